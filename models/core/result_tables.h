// Paper-ready result tables: an experiment's tables as data, their one Markdown writer
// (ResultReport: a results page's section as prose and tables in order), and their CSV and LaTeX
// (booktabs) forms. Every experiment writes its section through ResultReport, so its tables are
// data (title, columns, rows of cells with mean and interval) before they are Markdown. A table
// also comes from:
//   - an experiment's JSON "tables" (what the dashboard's SegDT page draws: per cell ours {mean,
//     low, high} and the paper's value, fractions), shown in percent as the page shows them;
//   - Markdown written earlier (a results page, a job recorded before its tables were data), each
//     pipe table under the heading or bold line before it, numbers as printed there.
// Every cell that holds an interval reads "mean [low, high]"; the paper's values stay a column of
// their own; a row's privileged inputs follow its name in brackets ("SAC [waypoints]").
// Torch-free.
#pragma once

#include <deque>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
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
  std::string caption;  // Markdown that follows the bold title on its line: " Goal reaching.", " (val, 200 episodes)."
  std::string row_header = "row";
  std::vector<TableColumn> columns;
  std::vector<TableRow> rows;

  // A row of cells as printed; each cell's numbers are read from its text (parse_table_cell).
  // Missing cells are empty; more cells than columns is an error.
  TableRow& add_row(const std::string& name, const std::vector<std::string>& cells);
};

// A table with these columns; a column whose name says "paper" holds the paper's values.
ResultTable make_table(std::string title, std::string caption, std::string row_header,
                       const std::vector<std::string>& columns);
// "**title**caption", a blank line, the pipe table, a blank line. A '|' inside a cell is escaped.
std::string table_markdown(const ResultTable& table);

// The tables as JSON (what a job's metric carries as "result_tables") and back.
nlohmann::json tables_to_data(const std::vector<ResultTable>& tables);
std::vector<ResultTable> tables_from_data(const nlohmann::json& data);

// A results page's section: prose (streamed in with <<, Markdown, verbatim) and tables, in order.
// Its Markdown is the prose and each table's table_markdown; its tables are the data.
class ResultReport {
 public:
  template <class T>
  ResultReport& operator<<(const T& value) {
    prose_ << value;
    return *this;
  }
  // Appends a table after the prose so far; add its rows through the reference (valid for the
  // report's life).
  ResultTable& table(ResultTable table);
  // The prose and the tables in order; a blank line after each table unless it ends the report.
  std::string markdown() const;
  const std::deque<ResultTable>& tables() const { return tables_; }
  std::vector<ResultTable> table_list() const { return {tables_.begin(), tables_.end()}; }

 private:
  // Prose before each table (index k: before table k), then the prose after the last.
  std::vector<std::string> prose_before_;
  std::ostringstream prose_;
  std::deque<ResultTable> tables_;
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
