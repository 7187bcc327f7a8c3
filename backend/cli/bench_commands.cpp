// segnav bench ...: benchmarks that print one JSON object.
#include <CLI/CLI.hpp>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/scene_source.h"
#include "sims/render/render_bench.h"

namespace segnav::backend::cli {

void add_bench_commands(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "benchmarks (JSON out)");
  bench->require_subcommand(1);

  auto* cmd = bench->add_subcommand("render", "renderer frames/s against the raw Embree ray cast");
  auto source = std::make_shared<SceneSource>();
  auto config = std::make_shared<sim::render::RenderBenchConfig>();
  auto json = std::make_shared<bool>(false);
  source->add_options(*cmd, true);
  cmd->add_option("--width", config->camera.width)->capture_default_str();
  cmd->add_option("--height", config->camera.height)->capture_default_str();
  cmd->add_option("--frames", config->frames)->capture_default_str()->check(CLI::Range(1, 10000000));
  cmd->add_option("--threads", config->threads)->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--repeats", config->repeats)->capture_default_str()->check(CLI::Range(1, 100));
  cmd->add_flag("--json", *json, "print JSON only (the default output is JSON too, indented)");
  cmd->callback([=] {
    const sim::Scene scene = source->load();
    auto result = sim::render::run_render_bench(scene, *config);
    result["scene"] = scene.name;
    std::cout << (*json ? result.dump() : result.dump(2)) << "\n";
  });
}

}  // namespace segnav::backend::cli
