#include "models/core/paper_values.h"

#include <limits>
#include <map>
#include <nlohmann/json.hpp>

#include "sims/core/check.h"

namespace segnav::models {

// models/papers/*.json, by file stem (generated: paper_data.cpp.in).
const std::map<std::string, const char*>& paper_files();

namespace {

std::map<std::string, std::vector<PaperTable>> parse_papers() {
  std::map<std::string, std::vector<PaperTable>> out;
  for (const auto& [name, text] : paper_files()) {
    const std::string where = "models/papers/" + name + ".json";
    nlohmann::json j;
    try {
      j = nlohmann::json::parse(text);
      auto& tables = out[name];
      for (const auto& t : j.at("tables")) {
        PaperTable table;
        table.paper = j.at("paper").get<std::string>();
        table.table = t.at("table").get<std::string>();
        table.caption = t.value("caption", "");
        table.unit = t.value("unit", "");
        table.columns = t.at("columns").get<std::vector<std::string>>();
        for (const auto& r : t.at("rows")) {
          PaperRow row{r.at("paper_row").get<std::string>(), r.at("ours").get<std::string>(), {}};
          for (const auto& v : r.at("values")) row.values.push_back(v.is_null() ? std::nullopt : std::optional(v.get<double>()));
          SEGNAV_CHECK(row.values.size() == table.columns.size(),
                       where + ": " + table.table + " row '" + row.ours + "' has " + std::to_string(row.values.size()) +
                           " values for " + std::to_string(table.columns.size()) + " columns");
          table.rows.push_back(std::move(row));
        }
        tables.push_back(std::move(table));
      }
    } catch (const nlohmann::json::exception& e) {
      throw Error(where + ": " + e.what());
    }
  }
  return out;
}

const std::map<std::string, std::vector<PaperTable>>& papers() {
  static const auto parsed = parse_papers();
  return parsed;
}

}  // namespace

const PaperRow* PaperTable::find(const std::string& name) const {
  for (const auto& r : rows)
    if (r.ours == name) return &r;
  return nullptr;
}

const PaperRow& PaperTable::row(const std::string& name) const {
  if (const auto* r = find(name)) return *r;
  throw Error(paper + ", " + table + ": no row for '" + name + "'");
}

std::vector<double> PaperTable::values(const std::string& name) const {
  std::vector<double> out;
  for (const auto& v : row(name).values) out.push_back(v ? *v : std::numeric_limits<double>::quiet_NaN());
  return out;
}

const PaperTable& paper_table(const std::string& paper, const std::string& table) {
  const auto it = papers().find(paper);
  SEGNAV_CHECK(it != papers().end(), "no paper '" + paper + "' in models/papers/");
  for (const auto& t : it->second)
    if (t.table == table) return t;
  throw Error("models/papers/" + paper + ".json: no " + table);
}

std::vector<std::string> paper_names() {
  std::vector<std::string> out;
  for (const auto& [name, tables] : papers()) out.push_back(name);
  return out;
}

}  // namespace segnav::models
