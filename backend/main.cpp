// The one segnav executable: every capability is a subcommand (segnav --help lists them).
#include <CLI/CLI.hpp>

#include "backend/cli/commands.h"
#include "backend/cli/run_cli.h"

int main(int argc, char** argv) {
  CLI::App app{"segnav: simulate indoor scenes, train and evaluate object-navigation agents"};
  app.require_subcommand(1);
  segnav::backend::cli::add_scene_commands(app);
  segnav::backend::cli::add_render_commands(app);
  segnav::backend::cli::add_nav_commands(app);
  segnav::backend::cli::add_dataset_commands(app);
  segnav::backend::cli::add_bench_commands(app);
  segnav::backend::cli::add_telemetry_commands(app);
  segnav::backend::cli::add_serve_commands(app);
  segnav::backend::cli::add_train_commands(app);
  segnav::backend::cli::add_segmenter_commands(app);
  segnav::backend::cli::add_segdt_commands(app);
  segnav::backend::cli::add_experiment_commands(app);
  return segnav::backend::cli::run_cli(app, argc, argv);
}
