// The downstream 3D tasks: each head's shapes and ranges, the metrics on crafted pairs (normal
// angle, abs rel, end-point error, top-1), the SAC encoder's weights copied into the network (and
// inflated over a clip for the flows' early fusion), and
// short runs on a rendered dataset that lower their loss and save a checkpoint that reloads to the
// same metric.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "models/downstream/downstream_training.h"
#include "models/sac/sac_networks.h"
#include "sims/core/check.h"
#include "sims/dataset/downstream_data.h"

namespace segnav::models::downstream {
namespace {

namespace fs = std::filesystem;

sac::SacModelConfig tiny_sizes() {
  sac::SacModelConfig m;
  m.base_channels = 4;
  m.groups = 2;
  m.temporal_channels = 8;
  m.sensor_hidden = 8;
  m.fusion_dim = 8;
  return m;
}

DownstreamConfig tiny_config(const std::string& task) {
  DownstreamConfig c;
  c.task = task;
  c.fpn_channels = 8;
  c.pose_hidden = 16;
  return c;
}

struct TempDir {
  fs::path path = fs::temp_directory_path() / ("segnav_downstream_" + std::to_string(::getpid()));
  TempDir() { fs::create_directories(path); }
  ~TempDir() { fs::remove_all(path); }
};

TEST(Downstream, EachHeadHasItsShapeAndRange) {
  torch::manual_seed(0);
  const struct {
    const char* task;
    int frames;
    std::vector<std::int64_t> shape;
  } cases[] = {{"pose", 2, {3, 64}}, {"depth", 1, {3, 1, 32, 32}}, {"normal", 1, {3, 3, 32, 32}},
               {"optical_flow", 4, {3, 2, 32, 32}}, {"scene_flow", 4, {3, 3, 32, 32}}};
  for (const auto& c : cases) {
    DownstreamNet net(task_from_string(c.task), tiny_sizes(), tiny_config(c.task));
    const auto frames = torch::randint(0, 256, {3, c.frames, 32, 32, 3}).to(torch::kUInt8);
    const auto out = net->forward(frames);
    EXPECT_EQ(out.sizes().vec(), c.shape) << c.task;
    const std::string task = c.task;
    if (task == "depth") {
      EXPECT_GT(out.min().item<float>(), 0.f);
      EXPECT_LT(out.max().item<float>(), 1.f);
    } else if (task == "normal") {
      EXPECT_NEAR(out.pow(2).sum(1).sqrt().mean().item<float>(), 1.f, 1e-4);
    } else if (task != "pose") {
      EXPECT_LE(out.abs().max().item<float>(), 1.f);
    }
    // The wrong number of frames is an error naming the task.
    try {
      net->forward(torch::zeros({1, c.frames + 1, 32, 32, 3}, torch::kUInt8));
      ADD_FAILURE() << c.task << " accepted the wrong clip length";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(c.task), std::string::npos) << e.what();
    }
  }
}

TEST(Downstream, AFlowConv3dWithSpatialExtentKeepsTheShape) {
  auto c = tiny_config("optical_flow");
  c.temporal_spatial_kernel = 3;
  DownstreamNet net(Task::kOpticalFlow, tiny_sizes(), c);
  EXPECT_EQ(net->forward(torch::zeros({2, 4, 32, 32, 3}, torch::kUInt8)).sizes().vec(), (std::vector<std::int64_t>{2, 2, 32, 32}));
}

TEST(Downstream, MetricsOnCraftedPairs) {
  const auto valid = torch::ones({1, 1, 2}, torch::kBool);
  {  // Normals: one pixel exact, one at 90 degrees -> mean 45.
    const auto target = torch::tensor({0.f, 0.f, 0.f, 0.f, 1.f, 1.f}).view({1, 3, 1, 2});
    const auto pred = torch::tensor({0.f, 1.f, 0.f, 0.f, 1.f, 0.f}).view({1, 3, 1, 2});
    MetricSum m;
    add_to_metric(Task::kNormal, pred, target, valid, m);
    EXPECT_NEAR(m.value(), 45.0, 1e-3);
    EXPECT_NEAR(task_loss(Task::kNormal, pred, target, valid).item<float>(), 0.5f, 1e-6);  // 1 - cos, mean
  }
  {  // Abs rel: |0.6 - 0.5| / 0.5 and |0.25 - 0.25| / 0.25 -> 0.1; an invalid pixel does not count.
    const auto target = torch::tensor({0.5f, 0.25f}).view({1, 1, 1, 2});
    const auto pred = torch::tensor({0.6f, 0.25f}).view({1, 1, 1, 2});
    MetricSum m;
    add_to_metric(Task::kDepth, pred, target, valid, m);
    EXPECT_NEAR(m.value(), 0.1, 1e-6);
    MetricSum first_only;
    add_to_metric(Task::kDepth, pred, target, torch::tensor({true, false}).view({1, 1, 2}), first_only);
    EXPECT_NEAR(first_only.value(), 0.2, 1e-6);
  }
  {  // End-point error: (0.3, 0.4) against 0 is 0.5; an exact pixel 0.
    const auto target = torch::zeros({1, 2, 1, 2});
    const auto pred = torch::tensor({0.3f, 0.f, 0.4f, 0.f}).view({1, 2, 1, 2});
    MetricSum m;
    add_to_metric(Task::kOpticalFlow, pred, target, valid, m);
    EXPECT_NEAR(m.value(), 0.25, 1e-6);
    EXPECT_NEAR(task_loss(Task::kOpticalFlow, pred, target, valid).item<float>(), (0.35f + 0.f) / 2, 1e-6);  // L1 per pixel: mean of |0.3|, |0.4|
  }
  {  // Top-1: two of three.
    const auto logits = torch::tensor({5.f, 0.f, 0.f, 5.f, 5.f, 0.f}).view({3, 2});
    MetricSum m;
    add_to_metric(Task::kPose, logits, torch::tensor({0, 1, 1}, torch::kLong), torch::Tensor(), m);
    EXPECT_NEAR(m.value(), 2.0 / 3.0, 1e-9);
  }
  EXPECT_TRUE(task_metric(Task::kPose).higher_is_better);
  EXPECT_FALSE(task_metric(Task::kSceneFlow).higher_is_better);
}

TEST(Downstream, TheFloorIsTheTrainingMeanOrTheMostFrequentClass) {
  TaskTensors train, val;
  // Depth: two training maps of 0.2 and 0.4 (one pixel of the second invalid) -> the mean map is
  // (0.3, 0.2); a val sample equal to it scores 0.
  train.target = torch::tensor({0.2f, 0.2f, 0.4f, 0.9f}).view({2, 1, 1, 2});
  train.valid = torch::tensor({true, true, true, false}).view({2, 1, 2});
  train.frames = torch::zeros({2, 1, 1, 2, 3}, torch::kUInt8);
  val.target = torch::tensor({0.3f, 0.2f}).view({1, 1, 1, 2});
  val.valid = torch::ones({1, 1, 2}, torch::kBool);
  val.frames = torch::zeros({1, 1, 1, 2, 3}, torch::kUInt8);
  EXPECT_NEAR(mean_target_floor(train, val, Task::kDepth), 0.0, 1e-6);
  // Pose: class 5 is the most frequent in training; it is right on one of two val pairs.
  train = {torch::zeros({3, 2, 1, 1, 3}, torch::kUInt8), torch::tensor({5, 5, 7}, torch::kLong), {}};
  val = {torch::zeros({2, 2, 1, 1, 3}, torch::kUInt8), torch::tensor({5, 9}, torch::kLong), {}};
  EXPECT_NEAR(mean_target_floor(train, val, Task::kPose), 0.5, 1e-9);
}

// A tiny SAC encoder drawn from `seed`, saved as dir/encoder.pt.
struct SavedEncoder {
  sac::SacEncoder encoder;
  std::string file;
};
SavedEncoder saved_encoder(const TempDir& dir, std::uint64_t seed) {
  torch::manual_seed(seed);
  SavedEncoder out{sac::SacEncoder(tiny_sizes(), 4), (dir.path / "encoder.pt").string()};
  sac::save_encoder(out.encoder, out.file);
  return out;
}

TEST(Downstream, ThePretrainedEncoderIsCopiedIntoTheNetwork) {
  TempDir dir;
  auto [encoder, file] = saved_encoder(dir, 1);
  EXPECT_EQ(encoder_sizes(file).base_channels, 4);
  DownstreamNet net(Task::kDepth, encoder_sizes(file), tiny_config("depth"));
  load_pretrained_resnet(file, net->resnet);
  const auto from = encoder->resnet->named_parameters();
  for (const auto& p : net->resnet->named_parameters())
    EXPECT_TRUE(torch::equal(p.value(), *from.find(p.key()))) << p.key();
  // An encoder of other sizes is refused with the file named.
  DownstreamNet wider(Task::kDepth, [] { auto m = tiny_sizes(); m.base_channels = 8; return m; }(), tiny_config("depth"));
  try {
    load_pretrained_resnet(file, wider->resnet);
    ADD_FAILURE() << "a mismatched encoder was loaded";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(file), std::string::npos) << e.what();
  }
}

TEST(Downstream, EarlyFusionInflatesThePretrainedStemOverTheClip) {
  TempDir dir;
  auto [encoder, file] = saved_encoder(dir, 2);
  auto c = tiny_config("scene_flow");
  c.flow_fusion = "early";
  DownstreamNet net(Task::kSceneFlow, encoder_sizes(file), c);
  EXPECT_FALSE(net->temporal) << "early fusion has no Conv3D";
  EXPECT_EQ(net->resnet->stem->weight.size(1), 12) << "4 RGB frames stacked";
  load_pretrained_resnet(file, net->resnet);
  // Every frame's slot holds the RGB filters divided by the 4 frames; the rest is copied as is.
  const auto rgb = encoder->resnet->stem->weight;
  for (int k = 0; k < 4; ++k)
    EXPECT_TRUE(torch::allclose(net->resnet->stem->weight.slice(1, 3 * k, 3 * k + 3), rgb / 4.0)) << "frame " << k;
  EXPECT_TRUE(torch::equal(net->resnet->block4->conv2->weight, encoder->resnet->block4->conv2->weight));
  // So a clip of one repeated frame meets the encoder's features of that frame at every stage
  // (weight standardisation and the group norm after the stem take the division out). Only the
  // standardisation's epsilon differs: against the inflated filters' variance, 16 times smaller,
  // it weighs 16 times more, about 0.1 % of the features here.
  torch::NoGradGuard no_grad;
  const auto frame = torch::randint(0, 256, {2, 32, 32, 3}).to(torch::kUInt8);
  const auto clip = frame.unsqueeze(1).expand({2, 4, 32, 32, 3}).contiguous();
  const auto single = encoder->resnet->stages(encoder_input(frame));
  const auto stacked = net->resnet->stages(encoder_input(clip.flatten(0, 1)).reshape({2, 12, 32, 32}));
  for (std::size_t i = 0; i < single.size(); ++i)
    EXPECT_LT(((single[i] - stacked[i]).norm() / single[i].norm()).item<float>(), 5e-3f) << "stage " << i << " (relative)";
  EXPECT_EQ(net->forward(clip).sizes().vec(), (std::vector<std::int64_t>{2, 3, 32, 32}));
  EXPECT_THROW(DownstreamConfig::from_json({{"flow_fusion", "middle"}}), Error);
}

// A tiny rendered dataset of `kind` at 32 x 32 from 2 scenes of `split`.
std::string make_dataset(const fs::path& dir, sim::dataset::DownstreamKind kind, const std::string& split, int count) {
  sim::dataset::DownstreamRequest r;
  r.kind = kind;
  r.scenes = split + ":2";
  r.count = count;
  r.width = r.height = 32;
  r.threads = 2;
  const auto out = (dir / (std::string(sim::dataset::downstream_kind_name(kind)) + "_" + split)).string();
  sim::dataset::write_downstream_dataset(r, out);
  return out;
}

TEST(Downstream, ShortRunsLowerTheirLossAndTheCheckpointReloads) {
  TempDir dir;
  torch::manual_seed(2);
  sac::SacEncoder encoder(tiny_sizes(), 4);
  const auto encoder_file = (dir.path / "encoder.pt").string();
  sac::save_encoder(encoder, encoder_file);
  const auto kind = sim::dataset::DownstreamKind::kGeometry;
  for (const std::string task : {"depth", "normal"}) {
    auto c = tiny_config(task);
    c.encoder = encoder_file;
    c.train_data = make_dataset(dir.path, kind, "train", 48);
    c.val_data = make_dataset(dir.path, kind, "val", 16);
    c.steps = 60;
    c.batch = 8;
    c.learning_rate = 3e-3;
    c.log_every = 10;
    c.eval_every = 0;
    std::vector<double> losses;
    DownstreamHooks hooks;
    hooks.on_progress = [&](const DownstreamProgress& p) { losses.push_back(p.loss_average); };
    const auto ckpt = (dir.path / (task + ".pt")).string();
    const auto result = train_downstream(c, ckpt, torch::kCPU, hooks);
    ASSERT_GE(losses.size(), 3u);
    EXPECT_LT(losses.back(), 0.8 * losses.front()) << task;
    EXPECT_EQ(result.val_samples, 16);
    auto loaded = load_downstream(ckpt);
    EXPECT_EQ(loaded.config.task, task);
    const auto val = task_tensors(open_task_dataset(c.val_data, task_from_string(task)), task_from_string(task), c.val_data);
    EXPECT_NEAR(evaluate_task(loaded.net, val, task_from_string(task), 0, 8, torch::kCPU), result.metric, 1e-5);
  }
  {  // A frozen encoder keeps the SAC weights exactly; the head still learns.
    auto c = tiny_config("depth");
    c.encoder = encoder_file;
    c.freeze_encoder = true;
    c.train_data = (dir.path / "geometry_train").string();
    c.val_data = (dir.path / "geometry_val").string();
    c.steps = 5;
    c.batch = 4;
    const auto ckpt = (dir.path / "frozen.pt").string();
    train_downstream(c, ckpt, torch::kCPU);
    auto loaded = load_downstream(ckpt);
    const auto from = encoder->resnet->named_parameters();
    for (const auto& p : loaded.net->resnet->named_parameters())
      EXPECT_TRUE(torch::equal(p.value(), *from.find(p.key()))) << p.key();
  }
  // A dataset of the wrong kind is refused, naming the folder and the command that makes the right one.
  auto c = tiny_config("pose");
  c.encoder = encoder_file;
  c.train_data = c.val_data = (dir.path / "geometry_train").string();
  try {
    train_downstream(c, "", torch::kCPU);
    ADD_FAILURE() << "a geometry dataset was read for pose";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--kind pose"), std::string::npos) << e.what();
  }
}

TEST(Downstream, ConfigErrorsNameTheField) {
  EXPECT_THROW(DownstreamConfig::from_json({{"task", "segmentation"}}), Error);
  EXPECT_THROW(DownstreamConfig::from_json({{"init", "imagenet"}}), Error);
  EXPECT_THROW(DownstreamConfig::from_json({{"steps", 0}}), Error);
  EXPECT_THROW(DownstreamConfig::from_json({{"encoder", ""}}), Error);
  EXPECT_THROW(DownstreamConfig::from_json({{"temporal_spatial_kernel", 2}}), Error);
  EXPECT_THROW(DownstreamConfig::from_json({{"flow_steps", -1}}), Error);
  // The flows' own step count reaches the flows only.
  auto c = DownstreamConfig::from_json({{"steps", 100}, {"flow_steps", 300}, {"task", "scene_flow"}});
  EXPECT_EQ(c.total_steps(), 300);
  c.task = "depth";
  EXPECT_EQ(c.total_steps(), 100);
  c.task = "optical_flow";
  c.flow_steps = 0;
  EXPECT_EQ(c.total_steps(), 100);
  try {
    DownstreamConfig::from_json({{"batchsize", 3}});
    ADD_FAILURE();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("batchsize"), std::string::npos);
  }
}

}  // namespace
}  // namespace segnav::models::downstream
