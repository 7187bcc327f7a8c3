// segnav experiment segdt | lstde: a method's paper tables re-run in this world from shipped checkpoints,
// written as Markdown + JSON to a folder and into README.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "backend/cli/commands.h"
#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_experiment.h"
#include "models/sac/sac_experiment.h"
#include "models/segdt/segdt_experiment.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

void write_experiment(const std::string& out, const std::string& name, const std::string& markdown,
                      const nlohmann::json& json, const std::string& readme,
                      const std::function<void(const std::string&, const std::string&)>& into_readme);

void add_segdt(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand("segdt", "SegDT Tables 1-3 from the shipped checkpoints (200 val episodes)");
  auto r = std::make_shared<models::segdt::SegDTExperimentRequest>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto readme = std::make_shared<std::string>("README.md");
  cmd->add_option("--episodes", r->episodes_file, "episode file (default: generate --count episodes on the val scenes)");
  cmd->add_option("--count", r->episodes, "episodes to generate when no file is given")->capture_default_str();
  auto unbalanced = std::make_shared<bool>(false);
  cmd->add_flag("--unbalanced", *unbalanced, "generated episodes follow the scenes' goal categories (default: "
                                                  "equal episodes per goal category, as the paper's splits)");
  cmd->add_option("--segdt", r->segdt, "SegDT checkpoint after both phases (Tables 1 and 2)")->capture_default_str();
  cmd->add_option("--segdt-offline", r->segdt_offline, "SegDT after the offline phase only (a Table 1 row; absent: none)")
      ->capture_default_str();
  cmd->add_option("--segdt-spf", r->segdt_spf, "SegDT checkpoint cloned from the follower (Table 3)")->capture_default_str();
  cmd->add_option("--segdt-rnn-table3", r->segdt_rnn_table3,
                  "SegDT checkpoint cloned from the RNN with the follower clone's schedule (Table 3)")
      ->capture_default_str();
  cmd->add_option("--goalreacher", r->goalreacher, "GoalReacher (RNN) checkpoint")->capture_default_str();
  cmd->add_option("--segmenter", r->segmenter, "single-frame segmenter checkpoint")->capture_default_str();
  cmd->add_option("--out", *out, "folder for segdt.md and segdt.json")->capture_default_str();
  cmd->add_option("--readme", *readme, "README to write the tables into (empty: none)")->capture_default_str();
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->callback([r, out, readme, unbalanced] {
    r->balanced = !*unbalanced;
    models::configure_torch(r->threads);
    const auto result = models::segdt::run_segdt_experiment(*r, [](const std::string& s) { std::cerr << "run: " << s << "\n"; });
    write_experiment(*out, "segdt", result.markdown, result.json, *readme, models::segdt::write_into_readme);
  });
}

// The tables as Markdown and JSON under `out` (NAME.md, NAME.json), and into README's section.
void write_experiment(const std::string& out, const std::string& name, const std::string& markdown,
                      const nlohmann::json& json, const std::string& readme,
                      const std::function<void(const std::string&, const std::string&)>& into_readme) {
  std::filesystem::create_directories(out);
  const auto md_path = std::filesystem::path(out) / (name + ".md"), json_path = std::filesystem::path(out) / (name + ".json");
  std::ofstream(md_path) << markdown;
  std::ofstream(json_path) << json.dump(2) << "\n";
  if (!readme.empty()) into_readme(readme, markdown);
  std::cout << markdown << "\nwrote " << md_path.string() << ", " << json_path.string()
            << (readme.empty() ? "" : " and the tables in " + readme) << "\n";
}

void add_lstde(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand(
      "lstde", "L-sTDE Table 1 (settings I/II/III x do zero/random; a, abar, sTDE) on val and val-atypical, and an "
               "epsilon sweep");
  auto r = std::make_shared<models::lstde::LstdeExperimentRequest>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto readme = std::make_shared<std::string>("README.md");
  cmd->add_option("--setting-i", r->setting_i, "setting I fact models, one per training seed");
  cmd->add_option("--setting-ii", r->setting_ii,
                  "setting II counterfactual models (trained with --setting II), paired with --setting-i's");
  cmd->add_option("--setting-iii", r->setting_iii, "setting III models (S and G randomly masked), one per seed");
  cmd->add_option("--episodes", r->episodes_typical, "typical-layout episodes (default: generate on val)");
  cmd->add_option("--atypical-episodes", r->episodes_atypical, "atypical-layout episodes (default: generate on val-atypical)");
  cmd->add_option("--count", r->episodes, "episodes to generate per split when no file is given")->capture_default_str();
  cmd->add_option("--epsilon", r->epsilon, "sTDE's threshold in Table 1")->capture_default_str();
  cmd->add_option("--epsilons", r->epsilons, "the sweep's thresholds")->capture_default_str();
  cmd->add_option("--out", *out, "folder for lstde.md and lstde.json")->capture_default_str();
  cmd->add_option("--readme", *readme, "README to write the tables into (empty: none)")->capture_default_str();
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->callback([r, out, readme] {
    models::configure_torch(r->threads);
    const auto result = models::lstde::run_lstde_experiment(*r, [](const std::string& s) { std::cerr << "run: " << s << "\n"; });
    write_experiment(*out, "lstde", result.markdown, result.json, *readme, models::lstde::write_lstde_into_readme);
  });
}

}  // namespace

namespace {

void add_embodiment(CLI::App& experiment) {
  auto* cmd = experiment.add_subcommand(
      "embodiment", "the embodiment paper: --part navigation, Table 2 (PointGoal SPL per scene, SAC policy)");
  auto r = std::make_shared<models::sac::EmbodimentNavigationRequest>();
  auto part = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("out/experiments");
  auto readme = std::make_shared<std::string>("README.md");
  cmd->add_option("--part", *part, "navigation (Table 2); the downstream tasks' part is not built yet")->required();
  cmd->add_option("--ckpt", r->checkpoint, "SAC policy (segnav export sac) or learner checkpoint")
      ->capture_default_str();
  cmd->add_option("--scenes", r->scenes, "evaluation scenes")->capture_default_str();
  cmd->add_option("--episodes-per-scene", r->episodes_per_scene, "PointGoal episodes per scene")->capture_default_str();
  cmd->add_option("--seed", r->seed, "episode seed")->capture_default_str();
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->add_option("--out", *out, "folder for embodiment_navigation.md and .json")->capture_default_str();
  cmd->add_option("--readme", *readme, "README to write the table into (empty: none)")->capture_default_str();
  r->checkpoint = "models/checkpoints/sac_pointgoal.pt";
  cmd->callback([r, part, out, readme] {
    SEGNAV_CHECK(*part == "navigation", "experiment embodiment --part: 'navigation' (Table 2), not '" + *part + "'");
    models::configure_torch(r->threads);
    const auto result = models::sac::run_embodiment_navigation(*r);
    write_experiment(*out, "embodiment_navigation", result.markdown, result.json, *readme,
                     models::sac::write_embodiment_into_readme);
  });
}

}  // namespace

void add_experiment_commands(CLI::App& app) {
  auto* experiment = app.add_subcommand("experiment", "re-run a method's paper tables in this world");
  experiment->require_subcommand(1);
  add_segdt(*experiment);
  add_lstde(*experiment);
  add_embodiment(*experiment);
}

}  // namespace segnav::backend::cli
