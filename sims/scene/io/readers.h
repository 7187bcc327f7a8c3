// The readers load_scene chooses between, each turning an imported assimp scene into a Scene:
// read_generic for segnav's own GLB and any other file, read_hm3d for HM3D-Semantics.
#pragma once

#include <string>
#include <unordered_map>
#include <vector>

#include "sims/scene/scene.h"

struct aiScene;

namespace segnav::sim::scene_io {

// Loading walks the node hierarchy itself instead of pre-transforming vertices, because node names
// are where most tools keep object identity ("chair.001"), and pre-transforming would merge them.
// Three readers share the walk: segnav's own GLB (node names carry category, index, name, room),
// HM3D-Semantics (objects are colours listed in a .semantic.txt) and any other file (categories
// from a sidecar mapping or from node/mesh/material names). See scene_io.h for the naming conventions.

// segnav's own GLB and any other file; textures that cannot be decoded are added to `warnings`.
Scene read_generic(const aiScene& ai, const std::string& path,
                   const std::unordered_map<std::string, CategoryId>& sidecar, std::vector<std::string>& warnings);

// HM3D-Semantics: every object is a colour of the semantic texture (or of the vertices).
Scene read_hm3d(const aiScene& ai, const std::string& path, const std::string& table_file);

}  // namespace segnav::sim::scene_io
