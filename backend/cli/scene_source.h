// "--scene FILE | --seed N [--rooms K]": the scene options every command that needs a scene takes.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "sims/scene/scene.h"

namespace CLI {
class App;
}

namespace segnav::backend::cli {

struct SceneSource {
  std::string file;
  std::string categories_file;
  std::optional<std::uint64_t> seed;
  int rooms = 0;

  // Adds --scene, --categories, --seed and --rooms to `command`.
  void add_options(CLI::App& command, bool seed_default_zero);
  // Loads the file or generates the apartment; throws segnav::Error when neither is given.
  sim::Scene load() const;
};

}  // namespace segnav::backend::cli
