#include "backend/cli/scene_source.h"

#include <CLI/CLI.hpp>

#include "sims/core/check.h"
#include "sims/scene/procgen.h"
#include "sims/scene/scene_io.h"
#include "sims/scene/subdivide.h"

namespace segnav::backend::cli {

void add_scene_load_options(CLI::App& command, sim::LoadOptions& options, bool categories) {
  if (categories)
    command.add_option("--categories", options.categories_file,
                       "JSON mapping node/mesh/material names to mpcat40 categories (default: "
                       "<scene stem>.categories.json beside the scene, when there is one)");
  command.add_option("--up", options.up,
                     "the scene files' up axis: y | z | -z | x ... (default: from a Habitat stage or "
                     "scene-dataset config, else y)");
  command.add_option("--front", options.front, "the scene files' front axis (default: +y for z up, else -z)");
  command.add_option("--stage-config", options.stage_config,
                     "Habitat *.stage_config.json giving up/front (default: <stem>.stage_config.json beside the scene)");
}

void SceneSource::add_options(CLI::App& command, bool seed_default_zero) {
  command.add_option("--scene", file, "scene file (GLB, glTF, OBJ, PLY, HM3D .semantic.glb, ...)");
  add_scene_load_options(command, load_options);
  auto* seed_option = command.add_option("--seed", seed, "generate an apartment or house from this seed");
  command.add_option("--preset", preset, "what --seed generates: apartment (1-6 rooms) or house (6-14 rooms, textured, lit)")
      ->capture_default_str();
  command.add_option("--rooms", rooms, "rooms of the generated scene (apartment 1-6, house 6-14; 0 = from the seed)")
      ->check(CLI::Range(0, 14));
  command.add_option("--subdivide", subdivide,
                     "split every triangle into 4 at its edge midpoints, N times (a scan-scale scene: --preset house "
                     "--subdivide 3 has about 1.6M triangles)")
      ->check(CLI::Range(0, 8));
  seed_option->excludes(command.get_option("--scene"));
  if (seed_default_zero) seed_option->description("generate an apartment or house from this seed (default 0)");
}

sim::Scene SceneSource::load(sim::LoadReport* report) const {
  sim::Scene scene = !file.empty() ? sim::load_scene(file, load_options, report) : sim::generate_preset(preset, seed.value_or(0), rooms);
  return subdivide > 0 ? sim::subdivided(scene, subdivide) : scene;
}

}  // namespace segnav::backend::cli
