#include "backend/cli/task_options.h"

#include <CLI/CLI.hpp>
#include <fstream>

#include "sims/core/check.h"

namespace segnav::backend::cli {

void TaskOptions::add_options(CLI::App& command) {
  command.add_option("--task", task, "objectgoal | objectnav | pointgoal")->capture_default_str();
  command.add_option("--config", config_file, "task config JSON (keys of segnav's TaskConfig)");
  command.add_option("--width", width, "observation width (default: the task's)");
  command.add_option("--height", height, "observation height (default: the task's)");
}

sim::task::TaskConfig TaskOptions::load() const {
  nlohmann::json json = nlohmann::json::object();
  if (!config_file.empty()) {
    std::ifstream in(config_file);
    SEGNAV_CHECK(in.good(), config_file + ": cannot read the task config");
    try {
      json = nlohmann::json::parse(in);
    } catch (const nlohmann::json::parse_error& e) {
      throw Error(config_file + ": not valid JSON (" + e.what() + ")");
    }
  }
  if (!json.contains("task")) json["task"] = task;
  if (width > 0) json["width"] = width;
  if (height > 0) json["height"] = height;
  try {
    return sim::task::TaskConfig::from_json(json);
  } catch (const Error& e) {
    throw Error((config_file.empty() ? "" : config_file + ": ") + e.what());
  }
}

}  // namespace segnav::backend::cli
