#include "models/world/world_experiment.h"

#include <filesystem>
#include <iomanip>
#include <map>
#include <sstream>

#include "models/agents/agent_registry.h"
#include "models/core/paper_values.h"
#include "models/lstde/lstde_config.h"
#include "models/lstde/lstde_training.h"
#include "models/rl/trainer.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/seg/segmenter_trainer.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"
#include "sims/dataset/segmentation_data.h"
#include "sims/env/cue_explorer.h"
#include "sims/env/evaluation.h"
#include "sims/env/frontier_explorer.h"
#include "sims/env/scene_library.h"
#include "sims/task/intervals.h"

namespace segnav::models::world {
namespace {

using nlohmann::json;
using sim::task::interval_cell;

// SegDT paper, Table 1 (Habitat, HM3D ObjectGoal; models/papers/segdt.json): the RNN's SR with
// ground-truth and with Mask2Former's masks, in percent.
double paper_rnn_sr(const std::string& row) { return paper_table("segdt", "Table 1").values(row).at(0); }

// The targets, each printed beside its number.
constexpr double kFollowerSrTarget = 0.98, kRnnGtSrTarget = 0.80, kPerceptionGapTarget = 0.15,
                 kPerceptionGapLowTarget = 0.10, kLayoutGainTarget = 0.10, kMisleadTarget = 0.10;

std::string signed_cell(const json& m) { return interval_cell(m, true); }

// "met" / "missed" for a mean against a lower bound; "—" when nothing was measured.
std::string verdict(const json& m, double at_least, const char* what = nullptr) {
  if (!m.is_object() || !m["mean"].is_number()) return "—";
  const bool met = m["mean"].get<double>() >= at_least;
  return std::string(met ? "met" : "**missed**") + (what ? std::string(" (") + what + ")" : "");
}

class WorldRunner {
 public:
  WorldRunner(const WorldExperimentRequest& r, const std::function<void(const std::string&)>& progress)
      : r_(r), progress_(progress) {
    objectgoal_ = sim::task::TaskConfig::load(r.objectgoal_config, sim::task::TaskKind::kObjectGoal);
    objectnav_ = sim::task::TaskConfig::load(r.objectnav_config, sim::task::TaskKind::kObjectNav);
    SEGNAV_CHECK(r.episodes >= 1, "experiment world: --count must be at least 1");
    check_world(r.houses);
    if (r.with_apartments) check_world(r.apartments);
  }

  // Every run of one world, keyed "<split>/<agent>", and its segmenter figures.
  json run_world(const WorldSpec& w) {
    json out = {{"world", w.name}, {"scenes", {{"val", w.val}, {"atypical", w.atypical}, {"prior", w.prior_scenes}}},
                {"checkpoints", {{"segmenter", w.segmenter}, {"goalreacher", w.goalreacher}}}};
    const auto segmenter = seg::Segmenter::load(w.segmenter, r_.device);

    auto goal_task = objectgoal_;
    goal_task.rgb = true;  // the segmenter reads RGB
    say(w.name + ": ObjectGoal episodes on " + w.val);
    const auto goal_episodes = generate(goal_task, w.val, true, "");
    out["runs"]["objectgoal/spf"] = evaluate(goal_task, goal_episodes, *agent("spf", "", agents::MaskSource::kTruth).agent);
    say(w.name + ": the segmenter along the follower's trajectories");
    {
      auto camera_task = goal_task;
      camera_task.camera.width = camera_task.camera.height = segmenter->config().model.resolution;
      const auto frames = sim::dataset::spf_trajectory_frames(camera_task, goal_episodes, "", r_.threads);
      auto s = seg::evaluate_segmenter(*segmenter, frames, 32);
      out["segmenter"] = {{"frames", s["frames"]},
                          {"miou_goal_interval", s["segmenter"]["intervals"]["miou_goal"]},
                          {"colour_miou_goal", s["colour_baseline"].is_object() ? s["colour_baseline"]["miou_goal"] : json()}};
    }
    say(w.name + ": the GoalReacher on ground-truth masks");
    out["runs"]["objectgoal/rnn_gt"] =
        evaluate(goal_task, goal_episodes, *agent("goalreacher", w.goalreacher, agents::MaskSource::kTruth).agent);
    say(w.name + ": the GoalReacher on the segmenter's masks");
    {
      auto on_predicted = agent("goalreacher", w.goalreacher, agents::MaskSource::kSegmenter, w.segmenter);
      out["runs"]["objectgoal/rnn_predicted"] = evaluate(goal_task, goal_episodes, *on_predicted.agent);
      out["runs"]["objectgoal/rnn_predicted"]["goal_mask_iou"] = on_predicted.predicted->mean_goal_iou();
    }

    say(w.name + ": ObjectNav episodes on " + w.val + " and misplaced-goal episodes on " + w.atypical);
    const auto nav_episodes = generate(objectnav_, w.val, false, "");
    const auto misplaced = generate(objectnav_, w.atypical, false, "atypical");
    lstde::LstdeConfig layout;
    layout.prior_scenes = w.prior_scenes;
    layout.validate();
    say(w.name + ": the layout prior over " + w.prior_scenes);
    const auto cues = lstde::layout_cues(layout, r_.threads);
    for (const auto& [split, episodes] : {std::pair{std::string("objectnav"), &nav_episodes}, std::pair{std::string("misplaced"), &misplaced}}) {
      auto run = [&, split = split, episodes = episodes](const std::string& name, sim::env::Agent& agent) {
        say(w.name + ": " + split + " " + name);
        out["runs"][split + "/" + name] = evaluate(objectnav_, *episodes, agent);
      };
      if (split == "objectnav") {
        sim::env::ShortestPathAgent spf_view(false, -1.f, true);
        run("spf-view", spf_view);
      }
      sim::env::ShortestPathAgent explorer(true, layout.train.teacher_stop_distance);
      run("explorer", explorer);
      sim::env::CueExplorerAgent layout_explorer(cues, layout.train.teacher_stop_distance);
      run("layout-explorer", layout_explorer);
      sim::env::FrontierExplorerAgent frontier;
      run("frontier-explorer", frontier);
      sim::env::FrontierExplorerAgent layout_frontier(cues);
      run("layout-frontier-explorer", layout_frontier);
    }
    return out;
  }

 private:
  static void check_world(const WorldSpec& w) {
    for (const auto& path : {w.segmenter, w.goalreacher})
      SEGNAV_CHECK(std::filesystem::exists(path), "experiment world: " + w.name + ": checkpoint " + path + " does not exist");
    for (const auto& set : {w.val, w.atypical, w.prior_scenes}) sim::env::scene_set(set);  // throws naming the set
  }

  void say(const std::string& s) const {
    if (progress_) progress_(s);
  }

  std::vector<sim::task::Episode> generate(const sim::task::TaskConfig& task, const std::string& scenes, bool balanced,
                                           const std::string& placement) const {
    sim::env::DatasetRequest d;
    d.scenes = scenes;
    d.count = r_.episodes;
    d.seed = 0;
    d.threads = r_.threads;
    d.balanced = balanced;
    d.goal_placement = placement;
    auto dataset = sim::env::generate_dataset(task, d);
    SEGNAV_CHECK(!dataset.episodes.empty(), "experiment world: no episodes on " + scenes);
    return std::move(dataset.episodes);
  }

  // `segnav eval --json`'s form: summary, intervals and every episode.
  // An agent from the agent registry on the request's device.
  agents::BuiltAgent agent(const std::string& name, const std::string& checkpoint, agents::MaskSource masks,
                           const std::string& segmenter = "") const {
    agents::AgentInputs in;
    in.checkpoint = checkpoint;
    in.segmenter = segmenter;
    in.masks = masks;
    in.device = r_.device;
    auto task = objectgoal_;
    return agents::build_agent(name, nlohmann::json::object(), in, task, [](const std::string& key) { return key; });
  }

  json evaluate(const sim::task::TaskConfig& task, const std::vector<sim::task::Episode>& episodes, sim::env::Agent& agent) const {
    sim::env::EvaluationConfig config;
    config.task = task;
    config.envs = r_.envs;
    config.threads = r_.threads;
    return sim::env::evaluate(config, episodes, agent).to_json(task.success_distance);
  }

  const WorldExperimentRequest& r_;
  std::function<void(const std::string&)> progress_;
  sim::task::TaskConfig objectgoal_, objectnav_;
};

const json& run_of(const json& world, const std::string& key) {
  SEGNAV_CHECK(world["runs"].contains(key), "experiment world: no run " + key);
  return world["runs"][key];
}

json sr(const json& world, const std::string& key) { return run_of(world, key)["intervals"]["success"]; }
json spl(const json& world, const std::string& key) { return run_of(world, key)["intervals"]["spl"]; }

// b − a over the same episodes, SR.
json paired_sr(const json& world, const std::string& a, const std::string& b) {
  return sim::task::paired_differences(run_of(world, a), run_of(world, b))["metrics"]["success"]["b_minus_a"];
}

// b − a over different episodes, SR.
json unpaired_sr(const json& world, const std::string& a, const std::string& b) {
  auto column = [&](const std::string& key, std::vector<double>* values, std::vector<std::string>* scenes) {
    for (const auto& e : run_of(world, key)["episodes"]) {
      values->push_back(e["success"].is_boolean() ? (e["success"].get<bool>() ? 1.0 : 0.0) : e["success"].get<double>());
      scenes->push_back(e["scene_id"].get<std::string>());
    }
  };
  std::vector<double> va, vb;
  std::vector<std::string> sa, sb;
  column(a, &va, &sa);
  column(b, &vb, &sb);
  return sim::task::unpaired_difference(va, sa, vb, sb);
}

// The paired gain of a layout-guided oracle over its layout-free twin, and its fall from typical to
// misplaced goals, for one pair of oracles.
struct LayoutNumbers {
  json gain, misplaced_gain, fall;
};

LayoutNumbers layout_numbers(const json& world, const std::string& free, const std::string& guided) {
  return {paired_sr(world, "objectnav/" + free, "objectnav/" + guided),
          paired_sr(world, "misplaced/" + free, "misplaced/" + guided),
          unpaired_sr(world, "objectnav/" + guided, "misplaced/" + guided)};
}

json negated(const json& d) {
  if (!d["mean"].is_number()) return d;
  auto n = d;
  n["mean"] = 0.0 - d["mean"].get<double>();  // 0 - x: no "-0.000"
  n["low"] = 0.0 - d["high"].get<double>();
  n["high"] = 0.0 - d["low"].get<double>();
  return n;
}

json perception_gap(const json& world) { return paired_sr(world, "objectgoal/rnn_predicted", "objectgoal/rnn_gt"); }

ResultReport report_of(const WorldExperimentRequest& r, const std::vector<json>& worlds) {
  const auto& houses = worlds.front();
  const bool contrast = worlds.size() > 1;
  ResultReport md;
  md << "Produced by `segnav experiment world` on " << r.episodes << " episodes per split (seed 0; ObjectGoal "
     << "balanced over the goal categories), task configs `" << r.objectgoal_config << "` and `" << r.objectnav_config
     << "` (view points must see their object), no sensor noise, no agent reading anything privileged but the "
     << "ground-truth goal masks of the GT rows and the oracles' map and pose. Brackets: 95 % intervals (bootstrap over "
     << "scenes); differences are paired per episode unless marked unpaired.\n\n";
  std::vector<std::string> columns = {"measure", "houses (`" + r.houses.val + "`)"};
  if (contrast) columns.push_back("apartments (`" + r.apartments.val + "`)");
  columns.push_back("target (houses)");
  auto& table = md.table(make_table("The premises", contrast ? ", houses beside apartments." : ", houses.", "premise", columns));
  auto row = [&](const std::string& premise, const std::string& measure, const std::function<std::string(const json&)>& of,
                 const std::string& target) {
    std::vector<std::string> cells = {measure, of(houses)};
    if (contrast) cells.push_back(of(worlds[1]));
    cells.push_back(target);
    table.add_row(premise, cells);
  };
  auto sr_spl = [](const std::string& key) {
    return [key](const json& w) { return "SR " + interval_cell(sr(w, key)) + ", SPL " + interval_cell(spl(w, key)); };
  };
  row("1. solvable", "follower (`spf`), ObjectGoal", sr_spl("objectgoal/spf"),
      "SR ≥ 0.98: " + verdict(sr(houses, "objectgoal/spf"), kFollowerSrTarget));
  row("1. solvable", "follower (`spf-view`), ObjectNav", sr_spl("objectnav/spf-view"),
      "SR ≥ 0.98: " + verdict(sr(houses, "objectnav/spf-view"), kFollowerSrTarget));
  row("2. perception", "segmenter goal mIoU, follower trajectories (colour-only floor)",
      [](const json& w) {
        const auto& s = w["segmenter"];
        std::ostringstream c;
        c << interval_cell(s["miou_goal_interval"]) << " (" << s["frames"] << " frames; colour ";
        if (s["colour_miou_goal"].is_number())
          c << std::fixed << std::setprecision(3) << s["colour_miou_goal"].get<double>();
        else
          c << "—";
        c << ")";
        return c.str();
      },
      "the world's doing, not the model's (same architecture and schedule)");
  row("3. perception costs", "RNN, ground-truth masks", sr_spl("objectgoal/rnn_gt"),
      "SR ≥ 0.80: " + verdict(sr(houses, "objectgoal/rnn_gt"), kRnnGtSrTarget));
  row("3. perception costs", "RNN, the segmenter's masks", sr_spl("objectgoal/rnn_predicted"), "");
  const auto gap = perception_gap(houses);
  std::ostringstream paper_gap;
  paper_gap << "≥ 0.15, interval above 0.10 (paper " << paper_rnn_sr("RNN with GT segmentation") << " → " << paper_rnn_sr("RNN with predicted segmentation") << "): "
            << verdict(gap, kPerceptionGapTarget) << "; low end "
            << (gap["low"].is_number() && gap["low"].get<double>() > kPerceptionGapLowTarget ? "above 0.10" : "**not above 0.10**");
  row("3. perception costs", "RNN GT − RNN predicted, SR", [](const json& w) { return signed_cell(perception_gap(w)); },
      paper_gap.str());
  for (const auto& [free, guided, label] :
       {std::tuple{"frontier-explorer", "layout-frontier-explorer", "frontier oracles"},
        std::tuple{"explorer", "layout-explorer", "depth-band oracles"}}) {
    const std::string f = free, g = guided, l = label;
    row("4. layout", l + ": `" + f + "` / `" + g + "` SR, ObjectNav",
        [&](const json& w) { return interval_cell(sr(w, "objectnav/" + f)) + " / " + interval_cell(sr(w, "objectnav/" + g)); }, "");
    const auto h = layout_numbers(houses, f, g);
    row("4. layout", l + ": layout − layout-free, SR", [&](const json& w) { return signed_cell(layout_numbers(w, f, g).gain); },
        "≥ +0.10: " + verdict(h.gain, kLayoutGainTarget));
    row("4. layout", l + ": layout − layout-free, SR, misplaced goals (`" + r.houses.atypical + "` / `" + r.apartments.atypical + "`)",
        [&](const json& w) { return signed_cell(layout_numbers(w, f, g).misplaced_gain); }, "below 0 (experience misleads)");
    row("4. layout", l + ": `" + g + "` typical − misplaced, SR (unpaired)",
        [&](const json& w) { return signed_cell(negated(layout_numbers(w, f, g).fall)); },
        "≥ 0.10: " + verdict(negated(h.fall), kMisleadTarget));
  }
  md << "Checkpoints: houses `" << r.houses.segmenter << "`, `" << r.houses.goalreacher << "`, layout prior over `"
     << r.houses.prior_scenes << "`";
  if (contrast)
    md << "; apartments `" << r.apartments.segmenter << "`, `" << r.apartments.goalreacher << "`, prior over `"
       << r.apartments.prior_scenes << "`";
  md << ". Episodes per split: ";
  for (std::size_t k = 0; k < worlds.size(); ++k)
    md << (k ? "; " : "") << worlds[k]["world"].get<std::string>() << " ObjectGoal "
       << run_of(worlds[k], "objectgoal/spf")["overall"]["episodes"] << ", ObjectNav "
       << run_of(worlds[k], "objectnav/spf-view")["overall"]["episodes"] << ", misplaced "
       << run_of(worlds[k], "misplaced/explorer")["overall"]["episodes"];
  md << ".\n";
  return md;
}

// The premises as the dashboard's experiment tables: per row a cell per world, ours (a mean with
// its interval) beside the SegDT paper's value where it has one (a fraction).
json tables_of(const WorldExperimentRequest& r, const std::vector<json>& worlds) {
  const json none;
  json rows = json::array();
  auto add = [&](const std::string& name, const std::string& checkpoints, const std::function<json(const json&)>& of,
                 const json& paper) {
    json cells = json::array();
    for (const auto& w : worlds) cells.push_back({{"ours", of(w)}, {"paper", paper}});
    rows.push_back({{"name", name}, {"checkpoints", checkpoints}, {"cells", cells}});
  };
  auto sr_of = [](const std::string& key) { return [key](const json& w) { return sr(w, key); }; };
  add("1. follower SR, ObjectGoal", "", sr_of("objectgoal/spf"), none);
  add("1. follower (spf-view) SR, ObjectNav", "", sr_of("objectnav/spf-view"), none);
  add("2. segmenter goal mIoU, follower trajectories", r.houses.segmenter,
      [](const json& w) { return w["segmenter"]["miou_goal_interval"]; }, none);
  add("3. RNN SR, ground-truth masks", r.houses.goalreacher, sr_of("objectgoal/rnn_gt"), paper_rnn_sr("RNN with GT segmentation") / 100);
  add("3. RNN SR, predicted masks", r.houses.goalreacher + " + " + r.houses.segmenter, sr_of("objectgoal/rnn_predicted"),
      paper_rnn_sr("RNN with predicted segmentation") / 100);
  add("3. RNN GT − predicted, SR (paired)", "", perception_gap, (paper_rnn_sr("RNN with GT segmentation") - paper_rnn_sr("RNN with predicted segmentation")) / 100);
  for (const auto& [free, guided, label] : {std::tuple{"frontier-explorer", "layout-frontier-explorer", "frontier"},
                                            std::tuple{"explorer", "layout-explorer", "depth-band"}}) {
    const std::string f = free, g = guided;
    add(std::string("4. ") + label + " oracles: layout − layout-free, SR (paired)", "",
        [&](const json& w) { return layout_numbers(w, f, g).gain; }, none);
    add(std::string("4. ") + label + " oracles: layout − layout-free on misplaced goals, SR (paired)", "",
        [&](const json& w) { return layout_numbers(w, f, g).misplaced_gain; }, none);
  }
  json columns = json::array();
  for (const auto& w : worlds) columns.push_back(w["world"]);
  return json::array({{{"title", "The premises"}, {"columns", columns}, {"rows", rows}}});
}

}  // namespace

WorldExperimentResult run_world_experiment(const WorldExperimentRequest& r, const std::function<void(const std::string&)>& progress) {
  WorldRunner runner(r, progress);
  std::vector<json> worlds{runner.run_world(r.houses)};
  if (r.with_apartments) worlds.push_back(runner.run_world(r.apartments));
  WorldExperimentResult out;
  const auto report = report_of(r, worlds);
  out.markdown = report.markdown();
  out.tables = report.table_list();
  json premises = json::object();
  for (const auto& w : worlds) {
    const auto name = w["world"].get<std::string>();
    premises[name] = {{"perception_gap_sr", perception_gap(w)},
                      {"segmenter_miou_goal", w["segmenter"]["miou_goal_interval"]}};
    for (const auto& [free, guided] : {std::pair{"frontier-explorer", "layout-frontier-explorer"}, std::pair{"explorer", "layout-explorer"}}) {
      const auto n = layout_numbers(w, free, guided);
      premises[name]["layout"][guided] = {{"gain_sr", n.gain}, {"misplaced_gain_sr", n.misplaced_gain},
                                          {"misplaced_minus_typical_sr", n.fall}};
    }
  }
  out.json = {{"experiment", "world"},
              {"episodes", r.episodes},
              {"objectgoal_config", r.objectgoal_config},
              {"objectnav_config", r.objectnav_config},
              {"premises", premises},
              {"tables", tables_of(r, worlds)},
              {"worlds", worlds}};
  return out;
}

void write_world_into_page(const std::string& path, const std::string& markdown) {
  replace_marked_section(path, "experiment world", markdown);
}

}  // namespace segnav::models::world
