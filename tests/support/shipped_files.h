// Paths of the files the repository ships, for tests that load them (SEGNAV_SOURCE_DIR is set by
// segnav_add_test).
#pragma once

#include <string>

namespace segnav::test {

// models/checkpoints/NAME in the source tree.
inline std::string shipped_checkpoint(const std::string& name) {
  return std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/" + name;
}

}  // namespace segnav::test
