// Running the segnav executable from a test: where it is (SEGNAV_BINARY, else the build's), and a
// command's output and exit status. Header-only; tests that link it get SEGNAV_BINARY_DEFAULT from
// CMake.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace segnav::test {

inline std::string segnav_binary() {
  if (const char* env = std::getenv("SEGNAV_BINARY"); env && *env) return env;
  return SEGNAV_BINARY_DEFAULT;
}

// Runs `command` in a shell; returns its stdout (with stderr too when `with_errors`) and puts its
// wait status in `status` (WEXITSTATUS for the exit code).
inline std::string run(const std::string& command, int& status, bool with_errors = false) {
  FILE* pipe = popen((command + (with_errors ? " 2>&1" : " 2>/dev/null")).c_str(), "r");
  if (!pipe) {
    status = -1;
    return {};
  }
  std::string out;
  char buf[4096];
  while (fgets(buf, sizeof buf, pipe)) out += buf;
  status = pclose(pipe);
  return out;
}

}  // namespace segnav::test
