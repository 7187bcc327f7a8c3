// The segmenter's pieces: Hungarian matching, the Mask2Former losses, semantic inference, the
// network's shapes, and a real short training run that overfits a few rendered frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "models/seg/hungarian.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/seg/segmentation_loss.h"
#include "models/seg/segmenter.h"
#include "models/seg/segmenter_trainer.h"
#include "sims/core/check.h"
#include "sims/env/evaluation.h"

#include <filesystem>
#include <unistd.h>

namespace segnav::models::seg {
namespace {

double brute_force_cost(const std::vector<double>& cost, int rows, int cols) {
  std::vector<int> columns(static_cast<std::size_t>(cols));
  std::iota(columns.begin(), columns.end(), 0);
  double best = 1e300;
  do {  // every ordered choice of `rows` distinct columns appears among the permutations
    double c = 0;
    for (int r = 0; r < rows; ++r) c += cost[static_cast<std::size_t>(r * cols + columns[static_cast<std::size_t>(r)])];
    best = std::min(best, c);
  } while (std::next_permutation(columns.begin(), columns.end()));
  return best;
}

TEST(Hungarian, MatchesBruteForceOnRandomMatrices) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> value(-3, 5);
  for (int trial = 0; trial < 200; ++trial) {
    const int cols = 1 + static_cast<int>(rng() % 6), rows = 1 + static_cast<int>(rng() % cols);
    std::vector<double> cost(static_cast<std::size_t>(rows * cols));
    for (auto& c : cost) c = trial % 3 == 0 ? std::round(value(rng)) : value(rng);  // ties too
    const auto assignment = min_cost_assignment(cost, rows, cols);
    ASSERT_EQ(assignment.size(), static_cast<std::size_t>(rows));
    std::vector<int> sorted = assignment;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_EQ(std::unique(sorted.begin(), sorted.end()), sorted.end()) << "columns must be distinct";
    double total = 0;
    for (int r = 0; r < rows; ++r) total += cost[static_cast<std::size_t>(r * cols + assignment[static_cast<std::size_t>(r)])];
    EXPECT_NEAR(total, brute_force_cost(cost, rows, cols), 1e-9) << rows << "x" << cols;
  }
}

TEST(Hungarian, RejectsBadInput) {
  EXPECT_THROW(min_cost_assignment({1, 2, 3, 4, 5, 6}, 3, 2), Error);
  EXPECT_THROW(min_cost_assignment({1, 2, 3}, 2, 2), Error);
  EXPECT_THROW(min_cost_assignment({1, std::nan("")}, 1, 2), Error);
  EXPECT_TRUE(min_cost_assignment({}, 0, 3).empty());
}

TEST(SegmentationLoss, DiceAndBceMatchHandComputedValues) {
  // One mask, two points: logits 0 and ln 3 (sigmoid 0.5 and 0.75), targets 1 and 0.
  auto logits = torch::tensor({{0.f, std::log(3.f)}});
  auto targets = torch::tensor({{1.f, 0.f}});
  // Dice: 1 - (2 * 0.5 + 1) / (1.25 + 1 + 1) = 1 - 2 / 3.25
  EXPECT_NEAR(dice_loss(logits, targets, 1).item<double>(), 1 - 2 / 3.25, 1e-6);
  // BCE: mean(-ln 0.5, -ln 0.25); divided by num_masks = 2
  EXPECT_NEAR(sigmoid_bce_loss(logits, targets, 2).item<double>(), 0.5 * (std::log(2.) + std::log(4.)) / 2, 1e-6);
}

TEST(SegmentationLoss, PointSampleInterpolatesBilinearly) {
  auto map = torch::tensor({{0.f, 1.f}, {2.f, 3.f}}).view({1, 1, 2, 2});
  // Pixel centres are at 0.25 and 0.75 (align_corners false); the middle is their mean.
  auto points = torch::tensor({{0.25f, 0.25f}, {0.75f, 0.25f}, {0.25f, 0.75f}, {0.5f, 0.5f}}).view({1, 4, 2});
  auto v = point_sample(map, points).flatten();
  EXPECT_NEAR(v[0].item<float>(), 0, 1e-6);
  EXPECT_NEAR(v[1].item<float>(), 1, 1e-6);
  EXPECT_NEAR(v[2].item<float>(), 2, 1e-6);
  EXPECT_NEAR(v[3].item<float>(), 1.5, 1e-6);
}

TEST(SegmentationLoss, TargetsAreOneMaskPerPresentCategory) {
  auto semantic = torch::tensor({0, 3, 3, 41, 10, 3}, torch::kUInt8).view({1, 2, 3});
  auto t = make_targets(semantic);
  ASSERT_EQ(t.labels.size(), 1u);
  EXPECT_TRUE(torch::equal(t.labels[0], torch::tensor({2, 9}, torch::kLong)));  // chair (3), sofa (10)
  EXPECT_EQ(t.masks[0].sum().item<float>(), 4.f);
  EXPECT_EQ(t.masks[0][0].sum().item<float>(), 3.f);
}

DecoderOutput random_output(int B, int Q, int h, torch::Generator& g) {
  DecoderOutput out;
  for (int l = 0; l < 2; ++l) {
    out.class_logits.push_back(torch::randn({B, Q, kSemanticClasses + 1}, g, torch::TensorOptions()));
    out.mask_logits.push_back(torch::randn({B, Q, h, h}, g, torch::TensorOptions()));
  }
  return out;
}

TEST(SegmentationLoss, MatchedLossIsInvariantToPermutingQueries) {
  auto g = at::detail::createCPUGenerator(3);
  auto out = random_output(2, 8, 8, g);
  auto semantic = torch::randint(0, 6, {2, 16, 16}, g, torch::TensorOptions().dtype(torch::kLong)).to(torch::kUInt8) * 3;
  const auto targets = make_targets(semantic);
  SegmenterLossConfig config;
  config.importance_sample_ratio = 0;  // uniform points: same draws for both orders
  auto perm = torch::randperm(8, g, torch::TensorOptions().dtype(torch::kLong));
  DecoderOutput permuted;
  for (std::size_t l = 0; l < out.class_logits.size(); ++l) {
    permuted.class_logits.push_back(out.class_logits[l].index_select(1, perm));
    permuted.mask_logits.push_back(out.mask_logits[l].index_select(1, perm));
  }
  auto g1 = at::detail::createCPUGenerator(11), g2 = at::detail::createCPUGenerator(11);
  const double a = segmentation_loss(out, targets, config, g1).total.item<double>();
  const double b = segmentation_loss(permuted, targets, config, g2).total.item<double>();
  EXPECT_NEAR(a, b, 1e-4 * std::abs(a));
  EXPECT_GT(a, 0);
}

TEST(SegmentationLoss, MatchingPicksTheQueryThatFitsEachTarget) {
  // Query 2 predicts the chair mask with class chair, query 0 the sofa: the matcher must find them.
  const int Q = 4, H = 8;
  auto masks = torch::zeros({2, H, H});
  masks[0].slice(0, 0, 4).fill_(1);  // chair: top half
  masks[1].slice(0, 4, 8).fill_(1);  // sofa: bottom half
  auto labels = torch::tensor({2, 9}, torch::kLong);
  auto class_logits = torch::zeros({Q, kSemanticClasses + 1});
  class_logits[2][2] = 8;
  class_logits[0][9] = 8;
  auto mask_logits = torch::full({Q, H, H}, -6.f);
  mask_logits[2] = masks[0] * 12 - 6;
  mask_logits[0] = masks[1] * 12 - 6;
  auto g = at::detail::createCPUGenerator(1);
  const auto pairs = match_queries(class_logits, mask_logits, labels, masks, {}, g);
  ASSERT_EQ(pairs.size(), 2u);
  EXPECT_EQ(pairs[0], std::make_pair(2, 0));
  EXPECT_EQ(pairs[1], std::make_pair(0, 1));
}

TEST(SemanticInference, CombinesQueryClassesAndMasks) {
  // Two confident queries: chair on the left column, bed on the right; a third says no object.
  auto class_logits = torch::full({1, 3, kSemanticClasses + 1}, -10.f);
  class_logits[0][0][2] = 10;                  // chair (mpcat40 3)
  class_logits[0][1][10] = 10;                 // bed (mpcat40 11)
  class_logits[0][2][kSemanticClasses] = 10;   // no object
  auto mask_logits = torch::full({1, 3, 2, 2}, -10.f);
  mask_logits[0][0].select(1, 0).fill_(10);
  mask_logits[0][1].select(1, 1).fill_(10);
  mask_logits[0][2].fill_(10);
  auto map = semantic_inference(class_logits, mask_logits, 2, 2);
  EXPECT_TRUE(torch::equal(map, torch::tensor({3, 11, 3, 11}, torch::kUInt8).view({1, 2, 2})));
}

TEST(SegmenterNet, ShapesOfEveryModule) {
  SegmenterModelConfig c;
  c.resolution = 64;
  c.backbone_width = 8;
  c.decoder_layers = 4;
  c.queries = 6;
  SegmenterNet net(c);
  auto images = normalise_rgb(torch::randint(0, 255, {2, 64, 64, 3}).to(torch::kUInt8));
  auto out = net->forward(images);
  ASSERT_EQ(out.backbone.size(), 4u);
  EXPECT_EQ(out.backbone[3].size(2), 4);  // 1/16 of 64 with stem stride 2
  EXPECT_EQ(out.pixels.mask_features.sizes(), (std::vector<int64_t>{2, c.mask_dim, 32, 32}));
  ASSERT_EQ(out.pixels.multi_scale.size(), 3u);
  EXPECT_EQ(out.pixels.multi_scale[0].size(2), 4);
  EXPECT_EQ(out.pixels.multi_scale[2].size(2), 16);
  EXPECT_EQ(out.decoder.class_logits.size(), 5u);  // initial queries + 4 layers
  EXPECT_EQ(out.class_logits().sizes(), (std::vector<int64_t>{2, 6, kSemanticClasses + 1}));
  EXPECT_EQ(out.mask_logits().sizes(), (std::vector<int64_t>{2, 6, 32, 32}));
  EXPECT_EQ(out.decoder.queries.sizes(), (std::vector<int64_t>{2, 6, c.hidden_dim}));
  c.stem_stride = 4;
  c.backbone_depth = 50;
  SegmenterNet deep(c);
  EXPECT_EQ(deep->forward(images).pixels.mask_features.size(2), 16);
}

TEST(SegmenterTraining, OverfitsAHandfulOfRenderedFrames) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("segnav_overfit_" + std::to_string(::getpid()));
  sim::dataset::SegDatasetRequest request;
  request.scenes = "train:1";
  request.count = 4;
  request.width = request.height = 32;
  sim::dataset::write_segmentation_dataset(request, dir.string());

  SegmenterTrainOptions o;
  auto& c = o.config;
  c.model.resolution = 32;
  c.model.backbone_width = 8;
  c.model.pixel_dim = c.model.mask_dim = 32;
  c.model.hidden_dim = 32;
  c.model.ffn_dim = 64;
  c.model.decoder_layers = 3;
  c.model.queries = 12;
  c.loss.points = 256;
  c.train.dataset = dir.string();
  c.train.batch = 4;
  c.train.steps = 150;
  c.train.lr = 2e-3f;
  c.train.warmup_steps = 10;
  c.train.flip = false;
  c.train.log_every = 10;
  o.out_dir = (dir / "run").string();
  std::vector<double> losses;
  SegmenterHooks hooks;
  hooks.on_progress = [&](const SegmenterProgress& p) { losses.push_back(p.loss_average); };

  const auto data = sim::dataset::SegmentationDataset::open(dir.string());
  std::vector<sim::dataset::SegFrame> frames;
  for (int i = 0; i < data.size(); ++i) frames.push_back(data.frame(i));
  o.max_steps = 1;  // the untrained network, for the "before" mIoU
  const auto before_run = train_segmenter(o, hooks);
  const auto before = evaluate_segmenter(*Segmenter::load(before_run.checkpoint), frames);
  o.max_steps = -1;
  o.resume = before_run.checkpoint;
  const auto result = train_segmenter(o, hooks);
  EXPECT_EQ(result.step, 150);
  const auto after = evaluate_segmenter(*Segmenter::load(result.checkpoint), frames);
  fs::remove_all(dir);

  ASSERT_GE(losses.size(), 10u);
  EXPECT_LT(losses.back(), 0.5 * losses.front()) << "loss " << losses.front() << " -> " << losses.back();
  const double miou_before = before["segmenter"]["miou_all"].get<double>();
  const double miou_after = after["segmenter"]["miou_all"].get<double>();
  EXPECT_GT(miou_after, miou_before + 0.2) << "mIoU " << miou_before << " -> " << miou_after;
  EXPECT_GT(after["segmenter"]["pixel_accuracy"].get<double>(), 0.8);
  EXPECT_TRUE(after["colour_baseline"].is_object());  // the colour floor travels with the checkpoint
}

}  // namespace
}  // namespace segnav::models::seg

namespace segnav::models::seg {
namespace {

TEST(MaskIou, MatchesHandCountsAndSaysWhenBothAreEmpty) {
  const std::vector<std::uint8_t> a = {1, 1, 0, 0, 1, 0}, b = {1, 0, 0, 1, 1, 0}, none(6, 0);
  EXPECT_DOUBLE_EQ(mask_iou(a.data(), b.data(), a.size()), 2.0 / 4.0);  // {0, 4} over {0, 1, 3, 4}
  EXPECT_DOUBLE_EQ(mask_iou(a.data(), a.data(), a.size()), 1.0);
  EXPECT_DOUBLE_EQ(mask_iou(a.data(), none.data(), a.size()), 0.0);
  EXPECT_DOUBLE_EQ(mask_iou(none.data(), none.data(), none.size()), -1.0);
  const std::vector<std::uint8_t> map = {3, 5, 3, 0, 7, 3};
  EXPECT_EQ(category_mask(map.data(), map.size(), 3), (std::vector<std::uint8_t>{1, 0, 1, 0, 0, 1}));
  EXPECT_EQ(category_mask(map.data(), map.size(), -1), none);
}

TEST(MaskIou, EpisodesPoolTheirFramesPixels) {
  EpisodeIou ious;
  const std::vector<std::uint8_t> a = {1, 1, 0, 0}, b = {1, 0, 0, 0}, none(4, 0);
  ious.add("s", "0", a.data(), b.data(), 4);        // 1 / 2
  ious.add("s", "0", none.data(), b.data(), 4);     // 0 / 1
  ious.add("s", "1", none.data(), none.data(), 4);  // nothing
  EXPECT_DOUBLE_EQ(ious.iou("s", "0"), 1.0 / 3.0) << "pooled, not the mean of 0.5 and 0";
  EXPECT_DOUBLE_EQ(ious.iou("s", "1"), -1.0);
  EXPECT_DOUBLE_EQ(ious.iou("other", "0"), -1.0);
}

// Records the goal masks it is shown and the environments' true ones, and acts like the follower.
class MaskProbe : public sim::env::Agent {
 public:
  std::string name() const override { return "probe"; }
  std::vector<std::string> sensors() const override { return {"goal_mask"}; }
  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& sim) override {
    const auto shown = sim.observations().get<std::uint8_t>("goal_mask");
    seen.emplace_back(shown.begin(), shown.end());
    truth.emplace_back();
    std::vector<sim::nav::Action> actions;
    for (int e = 0; e < sim.size(); ++e) {
      const auto& mask = sim.env(e).goal_mask();
      truth.back().insert(truth.back().end(), mask.begin(), mask.end());
      actions.push_back(sim.env(e).idle() ? sim::nav::Action::kStop : sim.env(e).oracle_action());
    }
    return actions;
  }
  std::vector<std::vector<std::uint8_t>> seen, truth;
};

TEST(PredictedMaskAgent, TheWrappedAgentSeesThePredictionOrWithoutReplacingTheTruth) {
  const auto segmenter = Segmenter::load(std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/segmenter.pt");
  sim::env::EvaluationConfig config;
  config.task = sim::task::TaskConfig::objectgoal();
  config.task.rgb = true;
  config.envs = 2;
  config.threads = 1;
  const auto episodes = sim::env::generate_dataset(config.task, {"val", 2, 0, 1}).episodes;
  for (const bool replace : {true, false}) {
    auto probe = std::make_unique<MaskProbe>();
    auto* p = probe.get();
    PredictedMaskAgent agent(std::move(probe), segmenter, replace);
    sim::env::evaluate(config, episodes, agent);
    ASSERT_FALSE(p->seen.empty());
    EXPECT_GT(agent.iou_frames(), 0);
    std::size_t differing = 0;
    for (std::size_t s = 0; s < p->seen.size(); ++s) differing += p->seen[s] != p->truth[s];
    if (replace) {
      EXPECT_GT(differing, 0u) << "the prediction, not the ground truth, reached the wrapped agent";
      EXPECT_GT(agent.mean_goal_iou(), 0.2) << "and it is a goal mask, not noise";
    } else {
      EXPECT_EQ(differing, 0u) << "observing only, the wrapped agent sees the ground truth";
    }
    EXPECT_NE(agent.name().find("probe"), std::string::npos);
  }
}

// A learned agent that names `names` and records what it was handed.
class LearnedProbe : public sim::env::LearnedAgent {
 public:
  explicit LearnedProbe(std::vector<std::string> names, std::vector<std::string> declared = {})
      : names_(std::move(names)), declared_(std::move(declared)) {}
  std::string name() const override { return "learned-probe"; }
  std::vector<std::string> sensors() const override { return names_; }
  std::vector<std::string> privileged() const override { return declared_; }
  std::vector<sim::nav::Action> act(const sim::env::ObservationBatch& obs) override {
    seen = obs.names();
    return std::vector<sim::nav::Action>(static_cast<std::size_t>(obs.envs), sim::nav::Action::kForward);
  }
  std::vector<std::string> seen;

 private:
  std::vector<std::string> names_, declared_;
};

TEST(PredictedMaskAgent, ALearnedAgentOnPredictedMasksGetsNoGroundTruthSemantics) {
  const auto segmenter = Segmenter::load(std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/segmenter.pt");
  sim::env::EvaluationConfig config;
  config.task = sim::task::TaskConfig::objectgoal();
  config.envs = 1;
  config.threads = 1;
  const auto episodes = sim::env::generate_dataset(config.task, {"val:1", 1, 0, 1}).episodes;

  auto honest = std::make_unique<LearnedProbe>(std::vector<std::string>{"depth", "goal_mask"});
  auto* h = honest.get();
  PredictedMaskAgent on_predicted(std::move(honest), segmenter, true);
  sim::env::evaluate(config, episodes, on_predicted);
  EXPECT_EQ(h->seen, (std::vector<std::string>{"depth", "goal_mask"}));

  // Naming ground-truth semantics is refused, not answered.
  PredictedMaskAgent peeking(std::make_unique<LearnedProbe>(std::vector<std::string>{"goal_mask", "semantic"}), segmenter,
                             true);
  try {
    sim::env::evaluate(config, episodes, peeking);
    ADD_FAILURE() << "a learned agent on predicted masks was handed ground-truth semantics";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("reads the ground-truth sensor 'semantic'"), std::string::npos) << e.what();
  }
  // Observing only (the baseline beside an agent on the truth), the same agent may read it when it
  // declares it a privileged input.
  PredictedMaskAgent observing(std::make_unique<LearnedProbe>(std::vector<std::string>{"goal_mask", "semantic"},
                                                              std::vector<std::string>{"goal_mask", "semantic"}),
                               segmenter, false);
  EXPECT_NO_THROW(sim::env::evaluate(config, episodes, observing));
}

}  // namespace
}  // namespace segnav::models::seg
