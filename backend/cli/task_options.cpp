#include "backend/cli/task_options.h"

#include <CLI/CLI.hpp>
#include <cmath>
#include <fstream>
#include <optional>

#include "sims/core/check.h"

namespace segnav::backend::cli {

void TaskOptions::add_options(CLI::App& command) {
  task_option_ = command.add_option("--task", task, "objectgoal | objectnav | pointgoal")->capture_default_str();
  command.add_option("--config", config_file, "task config JSON (keys of segnav's TaskConfig)");
  command.add_option("--width", width, "observation width (default: the task's)");
  command.add_option("--height", height, "observation height (default: the task's)");
}

nlohmann::json TaskOptions::config_json() const {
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
  return json;
}

sim::task::TaskConfig TaskOptions::load() const {
  nlohmann::json json = config_json();
  if (!json.contains("task")) json["task"] = task;
  if (width > 0) json["width"] = width;
  if (height > 0) json["height"] = height;
  try {
    return sim::task::TaskConfig::from_json(json);
  } catch (const Error& e) {
    throw Error((config_file.empty() ? "" : config_file + ": ") + e.what());
  }
}

sim::task::TaskConfig TaskOptions::load_for(const sim::task::EpisodeDataset& dataset, const std::string& file) const {
  nlohmann::json recorded;
  if (dataset.extra.contains("segnav") && dataset.extra["segnav"].contains("task"))
    recorded = dataset.extra["segnav"]["task"];
  std::string file_kind;
  if (recorded.is_object() && recorded.contains("task")) {
    file_kind = recorded["task"].get<std::string>();
  } else if (!dataset.episodes.empty()) {
    file_kind = dataset.episodes.front().object_category.empty() ? "pointgoal" : "objectnav";
  }
  nlohmann::json json = config_json();
  const bool given = task_option_ && task_option_->count() > 0;
  const std::string asked = json.contains("task") ? json["task"].get<std::string>() : (given ? task : "");
  if (!asked.empty() && !file_kind.empty()) {
    const auto kind = sim::task::task_kind_from_name(asked);
    const bool object_file = file_kind != "pointgoal";
    const bool same = recorded.is_object() ? kind == sim::task::task_kind_from_name(file_kind)
                                           : (kind != sim::task::TaskKind::kPointGoal) == object_file;
    SEGNAV_CHECK(same, "--task " + asked + " conflicts with " + file + ", whose episodes are " + file_kind +
                           " episodes; leave --task out to use the file's task");
  }
  nlohmann::json base = recorded.is_object() ? recorded : nlohmann::json::object();
  if (!base.contains("task")) base["task"] = asked.empty() ? (file_kind.empty() ? task : file_kind) : asked;
  for (const auto& [key, value] : json.items()) base[key] = value;
  if (width > 0) base["width"] = width;
  if (height > 0) base["height"] = height;
  try {
    return sim::task::TaskConfig::from_json(base);
  } catch (const Error& e) {
    throw Error((config_file.empty() ? file : config_file) + ": " + e.what());
  }
}

void TaskOptions::apply_checkpoint_camera(sim::task::TaskConfig& task, const nlohmann::json& checkpoint_task,
                                          const std::string& checkpoint) const {
  if (!checkpoint_task.is_object()) return;
  const nlohmann::json explicit_json = config_json();
  auto given = [&](const char* key) -> std::optional<double> {
    if (std::string(key) == "width" && width > 0) return width;
    if (std::string(key) == "height" && height > 0) return height;
    if (explicit_json.contains(key) && explicit_json[key].is_number()) return explicit_json[key].get<double>();
    return std::nullopt;
  };
  auto current = task.to_json();
  for (const char* key : {"width", "height", "hfov_deg", "camera_height"}) {
    if (!checkpoint_task.contains(key)) continue;
    const double trained = checkpoint_task[key].get<double>();
    if (const auto asked = given(key))
      SEGNAV_CHECK(std::fabs(*asked - trained) < 1e-4,
                   std::string("--") + (std::string(key) == "width" || std::string(key) == "height" ? "" : "config ") +
                       key + " " + std::to_string(*asked) + " differs from the camera " + checkpoint +
                       " was trained with (" + key + " " + std::to_string(trained) +
                       "); the agent would see frames unlike its training ones. Leave it out to use the checkpoint's");
    current[key] = checkpoint_task[key];
  }
  task = sim::task::TaskConfig::from_json(current);
}

}  // namespace segnav::backend::cli
