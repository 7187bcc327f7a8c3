// The one segnav executable: every capability is a subcommand (segnav --help lists them).
#include <malloc.h>

#include <CLI/CLI.hpp>

#include "backend/cli/commands.h"
#include "backend/cli/provenance.h"
#include "backend/cli/run_cli.h"

// Tensors of a few MB are allocated and freed thousands of times a second in training. glibc's
// defaults hand such blocks back to the kernel (mmap, or trimming the heap top) and take them
// again, page fault by page fault: a sixth of a PPO update went to the kernel. Keep them.
void keep_freed_memory() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's largest: blocks under 32 MB come from the heap
  mallopt(M_TRIM_THRESHOLD, 1 << 30);   // and the heap top is returned only beyond 1 GB free
  mallopt(M_TOP_PAD, 64 << 20);         // grown 64 MB at a time
}

int main(int argc, char** argv) {
  keep_freed_memory();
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
  segnav::backend::cli::add_export_lstde(app);
  segnav::backend::cli::add_segdt_commands(app);
  segnav::backend::cli::add_experiment_commands(app);
  segnav::backend::cli::add_sac_commands(app);
  segnav::backend::cli::add_downstream_commands(app);
  segnav::backend::cli::add_media_commands(app);
  segnav::backend::cli::set_command_line(argc, argv);  // for the captions of exported tables
  return segnav::backend::cli::run_cli(app, argc, argv);
}
