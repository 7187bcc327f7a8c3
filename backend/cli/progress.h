// Progress reporting of long commands: durations as "4m05s" / "1h02m".
#pragma once

#include <cstdio>
#include <string>

namespace segnav::backend::cli {

inline std::string duration(double s) {
  const long t = static_cast<long>(s);
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, t / 60 % 60);
  else std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  return buf;
}

}  // namespace segnav::backend::cli
