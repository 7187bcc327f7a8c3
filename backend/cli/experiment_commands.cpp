// segnav experiment segdt: a method's paper tables re-run in this world from shipped checkpoints,
// written as Markdown + JSON to a folder and into README.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "backend/cli/commands.h"
#include "models/core/torch_runtime.h"
#include "models/segdt/segdt_experiment.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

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
    std::filesystem::create_directories(*out);
    const auto md_path = std::filesystem::path(*out) / "segdt.md", json_path = std::filesystem::path(*out) / "segdt.json";
    std::ofstream(md_path) << result.markdown;
    std::ofstream(json_path) << result.json.dump(2) << "\n";
    if (!readme->empty()) models::segdt::write_into_readme(*readme, result.markdown);
    std::cout << result.markdown << "\nwrote " << md_path.string() << ", " << json_path.string()
              << (readme->empty() ? "" : " and the tables in " + *readme) << "\n";
  });
}

}  // namespace

void add_experiment_commands(CLI::App& app) {
  auto* experiment = app.add_subcommand("experiment", "re-run a method's paper tables in this world");
  experiment->require_subcommand(1);
  add_segdt(*experiment);
}

}  // namespace segnav::backend::cli
