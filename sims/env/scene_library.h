// Scene sets and scene ids. Generated apartments are named "apt_<seed>"; the train and val sets
// are disjoint seed ranges, so a val scene never appears in training. A scene id may also be a
// scene file: absolute, relative to the working directory, or relative to a scene folder. The
// folder may be a Habitat scene-dataset root: an id like "hm3d/val/00800-X/X.basis.glb" is also
// tried with its leading folders dropped, and a ".basis.glb" with a ".semantic.glb" and
// ".semantic.txt" beside it loads the semantic file (it holds the objects).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "sims/scene/scene.h"
#include "sims/scene/scene_io.h"

namespace segnav::sim::env {

struct SceneSet {
  std::string name;
  std::uint64_t first_seed = 0;
  int count = 0;
  bool atypical = false;  // the same seeds with atypical placement: ids "apt_<seed>_atypical"
  bool house = false;     // houses (procgen.h): ids "house_<seed>[_atypical]"
};

// "train": seeds 0..199; "val": seeds 100000..100019; "test": seeds 200000..200019;
// "val-atypical" / "test-atypical": the same val / test seeds, a kAtypicalFraction of their beds,
// toilets and sofas in rooms of other kinds (L-sTDE's test where experience misleads);
// "train-house", "val-house", "test-house", "val-house-atypical", "test-house-atypical": the
// same seed ranges as houses (HouseConfig), which a seed gives apart from its apartment;
// "val-select" / "val-house-select": seeds 300000..300019, the selection split where choices
// (thresholds, snapshots, ablations) are made, so that val and test only report;
// "<set>:N" takes the first N of a set. Throws segnav::Error otherwise.
SceneSet scene_set(const std::string& name);
// Every named set (the ones above), in that order.
const std::vector<SceneSet>& scene_sets();
std::vector<std::string> scene_ids(const SceneSet& set);
// Whether a scene id is a generated scene of a test set (test, test-atypical, test-house,
// test-house-atypical), with or without folders and a .glb suffix: results on it report only.
bool is_test_scene(const std::string& scene_id);
// Whether a name is a selection split (val-select, val-house-select, also as "<set>:N").
bool is_selection_set(const std::string& name);

// Where scene ids are looked up, and how their files are loaded.
struct SceneSearch {
  std::string scene_dir;  // a folder of scenes or a Habitat scene-dataset root; empty: none
  LoadOptions load;       // categories, up axis, stage config (scene_io.h)
};

// The file a scene id names, or "" for a generated scene id (apt_<seed> or house_<seed>, with
// _atypical, also with folders and a .glb suffix when no such file exists). Throws segnav::Error naming the places looked in.
std::string resolve_scene_file(const std::string& scene_id, const SceneSearch& search = {});

// Loads the file resolve_scene_file finds or generates the apartment.
Scene load_scene_by_id(const std::string& scene_id, const SceneSearch& search = {}, LoadReport* report = nullptr);

// The scene ids of a scene list: a set (train | val | test[:N]), a scene file, a folder (its scene
// files, recursively, sorted; a .basis.glb with a .semantic.glb beside it counts once), or a text
// file with one scene path per line (relative to the list's folder; '#' starts a comment). File
// ids are written relative to `scene_dir` when they lie under it. Throws segnav::Error naming the
// path when it is none of these or holds no scene file.
std::vector<std::string> scene_list(const std::string& spec, const std::string& scene_dir = "");
bool is_scene_set(const std::string& spec);

}  // namespace segnav::sim::env
