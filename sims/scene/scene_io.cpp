#include "sims/scene/scene_io.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cstdio>
#include <filesystem>

#include "sims/core/check.h"
#include "sims/scene/io/naming.h"
#include "sims/scene/io/readers.h"
#include "sims/scene/io/sidecars.h"
#include "sims/scene/scene_orientation.h"

namespace segnav::sim {

namespace fs = std::filesystem;

Scene load_scene(const std::string& path, const LoadOptions& options, LoadReport* report) {
  std::error_code ec;
  SEGNAV_CHECK(fs::is_regular_file(path, ec),
               path +
                   ": no such file; check the path (relative paths start at the working "
                   "directory " +
                   fs::current_path(ec).string() + ")");
  // Read the sidecar and the orientation first: a bad config is cheaper to report than a large
  // mesh is to import.
  std::string categories_file = options.categories_file;
  if (categories_file.empty()) {
    const fs::path beside =
        fs::path(path).parent_path() /
        (fs::path(path).filename().string().substr(0, fs::path(path).filename().string().find('.')) +
         ".categories.json");
    if (fs::is_regular_file(beside, ec)) categories_file = beside.string();
  }
  const auto sidecar = scene_io::read_sidecar(categories_file);
  const Orientation orientation = scene_orientation(path, options.up, options.front, options.stage_config);

  Assimp::Importer importer;
  // JoinIdenticalVertices works within a mesh, so instances (one per node and mesh) stay apart.
  const aiScene* ai =
      importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices);
  SEGNAV_CHECK(ai != nullptr && ai->mRootNode != nullptr,
               path + ": cannot read the scene (assimp: " + importer.GetErrorString() +
                   "); check that the file is complete and in a format assimp reads "
                   "(OBJ, PLY, glTF/GLB, FBX, ...)");

  Scene scene;
  const std::string lower_path = scene_io::lower(path);
  const std::string table_file =
      scene_io::ends_with(lower_path, ".semantic.glb") ? path.substr(0, path.size() - 4) + ".txt" : "";
  std::vector<std::string> warnings;
  if (!table_file.empty() && fs::is_regular_file(table_file, ec)) {
    scene = scene_io::read_hm3d(*ai, path, table_file);
  } else {
    scene = scene_io::read_generic(*ai, path, sidecar, warnings);
  }
  scene.validate(path);
  apply_orientation(scene, orientation);
  for (const auto& w : warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
  if (report) {
    report->orientation = orientation.describe();
    report->categories_file = categories_file;
    report->textured_triangles = static_cast<int>(
        std::count_if(scene.triangle_texture.begin(), scene.triangle_texture.end(), [](auto t) { return t >= 0; }));
    report->warnings = std::move(warnings);
  }
  return scene;
}

}  // namespace segnav::sim
