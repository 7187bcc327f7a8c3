// Paper-ready result tables: an experiment's tables as data, and their CSV and LaTeX (booktabs)
// forms. A table comes from either of an experiment's outputs:
//   - its JSON "tables" (what the dashboard's experiment page draws: per cell ours {mean, low,
//     high} and the paper's value, fractions), shown in percent as the page shows them;
//   - its Markdown (docs/results/*.md), each pipe table under the heading or bold line before it,
//     numbers as printed there.
// Every cell that holds an interval reads "mean [low, high]"; the paper's values stay a column of
// their own; a row's privileged inputs follow its name in brackets ("SAC [waypoints]").
// Torch-free.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace segnav::models {

struct TableCell {
  std::string text;  // as shown: "30.7 [24.0, 37.4]", "49.1", "—"
  std::optional<double> mean, low, high;
};

struct TableColumn {
  std::string name;
  bool paper = false;  // the paper's values
};

struct TableRow {
  std::string name;
  std::vector<std::string> privileged;  // inputs the agent reads that a deployed agent would not have
  std::vector<TableCell> cells;         // one per column
};

struct ResultTable {
  std::string title;
  std::string row_header = "row";
  std::vector<TableColumn> columns;
  std::vector<TableRow> rows;
};

// From an experiment JSON's "tables" (percent, one decimal; a paper column after each column).
std::vector<ResultTable> tables_from_json(const nlohmann::json& tables);
// Every pipe table of a Markdown text. A header naming "paper" marks a paper column.
std::vector<ResultTable> tables_from_markdown(const std::string& markdown);
// A "mean [low, high]" / plain-number / other cell as a TableCell.
TableCell parse_table_cell(const std::string& text);

// One CSV of all tables, tidy (one line per cell): table,row,column,cell,mean,low,high, after a
// "# caption" comment line (pandas: read_csv(..., comment='#')).
std::string tables_csv(const std::vector<ResultTable>& tables, const std::string& caption);
// One LaTeX table environment per table: a booktabs tabular with the caption, which names
// `caption` (command and commit). Needs \usepackage{booktabs}.
std::string tables_latex(const std::vector<ResultTable>& tables, const std::string& caption);
// Text for LaTeX: its special characters escaped, `code` in typewriter, the Unicode signs the
// tables use (−, ×, ≥, ≤, ±, ε, ā, π̄, Δ) as math.
std::string latex_escape(const std::string& text);

}  // namespace segnav::models
