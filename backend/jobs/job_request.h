// A job kind's fields as a FieldTable over its request struct (sims/core/fields.h): the table
// gives the kind's schema (fields_from_schema), and the worker reads the validated config back
// into the struct, with every field the table marks as a file resolved on the server. One
// declaration then names a field, its type, default, range and help for the launch form, the
// server's validation and the run.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "backend/jobs/job_kind.h"
#include "sims/core/fields.h"

namespace segnav::backend::jobs {

// A value of the field `field` (a schema entry) with its file resolved when the field is marked
// (`path`): "server": from the server's folder or the source tree (server_path); "episodes": a
// file name under DATA/episodes; "data": under DATA. A list resolves item by item; '..' is refused.
nlohmann::json resolve_file_field(const nlohmann::json& field, nlohmann::json value, const std::string& data_dir);

// The kind's fields from its table, with `defaults` as their defaults.
template <class R>
std::vector<FieldSpec> job_fields(const FieldTable<R>& table, const R& defaults = R{}) {
  return fields_from_schema(table.schema(defaults));
}

// The table's fields of a validated config read into a request that starts from `r`, files
// resolved under `data_dir` (DATA). Keys the table does not hold (the telemetry and Slurm fields)
// are left to their readers.
template <class R>
R read_job_request(const FieldTable<R>& table, const nlohmann::json& config, const std::string& data_dir, R r = {}) {
  for (const auto& field : table.schema(r)) {
    const std::string key = field["name"];
    if (!config.contains(key)) continue;
    table.read_one(key, resolve_file_field(field, config[key], data_dir), r, "config." + key);
  }
  return r;
}

}  // namespace segnav::backend::jobs
