// Reading environment variables (Slurm's SLURM_*, segnav's SEGNAV_*) with a fallback.
#pragma once

#include <cstdlib>
#include <string>

namespace segnav {

// The variable's value, or `fallback` when it is unset or empty.
inline std::string env_text(const char* name, const std::string& fallback = "") {
  const char* v = std::getenv(name);
  return v && *v ? std::string(v) : fallback;
}

// The variable as an integer, or `fallback` when it is unset or empty.
inline int env_int(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

}  // namespace segnav
