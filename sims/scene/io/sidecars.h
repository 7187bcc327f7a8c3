// Inputs next to the scene file: the categories sidecar (LoadOptions::categories_file) and the
// HM3D-Semantics object table (NAME.semantic.txt).
#pragma once

#include <cstdint>
#include <string>
#include <unordered_map>
#include <vector>

#include "sims/scene/categories.h"

namespace segnav::sim::scene_io {

// The sidecar: {"node, mesh or material name": "category"}; keys match case-insensitively.
std::unordered_map<std::string, CategoryId> read_sidecar(const std::string& file);

struct SemanticObject {
  long id;
  std::string name;
  std::string region;
};

// HM3D-Semantics table: a header line, then `id,HEXCOLOUR,"category name",region`.
std::unordered_map<std::uint32_t, SemanticObject> read_semantic_table(
    const std::string& file, std::vector<std::uint32_t>& order);

}  // namespace segnav::sim::scene_io
