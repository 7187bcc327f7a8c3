// Starting child processes, the one way every executor and the Slurm batch step do it.
#pragma once

#include <spawn.h>
#include <sys/types.h>

#include <string>
#include <vector>

namespace segnav::backend::jobs {

// This process's environment with each "NAME=value" of `set` replacing any entry of that name,
// and without the entries whose name starts with `drop_prefix` (when it is not empty).
std::vector<std::string> environment_with(const std::vector<std::string>& set, const std::string& drop_prefix = "");

// Starts argv[0] (a path, or a name looked up on PATH) with `environment` and the file actions
// (null: the standard streams as they are). Returns 0 and sets `pid`, or posix_spawnp's error.
int spawn_process(const std::vector<std::string>& argv, const std::vector<std::string>& environment,
                  const posix_spawn_file_actions_t* actions, pid_t& pid);

// Waits for `pid` to end: its exit status, or 128 + the signal that killed it.
int wait_for_exit(pid_t pid);

}  // namespace segnav::backend::jobs
