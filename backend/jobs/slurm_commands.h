// Running Slurm's command-line tools and reading their answers: sbatch, scontrol, scancel.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace segnav::backend::jobs {

struct CommandResult {
  int status = -1;     // exit status; -1 when it could not be run
  std::string output;  // stdout and stderr together
};

// Runs argv[0] (searched on PATH) with `extra_env` set in this process's environment; waits.
CommandResult run_command(const std::vector<std::string>& argv, const std::vector<std::string>& extra_env = {});

// The directory on PATH that holds `tool`, or "" when none does.
std::string find_on_path(const std::string& tool);

// `scontrol show job -o ID`'s one line as key -> value ("JobState" -> "RUNNING").
std::map<std::string, std::string> parse_scontrol_record(const std::string& line);

// "1-02:03:04", "02:03:04", "03:04", "45" (minutes) -> seconds; -1 when malformed.
long long slurm_time_seconds(const std::string& text);

}  // namespace segnav::backend::jobs
