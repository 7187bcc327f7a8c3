#include "backend/cli/provenance.h"

#include <array>
#include <cstdio>
#include <memory>

namespace segnav::backend::cli {
namespace {

std::string command_output(const std::string& command) {
  std::unique_ptr<FILE, int (*)(FILE*)> pipe(::popen(command.c_str(), "r"), ::pclose);
  if (!pipe) return "";
  std::string out;
  std::array<char, 256> buffer{};
  while (std::fgets(buffer.data(), buffer.size(), pipe.get())) out += buffer.data();
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  return out;
}

std::string& stored_command_line() {
  static std::string line;
  return line;
}

}  // namespace

const std::string& command_line() { return stored_command_line(); }

void set_command_line(int argc, char** argv) {
  std::string line = "segnav";
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    line += " " + (arg.find_first_of(" \t\"'") == std::string::npos ? arg : "'" + arg + "'");
  }
  stored_command_line() = line;
}

std::string source_commit() {
  const std::string git = "git -C '" SEGNAV_SOURCE_ROOT "' ";
  const auto commit = command_output(git + "rev-parse --short HEAD 2>/dev/null");
  if (commit.empty()) return "unknown";
  const auto changes = command_output(git + "status --porcelain --untracked-files=no 2>/dev/null");
  return commit + (changes.empty() ? "" : "+changes");
}

}  // namespace segnav::backend::cli
