// segnav bench ...: benchmarks that print one JSON object.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/scene_source.h"
#include "backend/cli/task_options.h"
#include "sims/env/evaluation.h"
#include "sims/nav/geodesic.h"
#include "sims/nav/path_finder.h"
#include "sims/env/scene_library.h"
#include "sims/render/render_bench.h"

namespace segnav::backend::cli {

void print_bench(nlohmann::json result, bool one_line) {
  result["machine"] = sim::render::machine_info();
  std::cout << (one_line ? result.dump() : result.dump(2)) << "\n";
}

void add_bench_commands(CLI::App& app) {
  auto* bench = app.add_subcommand("bench", "benchmarks (JSON out)");
  bench->require_subcommand(1);

  auto* cmd = bench->add_subcommand("render", "renderer frames/s against the raw Embree ray cast");
  auto source = std::make_shared<SceneSource>();
  auto config = std::make_shared<sim::render::RenderBenchConfig>();
  auto json = std::make_shared<bool>(false);
  auto textured = std::make_shared<bool>(false), flat = std::make_shared<bool>(false), unlit = std::make_shared<bool>(false);
  source->add_options(*cmd, true);
  cmd->add_flag("--textured", *textured,
                "texture every triangle of the scene (a 256x256 image, bilinear) to measure the texture cost");
  cmd->add_flag("--flat", *flat, "drop the scene's textures (its colours stay) to measure them against the same scene");
  cmd->add_flag("--no-lights", *unlit, "drop the scene's lights: the fixed directional light, no shadows");
  cmd->add_flag("--stages", config->stages,
                "also time each output set alone (depth, + semantic, + instance, + RGB, RGB alone): where the full "
                "frame's time goes beyond the raw ray cast");
  cmd->add_option("--width", config->camera.width)->capture_default_str();
  cmd->add_option("--height", config->camera.height)->capture_default_str();
  cmd->add_option("--frames", config->frames)->capture_default_str()->check(CLI::Range(1, 10000000));
  cmd->add_option("--threads", config->threads)->capture_default_str()->check(CLI::Range(1, 256));
  cmd->add_option("--repeats", config->repeats)->capture_default_str()->check(CLI::Range(1, 100));
  cmd->add_flag("--json", *json, "print JSON only (the default output is JSON too, indented)");
  cmd->callback([=] {
    sim::Scene loaded = source->load();
    if (*flat) {
      loaded.textures.clear();
      loaded.uvs.clear();
      loaded.triangle_texture.clear();
    }
    if (*unlit) loaded.lights.clear();
    const sim::Scene scene = *textured ? sim::render::with_bench_texture(std::move(loaded)) : std::move(loaded);
    auto result = sim::render::run_render_bench(scene, *config);
    result["scene"] = scene.name;
    result["textured_triangles"] = std::count_if(scene.triangle_texture.begin(), scene.triangle_texture.end(),
                                                 [](auto t) { return t >= 0; });
    result["lights"] = scene.lights.size();
    result["textures"] = scene.textures.size();
    print_bench(result, *json);
  });

  add_bench_stream_command(*bench);
  add_bench_charts_command(*bench);
  add_bench_events_command(*bench);
  add_bench_all_command(*bench);

  auto* env = bench->add_subcommand("env", "vectorised environment steps/s and cached geodesic queries/s");
  auto task = std::make_shared<TaskOptions>();
  auto env_counts = std::make_shared<std::vector<int>>(std::vector<int>{1, 8, 16});
  auto steps = std::make_shared<int>(20000);
  auto threads = std::make_shared<int>(2);
  auto env_json = std::make_shared<bool>(false);
  auto agents = std::make_shared<std::vector<std::string>>(std::vector<std::string>{"random", "follower"});
  auto scenes = std::make_shared<std::string>("train");
  task->add_options(*env);
  env->add_option("--scenes", *scenes, "the scene set the environments run on: train (apartments) or train-house")
      ->capture_default_str();
  env->add_option("--envs", *env_counts, "environment counts to measure")->capture_default_str();
  env->add_option("--agents", *agents,
                  "random (long episodes, rare resets) and/or follower (episodes of the task's real length)")
      ->capture_default_str()
      ->check(CLI::IsMember({"random", "follower"}));
  env->add_option("--steps", *steps, "environment steps per measurement")->capture_default_str();
  env->add_option("--threads", *threads, "threads")->capture_default_str();
  env->add_flag("--json", *env_json, "print JSON on one line");
  env->callback([=] {
    const auto config = task->load();
    nlohmann::json runs = nlohmann::json::array();
    for (const auto& agent : *agents)
      for (int n : *env_counts) runs.push_back(sim::env::bench_env(config, n, *steps, *threads, agent, *scenes));
    const sim::nav::PathFinder finder(sim::env::load_scene_by_id("apt_0"), config.agent);
    const auto& grid = finder.grid();
    const nlohmann::json result = {
        {"task", sim::task::task_kind_name(config.kind)},
        {"scenes", *scenes},
        {"runs", runs},
        {"geodesic_queries_per_s", sim::nav::bench_geodesic_queries(grid)},  // one cached goal
        {"geodesic_queries_per_s_16_goals", sim::nav::bench_geodesic_queries(grid, 10'000'000, 1, 16)},
        {"geodesic_queries_per_s_new_goal", sim::nav::bench_geodesic_queries(grid, 200, 1, 1'000'000)}};
    print_bench(result, *env_json);
  });
}

}  // namespace segnav::backend::cli
