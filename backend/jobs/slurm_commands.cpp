#include "backend/jobs/slurm_commands.h"

#include "backend/jobs/process.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cctype>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>

namespace segnav::backend::jobs {

CommandResult run_command(const std::vector<std::string>& argv, const std::vector<std::string>& extra_env) {
  CommandResult result;
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    result.output = std::strerror(errno);
    return result;
  }
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 1);
  posix_spawn_file_actions_adddup2(&actions, fds[1], 2);
  pid_t pid = -1;
  const int rc = spawn_process(argv, environment_with(extra_env), &actions, pid);
  posix_spawn_file_actions_destroy(&actions);
  ::close(fds[1]);
  if (rc != 0) {
    ::close(fds[0]);
    result.output = "cannot run " + argv[0] + ": " + std::strerror(rc);
    return result;
  }
  char buffer[4096];
  ssize_t n;
  while ((n = ::read(fds[0], buffer, sizeof buffer)) > 0 || (n < 0 && errno == EINTR))
    if (n > 0) result.output.append(buffer, static_cast<std::size_t>(n));
  ::close(fds[0]);
  result.status = wait_for_exit(pid);
  return result;
}

std::string find_on_path(const std::string& tool) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (dir.empty()) continue;
    const auto candidate = std::filesystem::path(dir) / tool;
    if (::access(candidate.c_str(), X_OK) == 0) return dir;
  }
  return "";
}

std::map<std::string, std::string> parse_scontrol_record(const std::string& line) {
  std::map<std::string, std::string> out;
  // Keys are words followed by '='; a value runs to the next " Key=" (values may hold spaces,
  // e.g. Command or Reason lines, but keys never do).
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    while (i < n && (line[i] == ' ' || line[i] == '\n')) ++i;
    const std::size_t eq = line.find('=', i);
    if (eq == std::string::npos) break;
    const std::string key = line.substr(i, eq - i);
    std::size_t end = eq + 1;
    while (end < n) {
      const std::size_t space = line.find(' ', end);
      if (space == std::string::npos) {
        end = n;
        break;
      }
      // The next token is a key if it is a word followed by '='.
      std::size_t k = space + 1;
      while (k < n && (std::isalnum(static_cast<unsigned char>(line[k])) || line[k] == ':' || line[k] == '/')) ++k;
      if (k < n && line[k] == '=' && k > space + 1) {
        end = space;
        break;
      }
      end = space + 1;
    }
    std::string value = line.substr(eq + 1, end - eq - 1);
    while (!value.empty() && (value.back() == '\n' || value.back() == ' ')) value.pop_back();
    out[key] = value;
    i = end;
  }
  return out;
}

long long slurm_time_seconds(const std::string& text) {
  if (text.empty()) return -1;
  long long days = 0;
  std::string rest = text;
  if (const auto dash = text.find('-'); dash != std::string::npos) {
    days = std::atoll(text.substr(0, dash).c_str());
    rest = text.substr(dash + 1);
  }
  std::vector<long long> parts;
  std::stringstream ss(rest);
  std::string part;
  while (std::getline(ss, part, ':')) {
    if (part.empty() || part.find_first_not_of("0123456789") != std::string::npos) return -1;
    parts.push_back(std::atoll(part.c_str()));
  }
  long long s = 0;
  if (text.find('-') != std::string::npos) {  // days-hours[:minutes[:seconds]]
    const long long h = parts.size() > 0 ? parts[0] : 0, m = parts.size() > 1 ? parts[1] : 0, sec = parts.size() > 2 ? parts[2] : 0;
    s = ((days * 24 + h) * 60 + m) * 60 + sec;
  } else if (parts.size() == 1) s = parts[0] * 60;  // minutes
  else if (parts.size() == 2) s = parts[0] * 60 + parts[1];
  else if (parts.size() == 3) s = (parts[0] * 60 + parts[1]) * 60 + parts[2];
  else return -1;
  return s;
}

}  // namespace segnav::backend::jobs
