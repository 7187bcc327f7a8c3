// Experiments: the commands that re-run a paper's tables in this world (`segnav experiment NAME`
// and the "experiment" job kind). One registry, in the way models/agents/ registers agents: each
// entry gives
//   - a name, a summary and the results page it writes into (docs/results/<page>.md);
//   - its options as a FieldTable schema, from which the command's flags and the job's fields are
//     made (backend/cli/field_flags.h, backend/jobs/experiment_job.cpp);
//   - a planner that reads the options (an error names the option as the caller shows it) and
//     returns the plan: the checkpoints it evaluates on test-split scenes (their test ledgers),
//     the run, and the writer of its page section.
// Every run returns the same output: its JSON, its Markdown and its tables as data. A new
// experiment is one entry file here (its options table and planner; the request and the run may
// live in it, or in its method's folder when other code calls the run), plus its declaration and
// call in experiment_registry.cpp.
// Torch-free interface.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/core/result_tables.h"
#include "sims/core/fields.h"

namespace segnav::models::experiments {

using Progress = std::function<void(const std::string&)>;
// How the caller shows an option in errors: "--count" on the command line, "config.episodes" in a job.
using OptionName = std::function<std::string(const std::string& key)>;

struct ExperimentOutput {
  nlohmann::json json;  // every number with its inputs ("tables" as data where the run draws them)
  std::string markdown;  // the results page's section
  // The tables as data (title, columns, rows of cells with mean and interval, the paper's values
  // as their own columns): the JSON's "tables" where the run gives them (the dashboard's page
  // tables, paper value per cell), else the Markdown's (ResultReport).
  std::vector<ResultTable> tables;
};

// Output from a run's JSON, its Markdown and the Markdown's tables.
ExperimentOutput output_of(nlohmann::json json, std::string markdown, std::vector<ResultTable> tables);
// What a test ledger keeps of a run (models/core/test_ledger.h): its episode count, SR and SPL
// where it reports them, its tables, and the rows of a table measured on test data
// ("test_rows": Table 3's test table).
nlohmann::json ledger_record(const nlohmann::json& result);

// An experiment with its options read.
struct ExperimentPlan {
  std::string output_name;  // file stem of its Markdown and JSON: segdt, segdt_stop_confidence, lstde_houses, ...
  std::string describe;     // what it runs on, for a log: "200 generated val episodes"
  int threads = 2;
  // Checkpoints it evaluates on test-split scenes: each goes through its test ledger
  // (models/core/test_ledger.h) before anything runs, and is recorded once the results are in.
  std::vector<std::string> test_checkpoints;
  std::function<ExperimentOutput(const Progress&)> run;
  // Writes the Markdown into its section of a results page (sims/core/marked_section.h); empty
  // for a run that reports nothing (a choice on a selection split).
  std::function<void(const std::string& page, const std::string& markdown)> write_page;
};

struct ExperimentEntry {
  std::string name;
  std::string summary;
  std::string page;        // the results page it writes into by default
  nlohmann::json options;  // FieldTable schema: name, type, default, description, range, flag, path
  std::function<ExperimentPlan(const nlohmann::json& options, const OptionName& shown)> plan;
};

// An option that cannot work (a wrong value, a file that cannot be read); `key` names it, so a job
// refuses it naming its field.
class OptionError : public Error {
 public:
  OptionError(std::string key, const std::string& message) : Error(message), key(std::move(key)) {}
  std::string key;
};

// Reads the given options into a request that starts from `defaults`; each error is an OptionError
// whose message names the option as `shown` does.
template <class R>
R read_request(const FieldTable<R>& table, const nlohmann::json& given, const OptionName& shown, R defaults = {}) {
  for (const auto& [key, value] : given.items()) {
    try {
      table.read_one(key, value, defaults, shown(key));
    } catch (const Error& e) {
      throw OptionError(key, e.what());
    }
  }
  return defaults;
}

// Runs `read` (reading the file option `key` names), its errors as OptionErrors naming the option.
template <class F>
auto read_option_file(const std::string& key, const OptionName& shown, F read) {
  try {
    return read();
  } catch (const OptionError&) {
    throw;
  } catch (const Error& e) {
    throw OptionError(key, shown(key) + ": " + e.what());
  }
}

class ExperimentRegistry {
 public:
  void add(ExperimentEntry entry);
  const ExperimentEntry* find(const std::string& name) const;
  // Throws segnav::Error naming the unknown experiment and listing the known ones.
  const ExperimentEntry& get(const std::string& name) const;
  const std::vector<ExperimentEntry>& all() const { return entries_; }
  std::vector<std::string> names() const;

 private:
  std::vector<ExperimentEntry> entries_;
};

// segdt, lstde, embodiment (Tables 2 and 3 of the embodiment paper), world.
const ExperimentRegistry& builtin_experiments();

}  // namespace segnav::models::experiments
