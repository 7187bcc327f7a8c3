// SegDT: the key/value cache equals the full forward, the causal structure (no token sees a later
// one, pass 1 never sees a goal-mask token), shapes, the imitation loss against hand values,
// teacher recording that is the same at any thread count, a real short offline run that
// overfits four recorded episodes, and a real short online run (rollouts, PPO, distillation).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <thread>

#include "models/core/checkpoint.h"
#include "models/policy/goalreacher.h"
#include "models/rl/data_parallel.h"
#include "models/seg/segmenter.h"
#include "models/seg/segmenter_trainer.h"
#include "models/segdt/segdt.h"
#include "models/segdt/segdt_agent.h"
#include "models/segdt/segdt_experiment.h"
#include "models/segdt/segdt_online.h"
#include "models/segdt/segdt_trainer.h"
#include "models/segdt/segdt_training.h"
#include "models/segdt/trajectory_recorder.h"
#include "sims/core/check.h"
#include "sims/dataset/trajectory_data.h"
#include "sims/env/evaluation.h"

namespace segnav::models::segdt {
namespace {

namespace fs = std::filesystem;

// Drives a SegDT agent and recounts, step by step and apart from the agent's own scoring, each
// episode's pooled intersection and union of its predicted goal pixels (the category map equal to
// the goal category) with the true goal mask.
class IouRecount : public sim::env::Agent {
 public:
  explicit IouRecount(SegDTAgent& inner) : inner_(inner) {}
  std::string name() const override { return inner_.name(); }
  std::vector<std::string> sensors() const override { return inner_.sensors(); }
  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& sim) override {
    auto actions = inner_.drive(sim);
    const auto& obs = sim.observations();
    const auto pixels = static_cast<std::size_t>(obs.height) * obs.width;
    const auto truth = obs.get<std::uint8_t>("goal_mask");
    const auto goals = obs.get<std::int32_t>("goal_category");
    const auto& maps = inner_.last_prediction();
    for (int e = 0; e < obs.envs; ++e) {
      if (sim.env(e).idle()) continue;
      auto& [intersection, union_] = counts[sim.env(e).episode().scene_id + "/" + sim.env(e).episode().episode_id];
      for (std::size_t p = 0; p < pixels; ++p) {
        const std::size_t i = static_cast<std::size_t>(e) * pixels + p;
        const bool predicted = maps[i] == goals[static_cast<std::size_t>(e)], real = truth[i] != 0;
        intersection += predicted && real;
        union_ += predicted || real;
      }
    }
    return actions;
  }
  std::map<std::string, std::pair<long long, long long>> counts;

 private:
  SegDTAgent& inner_;
};

constexpr int kR = 32;

SegDTModelConfig tiny_model() {
  SegDTModelConfig m;
  m.d_model = 32;
  m.layers = 2;
  m.heads = 2;
  m.ffn_dim = 64;
  m.context_steps = 8;  // shorter than an episode, so that the window slides in these tests
  m.queries = 6;        // the decoder's: the query tokens are its input queries
  m.depth_channels = 4;
  m.mask_channels = 4;
  m.head_hidden = 16;
  m.num_actions = 4;
  auto& s = m.segmenter;
  s.resolution = kR;
  s.backbone_width = 8;
  s.pixel_dim = 16;
  s.mask_dim = 16;
  s.hidden_dim = 16;
  s.heads = 2;
  s.ffn_dim = 32;
  s.decoder_layers = 2;
  s.queries = 6;
  return m;
}

// The apartments' shipped model: pooled image tokens, query tokens as an offset to the decoder's
// own queries, and the goal-mask statistics.
SegDTModelConfig tiny_offset_model() {
  auto m = tiny_model();
  m.image_grid = 1;
  m.queries = 3;
  m.query_path = "offset";
  m.mask_statistics = true;
  return m;
}

// Random frames of one sequence of T steps (batch-major for B sequences).
FrameInputs random_inputs(int B, int T, int seed) {
  torch::manual_seed(seed);
  const int N = B * T;
  FrameInputs in;
  in.images = torch::randn({N, 3, kR, kR});
  in.depth = torch::rand({N, 1, kR, kR}) * 5;
  in.category = torch::full({N}, 3, torch::kLong);
  in.previous_action = torch::randint(0, 5, {N}, torch::kLong);
  in.timestep = torch::arange(T, torch::kLong).repeat({B});
  return in;
}

FrameInputs frame_of(const FrameInputs& in, int n) {
  return {in.images.slice(0, n, n + 1), in.depth.slice(0, n, n + 1), in.category.slice(0, n, n + 1),
          in.previous_action.slice(0, n, n + 1), in.timestep.slice(0, n, n + 1)};
}

seg::PixelDecoderOutput pixels_of(const seg::PixelDecoderOutput& p, int n) {
  seg::PixelDecoderOutput one{p.mask_features.slice(0, n, n + 1), {}};
  for (const auto& m : p.multi_scale) one.multi_scale.push_back(m.slice(0, n, n + 1));
  return one;
}

class SegDTNetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    torch::manual_seed(0);
    net_ = SegDTNet(tiny_model());
    net_->eval();
    offset_net_ = SegDTNet(tiny_offset_model());
    offset_net_->eval();
    torch::NoGradGuard no_grad;
    // Non-zero query mixing, so the history reaches the decoder in these tests.
    for (auto& p : offset_net_->named_parameters())
      if (p.key() == "query_mix") p.value().normal_(0, 0.5);
  }
  SegDTNet net_{nullptr}, offset_net_{nullptr};
};

TEST_F(SegDTNetTest, ShapesOfASequence) {
  torch::NoGradGuard no_grad;
  const int B = 2, T = 5;
  const auto in = random_inputs(B, T, 1);
  const auto out = net_->forward_sequence(in, B, T, {}, {});
  EXPECT_EQ(out.logits.sizes(), (std::vector<int64_t>{B, T, 4}));
  EXPECT_EQ(out.value.sizes(), (std::vector<int64_t>{B, T}));
  EXPECT_EQ(out.query_tokens.sizes(), (std::vector<int64_t>{B * T, 6, 32}));
  EXPECT_EQ(out.goal_masks.sizes(), (std::vector<int64_t>{B * T, kR, kR}));
  const auto decoded = net_->segment(out.query_tokens, out.pixels);
  EXPECT_EQ(decoded.mask_logits.back().sizes(), (std::vector<int64_t>{B * T, 6, kR / 2, kR / 2}));
  EXPECT_EQ(decoded.class_logits.back().sizes(), (std::vector<int64_t>{B * T, 6, seg::kSemanticClasses + 1}));
  // The whole coarsest map: 32 px, stem stride 2, three more halvings -> 2 x 2 image tokens.
  EXPECT_EQ(tiny_model().image_side(), 2);
  EXPECT_EQ(tiny_model().slots_per_step(), 1 + 4 + 2 + 6 + 1);
  EXPECT_EQ(tiny_offset_model().slots_per_step(), 1 + 1 + 2 + 3 + 1);
  // The paper's frames: 160 px with ResNet's stride-4 stem -> the 5 x 5 map of 1/32 (SegDT §4.1).
  SegDTModelConfig paper;
  paper.segmenter.resolution = 160;
  paper.segmenter.stem_stride = 4;
  EXPECT_EQ(paper.image_tokens(), 25);
  // The offset path's module reads pooled tokens and still starts as the single-frame decoder.
  const auto offset = offset_net_->forward_sequence(random_inputs(B, T, 1), B, T, {}, {});
  EXPECT_EQ(offset.query_tokens.sizes(), (std::vector<int64_t>{B * T, 3, 32}));
}

TEST_F(SegDTNetTest, TheQueryTokensAreTheDecodersInputQueries) {
  torch::NoGradGuard no_grad;
  const auto in = random_inputs(1, 3, 5);
  const auto out = net_->forward_sequence(in, 1, 3, {}, {});
  // The decoder run on the projected query tokens as its input queries is SegDT's segmentation...
  const auto mine = net_->segment(out.query_tokens, out.pixels);
  auto* projection = net_->named_modules()["query_projection"]->as<torch::nn::LinearImpl>();
  ASSERT_NE(projection, nullptr);
  const auto direct = net_->decoder->forward(out.pixels, {}, projection->forward(out.query_tokens));
  EXPECT_TRUE(torch::equal(mine.mask_logits.back(), direct.mask_logits.back()));
  // ... and other query tokens give other masks: the decoder's own learned queries are not read.
  const auto other = net_->segment(out.query_tokens + torch::randn_like(out.query_tokens), out.pixels);
  EXPECT_GT((other.mask_logits.back() - mine.mask_logits.back()).abs().max().item<float>(), 1e-4f);
  const auto learned = net_->decoder->forward(out.pixels);
  EXPECT_GT((learned.mask_logits.back() - mine.mask_logits.back()).abs().max().item<float>(), 1e-4f);
}

TEST_F(SegDTNetTest, CachedStepsEqualTheFullForward) {
  torch::NoGradGuard no_grad;
  const int T = 7;  // within the 8-step context
  const auto in = random_inputs(1, T, 2);
  const auto truth = (torch::rand({T, kR, kR}) > 0.7).to(torch::kFloat);
  for (auto* net : {&net_, &offset_net_})
    for (const bool given : {true, false}) {
      const auto what = std::string((*net)->config().query_path) + (given ? ", given masks" : "");
      const auto full = (*net)->forward_sequence(in, 1, T, given ? truth : torch::Tensor(), {});
      const auto pixels = (*net)->frame_features(in.images);
      KVCache cache;
      for (int t = 0; t < T; ++t) {
        const auto step =
            (*net)->step(pixels_of(pixels, t), frame_of(in, t), cache, given ? truth.slice(0, t, t + 1) : torch::Tensor());
        ASSERT_TRUE(torch::equal(step.goal_mask, full.goal_masks[t])) << "step " << t << " (" << what << ")";
        EXPECT_LT((step.logits - full.logits[0][t]).abs().max().item<float>(), 1e-5f) << "step " << t << " (" << what << ")";
        EXPECT_LT((step.value - full.value[0][t]).abs().item<float>(), 1e-5f) << "step " << t << " (" << what << ")";
      }
      EXPECT_EQ(cache.length(), T * (*net)->config().slots_per_step());
    }
}

TEST_F(SegDTNetTest, TheCacheKeepsOnlyTheContext) {
  torch::NoGradGuard no_grad;
  const int T = 20;
  const auto in = random_inputs(1, T, 3);
  const auto pixels = net_->frame_features(in.images);
  // What each step added to the cache, kept as it was when the step ran.
  struct Added {
    std::vector<torch::Tensor> keys, values;
    torch::Tensor position, is_mask;
  };
  const auto entries_of = [](const KVCache& c, int64_t t) {
    const auto at = c.step.eq(t).nonzero().squeeze(1);
    Added a;
    for (const auto& k : c.keys) a.keys.push_back(k.index_select(2, at));
    for (const auto& v : c.values) a.values.push_back(v.index_select(2, at));
    a.position = c.position.index_select(0, at);
    a.is_mask = c.is_mask.index_select(0, at);
    return a;
  };
  KVCache cache;
  std::vector<Added> added;
  for (int t = 0; t < T; ++t) {
    net_->step(pixels_of(pixels, t), frame_of(in, t), cache);
    added.push_back(entries_of(cache, t));
    ASSERT_EQ(added.back().position.size(0), tiny_model().slots_per_step()) << "step " << t;
  }
  // The window slid: the last 8 steps' entries, in step order, each exactly as its step wrote it.
  ASSERT_EQ(cache.length(), 8 * tiny_model().slots_per_step());
  EXPECT_EQ(cache.step.min().item<int64_t>(), T - 8);
  EXPECT_TRUE(torch::equal(cache.step, std::get<0>(cache.step.sort()))) << "steps out of order";
  for (int t = T - 8; t < T; ++t) {
    const auto now = entries_of(cache, t);
    const auto& then = added[static_cast<std::size_t>(t)];
    EXPECT_TRUE(torch::equal(now.position, then.position) && torch::equal(now.is_mask, then.is_mask)) << "step " << t;
    ASSERT_EQ(now.keys.size(), then.keys.size());
    for (std::size_t l = 0; l < now.keys.size(); ++l)
      EXPECT_TRUE(torch::equal(now.keys[l], then.keys[l]) && torch::equal(now.values[l], then.values[l]))
          << "layer " << l << ", step " << t;
  }
}

TEST_F(SegDTNetTest, LaterStepsAndMaskTokensDoNotReachEarlierOutputs) {
  torch::NoGradGuard no_grad;
  const int T = 6;
  auto in = random_inputs(1, T, 4);
  const auto truth = (torch::rand({T, kR, kR}) > 0.5).to(torch::kFloat);
  const auto before = net_->forward_sequence(in, 1, T, truth, {});
  // Change the last step's frame: every earlier output stays, the last one moves.
  auto changed = in;
  changed.images = in.images.clone();
  changed.images[T - 1] = torch::randn({3, kR, kR});
  changed.depth = in.depth.clone();
  changed.depth[T - 1] = torch::rand({1, kR, kR}) * 5;
  const auto after = net_->forward_sequence(changed, 1, T, truth, {});
  EXPECT_LT((after.logits.slice(1, 0, T - 1) - before.logits.slice(1, 0, T - 1)).abs().max().item<float>(), 1e-6f);
  EXPECT_LT((after.query_tokens.slice(0, 0, T - 1) - before.query_tokens.slice(0, 0, T - 1)).abs().max().item<float>(), 1e-6f);
  // (The actor's last layer starts near zero, so the critic shows the change.)
  EXPECT_GT((after.value[0][T - 1] - before.value[0][T - 1]).abs().item<float>(), 1e-4f);
  // Change a goal mask: the query tokens (pass 1) of every step stay; the actor's outputs from that step on move.
  auto other_truth = truth.clone();
  other_truth[2] = 1 - truth[2];
  const auto masked = net_->forward_sequence(in, 1, T, other_truth, {});
  EXPECT_LT((masked.query_tokens - before.query_tokens).abs().max().item<float>(), 1e-6f);
  EXPECT_LT((masked.logits.slice(1, 0, 2) - before.logits.slice(1, 0, 2)).abs().max().item<float>(), 1e-6f);
  EXPECT_GT((masked.value[0][2] - before.value[0][2]).abs().item<float>(), 1e-4f);
}

TEST(SegDTLoss, ImitationTermsMatchHandValues) {
  // Two steps, the second padding: logits (0, ln 3) -> softmax (1/4, 3/4); teacher (1/2, 1/2).
  auto logits = torch::tensor({0.f, std::log(3.f), 5.f, -5.f}).view({1, 2, 2});
  auto probs = torch::tensor({0.5f, 0.5f, 1.f, 0.f}).view({1, 2, 2});
  auto valid = torch::tensor({true, false}).view({1, 2});
  const double expected = -(0.5 * std::log(0.25) + 0.5 * std::log(0.75));
  EXPECT_NEAR(soft_cross_entropy(logits, probs, valid).item<double>(), expected, 1e-6);
  auto value = torch::tensor({1.5f, 100.f}).view({1, 2}), target = torch::tensor({0.5f, 0.f}).view({1, 2});
  EXPECT_NEAR(masked_mse(value, target, valid).item<double>(), 1.0, 1e-6);
  // SegDT Eq. 1: lambda_act 1, lambda_MSE 0.1, lambda_segm 1 are the defaults.
  const SegDTLossConfig defaults;
  EXPECT_EQ(defaults.action_weight, 1.f);
  EXPECT_EQ(defaults.value_weight, 0.1f);
  EXPECT_EQ(defaults.segmentation_weight, 1.f);
  EXPECT_EQ(defaults.seg.mask_weight, 5.f);
  EXPECT_EQ(defaults.seg.dice_weight, 5.f);
  EXPECT_EQ(defaults.seg.class_weight, 2.f);
}

TEST(SegDTConfig, RoundTripsAndNamesBadFields) {
  SegDTConfig c;
  c.model = tiny_model();
  const auto back = SegDTConfig::from_json(c.to_json());
  EXPECT_EQ(back.to_json(), c.to_json());
  auto j = c.to_json();
  j["model"]["heads"] = 3;
  try {
    SegDTConfig::from_json(j);
    FAIL() << "d_model 32 with 3 heads was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.d_model"), std::string::npos) << e.what();
  }
  j = c.to_json();
  j["train"]["bogus"] = 1;
  EXPECT_THROW(SegDTConfig::from_json(j), Error);
}

TEST(SegDTConfig, ACheckpointFromBeforeTheQueryPathKeepsTheModelItWasTrainedWith) {
  SegDTConfig c;
  c.model = tiny_model();
  auto old = c.to_json();
  old["model"].erase("query_path");
  old["model"].erase("mask_statistics");
  old["train"].erase("group_by_length");
  // A checkpoint's config is a full dump, so a missing key means a file from before it existed.
  const auto from_file = SegDTConfig::from_checkpoint(old);
  EXPECT_EQ(from_file.model.query_path, "offset");
  EXPECT_TRUE(from_file.model.mask_statistics);
  EXPECT_FALSE(from_file.train.group_by_length);
  // A config a user writes takes the defaults; a checkpoint that has the keys keeps them.
  const auto written = SegDTConfig::from_json(old);
  EXPECT_EQ(written.model.query_path, "decoder_input");
  EXPECT_FALSE(written.model.mask_statistics);
  EXPECT_TRUE(written.train.group_by_length);
  EXPECT_EQ(SegDTConfig::from_checkpoint(c.to_json()).to_json(), c.to_json());
  // The shipped apartment checkpoints load as trained (pooled 2x2 tokens, 8 queries, the offset).
  const auto shipped = SegDTConfig::from_checkpoint(
      read_checkpoint_meta(std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/segdt.pt", kSegDTModel).config);
  EXPECT_EQ(shipped.model.query_path, "offset");
  EXPECT_EQ(shipped.model.queries, 8);
  EXPECT_EQ(shipped.model.image_tokens(), 4);
  SegDTNet net(shipped.model);
  load_checkpoint(std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/segdt.pt", kSegDTModel, *net, nullptr);
  // A bad path is named; so is a query count the decoder cannot take as its input.
  auto j = c.to_json();
  j["model"]["query_path"] = "sideways";
  try {
    SegDTConfig::from_json(j);
    ADD_FAILURE() << "query_path sideways was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.query_path"), std::string::npos) << e.what();
  }
  auto mismatched = tiny_model();
  mismatched.queries = 5;
  try {
    SegDTNet wrong(mismatched);
    ADD_FAILURE() << "5 query tokens for a 6-query decoder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("model.queries (5)"), std::string::npos) << e.what();
  }
}

torch::Tensor parameters_of(torch::nn::Module& module) {
  std::vector<torch::Tensor> all;
  for (const auto& p : module.parameters()) all.push_back(p.detach().flatten());
  return torch::cat(all);
}

// A trajectory of random frames of the given size (the GoalReacher's 4 actions, uniform teacher).
sim::dataset::Trajectory random_trajectory(int steps, int size, int goal) {
  sim::dataset::Trajectory t;
  t.goal_category = goal;
  t.width = t.height = size;
  t.num_actions = 4;
  std::mt19937 rng(1);
  const std::size_t px = static_cast<std::size_t>(size) * size;
  std::vector<std::uint8_t> rgb(px * 3), semantic(px);
  std::vector<float> depth(px);
  const std::vector<float> probs{0.25f, 0.25f, 0.25f, 0.25f};
  for (int s = 0; s < steps; ++s) {
    for (auto& v : rgb) v = static_cast<std::uint8_t>(rng() % 256);
    for (std::size_t i = 0; i < px; ++i) {
      semantic[i] = static_cast<std::uint8_t>(i < px / 3 ? goal : 1 + rng() % 20);
      depth[i] = static_cast<float>(rng() % 5000) / 1000.f;
    }
    t.add_step(rgb.data(), depth.data(), semantic.data(), 1, s == 0 ? -1 : 1, s, probs.data(), 0.5f, -0.01f);
  }
  return t;
}

TEST(SegDTBatches, LengthGroupsAreEachTrajectorysNeighboursInLength) {
  std::vector<sim::dataset::Trajectory> t;
  for (int steps : {5, 1, 9, 3, 7, 2}) t.push_back(random_trajectory(steps, 4, 3));
  // By length: #1 (1), #5 (2), #3 (3), #0 (5), #4 (7), #2 (9).
  const auto groups = length_groups(t, 3);
  ASSERT_EQ(groups.size(), 6u);
  EXPECT_EQ(groups[1], (std::vector<std::size_t>{1, 5, 3}));  // the shortest: the window starts at it
  EXPECT_EQ(groups[0], (std::vector<std::size_t>{3, 0, 4}));  // centred
  EXPECT_EQ(groups[2], (std::vector<std::size_t>{0, 4, 2}));  // the longest: the window ends at it
  // A batch larger than the data repeats trajectories, every one of them in every group.
  const auto all = length_groups(t, 8);
  for (const auto& g : all) {
    EXPECT_EQ(g.size(), 8u);
    EXPECT_EQ(std::set<std::size_t>(g.begin(), g.end()).size(), 6u);
  }
}

TEST(SegDTPaperScale, ConstructsTakesATrainingStepAndRunsACachedStep) {
  // SegDT §4-5 sizes: d 768 (GPT-2), 12 layers, 160 px, the whole 5 x 5 map of 1/32, 50 queries,
  // 64 frames of context. One training step on a 2-step window at batch 1 (64 frames of this
  // model are for a GPU), then one cached episode step.
  const auto config = SegDTConfig::load(std::string(SEGNAV_SOURCE_DIR) + "/models/configs/segdt_paper.json");
  const auto& m = config.model;
  EXPECT_EQ(m.d_model, 768);
  EXPECT_EQ(m.context_steps, 64);
  EXPECT_EQ(m.queries, 50);
  EXPECT_EQ(m.segmenter.resolution, 160);
  EXPECT_EQ(m.image_tokens(), 25);
  EXPECT_EQ(m.slots_per_step(), 1 + 25 + 2 + 50 + 1);
  // Its segmenter section is the segmenter config that trains the file it starts from.
  const auto segmenter = seg::SegmenterConfig::load(std::string(SEGNAV_SOURCE_DIR) + "/models/configs/segmenter_paper.json");
  EXPECT_EQ(segmenter.to_json()["model"], config.to_json()["model"]["segmenter"]);
  torch::manual_seed(0);
  SegDTNet net(m);
  net->train();
  const auto episode = random_trajectory(2, m.segmenter.resolution, 3);
  std::mt19937_64 rng(0);
  auto generator = at::detail::createCPUGenerator(1);
  const auto batch = make_batch({Window{&episode, 0, 2}}, 0.f, rng, torch::kCPU);
  auto [optimizer, factors] = make_optimizer(*net, config.train);
  const auto before = parameters_of(*net);
  const auto terms = training_loss(*net, batch, config.loss, rng, generator);
  ASSERT_TRUE(std::isfinite(terms.total.item<double>()));
  EXPECT_GT(terms.segmentation, 0);
  optimizer->zero_grad();
  terms.total.backward();
  optimizer->step();
  EXPECT_GT((parameters_of(*net) - before).abs().max().item<float>(), 0.f);
  net->eval();
  torch::NoGradGuard no_grad;
  KVCache cache;
  const auto pixels = net->frame_features(batch.in.images.slice(0, 0, 1));
  const auto step = net->step(pixels, frame_of(batch.in, 0), cache);
  EXPECT_EQ(step.logits.sizes(), (std::vector<int64_t>{4}));
  EXPECT_EQ(step.goal_mask.sizes(), (std::vector<int64_t>{160, 160}));
  EXPECT_EQ(cache.length(), m.slots_per_step());
}

class SegDTTrainingTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("segnav_segdt_test_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    RecordRequest r;
    r.teacher = "spf";
    r.scenes = "train:2";
    r.episodes = 4;
    r.width = r.height = kR;
    r.envs = 2;
    r.threads = 1;
    one_thread_ = record_trajectories(r);
    sim::dataset::write_trajectory_dataset(one_thread_, (root_ / "one").string(), "{}");
    r.threads = 2;
    sim::dataset::write_trajectory_dataset(record_trajectories(r), (root_ / "two").string(), "{}");
    // A briefly trained tiny segmenter stands in for the shipped one, as the initialisation.
    sim::dataset::SegDatasetRequest frames;
    frames.scenes = "train:2";
    frames.count = 96;
    frames.width = frames.height = kR;
    frames.threads = 1;
    sim::dataset::write_segmentation_dataset(frames, (root_ / "frames").string());
    seg::SegmenterTrainOptions s;
    s.config.model = tiny_model().segmenter;
    s.config.loss.points = 64;
    s.config.train.dataset = (root_ / "frames").string();
    s.config.train.batch = 8;
    s.config.train.steps = 250;
    s.config.train.lr = 3e-3f;
    s.config.train.warmup_steps = 10;
    s.config.train.checkpoint_every = 1000;
    s.out_dir = (root_ / "segmenter").string();
    segmenter_ = seg::train_segmenter(s).checkpoint;
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  // A tiny SegDT cloned for `steps` from the follower episodes (an online phase's start).
  static SegDTTrainOptions tiny_offline(const fs::path& out, long long steps) {
    SegDTTrainOptions offline;
    offline.config.model = tiny_model();
    offline.config.loss.seg.points = 64;
    offline.config.train.dataset = (root_ / "one").string();
    offline.config.train.segmenter = segmenter_;
    offline.config.train.batch = 2;
    offline.config.train.steps = steps;
    offline.out_dir = out.string();
    return offline;
  }
  static fs::path root_;
  static std::vector<sim::dataset::Trajectory> one_thread_;
  static std::string segmenter_;
};
std::string SegDTTrainingTest::segmenter_;
fs::path SegDTTrainingTest::root_;
std::vector<sim::dataset::Trajectory> SegDTTrainingTest::one_thread_;

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

TEST_F(SegDTTrainingTest, RecordedFollowerEpisodesAreCompleteAndThreadIndependent) {
  ASSERT_EQ(one_thread_.size(), 4u);
  for (const auto& t : one_thread_) {
    EXPECT_GE(t.steps(), 1);
    EXPECT_EQ(t.previous_action.front(), -1);
    EXPECT_EQ(t.action.back(), 0) << "the follower's episodes end with stop";
    EXPECT_TRUE(t.success);
    for (int s = 0; s < t.steps(); ++s) {
      EXPECT_EQ(t.step[static_cast<std::size_t>(s)], s);
      EXPECT_EQ(t.probs[static_cast<std::size_t>(s * 4 + t.action[static_cast<std::size_t>(s)])], 1.f);
    }
    // The follower's value is the discounted return: v_T-1 = r_T-1, v_t = r_t + 0.99 v_t+1.
    EXPECT_FLOAT_EQ(t.value.back(), t.reward.back());
    if (t.steps() > 1) {
      EXPECT_NEAR(t.value[0], t.reward[0] + 0.99f * t.value[1], 1e-5f);
    }
  }
  for (const auto& entry : fs::directory_iterator(root_ / "one"))
    EXPECT_EQ(read_bytes(entry.path()), read_bytes(root_ / "two" / entry.path().filename())) << entry.path();
}

// 64 steps of recorded frames as one episode: the fixture's follower episodes one after another,
// their steps numbered 0..63 (each episode is shorter than the 64 steps an episode may last).
sim::dataset::Trajectory episode_of_64_steps(const std::vector<sim::dataset::Trajectory>& recorded) {
  sim::dataset::Trajectory out;
  out.goal_category = recorded.front().goal_category;
  out.width = recorded.front().width;
  out.height = recorded.front().height;
  out.num_actions = recorded.front().num_actions;
  const std::size_t px = static_cast<std::size_t>(out.width) * out.height;
  for (int t = 0, k = 0, s = 0; t < 64; ++t, ++s) {
    if (s == recorded[static_cast<std::size_t>(k)].steps()) k = (k + 1) % static_cast<int>(recorded.size()), s = 0;
    const auto& r = recorded[static_cast<std::size_t>(k)];
    const auto ss = static_cast<std::size_t>(s);
    out.add_step(r.rgb.data() + ss * px * 3, r.depth.data() + ss * px, r.semantic.data() + ss * px, r.action[ss],
                 t == 0 ? -1 : out.action.back(), t, r.probs.data() + ss * static_cast<std::size_t>(r.num_actions),
                 r.value[ss], r.reward[ss]);
  }
  return out;
}

TEST_F(SegDTTrainingTest, ACachedStepEqualsTheFullForwardAtEveryStepOfAWholeEpisode) {
  torch::NoGradGuard no_grad;
  const auto episode = episode_of_64_steps(one_thread_);
  ASSERT_EQ(episode.steps(), 64);
  std::mt19937_64 rng(0);
  const auto batch = make_batch({Window{&episode, 0, 64}}, 0.f, rng, torch::kCPU);
  // The shipped context covers the whole episode: at every step t = 1..64 the cached step is the
  // forward the model trains on. A context of 8 slides, and past it the cached step is not.
  for (const int context : {64, 8}) {
    auto model = tiny_model();
    model.context_steps = context;
    torch::manual_seed(7);
    SegDTNet net(model);
    net->eval();
    const auto full = net->forward_sequence(batch.in, 1, 64, {}, {});
    const auto pixels = net->frame_features(batch.in.images);
    KVCache cache;
    float worst_within = 0, worst_past = 0;
    for (int t = 0; t < 64; ++t) {
      const auto step = net->step(pixels_of(pixels, t), frame_of(batch.in, t), cache);
      const float gap = std::max((step.logits - full.logits[0][t]).abs().max().item<float>(),
                                 (step.value - full.value[0][t]).abs().item<float>());
      if (t < context) {
        ASSERT_TRUE(torch::equal(step.goal_mask, full.goal_masks[t])) << "context " << context << ", step " << t + 1;
        ASSERT_LT(gap, 1e-5f) << "context " << context << ", step " << t + 1;
        worst_within = std::max(worst_within, gap);
      } else {
        worst_past = std::max(worst_past, gap);
      }
    }
    EXPECT_LT(worst_within, 1e-5f);
    if (context < 64) {
      EXPECT_GT(worst_past, 1e-4f) << "a sliding window's cached step past the window";
    }
  }
}

TEST_F(SegDTTrainingTest, OverfitsFourEpisodes) {
  SegDTTrainOptions o;
  o.config.model = tiny_model();
  o.config.loss.seg_frames = 16;
  o.config.loss.seg.points = 64;
  auto& t = o.config.train;
  t.dataset = (root_ / "one").string();
  t.segmenter = segmenter_;
  t.batch = 4;
  t.steps = 400;
  t.lr = 3e-3f;
  t.warmup_steps = 5;
  t.decoder_lr_scale = 1.f;
  t.ground_truth_mask_fraction = 0.5f;
  t.log_every = 30;
  t.checkpoint_every = 1000;
  o.out_dir = (root_ / "run").string();
  std::vector<SegDTProgress> reports;
  SegDTHooks hooks;
  hooks.on_progress = [&](const SegDTProgress& p) { reports.push_back(p); };
  const auto result = train_segdt_offline(o, hooks);
  ASSERT_GE(reports.size(), 2u);
  EXPECT_EQ(result.step, 400);
  EXPECT_GT(reports.back().action_accuracy, reports.front().action_accuracy + 0.1)
      << reports.front().action_accuracy << " -> " << reports.back().action_accuracy;
  EXPECT_GT(reports.back().goal_iou, reports.front().goal_iou + 0.05)
      << reports.front().goal_iou << " -> " << reports.back().goal_iou;
  EXPECT_LT(reports.back().segmentation_loss, reports.front().segmentation_loss);
  // The checkpoint resumes, and refuses a different model.
  ASSERT_TRUE(fs::exists(result.checkpoint));
  o.resume = result.checkpoint;
  t.steps = 405;
  EXPECT_EQ(train_segdt_offline(o).step, 405);
  o.config.model.layers = 3;
  EXPECT_THROW(train_segdt_offline(o), Error);

  // The trained checkpoint as an evaluator agent, on its own masks and on the ground truth, at the
  // model's resolution and at twice it (frames resized in, maps resized out).
  sim::env::EvaluationConfig ec;
  ec.task = sim::task::TaskConfig::objectgoal();
  ec.task.rgb = true;
  ec.envs = 2;
  ec.threads = 1;
  for (const int side : {kR, 2 * kR}) {
    ec.task.camera.width = ec.task.camera.height = side;
    sim::env::DatasetRequest request;
    request.scenes = "train:2";
    request.count = 4;
    request.threads = 1;
    const auto episodes = sim::env::generate_dataset(ec.task, request).episodes;
    SegDTAgent predicted(result.checkpoint, "cpu", "predicted");
    IouRecount recount(predicted);
    const auto run = sim::env::evaluate(ec, episodes, recount);
    EXPECT_EQ(run.outcomes.size(), episodes.size());
    EXPECT_GT(predicted.iou_frames(), 0);
    EXPECT_EQ(predicted.last_prediction().size(), static_cast<std::size_t>(2 * side * side));
    int measured = 0;
    for (const auto& o : run.outcomes) {
      // Each episode's IoU is the recount's pooled intersection over union, or -1 where both
      // masks were empty throughout.
      const double iou = predicted.episode_iou().iou(o.scene_id, o.episode_id);
      const auto [intersection, union_] = recount.counts.at(o.scene_id + "/" + o.episode_id);
      if (union_ == 0) EXPECT_EQ(iou, -1.0);
      else EXPECT_DOUBLE_EQ(iou, static_cast<double>(intersection) / static_cast<double>(union_));
      measured += iou >= 0;
    }
    EXPECT_GT(measured, 0) << "some episode saw its goal, predicted or true";
    EXPECT_EQ(predicted.episode_iou().iou("no such scene", "0"), -1.0);
    SegDTAgent truth(result.checkpoint, "cpu", "ground_truth");
    EXPECT_EQ(sim::env::evaluate(ec, episodes, truth).outcomes.size(), episodes.size());
    EXPECT_EQ(truth.iou_frames(), 0) << "no prediction is made on ground-truth masks";
  }
  EXPECT_THROW(SegDTAgent(result.checkpoint, "cpu", "sometimes"), Error);
  EXPECT_THROW(SegDTAgent(segmenter_, "cpu", "predicted"), Error) << "a segmenter checkpoint is not SegDT's";
}

// An RNN teacher's checkpoint at the fixture's resolution.
void save_rnn(policy::GoalReacherNet& rnn, const policy::GoalReacherConfig& g, const std::string& path) {
  CheckpointMeta rm;
  rm.model = "goalreacher";
  rm.config = g.to_json();
  save_checkpoint(path, rm, *rnn, nullptr);
}

// The online phase from `init` with `teacher` on two training scenes, two environments at a time.
SegDTTrainOptions tiny_online(const SegDTTrainOptions& offline, const std::string& init, const std::string& teacher) {
  SegDTTrainOptions o;
  o.config = offline.config;
  auto& c = o.config.online;
  c.init = init;
  c.teacher = teacher;
  c.scenes = "train:2";
  c.envs = 2;
  c.batch = 4;
  return o;
}

TEST_F(SegDTTrainingTest, OnlinePhaseLearnsBothModelsFromTheRnnsRollouts) {
  // The offline SegDT it starts from, briefly cloned, and an untrained RNN at the same resolution.
  const auto offline = tiny_offline(root_ / "offline", 3);
  const auto init = train_segdt_offline(offline).checkpoint;
  policy::GoalReacherConfig g;
  g.task.camera.width = g.task.camera.height = kR;
  policy::GoalReacherNet rnn(g.model);
  const auto teacher = (root_ / "rnn_init.pt").string();
  save_rnn(rnn, g, teacher);

  auto o = tiny_online(offline, init, teacher);
  auto& c = o.config.online;
  c.rollout_steps = 12;
  c.updates = 3;
  c.epochs = 1;
  c.lr = 1e-3f;
  c.rnn_lr = 1e-3f;
  c.segdt_acts = 0.5f;
  c.checkpoint_every = 2;
  o.out_dir = (root_ / "online").string();
  std::vector<SegDTProgress> reports;
  std::vector<SegDTPreview> previews;
  SegDTHooks hooks;
  hooks.on_progress = [&](const SegDTProgress& p) { reports.push_back(p); };
  hooks.on_preview = [&](const SegDTPreview& p) { previews.push_back(p); };
  const auto result = train_segdt_online(o, hooks);
  EXPECT_EQ(result.step, 3);
  ASSERT_EQ(reports.size(), 3u);
  for (const auto& p : reports) {
    EXPECT_EQ(p.phase, "online");
    EXPECT_TRUE(std::isfinite(p.loss) && std::isfinite(p.ppo_loss)) << p.to_json().dump();
    EXPECT_GT(p.action_loss, 0) << "the distillation term: cross-entropy to the RNN's distribution";
    EXPECT_GT(p.segmentation_loss, 0);
  }
  EXPECT_EQ(reports.back().env_steps, 3 * 12 * 2);
  EXPECT_EQ(reports.back().to_json()["env_steps"], 72);
  ASSERT_EQ(previews.size(), 3u);
  EXPECT_EQ(previews.back().rgb.size(), static_cast<std::size_t>(kR * kR * 3));

  // Both models learned: SegDT moved from its initialisation, the RNN (PPO) from its own.
  const auto online_dir = fs::path(o.out_dir);
  ASSERT_TRUE(fs::exists(online_dir / "latest.pt") && fs::exists(online_dir / "rnn.pt"));
  SegDTNet before(tiny_model()), after(tiny_model());
  load_checkpoint(init, kSegDTModel, *before, nullptr);
  const auto meta = load_checkpoint((online_dir / "latest.pt").string(), kSegDTModel, *after, nullptr);
  EXPECT_EQ(meta.metrics["phase"], "online");
  EXPECT_EQ(meta.updates, 3);
  EXPECT_GT((parameters_of(*before) - parameters_of(*after)).abs().max().item<float>(), 0.f);
  policy::GoalReacherNet trained(g.model);
  load_checkpoint((online_dir / "rnn.pt").string(), "goalreacher", *trained, nullptr);
  EXPECT_GT((parameters_of(*rnn) - parameters_of(*trained)).abs().max().item<float>(), 0.f);

  // It resumes with both models; an offline checkpoint is not a run to resume.
  o.resume = (online_dir / "latest.pt").string();
  o.config.online.updates = 4;
  EXPECT_EQ(train_segdt_online(o).step, 4);
  o.resume = init;
  try {
    train_segdt_online(o);
    ADD_FAILURE() << "resumed from an offline checkpoint";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("online.init"), std::string::npos) << e.what();
  }
  // DD-PPO: two ranks (threads here, Gloo on loopback) with different rollouts, so different
  // window counts; their all-reduces must still pair up. Rank 0 reports the steps of both.
  {
    const int port = rl::free_loopback_port();
    std::vector<SegDTTrainResult> ranks(2);
    std::vector<std::string> errors(2);
    std::vector<std::thread> threads;
    for (int r = 0; r < 2; ++r)
      threads.emplace_back([&, r] {
        try {
          SegDTTrainOptions d = o;
          d.resume.clear();
          d.config.online.updates = 2;
          d.out_dir = (root_ / "online_ddp").string();  // one --out for every rank, as the CLI is run
          d.distributed = {2, r, "127.0.0.1", port, 60};
          ranks[static_cast<std::size_t>(r)] = train_segdt_online(d);
        } catch (const std::exception& e) {
          errors[static_cast<std::size_t>(r)] = e.what();
        }
      });
    for (auto& t : threads) t.join();
    EXPECT_EQ(errors[0], "");
    EXPECT_EQ(errors[1], "");
    EXPECT_EQ(ranks[0].step, 2);
    EXPECT_EQ(ranks[1].step, 2);
    EXPECT_EQ(ranks[0].last.env_steps, 2 * 2 * 12 * 2);
    EXPECT_TRUE(fs::exists(root_ / "online_ddp" / "latest.pt"));
    EXPECT_TRUE(ranks[1].checkpoint.empty()) << "only rank 0 writes, though every rank was given the folder";
    EXPECT_EQ(ranks[0].checkpoint, (root_ / "online_ddp" / "latest.pt").string());
  }

  // A teacher of another resolution is refused, naming both sizes.
  o.resume.clear();
  g.task.camera.width = g.task.camera.height = 2 * kR;
  save_rnn(rnn, g, teacher);
  try {
    train_segdt_online(o);
    ADD_FAILURE() << "a 64 px teacher for a 32 px SegDT";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("64x64"), std::string::npos) << e.what();
  }
}

// The online phase's distillation, as the paper runs it (the RNN acts, SegDT never drives): a
// teacher whose distribution leans to one action everywhere (its actor's weights zero, its bias
// peaked: p = 0.95) and that does not learn itself. After three updates SegDT gives that action a
// clearly higher log-probability on the recorded follower episodes (frames of other trajectories).
TEST_F(SegDTTrainingTest, TheOnlinePhaseDistilsTheRnnsDistributionIntoSegDT) {
  constexpr int kLeaned = 2;
  const auto offline = tiny_offline(root_ / "distil_offline", 1);
  const auto init = train_segdt_offline(offline).checkpoint;
  policy::GoalReacherConfig g;
  g.task.camera.width = g.task.camera.height = kR;
  policy::GoalReacherNet rnn(g.model);
  {
    torch::NoGradGuard no_grad;
    const auto parameters = rnn->named_parameters();
    parameters["actor.weight"].zero_();
    parameters["actor.bias"].zero_().index_put_({kLeaned}, std::log(0.95f / 0.05f * 3.f));
  }
  const auto teacher = (root_ / "rnn_leaning.pt").string();
  save_rnn(rnn, g, teacher);

  // The online phase from `init`, distilling at `action_weight`; its last checkpoint.
  auto online = [&](float action_weight, const std::string& out) {
    auto o = tiny_online(offline, init, teacher);
    o.config.loss.action_weight = action_weight;
    auto& c = o.config.online;
    c.rollout_steps = 16;
    c.updates = 3;
    c.epochs = 3;
    c.lr = 3e-3f;
    c.rnn_lr = 0.f;
    c.segdt_acts = 0.f;
    o.out_dir = (root_ / out).string();
    train_segdt_online(o);
    return (root_ / out / "latest.pt").string();
  };
  const auto distilled = online(1.f, "distil_online"), undistilled = online(0.f, "undistilled_online");

  torch::NoGradGuard no_grad;
  const auto episode = episode_of_64_steps(one_thread_);
  std::mt19937_64 rng(0);
  const auto batch = make_batch({Window{&episode, 0, 64}}, 0.f, rng, torch::kCPU);
  auto leaned_log_prob = [&](const std::string& checkpoint) {
    SegDTNet net(tiny_model());
    load_checkpoint(checkpoint, kSegDTModel, *net, nullptr);
    net->eval();
    const auto logits = net->forward_sequence(batch.in, 1, 64, {}, {}).logits;
    return torch::log_softmax(logits, -1).select(-1, kLeaned).mean().item<float>();
  };
  const float before = leaned_log_prob(init);
  const float gain = leaned_log_prob(distilled) - before, control = leaned_log_prob(undistilled) - before;
  EXPECT_GT(gain, 0.15f) << "mean log p(action " << kLeaned << ") from " << before;
  // The same updates without the distillation term (segmentation, value) move it far less.
  EXPECT_LT(std::abs(control), gain / 3) << "gain " << gain;
}

TEST(SegDTExperiment, TablesGoBetweenTheReadmeMarkers) {
  const auto path = fs::temp_directory_path() / ("segnav_readme_" + std::to_string(::getpid()) + ".md");
  std::ofstream(path) << "# x\n<!-- segnav experiment segdt: begin -->\nold\n<!-- segnav experiment segdt: end -->\ntail\n";
  write_into_readme(path.string(), "new table\n");
  EXPECT_EQ(read_bytes(path), "# x\n<!-- segnav experiment segdt: begin -->\nnew table\n<!-- segnav experiment segdt: end -->\ntail\n");
  std::ofstream(path) << "# no markers\n";
  EXPECT_THROW(write_into_readme(path.string(), "t"), Error);
  EXPECT_EQ(read_bytes(path), "# no markers\n") << "a README without markers is left as it was";
  fs::remove(path);
}

// The experiment's default files are the phases their card names (segdt.md): the shipped SegDT
// is the offline phase run on to step 10,200 on the third sampled set; the online phase's start
// is the 1,800-step offline clone and its end an online-phase file.
TEST(SegDTExperiment, TheDefaultFilesAreThePhasesTheirCardNames) {
  const SegDTExperimentRequest r;
  auto meta = [](const std::string& file) {
    return read_checkpoint_meta(std::string(SEGNAV_SOURCE_DIR) + "/" + file, kSegDTModel);
  };
  const auto shipped = meta(r.segdt), offline = meta(r.segdt_offline), online = meta(r.segdt_online);
  EXPECT_EQ(shipped.metrics.value("phase", ""), "offline");
  EXPECT_EQ(shipped.step, 10200);
  EXPECT_EQ(shipped.config["train"]["dataset"], "data/trajectories/goalreacher_sampled_3");
  const auto trained_with = SegDTConfig::load(std::string(SEGNAV_SOURCE_DIR) + "/models/configs/segdt_sampled_3.json").to_json();
  const auto as_trained = SegDTConfig::from_checkpoint(shipped.config).to_json();
  EXPECT_EQ(as_trained["train"], trained_with["train"]) << "the card's config is the one the file was trained with";
  EXPECT_EQ(as_trained["loss"], trained_with["loss"]);
  EXPECT_EQ(offline.metrics.value("phase", ""), "offline");
  EXPECT_EQ(offline.step, 1800);
  EXPECT_EQ(online.metrics.value("phase", ""), "online");
}

// In houses the shipped SegDT is the two-phase model: the online phase's end is that file, which
// started from the offline file, and the offline file is its own row.
TEST(SegDTExperiment, TheHouseFilesAreTheTwoPhaseModelAndItsStart) {
  SegDTExperimentRequest houses;
  houses.world = "houses";
  const auto r = with_world_defaults(houses);
  EXPECT_EQ(r.segdt, "models/checkpoints/segdt_house.pt");
  EXPECT_EQ(r.segdt_online, r.segdt);
  EXPECT_EQ(r.segdt_offline, "models/checkpoints/segdt_house_offline.pt");
  auto meta = [](const std::string& file) {
    return read_checkpoint_meta(std::string(SEGNAV_SOURCE_DIR) + "/" + file, kSegDTModel);
  };
  const auto shipped = meta(r.segdt), offline = meta(r.segdt_offline);
  EXPECT_EQ(shipped.metrics.value("phase", ""), "online");
  EXPECT_EQ(shipped.config["online"]["init"], r.segdt_offline);
  EXPECT_EQ(shipped.config["online"]["segdt_acts"], 0.0) << "the RNN acts (SegDT §4.2.2)";
  EXPECT_EQ(offline.metrics.value("phase", ""), "offline");
  EXPECT_EQ(offline.step, 1600);
  EXPECT_EQ(offline.config["train"]["dataset"], "data/trajectories/goalreacher_house_sampled");
}

}  // namespace
}  // namespace segnav::models::segdt
