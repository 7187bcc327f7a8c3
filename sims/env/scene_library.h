// Scene sets and scene ids. Generated apartments are named "apt_<seed>"; the train and val sets
// are disjoint seed ranges, so a val scene never appears in training. A scene id may also be a
// scene file (absolute, or relative to a scene folder).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sims/scene/scene.h"

namespace segnav::sim::env {

struct SceneSet {
  std::string name;
  std::uint64_t first_seed = 0;
  int count = 0;
};

// "train": seeds 0..199; "val": seeds 100000..100019; "test": seeds 200000..200019;
// "train:N" / "val:N" / "test:N" take the first N of a set. Throws segnav::Error otherwise.
SceneSet scene_set(const std::string& name);
std::vector<std::string> scene_ids(const SceneSet& set);

// Loads a scene file (path or relative to scene_dir) or generates "apt_<seed>" (also accepted
// with folders and a .glb suffix when no such file exists).
Scene load_scene_by_id(const std::string& scene_id, const std::string& scene_dir = "");

}  // namespace segnav::sim::env
