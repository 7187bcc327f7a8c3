// The figures of one scene as JSON: what `segnav scene info --json` prints and GET
// /api/scenes/info answers. Plain data in, plain data out; reads the scene only.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "sims/scene/scene.h"
#include "sims/scene/scene_io.h"

namespace segnav::backend::http {

// name, rooms (name, kind, min_xz, max_xz), objects_per_category, triangles, vertices, instances,
// lights (count, windows, ambient), textures, textured_triangles, texture_bytes and bounds.
nlohmann::json scene_summary(const sim::Scene& scene);

// scene_summary plus how the scene was loaded (orientation, categories_file, warnings from
// `report`) and the floor check; a floor warning is prefixed with `source`, the id or file asked for.
nlohmann::json scene_info(const sim::Scene& scene, const sim::LoadReport& report, const std::string& source);

}  // namespace segnav::backend::http
