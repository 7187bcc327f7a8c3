// "--scene FILE | --seed N [--preset apartment|house] [--rooms K]": the scene options every command that needs a scene takes,
// and the load options (--categories, --up, --front, --stage-config) of every command that loads
// scene files.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "sims/scene/scene.h"
#include "sims/scene/scene_io.h"

namespace CLI {
class App;
}

namespace segnav::backend::cli {

// Adds --categories (when `categories`), --up, --front and --stage-config, filling `options`.
void add_scene_load_options(CLI::App& command, sim::LoadOptions& options, bool categories = true);

struct SceneSource {
  std::string file;
  sim::LoadOptions load_options;
  std::optional<std::uint64_t> seed;
  int rooms = 0;
  std::string preset = "apartment";  // what --seed generates (procgen.h's presets)
  int subdivide = 0;                 // split every triangle into 4, this many times (subdivide.h)

  // Adds --scene, the load options, --seed, --preset, --rooms and --subdivide to `command`.
  void add_options(CLI::App& command, bool seed_default_zero);
  // Loads the file or generates the apartment or house; throws segnav::Error when neither is given.
  sim::Scene load(sim::LoadReport* report = nullptr) const;
};

}  // namespace segnav::backend::cli
