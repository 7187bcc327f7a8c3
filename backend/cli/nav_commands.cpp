// segnav episodes generate | eval | agents | map
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <map>
#include <sstream>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <utility>

#include "backend/cli/agent_flags.h"
#include "backend/cli/commands.h"
#include "backend/cli/provenance.h"
#include "backend/cli/scene_source.h"
#include "backend/cli/task_options.h"
#include "models/core/checkpoint.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_training.h"
#include "models/rl/trainer.h"
#include "models/sac/sac_evaluation.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt_agent.h"
#include "sims/core/check.h"
#include "sims/core/text.h"
#include "sims/env/evaluation.h"
#include "sims/env/frontier_explorer.h"
#include "sims/env/scene_library.h"
#include "sims/nav/top_down_map.h"
#include "sims/task/intervals.h"

namespace segnav::backend::cli {
namespace {

// The episode file's scene load options (recorded by episodes generate) under the command's own.
sim::LoadOptions scene_load_of(const sim::task::EpisodeDataset& dataset, const sim::LoadOptions& given) {
  sim::LoadOptions options = given;
  if (!dataset.extra.contains("segnav") || !dataset.extra["segnav"].contains("scene_load")) return options;
  const auto& recorded = dataset.extra["segnav"]["scene_load"];
  const auto take = [&](std::string& field, const char* key) {
    if (field.empty() && recorded.contains(key)) field = recorded[key].get<std::string>();
  };
  if (given.up.empty() && given.front.empty()) {
    take(options.up, "up");
    take(options.front, "front");
  }
  take(options.stage_config, "stage_config");
  take(options.categories_file, "categories");
  return options;
}

void print_table(const nlohmann::json& summary) {
  auto row = [](const std::string& name, const nlohmann::json& m) {
    std::cout << std::left << std::setw(14) << name << std::right << std::fixed << std::setprecision(3)
              << std::setw(9) << m["episodes"].get<int>() << std::setw(9) << m["success"].get<float>()
              << std::setw(9) << m["spl"].get<float>() << std::setw(9) << m["soft_spl"].get<float>()
              << std::setw(9) << m["dts"].get<float>() << std::setw(9) << m["steps"].get<float>()
              << std::setw(11) << m["collisions"].get<float>() << "\n";
  };
  std::cout << std::left << std::setw(14) << "category" << std::right << std::setw(9) << "episodes"
            << std::setw(9) << "SR" << std::setw(9) << "SPL" << std::setw(9) << "SoftSPL" << std::setw(9)
            << "DTS" << std::setw(9) << "steps" << std::setw(11) << "collisions" << "\n";
  for (const auto& [name, m] : summary["per_category"].items()) row(name, m);
  if (summary.contains("per_goal_placement"))
    for (const auto& [name, m] : summary["per_goal_placement"].items()) row("goal " + name, m);
  row("overall", summary["overall"]);
  if (summary["overall"].value("unreachable", 0) > 0)
    std::cout << summary["overall"]["unreachable"].get<int>()
              << " episode(s) unreachable: counted as failures, left out of DTS\n";
  if (summary.contains("intervals")) {
    std::cout << "95 % intervals (scenes resampled):";
    for (const auto& [name, label] : {std::pair{"success", "SR"}, std::pair{"spl", "SPL"}, std::pair{"soft_spl", "SoftSPL"}}) {
      const auto& i = summary["intervals"][name];
      if (!i["low"].is_number()) continue;
      std::cout << " " << label << " [" << i["low"].get<double>() << ", " << i["high"].get<double>() << "]";
    }
    std::cout << "\n";
  }
}

void add_episodes_generate(CLI::App& app) {
  auto* episodes = app.add_subcommand("episodes", "episode datasets (Habitat json.gz)");
  episodes->require_subcommand(1);
  auto* cmd = episodes->add_subcommand("generate", "generate episodes over a scene set");
  auto task = std::make_shared<TaskOptions>();
  auto scenes = std::make_shared<std::string>("val");
  auto count = std::make_shared<int>(100);
  auto out = std::make_shared<std::string>();
  auto seed = std::make_shared<std::uint64_t>(0);
  auto threads = std::make_shared<int>(2);
  auto balanced = std::make_shared<bool>(false);
  auto placement = std::make_shared<std::string>();
  auto search = std::make_shared<sim::env::SceneSearch>();
  task->add_options(*cmd);
  cmd->add_option("--scenes", *scenes,
                  "scene set (train | val | test, the -atypical and -house sets, optionally :N for the first N), a scene file, a folder of "
                  "scene files, or a text file listing them")
      ->capture_default_str();
  cmd->add_option("--scene-dir", search->scene_dir, "folder scene ids are written relative to (and looked up in)");
  add_scene_load_options(*cmd, search->load);
  cmd->add_flag("--balanced", *balanced, "equal episodes per goal category (object tasks)");
  cmd->add_option("--goal-placement", *placement,
                  "object tasks: only episodes whose goal category stands typically (one instance in its usual "
                  "room kind) or atypically (none there: the *-atypical scene sets' misplaced beds, toilets, sofas)")
      ->check(CLI::IsMember({"typical", "atypical"}));
  cmd->add_option("--count", *count, "episodes in all (spread evenly over the scenes)")->check(CLI::Range(1, 10000000));
  cmd->add_option("--seed", *seed, "sampling seed")->capture_default_str();
  cmd->add_option("--threads", *threads, "scenes generated in parallel")->capture_default_str();
  cmd->add_option("--out", *out, "output file (.json.gz)")->required();
  cmd->callback([=] {
    const auto config = task->load();
    std::vector<std::string> skipped;
    const auto dataset = sim::env::generate_dataset(
        config, {*scenes, *count, *seed, *threads, *balanced, *search, *placement},
        [](int done, int total) { std::cerr << "\rscenes " << done << "/" << total << std::flush; }, &skipped);
    std::cerr << "\n";
    for (const auto& s : skipped) std::cerr << "skipped " << s << "\n";
    sim::task::write_episodes(dataset, *out);
    std::cout << "wrote " << dataset.episodes.size() << " episodes to " << *out << "\n";
  });
}

// segnav episodes check FILE: one line per problem, exit 2 when there is any.
void add_episodes_check(CLI::App& app) {
  auto* cmd = app.get_subcommand("episodes")->add_subcommand(
      "check", "validate an episode file: schema, scenes resolvable, starts navigable, goals reachable");
  auto task = std::make_shared<TaskOptions>();
  auto file = std::make_shared<std::string>();
  auto scene_dir = std::make_shared<std::string>();
  auto load = std::make_shared<sim::LoadOptions>();
  auto strict = std::make_shared<bool>(false);
  cmd->add_option("file", *file, "episode file (.json or .json.gz)")->required();
  task->add_options(*cmd);
  cmd->add_option("--scene-dir", *scene_dir, "folder the scene ids are relative to (may be a Habitat dataset root)");
  add_scene_load_options(*cmd, *load);
  cmd->add_flag("--strict", *strict,
                "also apply the task's sampling rules (start distance range, stored geodesic distance, goal in view)");
  cmd->callback([=] {
    const auto dataset = sim::task::read_episodes(*file);  // the schema: throws naming the episode and field
    const auto config = task->load_for(dataset, *file);
    const sim::env::SceneSearch search{*scene_dir, scene_load_of(dataset, *load)};
    std::map<std::string, std::vector<const sim::task::Episode*>> by_scene;
    for (const auto& e : dataset.episodes) by_scene[e.scene_id].push_back(&e);
    int problems = 0;
    auto problem = [&](const std::string& what) {
      ++problems;
      std::cout << *file << ": " << what << "\n";
    };
    for (const auto& [scene_id, episodes] : by_scene) {
      std::unique_ptr<sim::env::SceneAssets> assets;
      try {
        assets = std::make_unique<sim::env::SceneAssets>(scene_id, sim::env::load_scene_by_id(scene_id, search), config);
      } catch (const std::exception& e) {
        problem("scene " + scene_id + " (" + std::to_string(episodes.size()) + " episodes): " + e.what());
        continue;
      }
      for (const auto* e : episodes) {
        std::string why;
        if (sim::env::check_episode(*assets, config, *e, &why, *strict)) continue;
        std::ostringstream start;
        start << " (start " << e->start_position.x() << ", " << e->start_position.y() << ", " << e->start_position.z()
              << ")";
        problem("episode " + e->episode_id + " (scene " + scene_id + "): " + why + start.str());
      }
    }
    SEGNAV_CHECK(problems == 0, *file + ": " + std::to_string(problems) + " problem(s) in " +
                                    std::to_string(dataset.episodes.size()) + " episodes");
    std::cout << *file << ": " << dataset.episodes.size() << " episodes over " << by_scene.size()
              << " scenes, no problem found\n";
  });
}

// segnav episodes stats FILE: how far the goals are and how often they are in view at the start.
void add_episodes_stats(CLI::App& app) {
  auto* cmd = app.get_subcommand("episodes")->add_subcommand(
      "stats", "geodesic start-goal distances (median, quartiles) and how often the goal is in view at the start");
  auto task = std::make_shared<TaskOptions>();
  auto file = std::make_shared<std::string>();
  auto scene_dir = std::make_shared<std::string>();
  auto load = std::make_shared<sim::LoadOptions>();
  auto json = std::make_shared<bool>(false);
  cmd->add_option("file", *file, "episode file (.json or .json.gz)")->required();
  task->add_options(*cmd);
  cmd->add_option("--scene-dir", *scene_dir, "folder the scene ids are relative to");
  add_scene_load_options(*cmd, *load);
  cmd->add_flag("--json", *json, "print JSON");
  cmd->callback([=] {
    const auto dataset = sim::task::read_episodes(*file);
    const auto config = task->load_for(dataset, *file);
    const sim::env::SceneSearch search{*scene_dir, scene_load_of(dataset, *load)};
    std::map<std::string, std::vector<const sim::task::Episode*>> by_scene;
    for (const auto& e : dataset.episodes) by_scene[e.scene_id].push_back(&e);
    std::vector<float> distances;
    int in_view = 0;
    std::map<std::string, int> per_category;
    for (const auto& [scene_id, episodes] : by_scene) {
      sim::env::SceneAssets assets(scene_id, sim::env::load_scene_by_id(scene_id, search), config);
      for (const auto* e : episodes) {
        distances.push_back(e->geodesic_distance);
        in_view += sim::env::goal_fraction_at_start(assets, config, *e) >= config.min_goal_pixels;
        if (!e->object_category.empty()) ++per_category[e->object_category];
      }
    }
    SEGNAV_CHECK(!distances.empty(), *file + ": no episodes");
    std::sort(distances.begin(), distances.end());
    auto quantile = [&](double q) { return distances[static_cast<std::size_t>(q * static_cast<double>(distances.size() - 1) + 0.5)]; };
    const double n = static_cast<double>(distances.size());
    const nlohmann::json out = {{"file", *file},
                                {"episodes", distances.size()},
                                {"scenes", by_scene.size()},
                                {"geodesic_distance_m", {{"median", quantile(0.5)}, {"p25", quantile(0.25)}, {"p75", quantile(0.75)},
                                                         {"min", distances.front()}, {"max", distances.back()}}},
                                {"goal_in_view_at_start", in_view / n},
                                {"goal_out_of_view_at_start", 1.0 - in_view / n},
                                {"min_goal_pixels", config.min_goal_pixels},
                                {"episodes_per_category", per_category}};
    if (*json) {
      std::cout << out.dump(2) << "\n";
      return;
    }
    std::cout << *file << ": " << distances.size() << " episodes over " << by_scene.size() << " scenes\n"
              << "  geodesic start-goal distance: median " << quantile(0.5) << " m (quartiles " << quantile(0.25) << ", "
              << quantile(0.75) << ")\n"
              << "  goal out of view at the start: " << 100.0 * (1.0 - in_view / n) << " %\n";
  });
}

// L-sTDE's part of an eval's result: how it navigated and how often sTDE acted.
nlohmann::json lstde_report(const models::lstde::LstdeAgent& agent) {
  const auto& o = agent.options();
  return {{"navigate", models::lstde::navigate_name(o.navigate)},
          {"do", models::lstde::intervention_name(o.intervention)},
          {"epsilon", o.epsilon},
          {"stde_form", models::lstde::stde_form_name(o.stde_form)},
          {"max_weight", o.effective_max_weight()},
          {"counterfactual", o.counterfactual_checkpoint},
          {"detections", o.segmenter.empty() ? "ground_truth" : "predicted"},
          {"mean_layout_gap", agent.mean_gap()},
          {"stde_active_fraction", static_cast<double>(agent.stde_active_steps()) / std::max(1LL, agent.steps())}};
}

// Records a test-split evaluation in its checkpoints' ledgers, then prints the result: JSON, or
// the agent, the table and what its masks and layout did.
void report_evaluation(const nlohmann::json& out, const std::vector<std::string>& tested, const std::string& again,
                       bool as_json) {
  if (!tested.empty()) {
    models::record_test_evaluation(tested, command_line(), source_commit(),
                                   models::evaluation_record(out, out["episodes"].size()), again);
    std::cerr << "recorded in the test ledger of " << tested.front() << " (" << models::test_ledger_file(tested.front()) << ")\n";
  }
  if (as_json) {
    std::cout << out.dump() << "\n";
    return;
  }
  std::cout << "agent " << out["agent"].get<std::string>();
  if (!out["privileged"].empty())
    std::cout << " (privileged inputs, which a deployed agent would not have: " << joined(out["privileged"].get<std::vector<std::string>>()) << ")";
  std::cout << "\n";
  print_table(out);
  if (out.contains("segmenter"))
    std::cout << "goal masks predicted by " << out["segmenter"].get<std::string>() << ": mean goal-mask IoU "
              << out["goal_mask_iou"].get<double>() << "\n";
  if (out.value("goal_masks", "") == "segdt")
    std::cout << "goal masks predicted by SegDT: mean goal-mask IoU " << out["goal_mask_iou"].get<double>() << "\n";
  if (out.contains("lstde"))
    std::cout << "L-sTDE navigating with " << out["lstde"]["navigate"].get<std::string>() << ": mean layout gap "
              << out["lstde"]["mean_layout_gap"].get<double>() << ", sTDE active on "
              << out["lstde"]["stde_active_fraction"].get<double>() << " of the steps\n";
}

void add_eval(CLI::App& app) {
  auto* cmd = app.add_subcommand("eval", "evaluate an agent on an episode file");
  auto task = std::make_shared<TaskOptions>();
  auto agent_name = std::make_shared<std::string>("spf");
  auto episodes_file = std::make_shared<std::string>();
  auto scene_dir = std::make_shared<std::string>();
  auto envs = std::make_shared<int>(8);
  auto threads = std::make_shared<int>(2);
  auto json = std::make_shared<bool>(false);
  auto ckpt = std::make_shared<std::string>();
  auto device = std::make_shared<std::string>("cpu");
  auto sample = std::make_shared<bool>(false);
  auto stde = std::make_shared<bool>(false);
  auto segmenter_ckpt = std::make_shared<std::string>();
  auto goal_masks = std::make_shared<std::string>("predicted");
  auto load = std::make_shared<sim::LoadOptions>();
  auto again = std::make_shared<std::string>();
  auto agent_flags = std::make_shared<AgentFlags>();
  const auto& registry = models::agents::builtin_agents();
  task->add_options(*cmd);
  cmd->add_option("--agent", *agent_name, joined(registry.names(), " | ") + " (segnav agents lists them)")->capture_default_str();
  cmd->add_option("--ckpt", *ckpt, "checkpoint of a learned agent (goalreacher, segdt, lstde, sac); layout-explorer: the L-sTDE checkpoint "
                  "whose layout prior gives the cues (default: counted over the training scenes)");
  agent_flags->add_to(*cmd);
  cmd->add_flag("--stde", *stde, "lstde: the same as --navigate stde");
  cmd->add_option("--goal-masks", *goal_masks,
                  "segdt: predicted (its own) | ground_truth (with --segmenter: the single-frame segmenter's)")
      ->capture_default_str();
  cmd->add_option("--device", *device, "device of a learned agent: cpu | cuda[:N]")->capture_default_str();
  cmd->add_flag("--sample", *sample, "learned agents sample their actions instead of taking the most likely");
  cmd->add_option("--segmenter", *segmenter_ckpt,
                  "segmenter checkpoint: the agent sees its predicted goal masks instead of the ground truth (lstde: with "
                  "--detections predicted)");
  cmd->add_option("--episodes", *episodes_file, "episode file (.json.gz)");
  cmd->add_option("--again", *again,
                  "evaluate a checkpoint on test-split scenes again, for this reason (recorded in its test ledger); "
                  "without it a second test evaluation is refused");
  cmd->add_option("--scene-dir", *scene_dir,
                  "folder the episodes' scene ids are relative to (may be a Habitat scene-dataset root)");
  add_scene_load_options(*cmd, *load);
  cmd->add_option("--envs", *envs, "environments run side by side")->capture_default_str()->check(CLI::Range(1, 1024));
  cmd->add_option("--threads", *threads, "threads")->capture_default_str();
  cmd->add_flag("--json", *json, "print the metrics as JSON (with every episode; segdt: what it saw when it stopped)");
  cmd->callback([=] {
    if (!cmd->get_subcommands().empty()) return;  // eval segmenter | compare
    SEGNAV_CHECK(!episodes_file->empty(), "--episodes is required");
    const auto& entry = models::agents::builtin_agents().get(*agent_name);
    auto options = agent_flags->given();
    if (*stde) options["navigate"] = "stde";
    models::agents::AgentInputs inputs;
    inputs.checkpoint = *ckpt;
    inputs.segmenter = *segmenter_ckpt;
    inputs.device = *device;
    inputs.threads = *threads;
    inputs.sample = *sample;
    // The goal masks: SegDT's own unless --goal-masks ground_truth; any other agent's the
    // segmenter's when one is given.
    SEGNAV_CHECK(*goal_masks == "predicted" || *goal_masks == "ground_truth",
                 "--goal-masks: predicted or ground_truth, not '" + *goal_masks + "'");
    using models::agents::MaskSource;
    if (entry.name == "segdt" && *goal_masks == "predicted") inputs.masks = MaskSource::kOwn;
    else if (!segmenter_ckpt->empty()) inputs.masks = MaskSource::kSegmenter;
    const auto shown = AgentFlags::flag;
    // Checked before the episodes are read; every option's value, defaults filled in.
    const auto complete = models::agents::check_agent(entry.name, options, inputs, shown);
    const auto dataset = sim::task::read_episodes(*episodes_file);
    // The test ledger (models/core/test_ledger.h): a learned agent's checkpoints on test scenes.
    std::vector<std::string> tested;
    if (models::touches_test_split(dataset.episodes)) tested = models::agents::evaluated_checkpoints(entry.name, complete, inputs);
    models::check_test_evaluation(tested, *again);
    if (entry.evaluate_continuous) {
      auto out = entry.evaluate_continuous(complete, inputs, dataset.episodes, *envs);
      out["agent_name"] = entry.name;
      out["checkpoint"] = *ckpt;
      out["episodes_file"] = *episodes_file;
      report_evaluation(out, tested, *again, *json);
      return;
    }
    sim::env::EvaluationConfig config;
    config.task = task->load_for(dataset, *episodes_file);
    config.scenes = {*scene_dir, scene_load_of(dataset, *load)};
    config.envs = *envs;
    config.threads = *threads;
    if (entry.camera_from_checkpoint && !ckpt->empty())
      task->apply_checkpoint_camera(config.task, models::checkpoint_task(*ckpt), *ckpt);
    if (entry.checkpoint != models::agents::CheckpointUse::kNone || !inputs.segmenter.empty()) models::configure_torch(*threads);
    auto built = models::agents::build_agent(entry.name, options, inputs, config.task, shown);
    std::size_t finished = 0;
    sim::env::EvaluationHooks hooks;
    hooks.on_episode = [&](const auto&) {
      if (++finished % 10 == 0 || finished == dataset.episodes.size())
        std::cerr << "\repisodes " << finished << "/" << dataset.episodes.size() << std::flush;
    };
    const auto result = sim::env::evaluate(config, dataset.episodes, *built.agent, hooks);
    std::cerr << "\n";
    for (const auto& o : result.outcomes)
      if (o.unreachable)
        std::cerr << "warning: " << *episodes_file << ": episode " << o.episode_id << " (scene " << o.scene_id
                  << "): the goal cannot be reached from the start; counted as a failure (unreachable)\n";
    auto out = result.to_json(config.task.success_distance);
    out["agent"] = built.label;
    out["agent_name"] = entry.name;
    out["privileged"] = built.privileged;
    if (!ckpt->empty()) out["checkpoint"] = *ckpt;
    if (complete.value("stop_confidence", 0.0) > 0) out["stop_confidence"] = complete["stop_confidence"];
    out["goal_masks"] = built.predicted ? "predicted" : "ground_truth";
    if (built.segdt && built.segdt->goal_masks() == "predicted") {
      out["goal_masks"] = "segdt";
      out["goal_mask_iou"] = built.segdt->mean_goal_iou();
    }
    if (built.segdt)
      for (auto& e : out["episodes"]) {
        auto stop = built.segdt->stop_record(e["scene_id"].get<std::string>(), e["episode_id"].get<std::string>());
        if (!stop.is_null()) e["stop"] = std::move(stop);
      }
    if (built.predicted) {
      out["segmenter"] = *segmenter_ckpt;
      out["goal_mask_iou"] = built.predicted->mean_goal_iou();
    }
    if (built.lstde) out["lstde"] = lstde_report(*built.lstde);
    out["task"] = sim::task::task_kind_name(config.task.kind);
    out["episodes_file"] = *episodes_file;
    report_evaluation(out, tested, *again, *json);
  });
}

void add_map(CLI::App& app) {
  auto* cmd = app.add_subcommand("map", "top-down map of a scene with an episode: start, goal, paths");
  auto task = std::make_shared<TaskOptions>();
  auto scene_id = std::make_shared<std::string>();
  auto episodes_file = std::make_shared<std::string>();
  auto episode_id = std::make_shared<std::string>();
  auto agent_name = std::make_shared<std::string>("spf");
  auto out = std::make_shared<std::string>("map.png");
  auto search = std::make_shared<sim::env::SceneSearch>();
  task->add_options(*cmd);
  cmd->add_option("--scene-dir", search->scene_dir, "folder the scene ids are relative to");
  add_scene_load_options(*cmd, search->load);
  cmd->add_option("--scene", *scene_id, "scene file or generated id (apt_<seed>); default: the episode's");
  cmd->add_option("--episodes", *episodes_file, "episode file; default: sample one episode");
  cmd->add_option("--episode", *episode_id, "episode id in the file (default: the first of the scene)");
  cmd->add_option("--agent", *agent_name, "agent whose path is drawn: one without a checkpoint (spf, explorer, random, ...)")
      ->capture_default_str();
  cmd->add_option("--out", *out, "output PNG")->capture_default_str();
  cmd->callback([=] {
    const auto config = task->load();
    std::vector<sim::task::Episode> chosen;
    if (!episodes_file->empty()) {
      for (const auto& e : sim::task::read_episodes(*episodes_file).episodes)
        if ((episode_id->empty() || e.episode_id == *episode_id) && (scene_id->empty() || e.scene_id == *scene_id)) {
          chosen.push_back(e);
          break;
        }
      SEGNAV_CHECK(!chosen.empty(), *episodes_file + ": no episode " + (episode_id->empty() ? "" : "'" + *episode_id + "' ") +
                                        (scene_id->empty() ? "" : "of scene " + *scene_id));
    }
    const std::string id = chosen.empty() ? (scene_id->empty() ? "apt_0" : *scene_id) : chosen[0].scene_id;
    sim::env::VectorEnvConfig vc;
    vc.task = config;
    vc.scene_ids = {id};
    vc.scenes = *search;
    vc.threads = 1;
    sim::env::VectorEnv envs(vc, chosen.empty() ? std::vector<std::vector<sim::task::Episode>>{}
                                                : std::vector<std::vector<sim::task::Episode>>{chosen});
    auto& env = envs.env(0);
    const sim::task::Episode episode = env.episode();
    sim::nav::MapOverlay overlay;
    overlay.start = episode.start_position;
    for (const auto& g : episode.goals) {
      overlay.goals.push_back(g.position);
      overlay.goal_view_points.insert(overlay.goal_view_points.end(), g.view_points.begin(), g.view_points.end());
    }
    const auto& grid = env.assets().path_finder->grid();
    overlay.shortest_path = env.assets().path_finder->path_along(env.goal_field(), episode.start_position).points;
    SEGNAV_CHECK(models::agents::builtin_agents().get(*agent_name).checkpoint != models::agents::CheckpointUse::kRequired,
                 "--agent " + *agent_name + ": map draws the path of an agent without a checkpoint (segnav eval runs learned ones)");
    auto agent_task = config;
    auto agent = models::agents::build_agent(*agent_name, {}, {}, agent_task, AgentFlags::flag).agent;
    std::optional<sim::task::EpisodeOutcome> outcome;
    std::vector<Eigen::Vector3f> taken;
    sim::env::SimulatorAccess sim(envs);
    while (!outcome) {
      taken = env.path_taken();
      const auto& obs = envs.step(agent->drive(sim));
      outcome = obs.outcome[0];
    }
    const Eigen::Vector3f last = taken.back();
    overlay.path_taken = taken;
    overlay.agent_position = last;
    sim::nav::TopDownMap map(env.assets().scene, grid);
    SEGNAV_CHECK(cv::imwrite(*out, map.draw(overlay)), *out + ": cannot write the map");
    const auto m = sim::task::compute_metrics(*outcome, config.success_distance);
    std::cout << *out << ": episode " << episode.episode_id << " in " << id << ", " << *agent_name
              << (outcome->success ? " succeeded" : " failed") << " in " << outcome->steps << " steps, SPL "
              << m.spl << "\n";
  });
}

// segnav agents [--json]: the registered agents, what each reads and its options.
void add_agents(CLI::App& app) {
  auto* cmd = app.add_subcommand("agents", "the agents segnav eval and the eval job can run, with their options");
  auto json = std::make_shared<bool>(false);
  cmd->add_flag("--json", *json, "print the registry as JSON");
  cmd->callback([=] {
    const auto& registry = models::agents::builtin_agents();
    nlohmann::json out = nlohmann::json::array();
    for (const auto& e : registry.all()) {
      const char* checkpoint = e.checkpoint == models::agents::CheckpointUse::kRequired   ? "required"
                               : e.checkpoint == models::agents::CheckpointUse::kOptional ? "optional"
                                                                                         : "none";
      out.push_back({{"name", e.name}, {"summary", e.summary}, {"checkpoint", checkpoint},
                     {"checkpoint_model", e.checkpoint_model}, {"continuous", static_cast<bool>(e.evaluate_continuous)},
                     {"options", e.options.schema()}});
    }
    if (*json) {
      std::cout << out.dump(2) << "\n";
      return;
    }
    for (const auto& a : out) {
      std::cout << a["name"].get<std::string>() << ": " << a["summary"].get<std::string>() << "\n";
      if (a["checkpoint"] != "none")
        std::cout << "  --ckpt (" << a["checkpoint"].get<std::string>() << "): a " << a["checkpoint_model"].get<std::string>()
                  << " checkpoint\n";
      for (const auto& f : a["options"])
        std::cout << "  " << AgentFlags::flag(f["name"]) << " (default " << f["default"].dump() << "): "
                  << f["description"].get<std::string>() << "\n";
    }
  });
}

}  // namespace

// segnav eval compare A.json B.json: two evaluations of the same episodes, episode by episode.
void add_eval_compare(CLI::App& eval) {
  auto* cmd = eval.add_subcommand("compare",
                                  "B - A per episode for two `segnav eval --json` outputs of the same episodes (success, "
                                  "SPL, SoftSPL), with 95 % intervals resampling scenes");
  struct Args {
    std::string a, b, placement;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("a", args->a, "evaluation A (segnav eval --json output)")->required();
  cmd->add_option("b", args->b, "evaluation B, of the same episodes")->required();
  cmd->add_option("--goal-placement", args->placement, "only episodes whose goal stands typically | atypically")
      ->check(CLI::IsMember({"typical", "atypical"}));
  cmd->add_flag("--json", args->json, "print the comparison as JSON");
  cmd->callback([args] {
    auto read = [](const std::string& path) {
      std::ifstream in(path);
      SEGNAV_CHECK(in.good(), path + ": cannot read the evaluation");
      try {
        return nlohmann::json::parse(in);
      } catch (const nlohmann::json::parse_error& e) {
        throw Error(path + ": not valid JSON (" + e.what() + ")");
      }
    };
    const auto a = read(args->a);
    const auto b = read(args->b);
    const auto r = sim::task::paired_differences(a, b, args->placement);
    if (args->json) {
      std::printf("%s\n", r.dump(2).c_str());
      return;
    }
    std::printf("%d episodes in common%s\n", r["episodes"].get<int>(),
                args->placement.empty() ? "" : (", goals placed " + args->placement).c_str());
    for (const char* name : {"success", "spl", "soft_spl"}) {
      const auto& m = r["metrics"][name];
      std::printf("%-9s A %.3f  B %.3f  B - A %s\n", name, m["a"].get<double>(), m["b"].get<double>(),
                  sim::task::interval_cell(m["b_minus_a"], true).c_str());
    }
  });
}

void add_nav_commands(CLI::App& app) {
  add_episodes_generate(app);
  add_episodes_check(app);
  add_episodes_stats(app);
  add_eval(app);
  add_agents(app);
  add_eval_compare(*app.get_subcommand("eval"));
  add_map(app);
}

}  // namespace segnav::backend::cli
