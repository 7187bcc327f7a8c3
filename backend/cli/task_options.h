// "--task NAME [--config FILE.json] [--width W --height H]": the task options of every command
// that runs environments.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "sims/task/episode.h"
#include "sims/task/task_config.h"

namespace CLI {
class App;
class Option;
}

namespace segnav::backend::cli {

struct TaskOptions {
  std::string task = "objectgoal";
  std::string config_file;
  int width = 0, height = 0;  // 0: the task's default

  void add_options(CLI::App& command);
  sim::task::TaskConfig load() const;  // throws segnav::Error naming the file and field

  // The task of an episode file: the one it records (segnav's files) or, for Habitat files, the
  // kind its episodes imply (objectnav with a goal category, else pointgoal), with --config,
  // --width and --height applied. A --task of another kind than the file's is refused.
  sim::task::TaskConfig load_for(const sim::task::EpisodeDataset& dataset, const std::string& file) const;

  // A learned agent's camera (width, height, hfov_deg, camera_height from its checkpoint's task)
  // replaces the task's; an explicit --width/--height or --config camera that differs is refused.
  void apply_checkpoint_camera(sim::task::TaskConfig& task, const nlohmann::json& checkpoint_task,
                               const std::string& checkpoint) const;

 private:
  CLI::Option* task_option_ = nullptr;
  nlohmann::json config_json() const;
};

}  // namespace segnav::backend::cli
