// Registration of the command-line subcommands, one function per group. Each command runs inside
// its CLI11 callback; user errors surface as segnav::Error and main() prints them.
#pragma once

#include <nlohmann/json.hpp>

namespace CLI {
class App;
}

namespace segnav::backend::cli {

void add_scene_commands(CLI::App& app);   // scene generate | info | stats
void add_render_commands(CLI::App& app);  // render
void add_nav_commands(CLI::App& app);     // episodes generate | eval | agents | map
void add_bench_commands(CLI::App& app);   // bench render | env
void add_telemetry_commands(CLI::App& app);  // telemetry echo | list, bench dds
void add_serve_commands(CLI::App& app);   // serve | worker
void add_train_commands(CLI::App& app);   // train goalreacher | lstde, bench train (after add_bench_commands)
void add_export_lstde(CLI::App& app);  // after add_segmenter_commands, which makes "export"
void add_segmenter_commands(CLI::App& app);  // train | eval | bench | export segmenter (after train, nav, bench)
void add_bench_stream_command(CLI::App& bench);  // bench stream (called by add_bench_commands)
void add_bench_charts_command(CLI::App& bench);  // bench charts (called by add_bench_commands)
void add_bench_all_command(CLI::App& bench);     // bench all (called by add_bench_commands)
void add_bench_events_command(CLI::App& bench);  // bench events (called by add_bench_commands)
void add_dataset_commands(CLI::App& app);  // dataset segmentation
void add_segdt_commands(CLI::App& app);    // dataset trajectories, train | export | bench segdt (after segmenter)
void add_experiment_commands(CLI::App& app);  // experiment NAME, one per registered experiment
void add_downstream_commands(CLI::App& app);  // train downstream (after train)
void add_sac_commands(CLI::App& app);  // train | export | bench sac (after train, export, bench)
void add_media_commands(CLI::App& app);  // replay (episode videos), plot (chart images)

// Prints a benchmark's result with the machine it ran on ("machine": CPU, vector extensions,
// Embree's packet path), on one line or indented.
void print_bench(nlohmann::json result, bool one_line);

}  // namespace segnav::backend::cli
