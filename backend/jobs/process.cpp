#include "backend/jobs/process.h"

#include <sys/wait.h>

#include <cerrno>
#include <cstdlib>

extern char** environ;

namespace segnav::backend::jobs {

std::vector<std::string> environment_with(const std::vector<std::string>& set, const std::string& drop_prefix) {
  std::vector<std::string> out;
  for (char** e = environ; *e; ++e) {
    const std::string entry(*e);
    if (!drop_prefix.empty() && entry.rfind(drop_prefix, 0) == 0) continue;
    bool replaced = false;
    for (const auto& s : set) replaced |= entry.compare(0, s.find('=') + 1, s, 0, s.find('=') + 1) == 0;
    if (!replaced) out.push_back(entry);
  }
  out.insert(out.end(), set.begin(), set.end());
  return out;
}

std::vector<std::string> job_environment(std::vector<std::string> set, const std::string& drop_prefix) {
  if (!std::getenv("OMP_WAIT_POLICY")) set.push_back("OMP_WAIT_POLICY=PASSIVE");
  return environment_with(set, drop_prefix);
}

int spawn_process(const std::vector<std::string>& argv, const std::vector<std::string>& environment,
                  const posix_spawn_file_actions_t* actions, pid_t& pid) {
  std::vector<std::string> args = argv, env = environment;
  std::vector<char*> argp, envp;
  for (auto& a : args) argp.push_back(a.data());
  argp.push_back(nullptr);
  for (auto& e : env) envp.push_back(e.data());
  envp.push_back(nullptr);
  return ::posix_spawnp(&pid, argp[0], actions, nullptr, argp.data(), envp.data());
}

int wait_for_exit(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {}
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

}  // namespace segnav::backend::jobs
