// Job kinds: what the server can run. A kind is its name, a config schema (the dashboard builds
// its launch form from it; the server validates every request against it) and the function the
// worker process runs. Adding a kind is one registration in builtin_kinds.cpp.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sims/core/check.h"

namespace segnav::backend::jobs {

class JobContext;

struct FieldSpec {
  std::string name;
  std::string type;  // integer | number | string | boolean | enum | list
  nlohmann::json default_value;
  std::string description;
  std::optional<double> min, max;    // a number's, or every item's of a list of numbers
  std::vector<std::string> choices;  // enum only
  // More checks of a value of the right type (throws segnav::Error saying what is wrong); a job
  // whose config fails one is refused with 400 naming the field, before it is queued.
  std::function<void(const nlohmann::json&)> check = {};
  // Checks that need the server's data folder (a file under DATA must exist); run when
  // validate_config is given the folder.
  std::function<void(const nlohmann::json&, const std::string& data_dir)> check_in_data = {};
  // The field matters only when another field holds one of these values (the launch form shows
  // it then, e.g. L-sTDE's epsilon when "agent" is "lstde"): {field, values}; empty: always.
  std::pair<std::string, std::vector<std::string>> shown_when = {};
  // Non-empty: the field means something only under that executor ("slurm"); the launch form
  // shows it only when the server runs it.
  std::string executor = {};
  std::string items = {};  // list only: the items' type (integer | number | string | boolean)
  // The value names a file (FieldTable::path): "server" (from the server's folder or the source
  // tree), "episodes" (under DATA/episodes) or "data" (under DATA); empty: not a file.
  std::string path = {};
  nlohmann::json to_json() const;
};

// How the dashboard charts a kind's "train" metrics: small multiples, one chart per group of keys
// that mean the same kind of thing (losses, quality, optimisation, throughput), counters as text.
// Numeric keys in no group land in an "other" chart, so a new key still shows.
struct ChartGroup {
  std::string title;              // "Losses"
  std::vector<std::string> keys;  // metric keys in the train values, drawn in this order
  bool log = false;               // the chart starts on a log scale (the page can toggle it)
  std::string note;               // what the numbers are, e.g. "training rollouts"
};

struct TrainCharts {
  std::string x_label = "environment steps";  // what a train metric's step counts
  std::vector<ChartGroup> groups;
  std::vector<std::string> counters;  // shown as text: step, total_steps, episodes, elapsed_s, phase ...
  nlohmann::json to_json() const;
};

struct JobKind {
  std::string name;
  std::string description;
  std::vector<FieldSpec> fields;
  TrainCharts charts;  // empty groups: the kind reports no train metrics
  // Its worker runs as data-parallel ranks (DD-PPO): under Slurm, one per task; any other kind
  // runs as one task.
  bool distributed = false;
  // Completes the config from the server's files and checks it across fields, after the fields'
  // own checks, at submit (validate_config given the data folder): a field left at 0 takes the
  // checkpoint's camera, a stored episode must exist. Throws ConfigError naming the field.
  std::function<void(nlohmann::json& config, const std::string& data_dir)> complete = {};
  // Runs in the worker process; returns the process exit status (0 = succeeded). Throwing
  // segnav::Error fails the job with that message.
  std::function<int(JobContext&)> run;
  nlohmann::json to_json() const;
};

// Job fields from a FieldTable's schema (segnav::FieldTable::schema): one per value field, with
// its type, default, range, choices, list item type and file kind.
std::vector<FieldSpec> fields_from_schema(const nlohmann::json& schema);
// The field named `name` of `fields` (asserted to exist), to add a check or a condition to it.
FieldSpec& field_named(std::vector<FieldSpec>& fields, const std::string& name);

// A config that does not fit the schema; `field` is "config.<name>".
class ConfigError : public Error {
 public:
  ConfigError(std::string field, const std::string& message) : Error(message), field(std::move(field)) {}
  std::string field;
};

// Fills defaults and checks types and ranges; unknown keys are errors. With `data_dir`, also the
// fields' check_in_data.
nlohmann::json validate_config(const JobKind& kind, const nlohmann::json& config, const std::string& data_dir = "");

// Checks where a validated config asks to run against the server's executor ("local" | "slurm"):
// several tasks need the Slurm executor and a distributed kind. Throws ConfigError naming the field.
void check_placement(const JobKind& kind, const nlohmann::json& config, const std::string& executor);

class JobKindRegistry {
 public:
  // Adds the telemetry fields (dds, dds_domain) and the Slurm placement fields (nodes,
  // tasks_per_node, cpus_per_task, time_limit, min_ranks, max_restarts) to the kind.
  void add(JobKind kind);
  const JobKind* find(const std::string& name) const;
  const std::vector<JobKind>& all() const { return kinds_; }

 private:
  std::vector<JobKind> kinds_;
};

// Every kind segnav ships (eval now; the training kinds register here as they land).
const JobKindRegistry& builtin_job_kinds();

}  // namespace segnav::backend::jobs
