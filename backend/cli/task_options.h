// "--task NAME [--config FILE.json] [--width W --height H]": the task options of every command
// that runs environments.
#pragma once

#include <string>

#include "sims/task/task_config.h"

namespace CLI {
class App;
}

namespace segnav::backend::cli {

struct TaskOptions {
  std::string task = "objectgoal";
  std::string config_file;
  int width = 0, height = 0;  // 0: the task's default

  void add_options(CLI::App& command);
  sim::task::TaskConfig load() const;  // throws segnav::Error naming the file and field
};

}  // namespace segnav::backend::cli
