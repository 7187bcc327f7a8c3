#include "backend/jobs/job_kind.h"

#include <algorithm>
#include <cmath>

#include "backend/jobs/slurm_commands.h"
#include "sims/core/fields.h"

namespace segnav::backend::jobs {

nlohmann::json FieldSpec::to_json() const {
  nlohmann::json j = {{"name", name}, {"type", type}, {"default", default_value}, {"description", description}};
  if (min) j["min"] = *min;
  if (max) j["max"] = *max;
  if (!choices.empty()) j["choices"] = choices;
  if (!items.empty()) j["items"] = items;
  if (!path.empty()) j["path"] = path;
  if (!shown_when.first.empty()) j["shown_when"] = {{"field", shown_when.first}, {"values", shown_when.second}};
  if (!executor.empty()) j["executor"] = executor;
  return j;
}

nlohmann::json TrainCharts::to_json() const {
  nlohmann::json g = nlohmann::json::array();
  for (const auto& group : groups)
    g.push_back({{"title", group.title}, {"keys", group.keys}, {"log", group.log}, {"note", group.note}});
  return {{"x_label", x_label}, {"groups", g}, {"counters", counters}};
}

nlohmann::json JobKind::to_json() const {
  nlohmann::json f = nlohmann::json::array();
  for (const auto& field : fields) f.push_back(field.to_json());
  nlohmann::json j = {{"name", name}, {"description", description}, {"fields", f}, {"distributed", distributed}};
  if (!charts.groups.empty()) j["charts"] = charts.to_json();
  return j;
}

std::vector<FieldSpec> fields_from_schema(const nlohmann::json& schema) {
  std::vector<FieldSpec> fields;
  for (const auto& option : schema) {
    SEGNAV_ASSERT(option["type"] != "object");  // sections are not job fields
    FieldSpec f;
    f.name = option["name"];
    f.type = option["type"];
    f.default_value = option["default"];
    f.description = option.value("description", "");
    if (option.contains("min")) f.min = option["min"].get<double>();
    if (option.contains("max")) f.max = option["max"].get<double>();
    if (option.contains("choices")) f.choices = option["choices"].get<std::vector<std::string>>();
    f.items = option.value("items", "");
    f.path = option.value("path", "");
    fields.push_back(std::move(f));
  }
  return fields;
}

FieldSpec& field_named(std::vector<FieldSpec>& fields, const std::string& name) {
  const auto f = std::find_if(fields.begin(), fields.end(), [&](const FieldSpec& x) { return x.name == name; });
  SEGNAV_ASSERT(f != fields.end());
  return *f;
}

namespace {

// Checks one value of a scalar type (integer | number | boolean | string) and its range.
void check_scalar(const FieldSpec& f, const std::string& type, const nlohmann::json& v, const std::string& where) {
  auto range = [&](double x) {
    if ((f.min && x < *f.min) || (f.max && x > *f.max) || !std::isfinite(x))
      throw ConfigError(where, where + " must be in [" + (f.min ? nlohmann::json(*f.min).dump() : "-inf") + ", " +
                                   (f.max ? nlohmann::json(*f.max).dump() : "inf") + "], got " + v.dump());
  };
  if (type == "integer") {
    if (!v.is_number_integer()) throw ConfigError(where, where + " must be an integer, got " + v.dump());
    range(v.get<double>());
  } else if (type == "number") {
    if (!v.is_number()) throw ConfigError(where, where + " must be a number, got " + v.dump());
    range(v.get<double>());
  } else if (type == "boolean") {
    if (!v.is_boolean()) throw ConfigError(where, where + " must be true or false, got " + v.dump());
  } else if (type == "string") {
    if (!v.is_string()) throw ConfigError(where, where + " must be a string, got " + v.dump());
  }
}

}  // namespace

nlohmann::json validate_config(const JobKind& kind, const nlohmann::json& config, const std::string& data_dir) {
  if (!config.is_object()) throw ConfigError("config", "config must be a JSON object");
  for (const auto& [key, value] : config.items()) {
    const bool known = std::any_of(kind.fields.begin(), kind.fields.end(), [&](const auto& f) { return f.name == key; });
    if (!known) throw ConfigError("config." + key, "unknown config key '" + key + "' for job kind " + kind.name);
  }
  nlohmann::json out = nlohmann::json::object();
  for (const auto& f : kind.fields) {
    const std::string where = "config." + f.name;
    if (!config.contains(f.name)) {
      out[f.name] = f.default_value;
      continue;
    }
    const auto& v = config[f.name];
    if (f.type == "list") {
      if (!v.is_array()) throw ConfigError(where, where + " must be a list of " + f.items + " values, got " + v.dump());
      for (std::size_t k = 0; k < v.size(); ++k) check_scalar(f, f.items, v[k], where + "[" + std::to_string(k) + "]");
    } else if (f.type == "enum") {
      if (!v.is_string() || std::find(f.choices.begin(), f.choices.end(), v.get<std::string>()) == f.choices.end()) {
        std::string list;
        for (const auto& c : f.choices) list += (list.empty() ? "" : ", ") + c;
        throw ConfigError(where, where + " must be one of " + list + ", got " + v.dump());
      }
    } else {
      check_scalar(f, f.type, v, where);
    }
    try {
      if (f.check) f.check(v);
      if (f.check_in_data && !data_dir.empty()) f.check_in_data(v, data_dir);
    } catch (const Error& e) {
      throw ConfigError(where, where + ": " + e.what());
    }
    out[f.name] = v;
  }
  if (kind.complete && !data_dir.empty()) kind.complete(out, data_dir);
  return out;
}

namespace {

// The fields every kind has: where its telemetry goes (job_context.cpp reads them) and, under the
// Slurm executor, how its tasks are placed (slurm_executor.cpp, slurm_launch.cpp).
struct TelemetryFields {
  bool dds = true;
  int dds_domain = 0;
  double dds_linger_s = 0, dds_wait_s = 0;
};

const FieldTable<TelemetryFields>& telemetry_table() {
  using R = TelemetryFields;
  static const auto t = FieldTable<R>()
      .add("dds", &R::dds, "publish telemetry on DDS")
      .add("dds_domain", &R::dds_domain, "DDS domain id", {0, 232})
      .add("dds_linger_s", &R::dds_linger_s,
           "after the job, keep its DDS history up to this long until a subscriber has matched", {0, 600})
      .add("dds_wait_s", &R::dds_wait_s,
           "before the job runs, wait up to this long for a DDS subscriber on any of its topics (per-step topics are "
           "best effort: what is sent before a match is lost)",
           {0, 600});
  return t;
}

struct SlurmFields {
  int nodes = 1, tasks_per_node = 1, cpus_per_task = 1;
  std::string time_limit;
  int min_ranks = 1, max_restarts = 3;
};

const FieldTable<SlurmFields>& slurm_table() {
  using R = SlurmFields;
  static const auto t = FieldTable<R>()
      .add("nodes", &R::nodes, "Slurm: nodes (sbatch --nodes)", {1, 4096})
      .add("tasks_per_node", &R::tasks_per_node, "Slurm: tasks per node; a distributed kind runs one rank per task", {1, 256})
      .add("cpus_per_task", &R::cpus_per_task, "Slurm: CPUs per task (sbatch --cpus-per-task)", {1, 1024})
      .add("time_limit", &R::time_limit, "Slurm: time limit, e.g. 2:00:00 or 1-00:00:00 (empty: the server's default)")
      .add("min_ranks", &R::min_ranks, "Slurm: after a lost rank, restart only while at least this many remain", {1, 4096})
      .add("max_restarts", &R::max_restarts, "Slurm: restarts after lost ranks before the job fails", {0, 100});
  return t;
}

}  // namespace

void JobKindRegistry::add(JobKind kind) {
  SEGNAV_ASSERT(find(kind.name) == nullptr);
  for (auto& f : fields_from_schema(telemetry_table().schema({}))) kind.fields.push_back(std::move(f));
  auto slurm = fields_from_schema(slurm_table().schema({}));
  field_named(slurm, "time_limit").check = [](const nlohmann::json& v) {
    const std::string t = v.get<std::string>();
    SEGNAV_CHECK(t.empty() || slurm_time_seconds(t) > 0,
                 "'" + t + "' is not a Slurm time (minutes, MM:SS, HH:MM:SS or D-HH[:MM[:SS]])");
  };
  for (auto& f : slurm) {
    f.executor = "slurm";  // the launch form shows them only when the server runs Slurm
    kind.fields.push_back(std::move(f));
  }
  kinds_.push_back(std::move(kind));
}

void check_placement(const JobKind& kind, const nlohmann::json& config, const std::string& executor) {
  const long long tasks = config.value("nodes", 1LL) * config.value("tasks_per_node", 1LL);
  if (tasks > 1 && executor != "slurm")
    throw ConfigError("config.tasks_per_node", std::to_string(tasks) + " tasks need the Slurm executor (segnav serve "
                                               "--executor slurm); this server runs one process per job");
  if (tasks > 1 && !kind.distributed)
    throw ConfigError("config.tasks_per_node", "job kind " + kind.name + " runs as one task, not " + std::to_string(tasks));
  if (config.value("min_ranks", 1LL) > tasks)
    throw ConfigError("config.min_ranks", "min_ranks " + std::to_string(config.value("min_ranks", 1LL)) +
                                              " is more than the job's " + std::to_string(tasks) + " task(s)");
}

const JobKind* JobKindRegistry::find(const std::string& name) const {
  for (const auto& k : kinds_)
    if (k.name == name) return &k;
  return nullptr;
}

}  // namespace segnav::backend::jobs
