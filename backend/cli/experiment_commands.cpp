// segnav experiment segdt | lstde | embodiment: a method's paper tables re-run in this world from
// shipped checkpoints; segnav experiment world: the premises those methods rest on, in houses and
// apartments. Written as Markdown + JSON to a folder and into a results page (docs/results/).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/provenance.h"
#include "models/core/result_tables.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_experiment.h"
#include "models/lstde/lstde_experiment.h"
#include "models/sac/sac_experiment.h"
#include "models/segdt/segdt_experiment.h"
#include "models/world/world_experiment.h"
#include "sims/core/check.h"
#include "sims/task/episode.h"

namespace segnav::backend::cli {
namespace {

void write_experiment(const std::string& out, const std::string& name, const std::string& markdown,
                      const nlohmann::json& json, const std::string& readme,
                      const std::function<void(const std::string&, const std::string&)>& into_readme);

// An experiment's checkpoints on test scenes go through their test ledgers
// (models/core/test_ledger.h): refused before any episode runs when evaluated on test before
// (unless --again gives a reason), recorded once the results are in.
class TestLedgerGuard {
 public:
  TestLedgerGuard(bool on_test, std::vector<std::string> checkpoints, std::string again)
      : checkpoints_(on_test ? std::move(checkpoints) : std::vector<std::string>{}), again_(std::move(again)) {
    models::check_test_evaluation(checkpoints_, again_);
  }
  void record(const nlohmann::json& result) const {
    if (checkpoints_.empty()) return;
    models::record_test_evaluation(checkpoints_, command_line(), source_commit(), result, again_);
    std::cerr << "recorded in the test ledger of " << checkpoints_.size() << " checkpoint(s)\n";
  }

 private:
  std::vector<std::string> checkpoints_;
  std::string again_;
};

void add_segdt(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand("segdt", "SegDT Tables 1-3 from the shipped checkpoints (200 val episodes)");
  auto r = std::make_shared<models::segdt::SegDTExperimentRequest>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto readme = std::make_shared<std::string>("docs/results/segdt.md");
  cmd->add_option("--episodes", r->episodes_file, "episode file (default: generate --count episodes on the val scenes)");
  cmd->add_option("--count", r->episodes, "episodes to generate when no file is given")->capture_default_str();
  auto unbalanced = std::make_shared<bool>(false);
  cmd->add_flag("--unbalanced", *unbalanced, "generated episodes follow the scenes' goal categories (default: "
                                                  "equal episodes per goal category, as the paper's splits)");
  cmd->add_option("--segdt", r->segdt, "the SegDT checkpoint of Tables 1 and 2")->capture_default_str();
  cmd->add_option("--segdt-offline", r->segdt_offline,
                  "SegDT at the online phase's start, the offline phase only (a Table 1 row; absent: no online rows)")
      ->capture_default_str();
  cmd->add_option("--segdt-online", r->segdt_online,
                  "SegDT at the online phase's end (a Table 1 row; absent: no online rows)")
      ->capture_default_str();
  cmd->add_option("--segdt-spf", r->segdt_spf, "SegDT checkpoint cloned from the follower (Table 3)")->capture_default_str();
  cmd->add_option("--segdt-rnn-table3", r->segdt_rnn_table3,
                  "SegDT checkpoint cloned from the RNN with the follower clone's schedule (Table 3)")
      ->capture_default_str();
  cmd->add_option("--goalreacher", r->goalreacher, "GoalReacher (RNN) checkpoint")->capture_default_str();
  cmd->add_option("--segmenter", r->segmenter, "single-frame segmenter checkpoint")->capture_default_str();
  cmd->add_option("--stop-confidence", r->stop_confidence,
                  "the RNN and SegDT stop only when stop's probability is at least this (default 0: the most likely "
                  "action); the tables go to segdt_stop_confidence.md/.json and their own section of the results page");
  cmd->add_option("--out", *out, "folder for segdt.md and segdt.json")->capture_default_str();
  cmd->add_option("--readme", *readme, "results page to write the tables into (empty: none)")->capture_default_str();
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "cpu | cuda[:N]")->capture_default_str();
  auto again = std::make_shared<std::string>();
  cmd->add_option("--again", *again, "an episode file on test scenes: evaluate the checkpoints on test again, for this "
                                     "reason (recorded in their test ledgers)");
  cmd->callback([r, out, readme, unbalanced, again] {
    r->balanced = !*unbalanced;
    models::configure_torch(r->threads);
    const bool on_test = !r->episodes_file.empty() && models::touches_test_split(sim::task::read_episodes(r->episodes_file).episodes);
    std::vector<std::string> evaluated;
    for (const auto* file : {&r->segdt, &r->segdt_offline, &r->segdt_online, &r->segdt_spf, &r->segdt_rnn_table3, &r->goalreacher})
      if (std::filesystem::is_regular_file(*file)) evaluated.push_back(*file);
    const TestLedgerGuard ledger(on_test, evaluated, *again);
    const auto result = models::segdt::run_segdt_experiment(*r, [](const std::string& s) { std::cerr << "run: " << s << "\n"; });
    ledger.record({{"episodes", result.json["episodes"]}, {"tables", result.json["tables"]}});
    const bool stop_rule = r->stop_confidence > 0.f;
    write_experiment(*out, stop_rule ? "segdt_stop_confidence" : "segdt", result.markdown, result.json, *readme,
                     [stop_rule](const std::string& path, const std::string& markdown) {
                       models::segdt::write_into_readme(path, markdown, stop_rule);
                     });
  });
}

// The tables as Markdown and JSON under `out` (NAME.md, NAME.json), and into the results page's section.
void write_experiment(const std::string& out, const std::string& name, const std::string& markdown,
                      const nlohmann::json& json, const std::string& readme,
                      const std::function<void(const std::string&, const std::string&)>& into_readme) {
  std::filesystem::create_directories(out);
  const auto md_path = std::filesystem::path(out) / (name + ".md"), json_path = std::filesystem::path(out) / (name + ".json");
  std::ofstream(md_path) << markdown;
  std::ofstream(json_path) << json.dump(2) << "\n";
  // Paper-ready forms of the same tables: the page's data where the experiment gives it, else the
  // Markdown's tables.
  const auto tables = json.contains("tables") ? models::tables_from_json(json["tables"]) : models::tables_from_markdown(markdown);
  const std::string caption = "Made by `" + command_line() + "` at commit " + source_commit() +
                              (json.contains("tables") ? "; percent" : "; numbers as in the results page");
  const auto csv_path = std::filesystem::path(out) / (name + ".csv"), tex_path = std::filesystem::path(out) / (name + ".tex");
  std::ofstream(csv_path) << models::tables_csv(tables, caption);
  std::ofstream(tex_path) << models::tables_latex(tables, caption);
  if (!readme.empty()) into_readme(readme, markdown);
  std::cout << markdown << "\nwrote " << md_path.string() << ", " << json_path.string() << ", " << csv_path.string()
            << ", " << tex_path.string()
            << (readme.empty() ? "" : " and the tables in " + readme) << "\n";
}

void add_lstde(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand(
      "lstde", "L-sTDE Table 1 (settings I/II/III x do zero/random; a, abar, sTDE) on val and val-atypical, and an "
               "epsilon sweep");
  auto r = std::make_shared<models::lstde::LstdeExperimentRequest>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto readme = std::make_shared<std::string>("docs/results/lstde.md");
  cmd->add_option("--setting-i", r->setting_i, "setting I fact models, one per training seed");
  cmd->add_option("--setting-ii", r->setting_ii,
                  "setting II counterfactual models (trained with --setting II), paired with --setting-i's");
  cmd->add_option("--setting-iii", r->setting_iii, "setting III models (S and G randomly masked), one per seed");
  cmd->add_option("--episodes", r->episodes_typical, "typical-layout episodes (default: generate on val)");
  cmd->add_option("--atypical-episodes", r->episodes_atypical, "atypical-layout episodes (default: generate on val-atypical)");
  cmd->add_option("--misplaced-episodes", r->episodes_misplaced,
                  "misplaced-goal episodes (default: generate on val-atypical with --goal-placement atypical)");
  cmd->add_option("--count", r->episodes, "episodes to generate per split when no file is given")->capture_default_str();
  cmd->add_option("--world", r->world, "apartments (val, val-atypical, val-select) | houses (val-house, ...)")
      ->capture_default_str();
  cmd->add_option("--splits", r->splits,
                  "the splits to run: select (the world's selection split: the epsilon sweep runs there alone and "
                  "chooses each form's epsilon) | val | val-atypical | misplaced (the misplaced-goal episodes)")
      ->capture_default_str();
  cmd->add_option("--epsilon", r->epsilon, "sTDE's threshold in Table 1")->capture_default_str();
  cmd->add_option("--epsilons", r->epsilons, "the sweep's thresholds")->capture_default_str();
  cmd->add_option("--stde-forms", r->stde_forms,
                  "sTDE forms Table 1 and the sweep run: paper (a - s abar) | released (a + s (a - abar), s capped "
                  "at 0.8) | layout (a - s (a - a_nolayout), s capped at 1; adds a row of a_nolayout)")
      ->capture_default_str();
  cmd->add_flag("--sample", r->sample, "the learned agents sample their actions instead of taking the most likely");
  cmd->add_option("--out", *out, "folder for lstde.md and lstde.json")->capture_default_str();
  cmd->add_option("--readme", *readme, "results page to write the tables into (empty: none)")->capture_default_str();
  cmd->add_option("--max-steps", r->max_steps,
                  "steps before an episode ends (0: the task's 500; fewer: a quick check, not a result)")
      ->capture_default_str();
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->callback([r, out, readme] {
    models::configure_torch(r->threads);
    const auto result = models::lstde::run_lstde_experiment(*r, [](const std::string& s) { std::cerr << "run: " << s << "\n"; });
    const std::string world = r->world;
    write_experiment(*out, world == "houses" ? "lstde_houses" : "lstde", result.markdown, result.json, *readme,
                     [world](const std::string& path, const std::string& markdown) {
                       models::lstde::write_lstde_into_readme(path, markdown, world);
                     });
  });
}

}  // namespace

namespace {

void add_embodiment(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand(
      "embodiment", "the embodiment paper: --part navigation, Table 2 (PointGoal SPL per scene, SAC policy); "
                    "--part downstream, Table 3 (five 3D tasks, SAC-pretrained encoder vs from scratch)");
  auto nav = std::make_shared<models::sac::EmbodimentNavigationRequest>();
  auto down = std::make_shared<models::downstream::DownstreamExperimentRequest>();
  auto part = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto readme = std::make_shared<std::string>("docs/results/embodiment.md");
  auto schedule_file = std::make_shared<std::string>();
  auto steps = std::make_shared<long long>(0);
  auto threads = std::make_shared<int>(2);
  auto device = std::make_shared<std::string>("cpu");
  cmd->add_option("--part", *part, "navigation (Table 2) | downstream (Table 3)")->required();
  // The reference policy for Table 2; Table 3's encoder stays the file its published runs used.
  auto* ckpt = cmd->add_option("--ckpt", nav->checkpoint,
                               "SAC policy (segnav export sac) or learner checkpoint: navigation's policy (default "
                               "models/checkpoints/sac_pointgoal_drq.pt, the reference), downstream's pretrained "
                               "encoder (default models/checkpoints/sac_pointgoal.pt)");
  cmd->add_option("--scenes", nav->scenes, "navigation: evaluation scenes")->capture_default_str();
  auto again = std::make_shared<std::string>();
  cmd->add_option("--again", *again, "navigation on test scenes: evaluate the policy on test again, for this reason "
                                     "(recorded in its test ledger)");
  cmd->add_option("--episodes-per-scene", nav->episodes_per_scene, "navigation: PointGoal episodes per scene")->capture_default_str();
  cmd->add_option("--seed", nav->seed, "navigation: episode seed")->capture_default_str();
  cmd->add_option("--envs", nav->envs, "navigation: environments run side by side")->capture_default_str();
  cmd->add_option("--tasks", down->tasks, "downstream: tasks")->capture_default_str();
  cmd->add_option("--inits", down->inits, "downstream: encoder initialisations (scratch, pretrained)")->capture_default_str();
  cmd->add_option("--seeds", down->seeds, "downstream: seeds per task and initialisation")->capture_default_str();
  cmd->add_option("--config", *schedule_file, "downstream: the training schedule, a downstream config JSON (default: the built-in "
                                              "DownstreamConfig)");
  cmd->add_option("--steps", *steps, "downstream: optimiser steps per run (0: the config's)");
  auto frozen = std::make_shared<bool>(false);
  cmd->add_flag("--freeze-encoder", *frozen, "downstream: train the heads only, over fixed encoders (the results page's "
                                             "section 'experiment embodiment downstream frozen')");
  cmd->add_option("--data", down->data_dir, "downstream: dataset folder (generated when missing)")->capture_default_str();
  cmd->add_option("--runs", down->runs_dir, "downstream: finished runs, kept so an interrupted experiment continues")
      ->capture_default_str();
  cmd->add_option("--pose-pairs", down->data.pose_train, "downstream: training pose pairs")->capture_default_str();
  cmd->add_option("--geometry-frames", down->data.geometry_train, "downstream: training depth/normal frames")->capture_default_str();
  cmd->add_option("--motion-clips", down->data.motion_train, "downstream: training flow clips")->capture_default_str();
  cmd->add_option("--val-pose-pairs", down->data.pose_val, "downstream: val pose pairs")->capture_default_str();
  cmd->add_option("--val-geometry-frames", down->data.geometry_val, "downstream: val depth/normal frames")->capture_default_str();
  cmd->add_option("--val-motion-clips", down->data.motion_val, "downstream: val flow clips")->capture_default_str();
  auto resolution = std::make_shared<int>(64);
  cmd->add_option("--resolution", *resolution, "downstream: image width and height of the datasets")
      ->capture_default_str()
      ->check(CLI::Range(32, 512));
  cmd->add_option("--threads", *threads, "threads")->capture_default_str();
  cmd->add_option("--device", *device, "cpu | cuda[:N]")->capture_default_str();
  cmd->add_option("--out", *out, "folder for embodiment_<part>.md and .json")->capture_default_str();
  cmd->add_option("--readme", *readme, "results page to write the table into (empty: none)")->capture_default_str();
  cmd->callback([=] {
    SEGNAV_CHECK(*part == "navigation" || *part == "downstream",
                 "experiment embodiment --part: 'navigation' (Table 2) or 'downstream' (Table 3), not '" + *part + "'");
    if (ckpt->count() == 0)
      nav->checkpoint = *part == "navigation" ? "models/checkpoints/sac_pointgoal_drq.pt" : "models/checkpoints/sac_pointgoal.pt";
    models::configure_torch(*threads);
    if (*part == "navigation") {
      nav->threads = *threads;
      nav->device = *device;
      const TestLedgerGuard ledger(models::touches_test_split(nav->scenes), {nav->checkpoint}, *again);
      const auto result = models::sac::run_embodiment_navigation(*nav);
      ledger.record({{"episodes", result.json["episodes"]}, {"success", result.json["success"]}, {"spl", result.json["spl"]}});
      write_experiment(*out, "embodiment_navigation", result.markdown, result.json, *readme,
                       models::sac::write_embodiment_into_readme);
      return;
    }
    if (!schedule_file->empty()) down->schedule = models::downstream::DownstreamConfig::load(*schedule_file);
    if (*steps > 0) down->schedule.steps = *steps;
    if (*frozen) down->schedule.freeze_encoder = true;
    down->schedule.encoder = nav->checkpoint;
    down->data.width = down->data.height = *resolution;
    down->threads = *threads;
    down->device = *device;
    const auto result = models::downstream::run_downstream_experiment(*down, [](const std::string& s) { std::cerr << "run: " << s << std::endl; });
    const bool fixed = down->schedule.freeze_encoder;
    write_experiment(*out, fixed ? "embodiment_downstream_frozen" : "embodiment_downstream", result.markdown, result.json,
                     *readme, [fixed](const std::string& path, const std::string& markdown) {
                       models::downstream::write_downstream_into_readme(path, markdown, fixed);
                     });
  });
}

}  // namespace

namespace {

void add_world(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand(
      "world", "the papers' premises in houses (val-house, val-house-atypical) and apartments (val, val-atypical): "
               "the follower, the segmenter's mIoU, the GoalReacher on GT vs predicted masks, the layout oracles");
  auto r = std::make_shared<models::world::WorldExperimentRequest>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto page = std::make_shared<std::string>("docs/results/houses.md");
  auto houses_only = std::make_shared<bool>(false);
  cmd->add_option("--count", r->episodes, "episodes generated per split")->capture_default_str()->check(CLI::Range(1, 100000));
  cmd->add_option("--house-segmenter", r->houses.segmenter, "segmenter trained on house frames")->capture_default_str();
  cmd->add_option("--house-goalreacher", r->houses.goalreacher, "GoalReacher trained in houses")->capture_default_str();
  cmd->add_option("--segmenter", r->apartments.segmenter, "segmenter trained on apartment frames")->capture_default_str();
  cmd->add_option("--goalreacher", r->apartments.goalreacher, "GoalReacher trained in apartments")->capture_default_str();
  cmd->add_option("--house-prior-scenes", r->houses.prior_scenes, "houses the layout prior is counted over")->capture_default_str();
  cmd->add_option("--prior-scenes", r->apartments.prior_scenes, "apartments the layout prior is counted over")->capture_default_str();
  cmd->add_option("--objectgoal-config", r->objectgoal_config, "ObjectGoal task config, both worlds")->capture_default_str();
  cmd->add_option("--objectnav-config", r->objectnav_config, "ObjectNav task config, both worlds")->capture_default_str();
  cmd->add_flag("--houses-only", *houses_only, "leave out the apartments' contrast column");
  cmd->add_option("--out", *out, "folder for world.md and world.json")->capture_default_str();
  cmd->add_option("--page", *page, "results page to write the table into (empty: none)")->capture_default_str();
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->callback([r, out, page, houses_only] {
    r->with_apartments = !*houses_only;
    models::configure_torch(r->threads);
    const auto result = models::world::run_world_experiment(*r, [](const std::string& s) { std::cerr << "run: " << s << std::endl; });
    write_experiment(*out, "world", result.markdown, result.json, *page, models::world::write_world_into_page);
  });
}

}  // namespace

void add_experiment_commands(CLI::App& app) {
  auto* experiment = app.add_subcommand("experiment", "re-run a method's paper tables in this world, or measure the premises they rest on");
  experiment->require_subcommand(1);
  add_segdt(*experiment);
  add_lstde(*experiment);
  add_embodiment(*experiment);
  add_world(*experiment);
}

}  // namespace segnav::backend::cli
