#include "sims/env/scene_library.h"

#include <filesystem>
#include <regex>

#include "sims/core/check.h"
#include "sims/scene/procgen.h"
#include "sims/scene/scene_io.h"

namespace segnav::sim::env {

SceneSet scene_set(const std::string& spec) {
  const auto colon = spec.find(':');
  const std::string name = spec.substr(0, colon);
  SceneSet set;
  if (name == "train") set = {"train", 0, 200};
  else if (name == "val") set = {"val", 100000, 20};
  else if (name == "test") set = {"test", 200000, 20};
  else throw Error("unknown scene set '" + spec + "': use train, val or test (optionally :N)");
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
  for (int i = 0; i < set.count; ++i) ids.push_back(apartment_name(set.first_seed + static_cast<std::uint64_t>(i)));
  return ids;
}

Scene load_scene_by_id(const std::string& scene_id, const std::string& scene_dir) {
  namespace fs = std::filesystem;
  for (const fs::path candidate : {fs::path(scene_id), fs::path(scene_dir) / scene_id})
    if (!candidate.empty() && fs::is_regular_file(candidate)) {
      Scene scene = load_scene(candidate.string());
      if (scene.name.empty()) scene.name = candidate.stem().string();
      return scene;
    }
  static const std::regex generated(R"((?:.*/)?apt_(\d+)(?:\.glb)?)");
  std::smatch m;
  SEGNAV_CHECK(std::regex_match(scene_id, m, generated),
               "scene '" + scene_id + "': no such file" +
                   (scene_dir.empty() ? "" : " (also looked in " + scene_dir + ")") +
                   ", and not a generated apartment id (apt_<seed>)");
  return generate_apartment(std::stoull(m[1].str()));
}

}  // namespace segnav::sim::env
