// The "experiment" job kind: `segnav experiment <name>` as a job, for every registered experiment
// (models/experiments/): SegDT's Tables 1-3, L-sTDE's Table 1, the embodiment paper's Tables 2 and
// 3, the premises in houses and apartments. Its fields are the experiments' option tables, each
// shown for the experiments that take it; files resolve on the server (checkpoints and configs
// from its folder or the source tree, episode files under DATA/episodes, data folders under DATA).
// It reports one "experiment" metric: the result's JSON with the tables as data where the
// experiment draws them (the dashboard's experiment page renders them) and its Markdown.
#include "backend/cli/provenance.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/experiments/experiment.h"
#include "sims/core/text.h"

namespace segnav::backend::jobs {
namespace {

namespace ex = models::experiments;

// The experiment's plan from a validated config: its options with files resolved. An error names
// the field it came from.
ex::ExperimentPlan plan_of(const nlohmann::json& config, const std::string& data_dir) {
  const auto& entry = ex::builtin_experiments().get(config["name"]);
  nlohmann::json options = nlohmann::json::object();
  for (const auto& option : entry.options) {
    const std::string key = option["name"];
    try {
      options[key] = resolve_file_field(option, config[key], data_dir);
    } catch (const Error& e) {
      throw ConfigError("config." + key, e.what());
    }
  }
  try {
    return entry.plan(options, [](const std::string& key) { return "config." + key; });
  } catch (const ex::OptionError& e) {
    throw ConfigError("config." + e.key, e.what());
  }
}

int run_experiment(JobContext& job) {
  const auto& c = job.config();
  const std::string name = c["name"];
  const auto plan = plan_of(c, job.data_dir());
  models::configure_torch(plan.threads);
  const std::string again = c["again"];
  models::check_test_evaluation(plan.test_checkpoints, again, "again");
  job.log("experiment " + name + " on " + plan.describe);
  const auto result = plan.run([&](const std::string& line) {
    job.log(line);
    if (job.stop_requested()) throw Error("stopped");
  });
  auto reported = result.json;
  if (!reported.contains("experiment")) reported["experiment"] = name;
  reported["markdown"] = result.markdown;
  reported["result_tables"] = models::tables_to_data(result.tables);
  job.metric("experiment", 0, reported);
  if (!plan.test_checkpoints.empty()) {
    models::record_test_evaluation(plan.test_checkpoints, "experiment job " + std::to_string(job.job_id()) + " " + name,
                                   cli::source_commit(), ex::ledger_record(result.json), again);
    job.log("recorded in the test ledger (" + models::test_ledger_file(plan.test_checkpoints.front()) + ")");
  }
  job.log(result.markdown);
  return 0;
}

// The job's own fields around the experiments' options.
struct ExperimentJobFields {
  std::string name, again;
};

const FieldTable<ExperimentJobFields>& job_table() {
  using R = ExperimentJobFields;
  static const auto names = ex::builtin_experiments().names();
  static const std::string help = "the experiment: " + joined(names, ", ");
  static const auto t = FieldTable<R>()
      .choice("name", &R::name, names, help.c_str())
      .add("again", &R::again,
           "evaluate checkpoints on test-split scenes again, for this reason (recorded in their test ledgers); without "
           "it a second test evaluation is refused");
  return t;
}

// The name, one field per option key of the experiments (shown with the experiments that take
// it), then `again`.
std::vector<FieldSpec> experiment_fields() {
  const auto& registry = ex::builtin_experiments();
  auto own = job_fields(job_table(), {registry.names().front(), ""});
  std::vector<FieldSpec> fields = {own.front()};
  for (const auto& entry : registry.all())
    for (auto& f : fields_from_schema(entry.options)) {
      if (std::any_of(fields.begin(), fields.end(), [&](const FieldSpec& g) { return g.name == f.name; })) continue;
      // The experiments that take it, each with its own help ("world: episodes generated per split").
      std::vector<std::string> takers, helps;
      bool same_help = true;
      for (const auto& other : registry.all())
        for (const auto& option : other.options)
          if (option["name"] == f.name) {
            const std::string help = option.value("description", "");
            takers.push_back(other.name);
            helps.push_back(other.name + ": " + help);
            same_help = same_help && help == f.description;
          }
      const bool for_some = takers.size() < registry.all().size();
      if (!same_help) f.description = joined(helps, "; ");
      else if (for_some) f.description = joined(takers, ", ") + ": " + f.description;
      if (for_some) f.shown_when = {"name", takers};
      fields.push_back(std::move(f));
    }
  fields.push_back(own.back());
  return fields;
}

}  // namespace

void register_experiment_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "experiment";
  kind.description =
      "Re-run a method's paper tables in this world (segnav experiment NAME): SegDT's Tables 1-3, L-sTDE's Table 1, the "
      "embodiment paper's Tables 2 and 3, or the premises in houses and apartments; ours with 95 % intervals beside "
      "the paper's numbers.";
  kind.fields = experiment_fields();
  // At submit: the options read (a wrong value names its field) and the test ledger checked.
  kind.complete = [](nlohmann::json& config, const std::string& data_dir) {
    const auto plan = plan_of(config, data_dir);
    try {
      models::check_test_evaluation(plan.test_checkpoints, config["again"].get<std::string>(), "again");
    } catch (const Error& e) {
      throw ConfigError("config.again", e.what());
    }
  };
  kind.run = run_experiment;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
