// segnav experiment NAME: one subcommand per registered experiment (models/experiments/): a
// method's paper tables re-run in this world from shipped checkpoints, or the premises those
// methods rest on. Each command's flags are its experiment's option table (field_flags.h). Written
// as Markdown, JSON, CSV and LaTeX to a folder and into a results page (docs/results/).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/field_flags.h"
#include "backend/cli/provenance.h"
#include "models/core/result_tables.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/experiments/experiment.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

namespace ex = models::experiments;

// An experiment's checkpoints on test scenes go through their test ledgers
// (models/core/test_ledger.h): refused before any episode runs when evaluated on test before
// (unless --again gives a reason), recorded once the results are in.
class TestLedgerGuard {
 public:
  TestLedgerGuard(std::vector<std::string> checkpoints, std::string again)
      : checkpoints_(std::move(checkpoints)), again_(std::move(again)) {
    models::check_test_evaluation(checkpoints_, again_);
  }
  void record(const nlohmann::json& result) const {
    if (checkpoints_.empty()) return;
    models::record_test_evaluation(checkpoints_, command_line(), source_commit(), ex::ledger_record(result), again_);
    std::cerr << "recorded in the test ledger of " << checkpoints_.size() << " checkpoint(s)\n";
  }

 private:
  std::vector<std::string> checkpoints_;
  std::string again_;
};

// The tables as Markdown and JSON under `out` (NAME.md, NAME.json), their paper-ready forms
// (NAME.csv, NAME.tex), and the Markdown into the results page's section.
void write_experiment(const std::string& out, const ex::ExperimentPlan& plan, const ex::ExperimentOutput& result,
                      const std::string& page) {
  std::filesystem::create_directories(out);
  const auto path = [&](const char* ext) { return (std::filesystem::path(out) / (plan.output_name + ext)).string(); };
  std::ofstream(path(".md")) << result.markdown;
  std::ofstream(path(".json")) << result.json.dump(2) << "\n";
  const std::string caption = "Made by `" + command_line() + "` at commit " + source_commit() +
                              (result.json.contains("tables") ? "; percent" : "; numbers as in the results page");
  std::ofstream(path(".csv")) << models::tables_csv(result.tables, caption);
  std::ofstream(path(".tex")) << models::tables_latex(result.tables, caption);
  const bool to_page = !page.empty() && plan.write_page;
  if (to_page) plan.write_page(page, result.markdown);
  std::cout << result.markdown << "\nwrote " << path(".md") << ", " << path(".json") << ", " << path(".csv") << ", "
            << path(".tex") << (to_page ? " and the tables in " + page : "") << "\n";
}

void add_experiment(CLI::App& experiment, const ex::ExperimentEntry& entry) {
  auto* cmd = experiment.add_subcommand(entry.name, entry.summary);
  auto flags = std::make_shared<FieldFlags>();
  flags->add_all(*cmd, entry.options);
  auto out = std::make_shared<std::string>("out/experiments");
  auto page = std::make_shared<std::string>(entry.page);
  auto again = std::make_shared<std::string>();
  cmd->add_option("--out", *out, "folder for the tables as NAME.md, .json, .csv and .tex")->capture_default_str();
  cmd->add_option("--page,--readme", *page, "results page to write the tables into (empty: none)")->capture_default_str();
  cmd->add_option("--again", *again, "evaluate checkpoints on test-split scenes again, for this reason (recorded in their "
                                     "test ledgers; without it a second test evaluation is refused)");
  cmd->callback([&entry, flags, out, page, again] {
    const auto shown = [&entry](const std::string& key) {
      for (const auto& option : entry.options)
        if (option["name"] == key) return FieldFlags::flag_of(option);
      return "--" + key;
    };
    const auto plan = entry.plan(flags->given(), shown);
    models::configure_torch(plan.threads);
    const TestLedgerGuard ledger(plan.test_checkpoints, *again);
    const auto result = plan.run([](const std::string& line) { std::cerr << "run: " << line << std::endl; });
    ledger.record(result.json);
    write_experiment(*out, plan, result, *page);
  });
}

}  // namespace

void add_experiment_commands(CLI::App& app) {
  auto* experiment = app.add_subcommand("experiment", "re-run a method's paper tables in this world, or measure the premises they rest on");
  experiment->require_subcommand(1);
  for (const auto& entry : ex::builtin_experiments().all()) add_experiment(*experiment, entry);
}

}  // namespace segnav::backend::cli
