// segnav episodes generate | eval | map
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

#include "backend/cli/commands.h"
#include "backend/cli/provenance.h"
#include "backend/cli/scene_source.h"
#include "backend/cli/task_options.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_training.h"
#include "models/rl/checkpoint.h"
#include "models/rl/trainer.h"
#include "models/sac/sac_evaluation.h"
#include "models/seg/predicted_mask_agent.h"
#include "models/segdt/segdt_agent.h"
#include "sims/core/check.h"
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

void print_table(const nlohmann::json& summary);

// `eval --agent sac`: a SAC PointGoal policy (segnav export sac, or a learner checkpoint) on the
// file's PointGoal episodes with continuous control, as Table 2 runs it. The shortest path's
// waypoints it reads are a privileged input, named in the agent ("sac[10 waypoints]").
void eval_sac(const std::string& ckpt, const sim::task::EpisodeDataset& dataset, const std::string& episodes_file,
              int envs, int threads, const std::string& device, bool sample, bool as_json,
              const std::vector<std::string>& tested, const std::string& again) {
  SEGNAV_CHECK(!ckpt.empty(), "--agent sac needs --ckpt CHECKPOINT (a SAC policy from segnav export sac, or a learner checkpoint)");
  for (const auto& e : dataset.episodes)
    SEGNAV_CHECK(e.object_category.empty(), episodes_file + ": episode " + e.episode_id + " is an object episode ('" +
                                                e.object_category + "'); SAC navigates to points: make the file with "
                                                "segnav episodes generate --task pointgoal");
  models::configure_torch(threads);
  auto loaded = models::sac::load_sac_policy(ckpt);
  const auto result = models::sac::evaluate_sac(loaded.policy, loaded.config, dataset.episodes, envs, threads,
                                                models::parse_device(device), !sample);
  const float success_distance = loaded.config.task.success_distance;
  auto out = result.to_json(success_distance);
  const int waypoints = loaded.config.task.waypoints;
  out["agent"] = waypoints > 0 ? "sac[" + std::to_string(waypoints) + " waypoints]" : "sac";
  out["privileged"] = waypoints > 0 ? nlohmann::json::array({"waypoints"}) : nlohmann::json::array();
  out["checkpoint"] = ckpt;
  out["task"] = "pointgoal";
  out["episodes_file"] = episodes_file;
  out["per_scene"] = models::sac::per_scene_table(result.outcomes, success_distance);
  if (!tested.empty())
    models::record_test_evaluation(tested, command_line(), source_commit(),
                                   models::evaluation_record(out, result.outcomes.size()), again);
  if (as_json) {
    std::cout << out.dump() << "\n";
    return;
  }
  std::cout << "agent " << out["agent"].get<std::string>()
            << (waypoints > 0 ? " (it reads the shortest path's next waypoints: a privileged input)" : "") << "\n";
  print_table(out);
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
  auto stop_confidence = std::make_shared<float>(0.f);
  auto segmenter_ckpt = std::make_shared<std::string>();
  auto goal_masks = std::make_shared<std::string>("predicted");
  auto load = std::make_shared<sim::LoadOptions>();
  struct LstdeArgs {
    std::string navigate = "a", intervention = "zero", counterfactual, detections = "ground_truth", stde_form = "paper";
    bool stde = false;
    double epsilon = models::lstde::kDefaultEpsilon;
    double max_weight = -1;  // < 0: the form's own cap
  };
  auto lstde = std::make_shared<LstdeArgs>();
  auto stop_distance = std::make_shared<float>(-1.f);
  auto cue_min_lift = std::make_shared<double>(-1.0);
  auto prior_scenes = std::make_shared<std::string>();
  auto again = std::make_shared<std::string>();
  task->add_options(*cmd);
  cmd->add_option("--agent", *agent_name, "spf | spf-view | explorer | frontier-explorer | layout-explorer | layout-frontier-explorer | random | goalreacher | segdt | lstde | sac")->capture_default_str();
  cmd->add_option("--stop-distance", *stop_distance,
                  "explorer, layout-explorer: walk on inside the success region and stop this close to the goal "
                  "(metres; default: as soon as stopping succeeds)");
  cmd->add_option("--cue-min-lift", *cue_min_lift,
                  "layout-explorer: a category is a cue for the goal when views of the goal show it this many times "
                  "as often as views overall (default: the checkpoint's, else 2)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--prior-scenes", *prior_scenes,
                  "layout-explorer without --ckpt: the scene set its layout prior is counted over (default: the L-sTDE "
                  "config's, train:50; train-house:N for houses)");
  cmd->add_option("--ckpt", *ckpt, "checkpoint of a learned agent (goalreacher, segdt, lstde, sac); layout-explorer: the L-sTDE checkpoint "
                  "whose layout prior gives the cues (default: counted over the training scenes)");
  cmd->add_option("--navigate", lstde->navigate,
                  "lstde: act with a (the fact logits), abar (the counterfactual), stde (a - ReLU(D - eps) abar) or "
                  "a-nolayout (the fact model with w's goal row uniform: the layout removed)")
      ->capture_default_str();
  cmd->add_flag("--stde", lstde->stde, "lstde: the same as --navigate stde");
  cmd->add_option("--epsilon", lstde->epsilon, "lstde: sTDE's layout-gap threshold")->capture_default_str();
  cmd->add_option("--stde-form", lstde->stde_form,
                  "lstde: paper (a - s abar, Alg. 3) | released (a + s (a - abar), the authors' released code) | "
                  "layout (a - s (a - a_nolayout)); s = min(ReLU(D - eps), max weight)")
      ->capture_default_str();
  cmd->add_option("--stde-max-weight", lstde->max_weight,
                  "lstde: cap on sTDE's weight s (default: none for paper, 0.8 for released, 1 for layout)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--do", lstde->intervention, "lstde: abar's intervention on S and G: zero | random")
      ->capture_default_str();
  cmd->add_option("--detections", lstde->detections,
                  "lstde: ground_truth (instance ids) | predicted (the --segmenter's masks on RGB, no ground truth)")
      ->capture_default_str();
  cmd->add_option("--counterfactual", lstde->counterfactual,
                  "lstde, setting II: a separately trained counterfactual model (default: abar from --ckpt)");
  cmd->add_option("--goal-masks", *goal_masks,
                  "segdt: predicted (its own) | ground_truth (with --segmenter: the single-frame segmenter's)")
      ->capture_default_str();
  cmd->add_option("--device", *device, "device of a learned agent: cpu | cuda[:N]")->capture_default_str();
  cmd->add_flag("--sample", *sample, "learned agents sample their actions instead of taking the most likely");
  cmd->add_option("--stop-confidence", *stop_confidence,
                  "goalreacher, segdt: stop only when stop's probability is at least this; a stop below it becomes "
                  "the most likely other action (default 0: the most likely action, stop included)");
  cmd->add_option("--segmenter", *segmenter_ckpt,
                  "segmenter checkpoint: the agent sees its predicted goal masks instead of the ground truth");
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
    SEGNAV_CHECK(*stop_distance < 0 || *agent_name == "explorer" || *agent_name == "layout-explorer",
                 "--stop-distance is an option of --agent explorer and layout-explorer");
    const bool layout_guided = *agent_name == "layout-explorer" || *agent_name == "layout-frontier-explorer";
    SEGNAV_CHECK(*cue_min_lift < 0 || layout_guided, "--cue-min-lift is an option of --agent layout-explorer and layout-frontier-explorer");
    SEGNAV_CHECK(prior_scenes->empty() || (layout_guided && ckpt->empty()),
                 "--prior-scenes is an option of --agent layout-explorer without --ckpt (a checkpoint carries its own prior)");
    if (!prior_scenes->empty()) sim::env::scene_set(*prior_scenes);  // throws naming the set
    models::policy::check_stop_confidence(*stop_confidence, "--stop-confidence");
    SEGNAV_CHECK(*stop_confidence == 0.f || *agent_name == "goalreacher" || *agent_name == "segdt",
                 "--stop-confidence is an option of --agent goalreacher and segdt");
    SEGNAV_CHECK(*cue_min_lift < 0 || *cue_min_lift > 1,
                 "--cue-min-lift must be above 1 (a lift of 1 is no tie at all), not " + std::to_string(*cue_min_lift));
    const auto dataset = sim::task::read_episodes(*episodes_file);
    // The test ledger (models/core/test_ledger.h): a learned agent's checkpoints on test scenes.
    std::vector<std::string> tested;
    const bool on_test = models::touches_test_split(dataset.episodes);
    if (on_test && (*agent_name == "goalreacher" || *agent_name == "segdt" || *agent_name == "lstde" || *agent_name == "sac"))
      tested = {*ckpt, lstde->counterfactual};
    models::check_test_evaluation(tested, *again);
    if (*agent_name == "sac") {
      eval_sac(*ckpt, dataset, *episodes_file, *envs, *threads, *device, *sample, *json, tested, *again);
      return;
    }
    sim::env::EvaluationConfig config;
    config.task = task->load_for(dataset, *episodes_file);
    config.scenes = {*scene_dir, scene_load_of(dataset, *load)};
    config.envs = *envs;
    config.threads = *threads;
    std::unique_ptr<sim::env::Agent> agent;
    models::segdt::SegDTAgent* segdt = nullptr;
    models::lstde::LstdeAgent* lstde_agent = nullptr;
    if (*agent_name == "goalreacher") {
      SEGNAV_CHECK(!ckpt->empty(), "--agent goalreacher needs --ckpt CHECKPOINT");
      task->apply_checkpoint_camera(config.task, models::rl::checkpoint_task(*ckpt), *ckpt);
      models::configure_torch(*threads);
      agent = models::rl::load_goalreacher_agent(*ckpt, *device, *sample, *stop_confidence);
    } else if (*agent_name == "segdt") {
      SEGNAV_CHECK(!ckpt->empty(), "--agent segdt needs --ckpt CHECKPOINT");
      models::configure_torch(*threads);
      config.task.rgb = true;  // SegDT reads RGB
      auto made = std::make_unique<models::segdt::SegDTAgent>(*ckpt, *device, *goal_masks, *sample, 1, *stop_confidence);
      segdt = made.get();
      agent = std::move(made);
    } else if (*agent_name == "lstde") {
      SEGNAV_CHECK(!ckpt->empty(), "--agent lstde needs --ckpt CHECKPOINT");
      models::lstde::LstdeAgentOptions o;
      o.navigate = models::lstde::navigate_from_name(lstde->stde ? "stde" : lstde->navigate);
      o.intervention = models::lstde::intervention_from_name(lstde->intervention);
      o.epsilon = lstde->epsilon;
      o.stde_form = models::lstde::stde_form_from_name(lstde->stde_form);
      if (lstde->max_weight >= 0) o.max_weight = lstde->max_weight;
      o.counterfactual_checkpoint = lstde->counterfactual;
      o.device = *device;
      o.sample = *sample;
      SEGNAV_CHECK(lstde->detections == "ground_truth" || lstde->detections == "predicted",
                   "--detections: ground_truth or predicted, not '" + lstde->detections + "'");
      SEGNAV_CHECK(segmenter_ckpt->empty() || lstde->detections == "predicted",
                   "--agent lstde reads the segmenter's masks only with --detections predicted");
      if (lstde->detections == "predicted") {
        SEGNAV_CHECK(!segmenter_ckpt->empty(), "--detections predicted needs --segmenter CHECKPOINT");
        o.segmenter = *segmenter_ckpt;
        config.task.rgb = true;  // the segmenter reads RGB
      }
      task->apply_checkpoint_camera(config.task, models::rl::checkpoint_task(*ckpt), *ckpt);
      models::configure_torch(*threads);
      auto made = models::lstde::load_lstde_agent(*ckpt, o);
      lstde_agent = made.get();
      agent = std::move(made);
    } else if (*agent_name == "explorer") {
      agent = std::make_unique<sim::env::ShortestPathAgent>(true, *stop_distance);
    } else if (layout_guided) {
      // The layout-guided oracles with an L-sTDE checkpoint's prior and cue threshold, or with the
      // default config's (its prior counted over --prior-scenes or the training scenes first).
      models::lstde::LstdeConfig taught;
      if (!ckpt->empty())
        taught = models::lstde::LstdeConfig::from_json(models::rl::checkpoint_config(*ckpt, "lstde", {}, false));
      taught.train.teacher = "layout_explorer";
      if (!ckpt->empty()) task->apply_checkpoint_camera(config.task, models::rl::checkpoint_task(*ckpt), *ckpt);
      if (*stop_distance >= 0) taught.train.teacher_stop_distance = *stop_distance;
      if (*cue_min_lift > 0) taught.teacher_cue_min_lift = *cue_min_lift;
      if (!prior_scenes->empty()) taught.prior_scenes = *prior_scenes;
      taught.validate();
      if (*agent_name == "layout-explorer")
        agent = models::lstde::make_teacher_agent(taught, *threads);
      else
        agent = std::make_unique<sim::env::FrontierExplorerAgent>(models::lstde::layout_cues(taught, *threads));
    } else {
      agent = sim::env::make_baseline_agent(*agent_name, 1);
    }
    models::seg::PredictedMaskAgent* predicted = nullptr;
    if (!segmenter_ckpt->empty() && !lstde_agent) {
      models::configure_torch(*threads);
      config.task.rgb = true;  // the segmenter reads RGB
      auto wrapped = std::make_unique<models::seg::PredictedMaskAgent>(
          std::move(agent), models::seg::Segmenter::load(*segmenter_ckpt, *device));
      predicted = wrapped.get();
      agent = std::move(wrapped);
    }
    std::size_t finished = 0;
    sim::env::EvaluationHooks hooks;
    hooks.on_episode = [&](const auto&) {
      if (++finished % 10 == 0 || finished == dataset.episodes.size())
        std::cerr << "\repisodes " << finished << "/" << dataset.episodes.size() << std::flush;
    };
    const auto result = sim::env::evaluate(config, dataset.episodes, *agent, hooks);
    std::cerr << "\n";
    for (const auto& o : result.outcomes)
      if (o.unreachable)
        std::cerr << "warning: " << *episodes_file << ": episode " << o.episode_id << " (scene " << o.scene_id
                  << "): the goal cannot be reached from the start; counted as a failure (unreachable)\n";
    auto out = result.to_json(config.task.success_distance);
    out["agent"] = *agent_name;
    if (!ckpt->empty()) out["checkpoint"] = *ckpt;
    if (*stop_confidence > 0.f) out["stop_confidence"] = *stop_confidence;
    out["goal_masks"] = predicted ? "predicted" : "ground_truth";
    if (segdt && segdt->goal_masks() == "predicted") {
      out["goal_masks"] = "segdt";
      out["goal_mask_iou"] = segdt->mean_goal_iou();
    }
    if (segdt)
      for (auto& e : out["episodes"]) {
        auto stop = segdt->stop_record(e["scene_id"].get<std::string>(), e["episode_id"].get<std::string>());
        if (!stop.is_null()) e["stop"] = std::move(stop);
      }
    if (predicted) {
      out["segmenter"] = *segmenter_ckpt;
      out["goal_mask_iou"] = predicted->mean_goal_iou();
    }
    if (lstde_agent) {
      const auto& o = lstde_agent->options();
      out["lstde"] = {{"navigate", models::lstde::navigate_name(o.navigate)},
                      {"do", models::lstde::intervention_name(o.intervention)},
                      {"epsilon", o.epsilon},
                      {"stde_form", models::lstde::stde_form_name(o.stde_form)},
                      {"max_weight", o.effective_max_weight()},
                      {"counterfactual", o.counterfactual_checkpoint},
                      {"detections", o.segmenter.empty() ? "ground_truth" : "predicted"},
                      {"mean_layout_gap", lstde_agent->mean_gap()},
                      {"stde_active_fraction", static_cast<double>(lstde_agent->stde_active_steps()) /
                                                   std::max(1LL, lstde_agent->steps())}};
    }
    out["task"] = sim::task::task_kind_name(config.task.kind);
    out["episodes_file"] = *episodes_file;
    if (!tested.empty()) {
      models::record_test_evaluation(tested, command_line(), source_commit(),
                                     models::evaluation_record(out, result.outcomes.size()), *again);
      std::cerr << "recorded in the test ledger of " << *ckpt << " (" << models::test_ledger_file(*ckpt) << ")\n";
    }
    if (*json) std::cout << out.dump() << "\n";
    else {
      print_table(out);
      if (predicted) std::cout << "goal masks predicted by " << *segmenter_ckpt << ": mean goal-mask IoU "
                                << predicted->mean_goal_iou() << "\n";
      if (segdt && segdt->goal_masks() == "predicted")
        std::cout << "goal masks predicted by SegDT: mean goal-mask IoU " << segdt->mean_goal_iou() << "\n";
      if (lstde_agent)
        std::cout << "L-sTDE navigating with " << out["lstde"]["navigate"].get<std::string>() << ": mean layout gap "
                  << lstde_agent->mean_gap() << ", sTDE active on " << out["lstde"]["stde_active_fraction"].get<double>()
                  << " of the steps\n";
    }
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
  cmd->add_option("--agent", *agent_name, "agent whose path is drawn: spf | random")->capture_default_str();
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
    auto agent = sim::env::make_baseline_agent(*agent_name, 1);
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
  add_eval_compare(*app.get_subcommand("eval"));
  add_map(app);
}

}  // namespace segnav::backend::cli
