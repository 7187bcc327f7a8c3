// Running the segnav executable from a test: where it is (SEGNAV_BINARY, else the build's), and a
// command's output and exit status. Header-only; tests that link it get SEGNAV_BINARY_DEFAULT from
// CMake.
#pragma once

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <stdexcept>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <unistd.h>

namespace segnav::test {

// A test's own folder under the system's temporary one (fixtures: one per test), removed with
// everything in it at the end; path() of a file in it, text() of a file's whole content.
class ScratchFolder {
 public:
  explicit ScratchFolder(const std::string& prefix) {
    std::string pattern = (std::filesystem::temp_directory_path() / (prefix + "_XXXXXX")).string();
    if (!::mkdtemp(pattern.data())) throw std::runtime_error("mkdtemp failed for " + pattern);
    dir_ = pattern;
  }
  ~ScratchFolder() {
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  ScratchFolder(const ScratchFolder&) = delete;
  ScratchFolder& operator=(const ScratchFolder&) = delete;
  const std::filesystem::path& dir() const { return dir_; }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  std::string text(const std::string& name) const {
    std::ifstream in(path(name));
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
  }

 private:
  std::filesystem::path dir_;
};

inline std::string segnav_binary() {
  if (const char* env = std::getenv("SEGNAV_BINARY"); env && *env) return env;
#ifdef SEGNAV_BINARY_DEFAULT
  return SEGNAV_BINARY_DEFAULT;
#else
  return "segnav";
#endif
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

// Starts `command` in the background, stdout into `out_file` and stderr into `err_file`, and
// returns once `ready_text` shows in its stderr (or after `timeout`, or when it exited: the caller's
// checks of its output then fail). pclose() waits for it.
inline FILE* start_until_ready(const std::string& command, const std::string& out_file, const std::string& err_file,
                               const std::string& ready_text, std::chrono::seconds timeout) {
  std::remove(err_file.c_str());
  FILE* pipe = popen((command + " > " + out_file + " 2> " + err_file).c_str(), "r");
  if (!pipe) return nullptr;
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    std::ifstream err(err_file);
    const std::string text((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
    if (text.find(ready_text) != std::string::npos) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return pipe;
}

// `BINARY telemetry echo <args>` (segnav by default) as a subscriber that is on the domain when
// this returns; its stdout goes to `out_file`, its stderr beside it (`out_file`.err).
inline FILE* start_telemetry_echo(const std::string& args, const std::string& out_file,
                                  const std::string& binary = segnav_binary()) {
  return start_until_ready(binary + " telemetry echo " + args, out_file, out_file + ".err", "telemetry echo: listening",
                           std::chrono::seconds(60));
}

}  // namespace segnav::test
