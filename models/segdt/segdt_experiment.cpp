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
#include "models/policy/policy.h"
#include "models/rl/trainer.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt_agent.h"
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

}  // namespace

SegDTExperimentResult run_segdt_experiment(const SegDTExperimentRequest& r, const std::function<void(const std::string&)>& progress) {
  auto say = [&](const std::string& s) {
    if (progress) progress(s);
  };
  policy::check_stop_confidence(r.stop_confidence, "experiment segdt: --stop-confidence");
  sim::env::EvaluationConfig config;
  config.task = sim::task::TaskConfig::objectgoal();
  config.task.rgb = true;
  config.envs = r.envs;
  config.threads = r.threads;
  sim::task::EpisodeDataset dataset;
  if (r.episodes_file.empty()) {
    dataset = sim::env::generate_dataset(config.task, {"val", r.episodes, 0, r.threads, r.balanced});
  } else {
    dataset = sim::task::read_episodes(r.episodes_file);
  }
  const auto& episodes = dataset.episodes;
  SEGNAV_CHECK(!episodes.empty(), "experiment segdt: no episodes");
  const auto segmenter = seg::Segmenter::load(r.segmenter, r.device);
  std::vector<Run> runs;
  // The agents, from the agent registry; the learned ones that act with the request's stop rule.
  auto build = [&](const std::string& name, const std::string& checkpoint, agents::MaskSource masks, bool stop_rule = true) {
    agents::AgentInputs in;
    in.checkpoint = checkpoint;
    in.segmenter = r.segmenter;
    in.masks = masks;
    in.device = r.device;
    in.threads = r.threads;
    nlohmann::json options = nlohmann::json::object();
    if (stop_rule && checkpoint.size()) options["stop_confidence"] = r.stop_confidence;
    auto task = config.task;
    return agents::build_agent(name, options, in, task, [](const std::string& key) { return "--" + key; });
  };
  auto segdt_agent = [&](const std::string& path, agents::MaskSource masks) { return build("segdt", path, masks); };
  auto rnn_agent = [&](agents::MaskSource masks) { return build("goalreacher", r.goalreacher, masks); };

  say("random");
  {
    auto agent = build("random", "", agents::MaskSource::kTruth);
    runs.push_back(evaluate_run("Random", *agent.agent, config, episodes, {}));
  }
  say("shortest-path follower, with the single-frame segmenter and SegDT segmenting along");
  {
    // SegDT segments along; its actions are not taken
    auto segdt = build("segdt", r.segdt, agents::MaskSource::kOwn, false);
    const auto* segdt_ious = &segdt.segdt->episode_iou();
    seg::PredictedMaskAgent agent(std::make_unique<RideAlongAgent>(build("spf", "", agents::MaskSource::kTruth).agent,
                                                                   std::move(segdt.agent)),
                                  segmenter, false);
    runs.push_back(evaluate_run("Shortest-path follower", agent, config, episodes,
                                {{"single_frame", &agent.episode_iou()}, {"segdt", segdt_ious}}));
  }
  say("RNN (GoalReacher) on ground-truth masks");
  {
    auto agent = rnn_agent(agents::MaskSource::kTruth);
    runs.push_back(evaluate_run("RNN with GT segmentation", *agent.agent, config, episodes, {}));
  }
  say("SegDT on ground-truth masks");
  {
    runs.push_back(evaluate_run("SegDT with GT segmentation", *segdt_agent(r.segdt, agents::MaskSource::kTruth).agent, config,
                                episodes, {}));
  }
  say("RNN on the single-frame segmenter's masks");
  {
    auto agent = rnn_agent(agents::MaskSource::kSegmenter);
    runs.push_back(evaluate_run("RNN with predicted segmentation", *agent.agent, config, episodes,
                                {{"single_frame", &agent.predicted->episode_iou()}}));
  }
  say("SegDT on its own masks, the single-frame segmenter alongside");
  {
    auto segdt = segdt_agent(r.segdt, agents::MaskSource::kOwn);
    const auto* segdt_ious = &segdt.segdt->episode_iou();
    seg::PredictedMaskAgent agent(std::move(segdt.agent), segmenter, false);
    runs.push_back(evaluate_run("SegDT with predicted segmentation", agent, config, episodes,
                                {{"single_frame", &agent.episode_iou()}, {"segdt", segdt_ious}}));
  }
  say("SegDT on the single-frame segmenter's masks");
  {
    auto agent = segdt_agent(r.segdt, agents::MaskSource::kSegmenter);
    runs.push_back(evaluate_run("SegDT policy on single-frame masks", *agent.agent, config, episodes,
                                {{"single_frame", &agent.predicted->episode_iou()}}));
  }
  auto present = [](const std::string& path) { return !path.empty() && std::filesystem::exists(path); };
  const bool have_phases = present(r.segdt_offline) && present(r.segdt_online);
  if (have_phases) {
    for (const auto& [path, name] : {std::pair{r.segdt_offline, kOfflineRow}, std::pair{r.segdt_online, kOnlineRow}}) {
      say(std::string(name));
      const auto agent = segdt_agent(path, agents::MaskSource::kOwn);
      runs.push_back(evaluate_run(name, *agent.agent, config, episodes, {{"segdt", &agent.segdt->episode_iou()}}));
    }
  }
  const bool have_spf_clone = std::filesystem::exists(r.segdt_spf);
  const bool have_rnn_clone = std::filesystem::exists(r.segdt_rnn_table3);
  auto clone_steps = [](const SegDTAgent& a) { return a.training_metrics().value("step", 0LL); };
  long long spf_steps = 0, rnn_steps = 0;
  if (have_spf_clone) {
    say("SegDT cloned from the follower, on its own masks");
    const auto agent = segdt_agent(r.segdt_spf, agents::MaskSource::kOwn);
    spf_steps = clone_steps(*agent.segdt);
    runs.push_back(evaluate_run("SegDT cloned from the follower", *agent.agent, config, episodes, {{"segdt", &agent.segdt->episode_iou()}}));
  }
  if (have_rnn_clone) {
    say("SegDT cloned from the RNN for Table 3, on its own masks");
    const auto agent = segdt_agent(r.segdt_rnn_table3, agents::MaskSource::kOwn);
    rnn_steps = clone_steps(*agent.segdt);
    runs.push_back(evaluate_run("SegDT cloned from the RNN (Table 3)", *agent.agent, config, episodes, {{"segdt", &agent.segdt->episode_iou()}}));
  }
  auto find = [&](const std::string& name) -> const Run& {
    for (const auto& run : runs)
      if (run.name == name) return run;
    throw Error("experiment segdt: no run named " + name);
  };

  // Paper values (SegDT, Tables 1-3), in percent as printed there (NaN: the paper has no number).
  using Paper = std::vector<double>;
  const double none = std::numeric_limits<double>::quiet_NaN();
  const std::map<std::string, Paper> paper1 = {
      {"RNN with GT segmentation", {49.1, 36.4, 58.5}},  {"SegDT with GT segmentation", {47.3, 44.7, 56.3}},
      {"RNN with predicted segmentation", {31.2, 28.2, 46.2}}, {"SegDT with predicted segmentation", {40.2, 38.3, 51.5}}};
  const Paper paper2_gt = {none, none, 47.3, 44.7, 56.3}, paper2_single = {51.8, 59.2, 38.0, 36.2, 49.9},
              paper2_own = {53.7, 70.4, 40.2, 38.3, 51.5};
  const Paper paper3_spf = {8.0, 6.7, 27.3}, paper3_rnn = {18.0, 16.3, 33.9};
  auto paper_text = [](const Paper& p, std::size_t first = 0) {
    std::string s;
    for (std::size_t k = first; k < p.size(); ++k) {
      std::ostringstream v;
      v << std::fixed << std::setprecision(1) << p[k];
      s += (k > first ? " / " : "") + (std::isnan(p[k]) ? std::string("—") : v.str());
    }
    return s;
  };
  // The same tables as data, for the dashboard's experiment page: per cell ours (a mean with its
  // interval) and the paper's (a fraction, null when it has none), per row the checkpoints behind it.
  nlohmann::json tables = nlohmann::json::array();
  auto add_table = [&](const std::string& title, const std::vector<std::string>& columns) {
    tables.push_back({{"title", title}, {"columns", columns}, {"rows", nlohmann::json::array()}});
  };
  auto add_row = [&](const std::string& name, const std::string& checkpoints, const std::vector<nlohmann::json>& ours,
                     const Paper& paper) {
    nlohmann::json cells = nlohmann::json::array();
    for (std::size_t k = 0; k < ours.size(); ++k)
      cells.push_back({{"ours", ours[k]},
                       {"paper", k < paper.size() && !std::isnan(paper[k]) ? nlohmann::json(paper[k] / 100) : nlohmann::json()}});
    tables.back()["rows"].push_back({{"name", name}, {"checkpoints", checkpoints}, {"cells", cells}});
  };
  const std::map<std::string, std::string> table1_checkpoints = {
      {"RNN with GT segmentation", r.goalreacher}, {"SegDT with GT segmentation", r.segdt},
      {"RNN with predicted segmentation", r.goalreacher + " + " + r.segmenter},
      {"SegDT with predicted segmentation", r.segdt},
      {kOfflineRow, r.segdt_offline},
      {kOnlineRow, r.segdt_online}};
  add_table("Table 1. Goal reaching", {"SR", "SPL", "SoftSPL"});
  std::ostringstream md;
  std::ostringstream stop_confidence;  // empty without a stop rule
  if (r.stop_confidence > 0.f) stop_confidence << r.stop_confidence;
  const auto stop_rule = stop_confidence.str();
  md << "Produced by `segnav experiment segdt" << (stop_rule.empty() ? "" : " --stop-confidence " + stop_rule) << "` on "
     << episodes.size()
     << " ObjectGoal episodes"
     << (r.episodes_file.empty()
             ? std::string(" generated on the val scenes (seed 0") + (r.balanced ? ", equal episodes per goal category)" : ")")
             : " from " + r.episodes_file)
     << "; checkpoints `" << r.segdt << "`, `" << r.goalreacher << "`, `" << r.segmenter << "`"
     << (stop_rule.empty() ? "" : "; the RNN and SegDT stop only when stop's probability is at least " + stop_rule)
     << ". Brackets: 95 % intervals (bootstrap over scenes). "
     << "Paper values are the SegDT paper's (Habitat, HM3D), in percent.\n\n";
  md << "**Table 1.** Goal reaching.\n\n| method | SR | SPL | SoftSPL | paper SR / SPL / SoftSPL |\n|---|---|---|---|---|\n";
  std::vector<std::string> table1_rows = {"Random", "Shortest-path follower", "RNN with GT segmentation",
                                          "SegDT with GT segmentation", "RNN with predicted segmentation",
                                          "SegDT with predicted segmentation"};
  if (have_phases) table1_rows.insert(table1_rows.end(), {kOfflineRow, kOnlineRow});
  for (const auto& name : table1_rows) {
    const auto& m = find(name).metrics;
    const auto p = paper1.find(name);
    md << "| " << name << " | " << cell(m["sr"]) << " | " << cell(m["spl"]) << " | " << cell(m["soft_spl"]) << " | "
       << (p == paper1.end() ? "—" : paper_text(p->second)) << " |\n";
    const auto c = table1_checkpoints.find(name);
    add_row(name, c == table1_checkpoints.end() ? "" : c->second, {m["sr"], m["spl"], m["soft_spl"]},
            p == paper1.end() ? Paper{} : p->second);
  }
  {
    const auto& own = find("SegDT with predicted segmentation");
    const auto& rnn = find("RNN with predicted segmentation");
    md << "\nPaired over the same episodes (95 % intervals, bootstrap over scenes): SegDT on its own masks minus the "
          "RNN on the single-frame segmenter's, SR "
       << signed_cell(paired_difference(own, own.success, rnn, rnn.success)) << ", SPL "
       << signed_cell(paired_difference(own, own.spl, rnn, rnn.spl)) << ".";
    if (have_phases) {
      const auto& offline = find(kOfflineRow);
      const auto& online = find(kOnlineRow);
      md << " What the online phase adds to its start (`" << r.segdt_online << "` minus `" << r.segdt_offline
         << "`), on their own masks: SR " << signed_cell(paired_difference(online, online.success, offline, offline.success))
         << ", SPL " << signed_cell(paired_difference(online, online.spl, offline, offline.spl)) << ".";
      if (r.segdt != r.segdt_online)
        md << " `" << r.segdt << "` minus `" << r.segdt_online << "`, on their own masks: SR "
           << signed_cell(paired_difference(own, own.success, online, online.success)) << ", SPL "
           << signed_cell(paired_difference(own, own.spl, online, online.spl)) << ".";
    }
    md << "\n";
  }
  const auto& spf = find("Shortest-path follower");
  md << "\n**Table 2.** Goal mIoU (per-episode IoU of the goal category, averaged over episodes) and the SegDT "
        "policy on each kind of mask.\n\n"
        "| SegDT policy's masks | segmentation | mIoU, follower trajectories | mIoU, successful trajectories | SR | SPL | "
        "SoftSPL | paper mIoU SPF / success, SR / SPL / SoftSPL |\n|---|---|---|---|---|---|---|---|\n";
  const auto& gt = find("SegDT with GT segmentation").metrics;
  auto paper2_text = [&](const Paper& p) { return paper_text({p[0], p[1]}) + ", " + paper_text(p, 2); };
  md << "| ground truth | — | — | — | " << cell(gt["sr"]) << " | " << cell(gt["spl"]) << " | " << cell(gt["soft_spl"])
     << " | " << paper2_text(paper2_gt) << " |\n";
  const auto& single = find("SegDT policy on single-frame masks");
  md << "| single-frame segmenter | single frame | " << cell(miou(spf, "single_frame", false)) << " | "
     << cell(miou(single, "single_frame", true)) << " | " << cell(single.metrics["sr"]) << " | "
     << cell(single.metrics["spl"]) << " | " << cell(single.metrics["soft_spl"]) << " | " << paper2_text(paper2_single)
     << " |\n";
  const auto& own = find("SegDT with predicted segmentation");
  md << "| SegDT's own | navigation history | " << cell(miou(spf, "segdt", false)) << " | " << cell(miou(own, "segdt", true))
     << " | " << cell(own.metrics["sr"]) << " | " << cell(own.metrics["spl"]) << " | " << cell(own.metrics["soft_spl"])
     << " | " << paper2_text(paper2_own) << " |\n";
  add_table("Table 2. Goal mIoU and the SegDT policy on each kind of mask",
            {"mIoU, follower trajectories", "mIoU, successful trajectories", "SR", "SPL", "SoftSPL"});
  add_row("ground-truth masks", r.segdt, {nullptr, nullptr, gt["sr"], gt["spl"], gt["soft_spl"]}, paper2_gt);
  add_row("single-frame segmenter's masks", r.segdt + " + " + r.segmenter,
          {miou(spf, "single_frame", false), miou(single, "single_frame", true), single.metrics["sr"],
           single.metrics["spl"], single.metrics["soft_spl"]},
          paper2_single);
  add_row("SegDT's own masks", r.segdt,
          {miou(spf, "segdt", false), miou(own, "segdt", true), own.metrics["sr"], own.metrics["spl"],
           own.metrics["soft_spl"]},
          paper2_own);
  md << "\nOn the same successful SegDT episodes the single-frame segmenter's mIoU is "
     << cell(miou(own, "single_frame", true)) << "; on the RNN's successful episodes (RNN on single-frame masks) "
     << cell(miou(find("RNN with predicted segmentation"), "single_frame", true))
     << ". SegDT minus the single-frame segmenter, paired per episode: on the follower's trajectories "
     << signed_cell(paired_difference(spf, spf.ious.at("segdt"), spf, spf.ious.at("single_frame")))
     << ", on SegDT's successful episodes "
     << signed_cell(paired_difference(own, successful_ious(own, "segdt"), own, successful_ious(own, "single_frame"))) << ".\n";
  md << "\n**Table 3.** Offline behaviour cloning: where the trajectories come from (SegDT on its own masks; both "
        "clones trained with one config for the same number of steps).\n\n"
        "| trajectories cloned | checkpoint (optimiser steps) | SR | SPL | SoftSPL | paper SR / SPL / SoftSPL |\n"
        "|---|---|---|---|---|---|\n";
  add_table("Table 3. Offline behaviour cloning: where the trajectories come from", {"SR", "SPL", "SoftSPL"});
  auto table3_row = [&](const char* label, bool present, const std::string& path, long long steps, const char* run,
                        const Paper& paper) {
    if (!present) {
      md << "| " << label << " | not run: " << path << " is missing | | | | " << paper_text(paper) << " |\n";
      add_row(label, "", {nullptr, nullptr, nullptr}, paper);
      return;
    }
    const auto& m = find(run).metrics;
    md << "| " << label << " | `" << path << "` (" << steps << ") | " << cell(m["sr"]) << " | " << cell(m["spl"]) << " | "
       << cell(m["soft_spl"]) << " | " << paper_text(paper) << " |\n";
    add_row(label, path, {m["sr"], m["spl"], m["soft_spl"]}, paper);
  };
  table3_row("shortest-path follower", have_spf_clone, r.segdt_spf, spf_steps, "SegDT cloned from the follower", paper3_spf);
  table3_row("RNN (GoalReacher)", have_rnn_clone, r.segdt_rnn_table3, rnn_steps, "SegDT cloned from the RNN (Table 3)",
             paper3_rnn);

  SegDTExperimentResult out;
  out.markdown = md.str();
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& run : runs) {
    nlohmann::json row = {{"name", run.name}, {"metrics", run.metrics}};
    for (const auto& [predictor, values] : run.ious)
      row["miou"][predictor] = {{"all", miou(run, predictor, false)}, {"successful", miou(run, predictor, true)}};
    rows.push_back(row);
  }
  out.json = {{"experiment", "segdt"},
              {"episodes", episodes.size()},
              {"episodes_file", r.episodes_file},
              {"balanced", r.episodes_file.empty() && r.balanced},
              {"stop_confidence", r.stop_confidence},
              {"checkpoints", {{"segdt", r.segdt}, {"segdt_offline", have_phases ? r.segdt_offline : ""},
                               {"segdt_online", have_phases ? r.segdt_online : ""},
                               {"segdt_spf", have_spf_clone ? r.segdt_spf : ""},
                               {"segdt_rnn_table3", have_rnn_clone ? r.segdt_rnn_table3 : ""},
                               {"goalreacher", r.goalreacher}, {"segmenter", r.segmenter}}},
              {"runs", rows},
              {"tables", tables}};
  return out;
}

void write_into_readme(const std::string& path, const std::string& markdown, bool with_stop_rule) {
  replace_marked_section(path, with_stop_rule ? "experiment segdt --stop-confidence" : "experiment segdt", markdown);
}

}  // namespace segnav::models::segdt
