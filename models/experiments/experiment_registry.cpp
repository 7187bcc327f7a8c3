#include "models/experiments/experiment.h"
#include "sims/core/text.h"

namespace segnav::models::experiments {

ExperimentOutput output_of(nlohmann::json json, std::string markdown, std::vector<ResultTable> tables) {
  ExperimentOutput out;
  out.tables = json.contains("tables") ? tables_from_json(json["tables"]) : std::move(tables);
  out.json = std::move(json);
  out.markdown = std::move(markdown);
  return out;
}

nlohmann::json ledger_record(const nlohmann::json& result) {
  nlohmann::json kept = nlohmann::json::object();
  for (const char* key : {"episodes", "success", "spl", "tables", "test_rows"})
    if (result.contains(key)) kept[key] = result[key];
  return kept;
}

void ExperimentRegistry::add(ExperimentEntry entry) {
  SEGNAV_CHECK(!find(entry.name), "experiment '" + entry.name + "' is registered twice");
  SEGNAV_CHECK(static_cast<bool>(entry.plan), "experiment '" + entry.name + "' has no planner");
  for (const auto& option : entry.options) {
    const std::string key = option["name"];
    // One key means one thing across experiments: the job kind has one field per key.
    for (const auto& other : entries_)
      for (const auto& o : other.options)
        SEGNAV_CHECK(o["name"] != key || o["type"] == option["type"],
                     "experiment option '" + key + "' is a " + option["type"].get<std::string>() + " in " + entry.name +
                         " but a " + o["type"].get<std::string>() + " in " + other.name);
  }
  entries_.push_back(std::move(entry));
}

const ExperimentEntry* ExperimentRegistry::find(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.name == name) return &e;
  return nullptr;
}

const ExperimentEntry& ExperimentRegistry::get(const std::string& name) const {
  if (const auto* e = find(name)) return *e;
  throw Error("unknown experiment '" + name + "': use " + joined(names(), ", "));
}

std::vector<std::string> ExperimentRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& e : entries_) out.push_back(e.name);
  return out;
}

// The registrations builtin_experiments() makes, one per *_entry.cpp file.
void register_segdt_experiment(ExperimentRegistry& registry);
void register_lstde_experiment(ExperimentRegistry& registry);
void register_embodiment_experiment(ExperimentRegistry& registry);
void register_world_experiment(ExperimentRegistry& registry);

const ExperimentRegistry& builtin_experiments() {
  static const ExperimentRegistry registry = [] {
    ExperimentRegistry r;
    register_segdt_experiment(r);
    register_lstde_experiment(r);
    register_embodiment_experiment(r);
    register_world_experiment(r);
    return r;
  }();
  return registry;
}

}  // namespace segnav::models::experiments
