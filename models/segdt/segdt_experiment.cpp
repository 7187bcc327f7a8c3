#include "models/segdt/segdt_experiment.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iomanip>
#include <limits>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "models/agents/agent_registry.h"
#include "models/core/paper_values.h"
#include "models/policy/policy.h"
#include "models/rl/trainer.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt_agent.h"
#include "models/segdt/segdt_trainer.h"
#include "models/core/checkpoint.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"
#include "sims/env/evaluation.h"
#include "sims/task/intervals.h"
#include "sims/task/metrics.h"

namespace segnav::models::segdt {
namespace {

using sim::task::EpisodeOutcome;

// Table 1's rows of the online phase's start and end.
constexpr const char* kOfflineRow = "SegDT offline phase only (the online phase's start), predicted segmentation";
constexpr const char* kOnlineRow = "SegDT after the online phase, predicted segmentation";
// Table 1's rows of sampled actions (the paper samples; the other rows take the most likely action).
constexpr const char* kSegDTSampledRow = "SegDT with predicted segmentation, sampled actions";
constexpr const char* kRnnSampledRow = "RNN with predicted segmentation, sampled actions";

// Which training phases made a SegDT checkpoint, from its recorded metrics.
std::string phases_of(const std::string& checkpoint) {
  const auto metrics = read_checkpoint_meta(checkpoint, kSegDTModel).metrics;
  const auto steps = metrics.value("step", 0LL);
  if (metrics.value("phase", std::string("offline")) == "online")
    return "offline + online phases, " + std::to_string(steps) + " updates";
  return "offline phase only, " + std::to_string(steps) + " steps";
}

// Acts with `actor` while the observers see the same observations and act too (their actions are
// dropped): SegDT segmenting along the follower's trajectories.
class RideAlongAgent : public sim::env::Agent {
 public:
  RideAlongAgent(std::unique_ptr<sim::env::Agent> actor, std::unique_ptr<sim::env::Agent> observer)
      : actor_(std::move(actor)), observer_(std::move(observer)) {}
  std::string name() const override { return actor_->name(); }
  std::vector<std::string> sensors() const override { return seg::merge_sensors(actor_->sensors(), observer_->sensors()); }
  std::vector<sim::nav::Action> drive(sim::env::SimulatorAccess& sim) override {
    observer_->drive(sim);
    return actor_->drive(sim);
  }

 private:
  std::unique_ptr<sim::env::Agent> actor_, observer_;
};

struct Run {
  std::string name;
  nlohmann::json metrics;         // sr, spl, soft_spl with intervals
  std::vector<EpisodeOutcome> outcomes;
  std::vector<double> success, spl;
  std::vector<std::string> scenes;
  std::map<std::string, std::vector<double>> ious;  // per predictor: per-episode IoU (-1: none)
};

Run evaluate_run(const std::string& name, sim::env::Agent& agent, const sim::env::EvaluationConfig& config,
                 const std::vector<sim::task::Episode>& episodes,
                 const std::map<std::string, const seg::EpisodeIou*>& predictors) {
  Run run;
  run.name = name;
  const auto result = sim::env::evaluate(config, episodes, agent);
  std::vector<double> soft;
  double steps = 0;
  for (const auto& o : result.outcomes) {
    steps += o.steps;
    const auto m = sim::task::compute_metrics(o, config.task.success_distance);
    run.outcomes.push_back(o);
    run.success.push_back(m.success);
    run.spl.push_back(m.spl);
    soft.push_back(m.soft_spl);
    run.scenes.push_back(o.scene_id);
    for (const auto& [predictor, ious] : predictors) run.ious[predictor].push_back(ious->iou(o.scene_id, o.episode_id));
  }
  run.metrics = {{"sr", sim::task::mean_with_interval(run.success, run.scenes)},
                 {"spl", sim::task::mean_with_interval(run.spl, run.scenes)},
                 {"soft_spl", sim::task::mean_with_interval(soft, run.scenes)},
                 {"episodes", result.outcomes.size()},
                 {"mean_steps", result.outcomes.empty() ? 0.0 : steps / static_cast<double>(result.outcomes.size())},
                 {"seconds", result.seconds}};
  return run;
}

// A predictor's per-episode IoU with the unsuccessful episodes unmeasured.
std::vector<double> successful_ious(const Run& run, const std::string& predictor) {
  auto values = run.ious.at(predictor);
  for (std::size_t i = 0; i < values.size(); ++i)
    if (run.success[i] < 0.5) values[i] = -1;
  return values;
}

// Per-episode IoU of `predictor` over all episodes, or over the successful ones.
nlohmann::json miou(const Run& run, const std::string& predictor, bool successful_only) {
  if (!run.ious.count(predictor)) return nullptr;
  return sim::task::mean_with_interval(successful_only ? successful_ious(run, predictor) : run.ious.at(predictor), run.scenes);
}

// The paired difference of per-episode values a (of run ra) - b (of run rb) over the episodes
// both measured (>= 0), matched by scene and episode id, with its interval.
nlohmann::json paired_difference(const Run& ra, const std::vector<double>& a, const Run& rb, const std::vector<double>& b) {
  std::map<std::pair<std::string, std::string>, double> of_b;
  for (std::size_t i = 0; i < rb.outcomes.size(); ++i) of_b[{rb.outcomes[i].scene_id, rb.outcomes[i].episode_id}] = b[i];
  std::vector<double> d(a.size(), 0.0);
  std::vector<char> measured(a.size(), 0);
  for (std::size_t i = 0; i < ra.outcomes.size(); ++i) {
    const auto it = of_b.find({ra.outcomes[i].scene_id, ra.outcomes[i].episode_id});
    if (it == of_b.end() || a[i] < 0 || it->second < 0) continue;
    measured[i] = 1;
    d[i] = a[i] - it->second;
  }
  return sim::task::bootstrap_mean(d, measured, ra.scenes);
}

std::string signed_cell(const nlohmann::json& m) { return sim::task::interval_cell(m, true); }

std::string cell(const nlohmann::json& m) { return sim::task::interval_cell(m); }

// Paper values (SegDT, Tables 1-3: models/papers/segdt.json), in percent as printed there (NaN:
// the paper has no number).
using Paper = std::vector<double>;

std::string paper_text(const Paper& p, std::size_t first = 0) {
  std::string s;
  for (std::size_t k = first; k < p.size(); ++k) {
    std::ostringstream v;
    v << std::fixed << std::setprecision(1) << p[k];
    s += (k > first ? " / " : "") + (std::isnan(p[k]) ? std::string("—") : v.str());
  }
  return s;
}

// One `experiment segdt` run: every agent on the same episodes, then Tables 1-3 as Markdown and
// as data for the dashboard's experiment page.
class SegDTExperiment {
 public:
  SegDTExperiment(const SegDTExperimentRequest& request, const std::function<void(const std::string&)>& progress);
  SegDTExperimentResult run();

 private:
  void say(const std::string& s) const {
    if (progress_) progress_(s);
  }
  agents::BuiltAgent build(const std::string& name, const std::string& checkpoint, agents::MaskSource masks,
                           bool stop_rule = true, bool sample = false) const;
  void evaluate_agents();
  void evaluate_clones();
  const Run& find(const std::string& name) const;
  void write_caption();
  void table_one();
  void table_two();
  void table_three();
  nlohmann::json result_json() const;
  // The tables as data: per cell ours (a mean with its interval) and the paper's (a fraction, null
  // when it has none), per row the checkpoints behind it.
  void add_table(const std::string& title, const std::vector<std::string>& columns) {
    tables_.push_back({{"title", title}, {"columns", columns}, {"rows", nlohmann::json::array()}});
  }
  void add_row(const std::string& name, const std::string& checkpoints, const std::vector<nlohmann::json>& ours,
               const Paper& paper);

  const SegDTExperimentRequest& r_;
  const std::function<void(const std::string&)>& progress_;
  sim::env::EvaluationConfig config_;
  std::vector<sim::task::Episode> episodes_;
  std::shared_ptr<seg::Segmenter> segmenter_;  // the single-frame segmenter beside the agents
  std::string segdt_phases_;                    // which phases made r_.segdt (its rows' labels say)
  std::vector<Run> runs_;
  bool have_phases_ = false, have_spf_clone_ = false, have_rnn_clone_ = false;
  long long spf_steps_ = 0, rnn_steps_ = 0;
  ResultReport md_;
  nlohmann::json tables_ = nlohmann::json::array();
};

SegDTExperiment::SegDTExperiment(const SegDTExperimentRequest& r, const std::function<void(const std::string&)>& progress)
    : r_(r), progress_(progress) {
  policy::check_stop_confidence(r.stop_confidence, "experiment segdt: --stop-confidence");
  config_.task = is_house_world(r) ? sim::task::TaskConfig::load(r.house_task_config, sim::task::TaskKind::kObjectGoal)
                                    : sim::task::TaskConfig::objectgoal();
  config_.task.rgb = true;
  config_.envs = r.envs;
  config_.threads = r.threads;
  if (r.episodes_file.empty()) {
    sim::env::DatasetRequest request;
    request.scenes = is_house_world(r) ? "val-house" : "val";
    request.count = r.episodes;
    request.threads = r.threads;
    request.balanced = r.balanced;
    episodes_ = sim::env::generate_dataset(config_.task, request).episodes;
  } else {
    episodes_ = sim::task::read_episodes(r.episodes_file).episodes;
  }
  SEGNAV_CHECK(!episodes_.empty(), "experiment segdt: no episodes");
  segmenter_ = seg::Segmenter::load(r.segmenter, r.device);
  segdt_phases_ = phases_of(r.segdt);
}

// An agent from the agent registry; the learned ones act with the request's stop rule.
agents::BuiltAgent SegDTExperiment::build(const std::string& name, const std::string& checkpoint,
                                          agents::MaskSource masks, bool stop_rule, bool sample) const {
  agents::AgentInputs in;
  in.sample = sample;
  in.checkpoint = checkpoint;
  in.segmenter = r_.segmenter;
  in.masks = masks;
  in.device = r_.device;
  in.threads = r_.threads;
  nlohmann::json options = nlohmann::json::object();
  if (stop_rule && checkpoint.size()) options["stop_confidence"] = r_.stop_confidence;
  auto task = config_.task;
  return agents::build_agent(name, options, in, task, [](const std::string& key) { return "--" + key; });
}

void SegDTExperiment::evaluate_agents() {
  say("random");
  runs_.push_back(evaluate_run("Random", *build("random", "", agents::MaskSource::kTruth).agent, config_, episodes_, {}));
  say("shortest-path follower, with the single-frame segmenter and SegDT segmenting along");
  {
    // SegDT segments along; its actions are not taken
    auto segdt = build("segdt", r_.segdt, agents::MaskSource::kOwn, false);
    const auto* segdt_ious = &segdt.segdt->episode_iou();
    seg::PredictedMaskAgent agent(std::make_unique<RideAlongAgent>(build("spf", "", agents::MaskSource::kTruth).agent,
                                                                   std::move(segdt.agent)),
                                  segmenter_, false);
    runs_.push_back(evaluate_run("Shortest-path follower", agent, config_, episodes_,
                                 {{"single_frame", &agent.episode_iou()}, {"segdt", segdt_ious}}));
  }
  say("RNN (GoalReacher) on ground-truth masks");
  runs_.push_back(evaluate_run("RNN with GT segmentation", *build("goalreacher", r_.goalreacher, agents::MaskSource::kTruth).agent,
                               config_, episodes_, {}));
  say("SegDT on ground-truth masks");
  runs_.push_back(evaluate_run("SegDT with GT segmentation", *build("segdt", r_.segdt, agents::MaskSource::kTruth).agent,
                               config_, episodes_, {}));
  say("RNN on the single-frame segmenter's masks");
  {
    auto agent = build("goalreacher", r_.goalreacher, agents::MaskSource::kSegmenter);
    runs_.push_back(evaluate_run("RNN with predicted segmentation", *agent.agent, config_, episodes_,
                                 {{"single_frame", &agent.predicted->episode_iou()}}));
  }
  say("SegDT on its own masks, the single-frame segmenter alongside");
  {
    auto segdt = build("segdt", r_.segdt, agents::MaskSource::kOwn);
    const auto* segdt_ious = &segdt.segdt->episode_iou();
    seg::PredictedMaskAgent agent(std::move(segdt.agent), segmenter_, false);
    runs_.push_back(evaluate_run("SegDT with predicted segmentation", agent, config_, episodes_,
                                 {{"single_frame", &agent.episode_iou()}, {"segdt", segdt_ious}}));
  }
  say("SegDT on its own masks and the RNN on the single-frame segmenter's, sampling their actions");
  runs_.push_back(evaluate_run(kSegDTSampledRow, *build("segdt", r_.segdt, agents::MaskSource::kOwn, true, true).agent,
                               config_, episodes_, {}));
  runs_.push_back(evaluate_run(kRnnSampledRow,
                               *build("goalreacher", r_.goalreacher, agents::MaskSource::kSegmenter, true, true).agent,
                               config_, episodes_, {}));
  say("SegDT on the single-frame segmenter's masks");
  {
    auto agent = build("segdt", r_.segdt, agents::MaskSource::kSegmenter);
    runs_.push_back(evaluate_run("SegDT policy on single-frame masks", *agent.agent, config_, episodes_,
                                 {{"single_frame", &agent.predicted->episode_iou()}}));
  }
  auto present = [](const std::string& path) { return !path.empty() && std::filesystem::exists(path); };
  have_phases_ = present(r_.segdt_offline) && present(r_.segdt_online);
  if (have_phases_) {
    for (const auto& [path, name] : {std::pair{r_.segdt_offline, kOfflineRow}, std::pair{r_.segdt_online, kOnlineRow}}) {
      if (path == r_.segdt) {  // the shipped file itself (houses: the two-phase model): the same greedy run
        auto same = find("SegDT with predicted segmentation");
        same.name = name;
        runs_.push_back(std::move(same));
        continue;
      }
      say(std::string(name));
      const auto agent = build("segdt", path, agents::MaskSource::kOwn);
      runs_.push_back(evaluate_run(name, *agent.agent, config_, episodes_, {{"segdt", &agent.segdt->episode_iou()}}));
    }
  }
  evaluate_clones();
}

// Table 3's clones, where their files are present.
void SegDTExperiment::evaluate_clones() {
  have_spf_clone_ = std::filesystem::exists(r_.segdt_spf);
  have_rnn_clone_ = std::filesystem::exists(r_.segdt_rnn_table3);
  auto clone_steps = [](const SegDTAgent& a) { return a.training_metrics().value("step", 0LL); };
  if (have_spf_clone_) {
    say("SegDT cloned from the follower, on its own masks");
    const auto agent = build("segdt", r_.segdt_spf, agents::MaskSource::kOwn);
    spf_steps_ = clone_steps(*agent.segdt);
    runs_.push_back(evaluate_run("SegDT cloned from the follower", *agent.agent, config_, episodes_,
                                 {{"segdt", &agent.segdt->episode_iou()}}));
  }
  if (have_rnn_clone_) {
    say("SegDT cloned from the RNN for Table 3, on its own masks");
    const auto agent = build("segdt", r_.segdt_rnn_table3, agents::MaskSource::kOwn);
    rnn_steps_ = clone_steps(*agent.segdt);
    runs_.push_back(evaluate_run("SegDT cloned from the RNN (Table 3)", *agent.agent, config_, episodes_,
                                 {{"segdt", &agent.segdt->episode_iou()}}));
  }
}

const Run& SegDTExperiment::find(const std::string& name) const {
  for (const auto& run : runs_)
    if (run.name == name) return run;
  throw Error("experiment segdt: no run named " + name);
}

void SegDTExperiment::add_row(const std::string& name, const std::string& checkpoints,
                              const std::vector<nlohmann::json>& ours, const Paper& paper) {
  nlohmann::json cells = nlohmann::json::array();
  for (std::size_t k = 0; k < ours.size(); ++k)
    cells.push_back({{"ours", ours[k]},
                     {"paper", k < paper.size() && !std::isnan(paper[k]) ? nlohmann::json(paper[k] / 100) : nlohmann::json()}});
  tables_.back()["rows"].push_back({{"name", name}, {"checkpoints", checkpoints}, {"cells", cells}});
}

void SegDTExperiment::write_caption() {
  std::ostringstream stop_confidence;  // empty without a stop rule
  if (r_.stop_confidence > 0.f) stop_confidence << r_.stop_confidence;
  const auto stop_rule = stop_confidence.str();
  md_ << "Produced by `segnav experiment segdt" << (is_house_world(r_) ? " --world houses" : "")
      << (stop_rule.empty() ? "" : " --stop-confidence " + stop_rule) << "` on "
      << episodes_.size() << " ObjectGoal episodes"
      << (r_.episodes_file.empty()
              ? std::string(" generated on the ") + (is_house_world(r_) ? "val-house" : "val") + " scenes (seed 0" +
                    (r_.balanced ? ", equal episodes per goal category)" : ")") +
                    (is_house_world(r_) ? ", task `" + r_.house_task_config + "`" : "")
              : " from " + r_.episodes_file)
      << "; checkpoints `" << r_.segdt << "`, `" << r_.goalreacher << "`, `" << r_.segmenter << "`"
      << (stop_rule.empty() ? "" : "; the RNN and SegDT stop only when stop's probability is at least " + stop_rule)
      << ". Brackets: 95 % intervals (bootstrap over scenes). "
      << "Paper values are the SegDT paper's (Habitat, HM3D), in percent.\n\n";
}

void SegDTExperiment::table_one() {
  const auto& paper1 = paper_table("segdt", "Table 1");
  const std::map<std::string, std::string> checkpoints = {
      {"RNN with GT segmentation", r_.goalreacher}, {"SegDT with GT segmentation", r_.segdt},
      {"RNN with predicted segmentation", r_.goalreacher + " + " + r_.segmenter},
      {"SegDT with predicted segmentation", r_.segdt},
      {kSegDTSampledRow, r_.segdt},
      {kRnnSampledRow, r_.goalreacher + " + " + r_.segmenter},
      {kOfflineRow, r_.segdt_offline},
      {kOnlineRow, r_.segdt_online}};
  add_table("Table 1. Goal reaching", {"SR", "SPL", "SoftSPL"});
  auto& table = md_.table(make_table("Table 1.", " Goal reaching.", "method", {"SR", "SPL", "SoftSPL", "paper SR / SPL / SoftSPL"}));
  std::vector<std::string> rows = {"Random", "Shortest-path follower", "RNN with GT segmentation",
                                   "SegDT with GT segmentation", "RNN with predicted segmentation",
                                   "SegDT with predicted segmentation", kRnnSampledRow, kSegDTSampledRow};
  if (have_phases_) rows.insert(rows.end(), {kOfflineRow, kOnlineRow});
  for (const auto& name : rows) {
    const auto& m = find(name).metrics;
    const Paper paper = paper1.find(name) ? paper1.values(name) : Paper{};
    // The rows of r_.segdt say which phases made it; the phase rows say so in their names.
    const bool shipped_segdt = name.rfind("SegDT with", 0) == 0;
    table.add_row(shipped_segdt ? name + " (" + segdt_phases_ + ")" : name, {cell(m["sr"]), cell(m["spl"]), cell(m["soft_spl"]), paper.empty() ? "—" : paper_text(paper)});
    const auto c = checkpoints.find(name);
    add_row(name, c == checkpoints.end() ? "" : c->second, {m["sr"], m["spl"], m["soft_spl"]}, paper);
  }
  const auto& own = find("SegDT with predicted segmentation");
  const auto& rnn = find("RNN with predicted segmentation");
  md_ << "Paired over the same episodes (95 % intervals, bootstrap over scenes): SegDT on its own masks minus the "
         "RNN on the single-frame segmenter's, SR "
      << signed_cell(paired_difference(own, own.success, rnn, rnn.success)) << ", SPL "
      << signed_cell(paired_difference(own, own.spl, rnn, rnn.spl)) << "; both sampling their actions, SR "
      << signed_cell(paired_difference(find(kSegDTSampledRow), find(kSegDTSampledRow).success, find(kRnnSampledRow),
                                       find(kRnnSampledRow).success))
      << ". The other rows take the most likely action.";
  if (have_phases_) {
    const auto& offline = find(kOfflineRow);
    const auto& online = find(kOnlineRow);
    md_ << " What the online phase adds to its start (`" << r_.segdt_online << "` minus `" << r_.segdt_offline
        << "`), on their own masks: SR " << signed_cell(paired_difference(online, online.success, offline, offline.success))
        << ", SPL " << signed_cell(paired_difference(online, online.spl, offline, offline.spl)) << ".";
    if (r_.segdt != r_.segdt_online)
      md_ << " `" << r_.segdt << "` minus `" << r_.segdt_online << "`, on their own masks: SR "
          << signed_cell(paired_difference(own, own.success, online, online.success)) << ", SPL "
          << signed_cell(paired_difference(own, own.spl, online, online.spl)) << ".";
  }
  md_ << "\n";
}

void SegDTExperiment::table_two() {
  const auto& paper2 = paper_table("segdt", "Table 2");
  const Paper paper_gt = paper2.values("ground-truth masks"), paper_single = paper2.values("single-frame segmenter's masks"),
              paper_own = paper2.values("SegDT's own masks");
  auto paper2_text = [&](const Paper& p) { return paper_text({p[0], p[1]}) + ", " + paper_text(p, 2); };
  const auto& spf = find("Shortest-path follower");
  md_ << "\n";
  auto& table = md_.table(make_table(
      "Table 2.",
      " Goal mIoU (per-episode IoU of the goal category, averaged over episodes) and the SegDT policy on each kind of mask.",
      "SegDT policy's masks",
      {"segmentation", "mIoU, follower trajectories", "mIoU, successful trajectories", "SR", "SPL", "SoftSPL",
       "paper mIoU SPF / success, SR / SPL / SoftSPL"}));
  const auto& gt = find("SegDT with GT segmentation").metrics;
  table.add_row("ground truth", {"—", "—", "—", cell(gt["sr"]), cell(gt["spl"]), cell(gt["soft_spl"]), paper2_text(paper_gt)});
  const auto& single = find("SegDT policy on single-frame masks");
  table.add_row("single-frame segmenter",
                {"single frame", cell(miou(spf, "single_frame", false)), cell(miou(single, "single_frame", true)),
                 cell(single.metrics["sr"]), cell(single.metrics["spl"]), cell(single.metrics["soft_spl"]),
                 paper2_text(paper_single)});
  const auto& own = find("SegDT with predicted segmentation");
  table.add_row("SegDT's own", {"navigation history", cell(miou(spf, "segdt", false)), cell(miou(own, "segdt", true)),
                                cell(own.metrics["sr"]), cell(own.metrics["spl"]), cell(own.metrics["soft_spl"]),
                                paper2_text(paper_own)});
  add_table("Table 2. Goal mIoU and the SegDT policy on each kind of mask",
            {"mIoU, follower trajectories", "mIoU, successful trajectories", "SR", "SPL", "SoftSPL"});
  add_row("ground-truth masks", r_.segdt, {nullptr, nullptr, gt["sr"], gt["spl"], gt["soft_spl"]}, paper_gt);
  add_row("single-frame segmenter's masks", r_.segdt + " + " + r_.segmenter,
          {miou(spf, "single_frame", false), miou(single, "single_frame", true), single.metrics["sr"],
           single.metrics["spl"], single.metrics["soft_spl"]},
          paper_single);
  add_row("SegDT's own masks", r_.segdt,
          {miou(spf, "segdt", false), miou(own, "segdt", true), own.metrics["sr"], own.metrics["spl"],
           own.metrics["soft_spl"]},
          paper_own);
  md_ << "On the same successful SegDT episodes the single-frame segmenter's mIoU is "
      << cell(miou(own, "single_frame", true)) << "; on the RNN's successful episodes (RNN on single-frame masks) "
      << cell(miou(find("RNN with predicted segmentation"), "single_frame", true))
      << ". SegDT minus the single-frame segmenter, paired per episode: on the follower's trajectories "
      << signed_cell(paired_difference(spf, spf.ious.at("segdt"), spf, spf.ious.at("single_frame")))
      << ", on SegDT's successful episodes "
      << signed_cell(paired_difference(own, successful_ious(own, "segdt"), own, successful_ious(own, "single_frame")))
      << ".\n";
}

void SegDTExperiment::table_three() {
  const auto& paper3 = paper_table("segdt", "Table 3");
  const Paper paper_spf = paper3.values("shortest-path follower"), paper_rnn = paper3.values("RNN (GoalReacher)");
  md_ << "\n";
  auto& table = md_.table(make_table("Table 3.",
                                     " Offline behaviour cloning: where the trajectories come from (SegDT on its own masks; "
                                     "both clones trained with one config for the same number of steps).",
                                     "trajectories cloned",
                                     {"checkpoint (optimiser steps)", "SR", "SPL", "SoftSPL", "paper SR / SPL / SoftSPL"}));
  add_table("Table 3. Offline behaviour cloning: where the trajectories come from", {"SR", "SPL", "SoftSPL"});
  auto row = [&](const char* label, bool present, const std::string& path, long long steps, const char* run,
                 const Paper& paper) {
    if (!present) {
      table.add_row(label, {"not run: " + path + " is missing", "", "", "", paper_text(paper)});
      add_row(label, "", {nullptr, nullptr, nullptr}, paper);
      return;
    }
    const auto& m = find(run).metrics;
    table.add_row(label, {"`" + path + "` (" + std::to_string(steps) + ")", cell(m["sr"]), cell(m["spl"]),
                          cell(m["soft_spl"]), paper_text(paper)});
    add_row(label, path, {m["sr"], m["spl"], m["soft_spl"]}, paper);
  };
  row("shortest-path follower", have_spf_clone_, r_.segdt_spf, spf_steps_, "SegDT cloned from the follower", paper_spf);
  row("RNN (GoalReacher)", have_rnn_clone_, r_.segdt_rnn_table3, rnn_steps_, "SegDT cloned from the RNN (Table 3)",
      paper_rnn);
}

nlohmann::json SegDTExperiment::result_json() const {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& run : runs_) {
    nlohmann::json row = {{"name", run.name}, {"metrics", run.metrics}};
    for (const auto& [predictor, values] : run.ious)
      row["miou"][predictor] = {{"all", miou(run, predictor, false)}, {"successful", miou(run, predictor, true)}};
    rows.push_back(row);
  }
  return {{"experiment", "segdt"},
          {"world", r_.world},
          {"segdt_phases", segdt_phases_},
          {"episodes", episodes_.size()},
          {"episodes_file", r_.episodes_file},
          {"balanced", r_.episodes_file.empty() && r_.balanced},
          {"stop_confidence", r_.stop_confidence},
          {"checkpoints", {{"segdt", r_.segdt}, {"segdt_offline", have_phases_ ? r_.segdt_offline : ""},
                           {"segdt_online", have_phases_ ? r_.segdt_online : ""},
                           {"segdt_spf", have_spf_clone_ ? r_.segdt_spf : ""},
                           {"segdt_rnn_table3", have_rnn_clone_ ? r_.segdt_rnn_table3 : ""},
                           {"goalreacher", r_.goalreacher}, {"segmenter", r_.segmenter}}},
          {"runs", rows},
          {"tables", tables_}};
}

SegDTExperimentResult SegDTExperiment::run() {
  evaluate_agents();
  write_caption();
  table_one();
  table_two();
  table_three();
  SegDTExperimentResult out;
  out.markdown = md_.markdown();
  out.tables = md_.table_list();
  out.json = result_json();
  return out;
}

}  // namespace

SegDTExperimentResult run_segdt_experiment(const SegDTExperimentRequest& r, const std::function<void(const std::string&)>& progress) {
  return SegDTExperiment(r, progress).run();
}

void write_into_readme(const std::string& path, const std::string& markdown, bool with_stop_rule, bool houses) {
  replace_marked_section(path,
                         std::string("experiment segdt") + (houses ? " --world houses" : "") +
                             (with_stop_rule ? " --stop-confidence" : ""),
                         markdown);
}

bool is_house_world(const SegDTExperimentRequest& r) { return r.world == "houses"; }

SegDTExperimentRequest with_world_defaults(SegDTExperimentRequest r) {
  SEGNAV_CHECK(r.world == "apartments" || r.world == "houses",
               "experiment segdt: --world is apartments or houses, not '" + r.world + "'");
  if (!is_house_world(r)) return r;
  const SegDTExperimentRequest apartments;
  const std::pair<std::string SegDTExperimentRequest::*, const char*> house_files[] = {
      {&SegDTExperimentRequest::segdt, "models/checkpoints/segdt_house.pt"},
      {&SegDTExperimentRequest::segdt_offline, "models/checkpoints/segdt_house_offline.pt"},
      {&SegDTExperimentRequest::segdt_online, "models/checkpoints/segdt_house.pt"},  // the shipped file is two-phase
      {&SegDTExperimentRequest::segdt_spf, "models/checkpoints/segdt_house_spf.pt"},
      {&SegDTExperimentRequest::segdt_rnn_table3, "models/checkpoints/segdt_house_rnn_clone.pt"},
      {&SegDTExperimentRequest::goalreacher, "models/checkpoints/goalreacher_house.pt"},
      {&SegDTExperimentRequest::segmenter, "models/checkpoints/segmenter_house.pt"}};
  for (const auto& [field, house] : house_files)
    if (r.*field == apartments.*field) r.*field = house;
  return r;
}

}  // namespace segnav::models::segdt
