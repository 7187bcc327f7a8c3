// The papers' reported numbers as data: models/papers/<paper>.json, compiled into the library so
// that no run depends on the source tree. Each table cites the paper's table, each row the paper's
// own label beside the name this project's tables give it; a value the paper does not report is
// empty. Torch-free.
#pragma once

#include <optional>
#include <string>
#include <vector>

namespace segnav::models {

struct PaperRow {
  std::string paper_row;  // as the paper labels it
  std::string ours;       // the row of our table it stands beside
  std::vector<std::optional<double>> values;  // one per column
};

struct PaperTable {
  std::string paper, table, caption, unit;  // unit: "percent", "fraction", ...
  std::vector<std::string> columns;
  std::vector<PaperRow> rows;
  // The row whose `ours` is `name`; throws segnav::Error naming the paper, table and row.
  const PaperRow& row(const std::string& name) const;
  const PaperRow* find(const std::string& name) const;  // null: the paper has no such row
  // Its values with NaN where the paper has none.
  std::vector<double> values(const std::string& name) const;
};

// `paper` is the file's stem ("segdt", "embodiment"), `table` as the paper numbers it ("Table 1").
// Throws segnav::Error naming what is missing.
const PaperTable& paper_table(const std::string& paper, const std::string& table);
// The papers compiled in.
std::vector<std::string> paper_names();

}  // namespace segnav::models
