#include "sims/dataset/segmentation_data.h"


#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <random>

#include "sims/core/check.h"
#include "sims/core/thread_pool.h"
#include "sims/dataset/shard_file.h"
#include "sims/env/agents.h"
#include "sims/env/environment.h"
#include "sims/env/evaluation.h"
#include "sims/env/scene_library.h"
#include "sims/scene/categories.h"

namespace segnav::sim::dataset {
namespace {

namespace fs = std::filesystem;

constexpr int kLabelCount = ConfusionMatrix::kClasses;  // semantic ids 0..40
constexpr const char* kIndexFormat = "segnav-seg";
constexpr int kIndexVersion = 1;

// Shard file: a fixed header, then one zlib stream holding, for all its frames in order,
//   every frame's rgb | every frame's semantic | goal category + 1 per frame (0 = none) |
//   one scene id per frame, each ended by '\n'.
// Grouped by channel, a frame's bytes are plain slices, and the stream comes out a few percent
// smaller than frame by frame.
// Header fields: width, height, frame count.
constexpr ShardFormat kShardFormat{"SEGSHARD", 1, 3, "segnav segmentation shard"};
// Shards are compressed between render waves, with the pool idle. On 64x64 frames level 1 runs
// about 2.5x faster than level 6 for files about 30% larger (6.8x vs 8.9x smaller than raw).
constexpr int kZlibLevel = 1;
// Bounds what a (corrupt) header may make the reader allocate for scene ids.
constexpr std::size_t kMaxSceneIdBytes = 4096;

// Scenes rendered per wave, per thread: enough to even out slow scenes, few enough that a wave's
// frames stay small next to a whole dataset.
constexpr int kScenesPerThreadPerWave = 4;

CategoryId stored_label(CategoryId c) { return c < kLabelCount ? c : category::kVoid; }

float uniform(std::mt19937_64& rng, float lo, float hi) {
  // From the raw bits: identical on every standard library.
  return lo + (hi - lo) * static_cast<float>(rng() >> 40) / static_cast<float>(1ull << 24);
}

SegFrame to_seg_frame(const render::Frame& frame, int goal_category, const std::string& scene_id) {
  SEGNAV_ASSERT(frame.rgb.size() == 3 * frame.category.size());
  SegFrame out{frame.width, frame.height, frame.rgb, frame.category, goal_category, scene_id};
  for (auto& c : out.semantic) c = stored_label(c);
  return out;
}

std::size_t pixels_of(int width, int height) { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }

void count_pixels(const SegFrame& frame, std::array<long long, kLabelCount>& counts) {
  for (auto c : frame.semantic) ++counts[c];
}

// ---- shards ----

std::string encode_payload(const std::vector<SegFrame>& frames) {
  std::string raw;
  for (const auto& f : frames) raw.append(f.rgb.begin(), f.rgb.end());
  for (const auto& f : frames) raw.append(f.semantic.begin(), f.semantic.end());
  for (const auto& f : frames) raw.push_back(static_cast<char>(f.goal_category + 1));
  for (const auto& f : frames) {
    SEGNAV_CHECK(f.scene_id.find('\n') == std::string::npos && f.scene_id.size() < kMaxSceneIdBytes,
                 "scene id '" + f.scene_id + "' cannot be stored in a shard (newline or too long)");
    raw += f.scene_id;
    raw += '\n';
  }
  return raw;
}

std::string encode_frames(const std::vector<SegFrame>& frames, int width, int height, const std::string& path) {
  return encode_shard(kShardFormat,
                      {static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(height),
                       static_cast<std::uint32_t>(frames.size())},
                      encode_payload(frames), kZlibLevel, path);
}

// The shard's frames, checked against what index.json says about them.
std::vector<SegFrame> read_shard(const std::string& path, int width, int height, int expected_count) {
  const std::string data = read_whole_file(path, "a shard listed in index.json");
  const ShardHeader header = read_shard_header(data, kShardFormat, path);
  const struct {
    std::uint32_t width, height, count;
    std::uint64_t raw_bytes;
  } h{header.fields[0], header.fields[1], header.fields[2], header.raw_bytes};
  SEGNAV_CHECK(static_cast<int>(h.width) == width && static_cast<int>(h.height) == height,
               path + ": frames are " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                   " but index.json says " + std::to_string(width) + "x" + std::to_string(height));
  SEGNAV_CHECK(static_cast<int>(h.count) == expected_count, path + ": holds " + std::to_string(h.count) +
                                                                " frames but index.json says " +
                                                                std::to_string(expected_count));
  const std::size_t pixels = pixels_of(width, height);
  const std::size_t fixed = h.count * (4 * pixels + 1);
  SEGNAV_CHECK(h.raw_bytes >= fixed + h.count && h.raw_bytes <= fixed + h.count * kMaxSceneIdBytes,
               path + ": corrupt shard header (payload size " + std::to_string(h.raw_bytes) + ")");
  const std::string raw = inflate_shard(data, header, kShardFormat, path);

  std::vector<SegFrame> frames(h.count);
  std::size_t at = 0;
  for (auto& f : frames) {
    f.width = width;
    f.height = height;
    f.rgb.assign(raw.begin() + static_cast<std::ptrdiff_t>(at), raw.begin() + static_cast<std::ptrdiff_t>(at + 3 * pixels));
    at += 3 * pixels;
  }
  for (auto& f : frames) {
    f.semantic.assign(raw.begin() + static_cast<std::ptrdiff_t>(at), raw.begin() + static_cast<std::ptrdiff_t>(at + pixels));
    at += pixels;
    for (auto c : f.semantic)
      SEGNAV_CHECK(c < kLabelCount, path + ": corrupt shard (semantic id " + std::to_string(c) + " outside 0..40)");
  }
  for (auto& f : frames) f.goal_category = static_cast<unsigned char>(raw[at++]) - 1;
  for (auto& f : frames) {
    const std::size_t end = raw.find('\n', at);
    SEGNAV_CHECK(end != std::string::npos, path + ": corrupt shard (scene ids cut short)");
    f.scene_id = raw.substr(at, end - at);
    at = end + 1;
  }
  SEGNAV_CHECK(at == raw.size(), path + ": corrupt shard (bytes after the last scene id)");
  return frames;
}

// Buffers frames and writes full shards as they fill; index.json is written by finish().
class ShardWriter {
 public:
  ShardWriter(std::string dir, int width, int height, int frames_per_shard)
      : dir_(std::move(dir)), width_(width), height_(height), per_shard_(frames_per_shard) {
    std::error_code error;
    fs::create_directories(dir_, error);
    SEGNAV_CHECK(!error && fs::is_directory(dir_), dir_ + ": cannot create the output folder (" + error.message() + ")");
    // A stale index would describe shards this run is about to overwrite.
    fs::remove(fs::path(dir_) / kIndexFile, error);
    SEGNAV_CHECK(!error, dir_ + "/" + kIndexFile + ": cannot remove the old index (" + error.message() + ")");
  }

  void add(SegFrame frame) {
    SEGNAV_ASSERT(frame.width == width_ && frame.height == height_);
    count_pixels(frame, pixels_);
    pending_.push_back(std::move(frame));
    if (static_cast<int>(pending_.size()) == per_shard_) flush();
  }

  void finish(const std::string& scenes, float hfov_deg) {
    flush();
    nlohmann::json index = {{"format", kIndexFormat}, {"version", kIndexVersion}, {"width", width_},
                            {"height", height_},     {"count", count_},         {"scenes", scenes},
                            {"hfov_deg", hfov_deg},  {"shards", shards_},       {"category_pixels", pixels_}};
    write_file_atomically((fs::path(dir_) / kIndexFile).string(), index.dump(2) + "\n");
    remove_shards_from(dir_, static_cast<int>(shards_.size()));
  }

 private:
  void flush() {
    if (pending_.empty()) return;
    const std::string name = shard_file_name(static_cast<int>(shards_.size()));
    const std::string path = (fs::path(dir_) / name).string();
    write_file_atomically(path, encode_frames(pending_, width_, height_, path));
    shards_.push_back({{"file", name}, {"count", pending_.size()}});
    count_ += static_cast<int>(pending_.size());
    pending_.clear();
  }


  std::string dir_;
  int width_, height_, per_shard_;
  std::vector<SegFrame> pending_;
  nlohmann::json shards_ = nlohmann::json::array();
  std::array<long long, kLabelCount> pixels_{};
  int count_ = 0;
};

// ---- index ----

struct ShardEntry {
  std::string file;
  int count;
};

struct Index {
  int width = 0, height = 0, count = 0;
  std::vector<ShardEntry> shards;
  std::array<long long, kLabelCount> category_pixels{};
};

Index read_index(const std::string& dir) {
  const std::string path = (fs::path(dir) / kIndexFile).string();
  const auto j = read_dataset_index(dir, kIndexFormat, kIndexVersion,
                                    "write the dataset with `segnav dataset segmentation --out " + dir + "`");
  Index index;
  index.width = index_field<int>(j, "width", path);
  index.height = index_field<int>(j, "height", path);
  index.count = index_field<int>(j, "count", path);
  SEGNAV_CHECK(index.width >= 1 && index.height >= 1 && index.count >= 0,
               path + ": width and height must be at least 1 and count not negative");
  const auto shards = index_field<nlohmann::json>(j, "shards", path);
  SEGNAV_CHECK(shards.is_array(), path + ": 'shards' must be an array");
  int total = 0;
  for (const auto& s : shards) {
    ShardEntry e{index_field<std::string>(s, "file", path), index_field<int>(s, "count", path)};
    SEGNAV_CHECK(!e.file.empty() && e.file.find('/') == std::string::npos && e.count >= 0,
                 path + ": bad shard entry " + s.dump());
    total += e.count;
    index.shards.push_back(std::move(e));
  }
  SEGNAV_CHECK(total == index.count, path + ": shards hold " + std::to_string(total) + " frames but count is " +
                                         std::to_string(index.count));
  const auto pixels = index_field<std::vector<long long>>(j, "category_pixels", path);
  SEGNAV_CHECK(pixels.size() == kLabelCount, path + ": category_pixels must have 41 entries");
  std::copy(pixels.begin(), pixels.end(), index.category_pixels.begin());
  return index;
}

// ---- generation ----

struct ScenePlan {
  std::string scene_id;
  std::uint64_t seed = 0;
  int frames = 0;
  int trajectory_frames = 0;
};

void validate(const SegDatasetRequest& r) {
  SEGNAV_CHECK(r.count >= 1, "segmentation dataset: count must be at least 1");
  SEGNAV_CHECK(r.width >= 1 && r.height >= 1 && r.width <= 4096 && r.height <= 4096,
               "segmentation dataset: width and height must be 1..4096");
  SEGNAV_CHECK(r.trajectory_fraction >= 0.f && r.trajectory_fraction <= 1.f,
               "segmentation dataset: trajectory_fraction must be in [0, 1]");
  SEGNAV_CHECK(r.frames_per_shard >= 1, "segmentation dataset: frames_per_shard must be at least 1");
  SEGNAV_CHECK(r.threads >= 0, "segmentation dataset: threads must be 0 (all cores) or more");
}

task::TaskConfig dataset_task(const SegDatasetRequest& r) {
  auto task = task::TaskConfig::objectgoal();
  task.camera.width = r.width;
  task.camera.height = r.height;
  task.rgb = true;
  task.validate();
  return task;
}

// Frames spread evenly over the scenes. Trajectory frames are spread by the running total
// (frame g is a trajectory frame when floor((g+1) f) > floor(g f)), so the dataset holds
// floor(count * f) of them whatever the per-scene rounding.
std::vector<ScenePlan> plan_scenes(const SegDatasetRequest& r) {
  const auto ids = env::scene_ids(env::scene_set(r.scenes));
  const int used = std::min<int>(static_cast<int>(ids.size()), r.count);
  auto trajectory_before = [&](long long g) {
    return static_cast<long long>(std::floor(static_cast<double>(g) * static_cast<double>(r.trajectory_fraction)));
  };
  std::vector<ScenePlan> plans;
  long long begin = 0;
  for (int k = 0; k < used; ++k) {
    const int n = r.count / used + (k < r.count % used ? 1 : 0);
    ScenePlan p;
    p.scene_id = ids[static_cast<std::size_t>(k)];
    p.seed = r.seed * 1000003 + static_cast<std::uint64_t>(k);
    p.frames = n;
    p.trajectory_frames = static_cast<int>(trajectory_before(begin + n) - trajectory_before(begin));
    plans.push_back(std::move(p));
    begin += n;
  }
  return plans;
}

// Up to `count` frames along follower trajectories of episodes sampled in the scene; fewer
// (possibly none) when the scene cannot host an episode.
void append_trajectory_frames(const std::shared_ptr<env::SceneAssets>& assets, const task::TaskConfig& task,
                              int count, std::uint64_t seed, std::vector<SegFrame>& out) {
  if (count == 0 || assets->goal_categories_present(task.success_distance).empty()) return;
  std::optional<env::Environment> env;
  try {
    env.emplace(assets, task, seed);  // samples the first episode
    for (int taken = 0; taken < count; ++taken) {
      out.push_back(to_seg_frame(env->frame(), env->goal_category(), assets->scene_id));
      if (taken + 1 < count) env->step(env->oracle_action());  // auto-resets into a new episode
    }
  } catch (const Error&) {
    // Sampling failed: the remaining frames come from random poses.
  }
}

void append_random_frames(env::SceneAssets& assets, const task::TaskConfig& task, int count, std::mt19937_64& rng,
                          std::vector<SegFrame>& out) {
  const auto& grid = assets.path_finder->grid();
  render::Frame frame;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3f position = grid.random_navigable_point(rng, grid.largest_island());
    const float yaw = uniform(rng, -static_cast<float>(M_PI), static_cast<float>(M_PI));
    const render::CameraPose pose{position + Eigen::Vector3f(0, task.camera_height, 0), yaw, 0.f};
    assets.renderer->render(task.camera, pose, render::kOutputRgb | render::kOutputCategory, frame);
    out.push_back(to_seg_frame(frame, -1, assets.scene_id));
  }
}

std::vector<SegFrame> scene_frames(const ScenePlan& plan, const task::TaskConfig& task) {
  try {
    auto assets = std::make_shared<env::SceneAssets>(plan.scene_id, env::load_scene_by_id(plan.scene_id), task);
    std::mt19937_64 rng(plan.seed);
    std::vector<SegFrame> frames;
    frames.reserve(static_cast<std::size_t>(plan.frames));
    append_trajectory_frames(assets, task, plan.trajectory_frames, rng(), frames);
    append_random_frames(*assets, task, plan.frames - static_cast<int>(frames.size()), rng, frames);
    return frames;
  } catch (const Error& e) {
    throw Error(plan.scene_id + ": " + e.what());
  }
}

// ---- SPF trajectories ----

// The shortest-path follower, keeping a copy of each busy environment's observation before it
// acts. evaluate() groups episodes by scene, in input order, and every scene runs in one
// environment, so the k-th episode to start in a scene is that scene's k-th input episode.
class RecordingFollower : public env::Agent {
 public:
  RecordingFollower(const std::vector<task::Episode>& episodes, std::vector<std::vector<SegFrame>>& frames)
      : frames_(frames) {
    for (std::size_t i = 0; i < episodes.size(); ++i) by_scene_[episodes[i].scene_id].episodes.push_back(i);
  }
  std::string name() const override { return follower_.name(); }

  std::vector<nav::Action> act(env::VectorEnv& envs, const env::ObservationBatch& observations) override {
    for (int i = 0; i < envs.size(); ++i)
      if (!envs.env(i).idle()) record(envs.env(i));
    return follower_.act(envs, observations);
  }

 private:
  struct SceneProgress {
    std::vector<std::size_t> episodes;  // input indices, in order
    std::size_t started = 0;
  };

  void record(const env::Environment& e) {
    auto& scene = by_scene_.at(e.episode().scene_id);
    if (e.steps() == 0) ++scene.started;
    SEGNAV_ASSERT(scene.started >= 1 && scene.started <= scene.episodes.size());
    frames_[scene.episodes[scene.started - 1]].push_back(
        to_seg_frame(e.frame(), e.goal_category(), e.episode().scene_id));
  }

  env::ShortestPathAgent follower_;
  std::vector<std::vector<SegFrame>>& frames_;
  std::map<std::string, SceneProgress> by_scene_;
};

// `keep` frames evenly spaced over the episode, the first one included.
void subsample(std::vector<SegFrame>& frames, int keep) {
  if (keep <= 0 || static_cast<int>(frames.size()) <= keep) return;
  std::vector<SegFrame> kept;
  const std::size_t n = frames.size();
  for (int k = 0; k < keep; ++k) kept.push_back(std::move(frames[static_cast<std::size_t>(k) * n / static_cast<std::size_t>(keep)]));
  frames = std::move(kept);
}

// ---- colour classifier ----

int bin_of(const std::uint8_t* rgb) {
  constexpr int shift = 8 - ColourClassifier::kBits;
  return (rgb[0] >> shift) << (2 * ColourClassifier::kBits) | (rgb[1] >> shift) << ColourClassifier::kBits |
         (rgb[2] >> shift);
}

// The bin at `bits` per channel containing a full-resolution (kBits) bin.
int coarser_bin(int bin, int bits) {
  constexpr int k = ColourClassifier::kBits, mask = (1 << k) - 1;
  const int drop = k - bits;
  const int r = (bin >> (2 * k)) >> drop, g = ((bin >> k) & mask) >> drop, b = (bin & mask) >> drop;
  return (r << (2 * bits)) | (g << bits) | b;
}

// The most frequent category of one histogram row (1..40; ties: the lower id), 0 when empty.
std::uint8_t majority(const long long* row) {
  int best = 0;
  for (int c = 1; c < kLabelCount; ++c)
    if (row[c] > row[best]) best = c;
  return static_cast<std::uint8_t>(best);
}

}  // namespace

// ---- public API ----

void write_segmentation_dataset(const SegDatasetRequest& request, const std::string& out_dir,
                                const std::function<void(int, int)>& progress) {
  validate(request);
  const auto task = dataset_task(request);
  const auto plans = plan_scenes(request);
  ShardWriter writer(out_dir, request.width, request.height, request.frames_per_shard);
  ThreadPool pool(request.threads);
  const std::size_t wave = static_cast<std::size_t>(kScenesPerThreadPerWave * pool.size());
  int done = 0;
  std::mutex progress_mutex;
  for (std::size_t first = 0; first < plans.size(); first += wave) {
    const std::size_t n = std::min(wave, plans.size() - first);
    std::vector<std::vector<SegFrame>> frames(n);
    pool.parallel_for(static_cast<int>(n), [&](int i, int) {
      const auto k = static_cast<std::size_t>(i);
      frames[k] = scene_frames(plans[first + k], task);
      std::lock_guard<std::mutex> lock(progress_mutex);
      done += static_cast<int>(frames[k].size());
      if (progress) progress(done, request.count);
    });
    for (auto& scene : frames)
      for (auto& f : scene) writer.add(std::move(f));
  }
  writer.finish(request.scenes, task.camera.hfov_deg);
}

SegmentationDataset SegmentationDataset::open(const std::string& dir) {
  const Index index = read_index(dir);
  std::vector<SegFrame> frames;
  frames.reserve(static_cast<std::size_t>(index.count));
  for (const auto& shard : index.shards) {
    auto part = read_shard((fs::path(dir) / shard.file).string(), index.width, index.height, shard.count);
    std::move(part.begin(), part.end(), std::back_inserter(frames));
  }
  // read_shard has checked every frame's size and ids.
  SegmentationDataset data;
  data.width_ = index.width;
  data.height_ = index.height;
  for (const auto& f : frames) count_pixels(f, data.category_pixels_);
  data.frames_ = std::move(frames);
  SEGNAV_CHECK(data.category_pixels_ == index.category_pixels,
               (fs::path(dir) / kIndexFile).string() + ": category_pixels disagree with the shards' frames");
  return data;
}

SegmentationDataset SegmentationDataset::from_frames(std::vector<SegFrame> frames) {
  SegmentationDataset data;
  if (!frames.empty()) {
    data.width_ = frames.front().width;
    data.height_ = frames.front().height;
  }
  const std::size_t pixels = pixels_of(data.width_, data.height_);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    SEGNAV_CHECK(f.width == data.width_ && f.height == data.height_ && f.rgb.size() == 3 * pixels &&
                     f.semantic.size() == pixels,
                 "segmentation frame " + std::to_string(i) + " is " + std::to_string(f.width) + "x" +
                     std::to_string(f.height) + " with " + std::to_string(f.rgb.size()) + " rgb and " +
                     std::to_string(f.semantic.size()) + " semantic bytes; frame 0 is " +
                     std::to_string(data.width_) + "x" + std::to_string(data.height_));
    for (auto c : f.semantic)
      SEGNAV_CHECK(c < kLabelCount, "segmentation frame " + std::to_string(i) + ": semantic id " +
                                        std::to_string(c) + " outside 0..40");
    count_pixels(f, data.category_pixels_);
  }
  data.frames_ = std::move(frames);
  return data;
}

std::vector<SegFrame> spf_trajectory_frames(const task::TaskConfig& task, const std::vector<task::Episode>& episodes,
                                            const std::string& scene_dir, int threads, int max_frames_per_episode) {
  env::EvaluationConfig config;
  config.task = task;
  config.task.rgb = true;
  config.scene_dir = scene_dir;
  config.threads = threads;
  std::vector<std::vector<SegFrame>> per_episode(episodes.size());
  RecordingFollower agent(episodes, per_episode);
  env::evaluate(config, episodes, agent);
  std::vector<SegFrame> out;
  for (auto& frames : per_episode) {
    subsample(frames, max_frames_per_episode);
    std::move(frames.begin(), frames.end(), std::back_inserter(out));
  }
  return out;
}

// ---- ConfusionMatrix ----

void ConfusionMatrix::add(const std::uint8_t* predicted, const std::uint8_t* truth, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const int t = truth[i], p = predicted[i];
    if (t >= kClasses || p >= kClasses) [[unlikely]] {
      // Unlabeled truth (mpcat40 41) is not a class: skipped like void.
      SEGNAV_CHECK(t == category::kUnlabeled && p < kClasses,
                   "confusion matrix: pixel " + std::to_string(i) + " has truth " + std::to_string(t) +
                       ", prediction " + std::to_string(p) + " (ids must be 0..40)");
      continue;
    }
    if (t == category::kVoid) continue;
    ++counts_[index(t, p)];
  }
}

void ConfusionMatrix::merge(const ConfusionMatrix& other) {
  for (std::size_t i = 0; i < counts_.size(); ++i) counts_[i] += other.counts_[i];
}

long long ConfusionMatrix::truth_pixels(int category) const {
  SEGNAV_ASSERT(category >= 0 && category < kClasses);
  long long n = 0;
  for (int p = 0; p < kClasses; ++p) n += count(category, p);
  return n;
}

double ConfusionMatrix::iou(int category) const {
  SEGNAV_ASSERT(category >= 0 && category < kClasses);
  if (category == category::kVoid) return std::numeric_limits<double>::quiet_NaN();
  long long predicted = 0;
  for (int t = 0; t < kClasses; ++t) predicted += count(t, category);
  const long long tp = count(category, category);
  const long long union_ = truth_pixels(category) + predicted - tp;
  if (union_ == 0) return std::numeric_limits<double>::quiet_NaN();
  return static_cast<double>(tp) / static_cast<double>(union_);
}

double ConfusionMatrix::mean_iou(const std::vector<int>& categories) const {
  double sum = 0;
  int n = 0;
  for (int c : categories)
    if (c != category::kVoid && truth_pixels(c) > 0) {
      sum += iou(c);
      ++n;
    }
  return n == 0 ? std::numeric_limits<double>::quiet_NaN() : sum / n;
}

double ConfusionMatrix::pixel_accuracy() const {
  long long correct = 0, total = 0;
  for (int t = 1; t < kClasses; ++t) {
    correct += count(t, t);
    total += truth_pixels(t);
  }
  return total == 0 ? std::numeric_limits<double>::quiet_NaN() : static_cast<double>(correct) / static_cast<double>(total);
}

nlohmann::json ConfusionMatrix::to_json() const {
  auto number = [](double v) { return std::isnan(v) ? nlohmann::json(nullptr) : nlohmann::json(v); };
  std::vector<int> goal(kGoalCategories.begin(), kGoalCategories.end()), all;
  nlohmann::json per_category = nlohmann::json::object();
  long long pixels = 0;
  for (int c = 1; c < kClasses; ++c) {
    all.push_back(c);
    per_category[std::string(category_info(static_cast<CategoryId>(c)).name)] = number(iou(c));
    pixels += truth_pixels(c);
  }
  return {{"miou_goal", number(mean_iou(goal))},
          {"miou_all", number(mean_iou(all))},
          {"per_category", per_category},
          {"pixel_accuracy", number(pixel_accuracy())},
          {"pixels", pixels}};
}

// ---- ColourClassifier ----

void ColourClassifier::fit(const SegmentationDataset& data) {
  // Histograms at every resolution kBits..0 (level b has 2^(3b) bins), so an empty bin can fall
  // back to the first coarser one that holds pixels.
  std::vector<std::vector<long long>> levels(kBits + 1);
  for (int b = 0; b <= kBits; ++b) levels[static_cast<std::size_t>(b)].assign((std::size_t{1} << (3 * b)) * kLabelCount, 0);
  auto& finest = levels[kBits];
  for (int i = 0; i < data.size(); ++i) {
    const auto& f = data.frame(i);
    for (std::size_t p = 0; p < f.semantic.size(); ++p)
      if (f.semantic[p] != category::kVoid) ++finest[static_cast<std::size_t>(bin_of(&f.rgb[3 * p])) * kLabelCount + f.semantic[p]];
  }
  for (int bin = 0; bin < kBins; ++bin)
    for (int b = 0; b < kBits; ++b) {
      auto* coarse = &levels[static_cast<std::size_t>(b)][static_cast<std::size_t>(coarser_bin(bin, b)) * kLabelCount];
      const auto* fine = &finest[static_cast<std::size_t>(bin) * kLabelCount];
      for (int c = 0; c < kLabelCount; ++c) coarse[c] += fine[c];
    }
  SEGNAV_CHECK(majority(levels[0].data()) != category::kVoid,
               "colour classifier: the dataset has no labelled (non-void) pixel to fit");
  labels_.assign(kBins, category::kVoid);
  for (int bin = 0; bin < kBins; ++bin)
    for (int b = kBits; b >= 0 && labels_[static_cast<std::size_t>(bin)] == category::kVoid; --b)
      labels_[static_cast<std::size_t>(bin)] =
          majority(&levels[static_cast<std::size_t>(b)][static_cast<std::size_t>(coarser_bin(bin, b)) * kLabelCount]);
}

void ColourClassifier::predict(const std::uint8_t* rgb, std::size_t pixels, std::uint8_t* out) const {
  SEGNAV_ASSERT(fitted());
  for (std::size_t p = 0; p < pixels; ++p) out[p] = labels_[static_cast<std::size_t>(bin_of(rgb + 3 * p))];
}

nlohmann::json ColourClassifier::to_json() const {
  SEGNAV_ASSERT(fitted());
  std::string labels(labels_.size(), '0');
  for (std::size_t i = 0; i < labels_.size(); ++i) labels[i] = static_cast<char>('0' + labels_[i]);
  return {{"format", "segnav-colour-classifier"}, {"version", 1}, {"bits", kBits}, {"labels", labels}};
}

ColourClassifier ColourClassifier::from_json(const nlohmann::json& json) {
  const std::string what = "colour classifier JSON";
  ColourClassifier out;
  try {
    SEGNAV_CHECK(json.is_object() && json.value("format", "") == "segnav-colour-classifier",
                 what + ": format must be segnav-colour-classifier");
    SEGNAV_CHECK(json.value("version", 0) == 1, what + ": version must be 1");
    SEGNAV_CHECK(json.value("bits", 0) == kBits, what + ": bits must be " + std::to_string(kBits));
    SEGNAV_CHECK(json.contains("labels") && json["labels"].is_string(), what + ": 'labels' must be a string");
    const auto& labels = json["labels"].get_ref<const std::string&>();
    SEGNAV_CHECK(labels.size() == static_cast<std::size_t>(kBins), what + ": 'labels' must have " +
                                                                       std::to_string(kBins) + " characters, has " +
                                                                       std::to_string(labels.size()));
    out.labels_.resize(labels.size());
    for (std::size_t i = 0; i < labels.size(); ++i) {
      const int c = labels[i] - '0';
      SEGNAV_CHECK(c >= 0 && c < kLabelCount, what + ": label " + std::to_string(i) + " is not a category 0..40");
      out.labels_[i] = static_cast<std::uint8_t>(c);
    }
  } catch (const nlohmann::json::exception& e) {
    throw Error(what + ": " + e.what());  // a field of the wrong type
  }
  return out;
}

}  // namespace segnav::sim::dataset
