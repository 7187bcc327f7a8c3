#include "sims/env/scene_library.h"

#include <filesystem>
#include <algorithm>
#include <fstream>
#include <regex>

#include "sims/core/check.h"
#include "sims/scene/procgen.h"
#include "sims/scene/scene_io.h"

namespace segnav::sim::env {

// Every scene set by name; apartments and houses use the same disjoint seed ranges.
const std::vector<SceneSet>& scene_sets() {
  static const std::vector<SceneSet> sets = {
      {"train", 0, 200},
      {"val", 100000, 20},
      {"test", 200000, 20},
      {"val-atypical", 100000, 20, true},
      {"test-atypical", 200000, 20, true},
      {"train-house", 0, 200, false, true},
      {"val-house", 100000, 20, false, true},
      {"test-house", 200000, 20, false, true},
      {"val-house-atypical", 100000, 20, true, true},
      {"test-house-atypical", 200000, 20, true, true},
      {"val-select", 300000, 20},
      {"val-house-select", 300000, 20, false, true},
  };
  return sets;
}

namespace {

std::string known_set_names() {
  std::string names;
  for (const auto& s : scene_sets()) names += (names.empty() ? "" : ", ") + s.name;
  return names;
}

const SceneSet* find_set(const std::string& name) {
  for (const auto& s : scene_sets())
    if (s.name == name) return &s;
  return nullptr;
}

}  // namespace

SceneSet scene_set(const std::string& spec) {
  const auto colon = spec.find(':');
  const std::string name = spec.substr(0, colon);
  const SceneSet* known = find_set(name);
  if (!known) throw Error("unknown scene set '" + spec + "': use " + known_set_names() + " (optionally :N)");
  SceneSet set = *known;
  if (colon != std::string::npos) {
    int n = 0;
    try {
      n = std::stoi(spec.substr(colon + 1));
    } catch (const std::exception&) {
      throw Error("scene set '" + spec + "': the count after ':' must be a number");
    }
    SEGNAV_CHECK(n >= 1 && n <= 100000, "scene set '" + spec + "': count must be 1..100000");
    set.count = n;
  }
  return set;
}

std::vector<std::string> scene_ids(const SceneSet& set) {
  std::vector<std::string> ids;
  for (int i = 0; i < set.count; ++i)
    ids.push_back((set.house ? house_name : apartment_name)(set.first_seed + static_cast<std::uint64_t>(i)) +
                  (set.atypical ? "_atypical" : ""));
  return ids;
}

bool is_selection_set(const std::string& name) {
  const std::string set = name.substr(0, name.find(':'));
  return set == "val-select" || set == "val-house-select";
}

bool is_test_scene(const std::string& scene_id) {
  static const std::regex generated(R"((?:^|.*/)(?:apt|house)_(\d+)(?:_atypical)?(?:\.glb)?$)");
  std::smatch m;
  if (!std::regex_match(scene_id, m, generated)) return false;
  const auto seed = std::stoull(m[1].str());
  for (const auto& set : scene_sets())
    if (set.name.rfind("test", 0) == 0 && seed >= set.first_seed && seed < set.first_seed + static_cast<std::uint64_t>(set.count))
      return true;
  return false;
}

namespace {

namespace fs = std::filesystem;

bool has_suffix(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool is_scene_file_name(const std::string& name) {
  const std::string l = lower(name);
  for (const char* ext : {".glb", ".gltf", ".obj", ".ply", ".fbx", ".dae", ".3ds", ".stl"})
    if (has_suffix(l, ext)) return true;
  return false;
}

// HM3D: X.basis.glb holds the render mesh (KTX2 textures), X.semantic.glb with X.semantic.txt the
// objects; segnav loads the latter.
fs::path semantic_sibling(const fs::path& file) {
  const std::string name = file.filename().string();
  if (!has_suffix(lower(name), ".basis.glb")) return {};
  const std::string stem = name.substr(0, name.size() - 10);
  const fs::path glb = file.parent_path() / (stem + ".semantic.glb");
  const fs::path txt = file.parent_path() / (stem + ".semantic.txt");
  std::error_code ec;
  return fs::is_regular_file(glb, ec) && fs::is_regular_file(txt, ec) ? glb : fs::path();
}

// Generated ids: "apt_<seed>" or "house_<seed>", optionally "_atypical", also with folders and ".glb".
const std::regex& generated_id() {
  static const std::regex id(R"((?:.*/)?(apt|house)_(\d+)(_atypical)?(?:\.glb)?)");
  return id;
}

std::string relative_to(const fs::path& file, const std::string& scene_dir) {
  if (scene_dir.empty()) return file.string();
  std::error_code ec;
  const fs::path rel = fs::relative(fs::absolute(file), fs::absolute(scene_dir), ec);
  if (ec || rel.empty() || *rel.begin() == "..") return file.string();
  return rel.string();
}

}  // namespace

bool is_scene_set(const std::string& spec) { return find_set(spec.substr(0, spec.find(':'))) != nullptr; }

std::string resolve_scene_file(const std::string& scene_id, const SceneSearch& search) {
  std::vector<fs::path> candidates = {fs::path(scene_id)};
  if (!search.scene_dir.empty()) {
    const fs::path id(scene_id);
    candidates.push_back(fs::path(search.scene_dir) / id);
    // A Habitat id holds the dataset's own folders ("hm3d/val/..."); the root may sit below them.
    std::vector<fs::path> parts(id.begin(), id.end());
    for (std::size_t k = 1; k + 1 < parts.size(); ++k) {
      fs::path rest;
      for (std::size_t j = k; j < parts.size(); ++j) rest /= parts[j];
      candidates.push_back(fs::path(search.scene_dir) / rest);
    }
  }
  std::error_code ec;
  for (const auto& candidate : candidates)
    if (!candidate.empty() && fs::is_regular_file(candidate, ec)) {
      const fs::path semantic = semantic_sibling(candidate);
      return (semantic.empty() ? candidate : semantic).string();
    }
  SEGNAV_CHECK(std::regex_match(scene_id, generated_id()),
               "scene '" + scene_id + "': no such file" +
                   (search.scene_dir.empty() ? " (give --scene-dir for ids relative to a scene folder)"
                                             : " (also looked in " + search.scene_dir + ")") +
                   ", and not a generated scene id (apt_<seed> or house_<seed>)");
  return {};
}

Scene load_scene_by_id(const std::string& scene_id, const SceneSearch& search, LoadReport* report) {
  const std::string file = resolve_scene_file(scene_id, search);
  if (!file.empty()) {
    Scene scene = load_scene(file, search.load, report);
    if (scene.name.empty()) scene.name = fs::path(file).stem().string();
    return scene;
  }
  std::smatch m;
  std::regex_match(scene_id, m, generated_id());
  const std::uint64_t seed = std::stoull(m[2].str());
  const bool atypical = m[3].matched;
  Scene scene;
  if (m[1].str() == "house") {
    HouseConfig config;
    if (atypical) config.atypical_fraction = kAtypicalFraction;
    scene = generate_house(seed, config);
  } else {
    ApartmentConfig config;
    if (atypical) config.atypical_fraction = kAtypicalFraction;
    scene = generate_apartment(seed, config);
  }
  if (atypical) scene.name += "_atypical";
  return scene;
}

std::vector<std::string> scene_list(const std::string& spec, const std::string& scene_dir) {
  if (is_scene_set(spec)) return scene_ids(scene_set(spec));
  std::error_code ec;
  fs::path path(spec);
  if (!fs::exists(path, ec) && !scene_dir.empty() && fs::exists(fs::path(scene_dir) / spec, ec))
    path = fs::path(scene_dir) / spec;
  std::vector<std::string> ids;
  if (fs::is_directory(path, ec)) {
    std::vector<fs::path> files;
    for (const auto& entry : fs::recursive_directory_iterator(path, ec))
      if (entry.is_regular_file() && is_scene_file_name(entry.path().filename().string())) files.push_back(entry.path());
    std::sort(files.begin(), files.end());
    for (const auto& f : files) {
      const std::string name = lower(f.filename().string());
      // HM3D pairs count once, under the .basis.glb name Habitat's episode files use.
      if (has_suffix(name, ".semantic.glb") &&
          fs::is_regular_file(f.parent_path() / (f.filename().string().substr(0, name.size() - 13) + ".basis.glb"), ec))
        continue;
      ids.push_back(relative_to(f, scene_dir));
    }
    SEGNAV_CHECK(!ids.empty(), spec + ": the folder holds no scene file (.glb, .gltf, .obj, .ply, .fbx, ...)");
    return ids;
  }
  SEGNAV_CHECK(fs::is_regular_file(path, ec),
               "--scenes " + spec + ": not a scene set (" + known_set_names() + ", optionally :N), and no such file or folder");
  if (is_scene_file_name(path.filename().string())) return {relative_to(path, scene_dir)};
  std::ifstream in(path);
  std::string line;
  int number = 0;
  while (std::getline(in, line)) {
    ++number;
    line = line.substr(0, line.find('#'));
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos) continue;
    line = line.substr(first, line.find_last_not_of(" \t\r") - first + 1);
    fs::path file(line);
    if (file.is_relative()) file = path.parent_path() / file;
    SEGNAV_CHECK(fs::is_regular_file(file, ec), spec + ":" + std::to_string(number) + ": no such scene file " + file.string());
    ids.push_back(relative_to(file, scene_dir));
  }
  SEGNAV_CHECK(!ids.empty(), spec + ": the scene list names no scene (one path per line)");
  return ids;
}

}  // namespace segnav::sim::env
