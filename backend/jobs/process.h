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
// A job process's environment: environment_with(set, drop_prefix), and OpenMP's idle threads
// sleeping rather than spinning (OMP_WAIT_POLICY=PASSIVE) unless this environment names a policy.
// A job shares the cores with the server and the other jobs; libtorch's spinning threads in one
// process starve the others (two 20-episode SAC evaluations side by side on 2 cores: 90 s each
// spinning, 11 and 17 s passive).
std::vector<std::string> job_environment(std::vector<std::string> set, const std::string& drop_prefix = "");

// Starts argv[0] (a path, or a name looked up on PATH) with `environment` and the file actions
// (null: the standard streams as they are). Returns 0 and sets `pid`, or posix_spawnp's error.
int spawn_process(const std::vector<std::string>& argv, const std::vector<std::string>& environment,
                  const posix_spawn_file_actions_t* actions, pid_t& pid);

// Waits for `pid` to end: its exit status, or 128 + the signal that killed it.
int wait_for_exit(pid_t pid);

}  // namespace segnav::backend::jobs
