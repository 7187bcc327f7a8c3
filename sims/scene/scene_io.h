// Scene files in and out, through assimp.
//
// In: OBJ, PLY, glTF/GLB, FBX, ... (anything assimp reads). Categories come, in order, from a
// sidecar JSON mapping (LoadOptions::categories_file: {"node, mesh or material name": "category"}),
// from node, mesh and material names matched against the category table (categories.h), or, for
// HM3D-Semantics files (NAME.semantic.glb next to NAME.semantic.txt), from the per-object colours
// listed in the .semantic.txt table.
//   - The sidecar is matched (case-insensitively) on node, mesh and material names and on the file
//     stem ("scan_42" for scan_42.ply), so single-object files without names can be mapped.
//   - Without a sidecar match, names go through category_from_name: node, mesh, material, then the
//     enclosing nodes (a part "legs" under "chair_2" is a chair). Unmatched objects are unlabeled.
//   - HM3D: one instance per listed colour that has triangles, named "region_<r>/<name>_<id>", in
//     table order, plus one "unlabeled" instance for unlisted colours. Colours are vertex colours
//     or the base colour texture sampled at each triangle's UV centroid (embedded or external).
//   - Loaded vertices keep their colour (vertex colour, else material colour, else grey) and
//     Material::color is white, except for GLBs written by export_glb, whose materials come back.
// Orientation: the file is rotated to segnav's Y-up frame as scene_orientation.h says (--up,
// a Habitat stage config, a scene-dataset config's stage defaults).
// Textures: base-colour textures (glTF embedded or external PNG/JPEG, OBJ/MTL map_Kd; anything
// OpenCV decodes) are kept with their texture coordinates and sampled by the renderer. A texture
// that cannot be decoded (KTX2/Basis, a missing file) gets a one-line warning naming it, and its
// triangles keep the material colour.
// Out: GLB, one node per instance named "<category>#<instance index>|<instance name>" under room
// nodes ("room:<kind>:<name>:<minx>,<minz>,<maxx>,<maxz>"), so that it opens in other tools and
// loads back identically: instance order, names, categories, rooms, materials (encoded in the
// material name "segnav:<pattern>:<scale>:<r,g,b>:<r2,g2,b2>"), triangle count per instance,
// bit-exact positions and vertex colours, textures (embedded PNG) with their coordinates, and
// lights (nodes "light:..." and "ambient:..." under the root). Not restored: vertex sharing across triangles beyond what
// assimp rejoins, the interleaving of triangles of different instances (each comes back grouped),
// and the material of an instance without triangles (glTF keeps no material on a meshless node).
#pragma once

#include <string>
#include <vector>

#include "sims/scene/scene.h"

namespace segnav::sim {

struct LoadOptions {
  std::string categories_file;  // sidecar mapping, see above; empty: "<file stem>.categories.json"
                                // beside the scene when there is one
  std::string up, front;        // axis texts (scene_orientation.h); empty: from the configs
  std::string stage_config;     // a Habitat *.stage_config.json; empty: the one beside the scene
};

// What loading decided and noticed, for commands that report it (scene info).
struct LoadReport {
  std::string orientation;            // Orientation::describe()
  std::string categories_file;        // the sidecar used, if any
  int textured_triangles = 0;
  std::vector<std::string> warnings;  // also printed on stderr, one line each
};

// Throws segnav::Error naming the file when it cannot be read, holds no triangles, or no
// category can be found for any object (the message says how to provide one).
Scene load_scene(const std::string& path, const LoadOptions& options = {}, LoadReport* report = nullptr);

// Writes `scene` as binary glTF. Throws segnav::Error when the file cannot be written.
void export_glb(const Scene& scene, const std::string& path);

}  // namespace segnav::sim
