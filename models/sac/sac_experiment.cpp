#include "models/sac/sac_experiment.h"

#include <cstdio>
#include <sstream>

#include "models/core/paper_values.h"
#include "models/core/torch_runtime.h"
#include "models/sac/sac_evaluation.h"
#include "models/sac/sac_observation.h"
#include "sims/core/marked_section.h"
#include "sims/core/text.h"
#include "sims/task/intervals.h"

namespace segnav::models::sac {

namespace {

// The embodiment paper's Table 2 (models/papers/embodiment.json): SPL per scene (iGibson scenes
// 01-16) and its mean.
constexpr int kPaperScenes = 16;

std::string fixed(double v, int digits = 3) {
  char b[32];
  std::snprintf(b, sizeof b, "%.*f", digits, v);
  return b;
}

// The agent as a result row names it: the shortest path's waypoints are a privileged input
// (the paper's §3.3 feeds them too), so the row says it reads them.
std::string agent_label(const SacConfig& config) {
  const auto privileged = privileged_inputs(config.task);
  return privileged.empty() ? "SAC" : "SAC [" + joined(privileged) + "]";
}
nlohmann::json privileged_of(const SacConfig& config) {
  return config.task.waypoints > 0 ? nlohmann::json::array({"waypoints"}) : nlohmann::json::array();
}
std::string reads(const SacConfig& config) {
  return "RGB, velocity, point goal" +
         (config.task.waypoints > 0 ? ", the shortest path's next " + std::to_string(config.task.waypoints) + " waypoints"
                                    : std::string());
}

}  // namespace

EmbodimentNavigationResult run_embodiment_navigation(const EmbodimentNavigationRequest& r) {
  auto loaded = load_sac_policy(r.checkpoint);
  const auto episodes = sac_episodes(loaded.config, r.scenes, r.episodes_per_scene, r.seed, r.threads);
  const auto result = evaluate_sac(loaded.policy, loaded.config, episodes, r.envs, r.threads, parse_device(r.device));
  const float success_distance = loaded.config.task.success_distance;
  const auto scores = navigation_scores(result.outcomes, success_distance);
  const auto& sr_ci = scores.success;
  const auto& spl_ci = scores.spl;
  const auto table = per_scene_table(result.outcomes, success_distance);

  const auto& paper = paper_table("embodiment", "Table 2");
  auto paper_spl = [&](const std::string& row) { return paper.values(row).at(0); };
  const double paper_mean_spl = paper_spl("mean");
  EmbodimentNavigationResult out;
  out.json = {{"experiment", "embodiment"},
              {"part", "navigation"},
              {"checkpoint", r.checkpoint},
              {"scenes", r.scenes},
              {"episodes_per_scene", r.episodes_per_scene},
              {"episodes", result.outcomes.size()},
              {"success", sr_ci},
              {"spl", spl_ci},
              {"summary", sim::task::to_json(result.summary)},
              {"per_scene", table},
              {"paper", {{"mean_spl", paper_mean_spl}}},
              {"seconds", result.seconds},
              {"steps", result.steps}};

  const std::string agent = agent_label(loaded.config);
  out.json["agent"] = agent;
  out.json["privileged"] = privileged_of(loaded.config);
  ResultReport md;
  std::ostringstream caption;
  caption << " (`" << r.checkpoint << "`, " << r.scenes << " x " << r.episodes_per_scene
          << " episodes, deterministic actions; 95 % intervals by the cluster bootstrap over scenes). Ours: SR "
          << sim::task::interval_cell(sr_ci) << ", SPL " << sim::task::interval_cell(spl_ci) << "; the paper: mean SPL "
          << fixed(paper_mean_spl)
          << " over its 16 iGibson scenes (its scene k is not our scene k: the columns sit side by side only as "
             "reference).";
  auto& per_scene = md.table(make_table("Table 2, PointGoal navigation, " + agent, caption.str(), "#",
                                        {"scene", "episodes", "SR", "SPL", "SoftSPL", "the paper's SPL (scene k)"}));
  for (std::size_t k = 0; k < table.size(); ++k) {
    const auto& row = table[k];
    per_scene.add_row(std::to_string(k + 1),
                      {row["scene"].get<std::string>(), std::to_string(row["episodes"].get<int>()),
                       fixed(row["success"].get<double>()), fixed(row["spl"].get<double>()),
                       fixed(row["soft_spl"].get<double>()),
                       k < kPaperScenes ? fixed(paper_spl("scene " + std::to_string(k + 1))) : "-"});
  }
  per_scene.add_row("", {"**mean**", std::to_string(result.outcomes.size()), fixed(result.summary.mean.success),
                         fixed(result.summary.mean.spl), fixed(result.summary.mean.soft_spl), fixed(paper_mean_spl)});
  if (!r.compare.empty()) {
    auto& by_input = md.table(make_table(
        "Table 2 by what the policy reads", " (the same " + std::to_string(result.outcomes.size()) +
                                                " episodes; differences from the first row paired by episode, 95 % "
                                                "intervals clustered by scene).",
        "policy", {"file", "reads", "SR", "SPL", "SoftSPL", "SR − first row", "SPL − first row"}));
    const auto first = result.to_json(success_distance);
    const auto row_of = [&](const std::string& checkpoint, const SacConfig& config, const nlohmann::json& eval,
                            const nlohmann::json* difference) {
      const auto minus_first = [&](const char* metric) {
        return difference ? sim::task::interval_cell((*difference)[metric]["b_minus_a"], true) : std::string("–");
      };
      const auto& intervals = eval["intervals"];
      auto& row = by_input.add_row(
          "SAC", {"`" + checkpoint + "`", reads(config), sim::task::interval_cell(intervals["success"]),
                  sim::task::interval_cell(intervals["spl"]), sim::task::interval_cell(intervals["soft_spl"]),
                  minus_first("success"), minus_first("spl")});
      row.privileged = privileged_inputs(config.task);
    };
    row_of(r.checkpoint, loaded.config, first, nullptr);
    out.json["compared"] = nlohmann::json::array();
    for (const auto& checkpoint : r.compare) {
      auto other = load_sac_policy(checkpoint);
      const auto eval = evaluate_sac(other.policy, other.config, episodes, r.envs, r.threads, parse_device(r.device))
                            .to_json(success_distance);
      const auto difference = sim::task::paired_differences(first, eval)["metrics"];
      row_of(checkpoint, other.config, eval, &difference);
      out.json["compared"].push_back({{"checkpoint", checkpoint}, {"agent", agent_label(other.config)},
                                      {"privileged", privileged_of(other.config)},
                                      {"success", eval["intervals"]["success"]}, {"spl", eval["intervals"]["spl"]},
                                      {"minus_first", difference}});
    }
  }
  out.markdown = md.markdown();
  out.tables = md.table_list();
  return out;
}

void write_embodiment_into_readme(const std::string& path, const std::string& markdown) {
  replace_marked_section(path, "experiment embodiment navigation", markdown);
}

}  // namespace segnav::models::sac
