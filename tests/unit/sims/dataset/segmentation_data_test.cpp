#include "sims/dataset/segmentation_data.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

#include "sims/core/check.h"
#include "sims/dataset/colour_classifier.h"
#include "sims/env/agents.h"
#include "sims/env/evaluation.h"
#include "sims/scene/categories.h"
#include "tests/support/error_of.h"

namespace segnav::sim::dataset {
namespace {

namespace fs = std::filesystem;
using task::ConfusionMatrix;

using test::error_of;

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream(p, std::ios::binary | std::ios::trunc) << bytes;
}

// One tiny dataset written once (scene loading dominates the time), at 1 and at 2 threads.
class SegmentationDatasetTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    std::random_device rd;
    root_ = new fs::path(fs::temp_directory_path() /
                         ("segnav_segdata_" + std::to_string(::getpid()) + "_" + std::to_string(rd())));
    write_segmentation_dataset(request(1), (*root_ / "one").string());
    write_segmentation_dataset(request(2), (*root_ / "two").string());
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
  }

  static SegDatasetRequest request(int threads) {
    SegDatasetRequest r;
    r.scenes = "train:2";
    r.count = 24;
    r.width = r.height = 32;
    r.seed = 5;
    r.threads = threads;
    r.frames_per_shard = 10;
    return r;
  }
  static fs::path dir(const std::string& name) { return *root_ / name; }
  // A copy of the one-thread dataset to damage.
  static fs::path copy(const std::string& name) {
    const fs::path to = dir(name);
    fs::copy(dir("one"), to, fs::copy_options::recursive | fs::copy_options::overwrite_existing);
    return to;
  }

  static fs::path* root_;
};
fs::path* SegmentationDatasetTest::root_ = nullptr;

TEST_F(SegmentationDatasetTest, ReopensWithTheRequestedFramesAndLabels) {
  const auto data = SegmentationDataset::open(dir("one").string());
  ASSERT_EQ(data.size(), 24);
  EXPECT_EQ(data.width(), 32);
  EXPECT_EQ(data.height(), 32);
  EXPECT_TRUE(fs::exists(dir("one") / "shard_00002.bin"));  // 10 + 10 + 4
  EXPECT_FALSE(fs::exists(dir("one") / "shard_00003.bin"));

  std::set<int> goals_seen, scenes_trajectory;
  int trajectory_frames = 0;
  std::array<long long, 41> pixels{};
  for (int i = 0; i < data.size(); ++i) {
    const auto& f = data.frame(i);
    ASSERT_EQ(f.rgb.size(), 32u * 32u * 3u);
    ASSERT_EQ(f.semantic.size(), 32u * 32u);
    for (auto c : f.semantic) {
      ASSERT_LE(c, 40);
      ++pixels[c];
      if (is_goal_category(c)) goals_seen.insert(c);
    }
    EXPECT_TRUE(f.scene_id == "apt_0" || f.scene_id == "apt_1") << f.scene_id;
    if (f.goal_category >= 0) {
      ++trajectory_frames;
      EXPECT_TRUE(is_goal_category(static_cast<CategoryId>(f.goal_category)));
    }
  }
  EXPECT_EQ(trajectory_frames, 12);  // trajectory_fraction 0.5, both scenes host episodes
  EXPECT_GE(goals_seen.size(), 3u);
  EXPECT_EQ(pixels, data.category_pixels());
  const auto index = nlohmann::json::parse(read_bytes(dir("one") / "index.json"));
  EXPECT_EQ(index["format"], "segnav-seg");
  EXPECT_EQ(index["shards"].size(), 3u);
  EXPECT_EQ(index["category_pixels"].get<std::vector<long long>>(),
            std::vector<long long>(pixels.begin(), pixels.end()));
}

TEST_F(SegmentationDatasetTest, SameSeedGivesTheSameBytesAtAnyThreadCount) {
  for (const auto& entry : fs::directory_iterator(dir("one"))) {
    const auto name = entry.path().filename();
    EXPECT_EQ(read_bytes(entry.path()), read_bytes(dir("two") / name)) << name;
  }
  const auto a = SegmentationDataset::open(dir("one").string());
  const auto b = SegmentationDataset::open(dir("two").string());
  ASSERT_EQ(a.size(), b.size());
  for (int i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.frame(i).rgb, b.frame(i).rgb) << i;
    EXPECT_EQ(a.frame(i).semantic, b.frame(i).semantic) << i;
    EXPECT_EQ(a.frame(i).goal_category, b.frame(i).goal_category) << i;
  }
}

TEST_F(SegmentationDatasetTest, DamagedFilesGiveErrorsNamingTheFile) {
  EXPECT_NE(error_of([] { SegmentationDataset::open(dir("missing").string()); }).find("index.json: no such file"),
            std::string::npos);

  const auto truncated = copy("truncated");
  const auto shard = truncated / "shard_00001.bin";
  std::string bytes = read_bytes(shard);
  write_bytes(shard, bytes.substr(0, bytes.size() / 2));
  auto message = error_of([&] { SegmentationDataset::open(truncated.string()); });
  EXPECT_NE(message.find("shard_00001.bin: truncated"), std::string::npos) << message;

  const auto corrupt = copy("corrupt");
  bytes = read_bytes(corrupt / "shard_00001.bin");
  for (std::size_t i = bytes.size() / 2; i < bytes.size() / 2 + 16; ++i) bytes[i] = static_cast<char>(~bytes[i]);
  write_bytes(corrupt / "shard_00001.bin", bytes);
  message = error_of([&] { SegmentationDataset::open(corrupt.string()); });
  EXPECT_NE(message.find("shard_00001.bin: corrupt"), std::string::npos) << message;

  const auto resized = copy("resized");
  auto index = nlohmann::json::parse(read_bytes(resized / "index.json"));
  index["width"] = 64;
  write_bytes(resized / "index.json", index.dump());
  message = error_of([&] { SegmentationDataset::open(resized.string()); });
  EXPECT_NE(message.find("shard_00000.bin: frames are 32x32 but index.json says 64x32"), std::string::npos) << message;

  const auto wrong_format = copy("wrong_format");
  index["width"] = 32;
  index["format"] = "something-else";
  write_bytes(wrong_format / "index.json", index.dump());
  message = error_of([&] { SegmentationDataset::open(wrong_format.string()); });
  EXPECT_NE(message.find("index.json: format 'something-else'"), std::string::npos) << message;

  index["format"] = "segnav-seg";
  index["version"] = 7;
  write_bytes(wrong_format / "index.json", index.dump());
  message = error_of([&] { SegmentationDataset::open(wrong_format.string()); });
  EXPECT_NE(message.find("index.json: version 7"), std::string::npos) << message;

  write_bytes(wrong_format / "index.json", "{not json");
  message = error_of([&] { SegmentationDataset::open(wrong_format.string()); });
  EXPECT_NE(message.find("index.json: not valid JSON"), std::string::npos) << message;
}

TEST_F(SegmentationDatasetTest, RewritingAFolderReplacesItsDataset) {
  const auto folder = copy("rewritten");
  auto smaller = request(1);
  smaller.scenes = "train:1";
  smaller.count = 5;
  write_segmentation_dataset(smaller, folder.string());
  EXPECT_EQ(SegmentationDataset::open(folder.string()).size(), 5);
  EXPECT_TRUE(fs::exists(folder / "shard_00000.bin"));
  EXPECT_FALSE(fs::exists(folder / "shard_00001.bin"));
}

TEST(ConfusionMatrix, IouOfHandMadeMasks) {
  using namespace category;
  // Pixel 3 is void in the truth and must not count, whatever was predicted there.
  const std::vector<std::uint8_t> truth = {kWall, kWall, kWall, kVoid, kChair, kChair, kTable, kTable};
  const std::vector<std::uint8_t> pred = {kWall, kWall, kChair, kChair, kChair, kVoid, kTable, kCabinet};
  ConfusionMatrix m;
  m.add(pred.data(), truth.data(), truth.size());
  EXPECT_DOUBLE_EQ(m.iou(kWall), 2.0 / 3.0);   // TP 2, FN 1
  EXPECT_DOUBLE_EQ(m.iou(kChair), 1.0 / 3.0);  // TP 1, FP 1 (a wall pixel), FN 1 (predicted void)
  EXPECT_DOUBLE_EQ(m.iou(kTable), 0.5);        // TP 1, FN 1
  EXPECT_DOUBLE_EQ(m.iou(kCabinet), 0.0);      // predicted once, never true
  EXPECT_TRUE(std::isnan(m.iou(kSofa)));       // neither true nor predicted
  EXPECT_TRUE(std::isnan(m.iou(kVoid)));
  // Cabinet is absent from the truth, so the mean leaves it out.
  EXPECT_DOUBLE_EQ(m.mean_iou({kWall, kChair, kCabinet}), 0.5);
  EXPECT_TRUE(std::isnan(m.mean_iou({kCabinet, kSofa})));
  EXPECT_DOUBLE_EQ(m.pixel_accuracy(), 4.0 / 7.0);

  const auto j = m.to_json();
  EXPECT_DOUBLE_EQ(j["miou_goal"].get<double>(), 1.0 / 3.0);  // chair is the only goal in the truth
  EXPECT_DOUBLE_EQ(j["miou_all"].get<double>(), (2.0 / 3.0 + 1.0 / 3.0 + 0.5) / 3.0);
  EXPECT_DOUBLE_EQ(j["per_category"]["chair"].get<double>(), 1.0 / 3.0);
  EXPECT_DOUBLE_EQ(j["per_category"]["cabinet"].get<double>(), 0.0);
  EXPECT_TRUE(j["per_category"]["sofa"].is_null());
  EXPECT_EQ(j["pixels"], 7);

  ConfusionMatrix twice = m;
  twice.merge(m);
  EXPECT_DOUBLE_EQ(twice.iou(kWall), m.iou(kWall));
  EXPECT_EQ(twice.count(kWall, kWall), 4);

  const std::uint8_t unlabeled = kUnlabeled, bad = 41, wall = kWall;
  ConfusionMatrix skip;
  skip.add(&wall, &unlabeled, 1);  // unlabeled truth is skipped like void
  EXPECT_EQ(skip.to_json()["pixels"], 0);
  EXPECT_NE(error_of([&] { skip.add(&bad, &wall, 1); }).find("ids must be 0..40"), std::string::npos);
}

// Frames where colour alone decides the class: a wall-grey background, chair-red, plant-green
// and bed-blue patches, and black void pixels.
SegmentationDataset colour_coded_dataset() {
  struct Patch {
    std::array<std::uint8_t, 3> rgb;
    CategoryId category;
  };
  const std::vector<Patch> palette = {{{128, 128, 128}, category::kWall}, {{200, 10, 10}, category::kChair},
                                      {{10, 200, 10}, category::kPlant},  {{10, 10, 200}, category::kBed},
                                      {{0, 0, 0}, category::kVoid}};
  std::vector<SegFrame> frames;
  for (int f = 0; f < 3; ++f) {
    SegFrame frame{8, 8, std::vector<std::uint8_t>(192), std::vector<std::uint8_t>(64), -1, "crafted"};
    for (int p = 0; p < 64; ++p) {
      const int row = p / 8, col = p % 8;
      // Mostly wall; the other patches move from frame to frame.
      const auto& patch = palette[row < 4 ? 0 : static_cast<std::size_t>(1 + (col + f) % 4)];
      std::copy(patch.rgb.begin(), patch.rgb.end(), frame.rgb.begin() + 3 * p);
      frame.semantic[static_cast<std::size_t>(p)] = patch.category;
    }
    frames.push_back(std::move(frame));
  }
  return SegmentationDataset::from_frames(std::move(frames));
}

TEST(ConfusionMatrix, BootstrapIntervalOfMiouSpreadsWithTheScenes) {
  // Scenes where the chair is found perfectly and scenes where it is missed half the time.
  const auto chair = static_cast<std::uint8_t>(category::kChair);
  std::vector<ConfusionMatrix> scenes(8);
  for (std::size_t k = 0; k < scenes.size(); ++k) {
    std::vector<std::uint8_t> truth(100, chair), predicted(100, chair);
    if (k % 2) std::fill(predicted.begin(), predicted.begin() + 50, static_cast<std::uint8_t>(category::kWall));
    scenes[k].add(predicted.data(), truth.data(), truth.size());
  }
  const auto j = task::bootstrap_miou(scenes);
  ConfusionMatrix pooled;
  for (const auto& m : scenes) pooled.merge(m);
  EXPECT_NEAR(j["miou_goal"]["mean"].get<double>(), pooled.mean_iou({chair}), 1e-12);
  EXPECT_LT(j["miou_goal"]["low"].get<double>(), j["miou_goal"]["mean"].get<double>());
  EXPECT_GT(j["miou_goal"]["high"].get<double>(), j["miou_goal"]["mean"].get<double>());
  EXPECT_EQ(j["clusters"], 8);
  // Identical scenes: no spread.
  const auto same = task::bootstrap_miou(std::vector<ConfusionMatrix>(4, scenes[0]));
  EXPECT_DOUBLE_EQ(same["miou_goal"]["low"].get<double>(), same["miou_goal"]["high"].get<double>());
}

TEST(ColourClassifier, ColourCodedClassesArePredictedPerfectly) {
  const auto data = colour_coded_dataset();
  ColourClassifier classifier;
  classifier.fit(data);
  ConfusionMatrix m;
  for (int i = 0; i < data.size(); ++i) {
    const auto& f = data.frame(i);
    std::vector<std::uint8_t> out(f.semantic.size());
    classifier.predict(f.rgb.data(), out.size(), out.data());
    m.add(out.data(), f.semantic.data(), out.size());
  }
  EXPECT_DOUBLE_EQ(m.pixel_accuracy(), 1.0);
  EXPECT_DOUBLE_EQ(m.to_json()["miou_all"].get<double>(), 1.0);

  // Unseen colours: a brighter red shares the chair's 3-bit bin; black was only ever void, so it
  // falls back to the most common category (wall).
  const std::uint8_t unseen[] = {220, 10, 10, 0, 0, 0};
  std::uint8_t out[2];
  classifier.predict(unseen, 2, out);
  EXPECT_EQ(out[0], category::kChair);
  EXPECT_EQ(out[1], category::kWall);

  const auto restored = ColourClassifier::from_json(nlohmann::json::parse(classifier.to_json().dump()));
  std::uint8_t again[2];
  restored.predict(unseen, 2, again);
  EXPECT_EQ(std::vector<std::uint8_t>(out, out + 2), std::vector<std::uint8_t>(again, again + 2));
  auto broken = classifier.to_json();
  broken["labels"] = "0123";
  EXPECT_NE(error_of([&] { ColourClassifier::from_json(broken); }).find("'labels' must have 32768"), std::string::npos);
}

TEST(ColourClassifier, RefusesADatasetWithoutLabels) {
  SegFrame frame{2, 2, std::vector<std::uint8_t>(12, 50), std::vector<std::uint8_t>(4, 0), -1, "void"};
  ColourClassifier classifier;
  EXPECT_NE(error_of([&] { classifier.fit(SegmentationDataset::from_frames({frame})); }).find("no labelled"),
            std::string::npos);
}

TEST(SpfTrajectoryFrames, OneFramePerFollowerStepInEpisodeOrder) {
  auto task = task::TaskConfig::objectgoal();
  task.camera.width = task.camera.height = 32;
  task.rgb = false;  // forced on for the frames
  const auto episodes = env::generate_dataset(task, {"val:2", 2, 3, 2}).episodes;
  ASSERT_EQ(episodes.size(), 2u);

  env::ShortestPathAgent follower;
  env::EvaluationConfig config;
  config.task = task;
  const auto result = env::evaluate(config, episodes, follower);
  std::map<std::string, int> steps;
  for (const auto& o : result.outcomes) steps[o.episode_id] = o.steps;

  const auto frames = spf_trajectory_frames(task, episodes, "", 2);
  const std::size_t expected = static_cast<std::size_t>(steps.at(episodes[0].episode_id) + steps.at(episodes[1].episode_id));
  ASSERT_EQ(frames.size(), expected);
  const auto first_of_second = static_cast<std::size_t>(steps.at(episodes[0].episode_id));
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& episode = episodes[i < first_of_second ? 0 : 1];
    EXPECT_EQ(frames[i].scene_id, episode.scene_id);
    EXPECT_EQ(frames[i].goal_category, *category_from_name(episode.object_category));
    EXPECT_EQ(frames[i].rgb.size(), 32u * 32u * 3u);
    EXPECT_EQ(frames[i].semantic.size(), 32u * 32u);
  }
  // The start view shows the goal (the task's episodes are sampled that way).
  const auto& start = frames[0];
  EXPECT_GT(std::count(start.semantic.begin(), start.semantic.end(), start.goal_category), 0);

  const auto capped = spf_trajectory_frames(task, episodes, "", 1, 3);
  ASSERT_EQ(capped.size(), 6u);
  EXPECT_EQ(capped[0].rgb, frames[0].rgb);  // the start view is kept
  EXPECT_EQ(capped[3].rgb, frames[first_of_second].rgb);
}

}  // namespace
}  // namespace segnav::sim::dataset
