#include "backend/cli/scene_source.h"

#include <CLI/CLI.hpp>

#include "sims/core/check.h"
#include "sims/scene/procgen.h"
#include "sims/scene/scene_io.h"

namespace segnav::backend::cli {

void SceneSource::add_options(CLI::App& command, bool seed_default_zero) {
  command.add_option("--scene", file, "scene file (GLB, glTF, OBJ, PLY, HM3D .semantic.glb, ...)");
  command.add_option("--categories", categories_file,
                     "JSON mapping node/mesh/material names to mpcat40 categories");
  auto* seed_option = command.add_option("--seed", seed, "generate an apartment from this seed");
  command.add_option("--rooms", rooms, "rooms of the generated apartment (1-6; 0 = from the seed)")
      ->check(CLI::Range(0, 6));
  seed_option->excludes(command.get_option("--scene"));
  if (seed_default_zero) seed_option->description("generate an apartment from this seed (default 0)");
}

sim::Scene SceneSource::load() const {
  if (!file.empty()) return sim::load_scene(file, {categories_file});
  sim::ApartmentConfig config;
  config.rooms = rooms;
  return sim::generate_apartment(seed.value_or(0), config);
}

}  // namespace segnav::backend::cli
