#include "models/core/result_tables.h"

#include <cstdio>
#include <cstring>
#include <regex>
#include <sstream>

#include "sims/core/check.h"
#include "sims/core/text.h"

namespace segnav::models {
namespace {

std::string percent(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.1f", 100 * v);
  return buffer;
}

// Cells of a Markdown table line "| a | b |".
std::vector<std::string> pipe_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::string t = trim(line);
  if (!t.empty() && t.front() == '|') t.erase(0, 1);
  if (!t.empty() && t.back() == '|') t.pop_back();
  std::string cell;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] == '\\' && i + 1 < t.size() && t[i + 1] == '|') {
      cell += '|';
      ++i;
    } else if (t[i] == '|') {
      cells.push_back(trim(cell));
      cell.clear();
    } else {
      cell += t[i];
    }
  }
  cells.push_back(trim(cell));
  return cells;
}

// A column of the paper's values: its name says "paper", in any case.
bool is_paper_column(const std::string& name) {
  std::string lower = name;
  for (auto& ch : lower) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return lower.find("paper") != std::string::npos;
}

// Markdown emphasis and code marks dropped: **a** -> a, `b` -> b.
std::string plain(std::string s) {
  for (const char* mark : {"**", "`"})
    for (std::size_t at; (at = s.find(mark)) != std::string::npos;) s.erase(at, std::strlen(mark));
  return s;
}

// The title a table's preceding line gives it: a heading's text, or a paragraph's bold lead.
std::string title_of(const std::string& line) {
  std::string t = trim(line);
  if (t.rfind('#', 0) == 0) return trim(t.substr(t.find_first_not_of('#')));
  if (t.rfind("**", 0) == 0) {
    const auto end = t.find("**", 2);
    if (end != std::string::npos) return trim(t.substr(2, end - 2));
  }
  t = plain(t);
  return t.size() > 90 ? t.substr(0, 87) + "..." : t;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string q = "\"";
  for (const char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

std::string number(const std::optional<double>& v) {
  if (!v) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", *v);
  return buffer;
}

std::string row_label(const TableRow& row) {
  std::string name = row.name;
  if (!row.privileged.empty()) {
    name += " [";
    for (std::size_t i = 0; i < row.privileged.size(); ++i) name += (i ? ", " : "") + row.privileged[i];
    name += "]";
  }
  return name;
}

}  // namespace

TableCell parse_table_cell(const std::string& text) {
  TableCell cell{trim(text), {}, {}, {}};
  // The tables print a minus as U+2212; read it as '-'.
  std::string t = std::regex_replace(plain(cell.text), std::regex("\xE2\x88\x92"), "-");
  static const std::regex interval(R"(^\s*([-+]?\d*\.?\d+(?:e[-+]?\d+)?)\s*\[\s*([-+]?\d*\.?\d+(?:e[-+]?\d+)?)\s*,\s*([-+]?\d*\.?\d+(?:e[-+]?\d+)?)\s*\]\s*$)");
  static const std::regex scalar(R"(^\s*([-+]?\d*\.?\d+(?:e[-+]?\d+)?)\s*$)");
  std::smatch m;
  if (std::regex_match(t, m, interval)) {
    cell.mean = std::stod(m[1].str());
    cell.low = std::stod(m[2].str());
    cell.high = std::stod(m[3].str());
  } else if (std::regex_match(t, m, scalar)) {
    cell.mean = std::stod(m[1].str());
  }
  return cell;
}

std::vector<ResultTable> tables_from_json(const nlohmann::json& tables) {
  std::vector<ResultTable> out;
  for (const auto& t : tables) {
    ResultTable table;
    table.title = t.value("title", std::string());
    for (const auto& c : t.at("columns")) {
      table.columns.push_back({c.get<std::string>(), false});
      table.columns.push_back({c.get<std::string>() + " (paper)", true});
    }
    for (const auto& r : t.at("rows")) {
      TableRow row;
      row.name = r.value("name", std::string());
      if (r.contains("privileged"))
        for (const auto& p : r["privileged"]) row.privileged.push_back(p.get<std::string>());
      for (const auto& c : r.at("cells")) {
        TableCell ours{"—", {}, {}, {}}, paper{"—", {}, {}, {}};
        const auto& o = c.value("ours", nlohmann::json());
        if (o.is_object() && o.contains("mean") && o["mean"].is_number()) {
          ours.mean = 100 * o["mean"].get<double>();
          ours.text = percent(o["mean"].get<double>());
          if (o.contains("low") && o["low"].is_number() && o.contains("high") && o["high"].is_number()) {
            ours.low = 100 * o["low"].get<double>();
            ours.high = 100 * o["high"].get<double>();
            ours.text += " [" + percent(o["low"].get<double>()) + ", " + percent(o["high"].get<double>()) + "]";
          }
        }
        if (c.contains("paper") && c["paper"].is_number()) {
          paper.mean = 100 * c["paper"].get<double>();
          paper.text = percent(c["paper"].get<double>());
        }
        row.cells.push_back(ours);
        row.cells.push_back(paper);
      }
      table.rows.push_back(std::move(row));
    }
    out.push_back(std::move(table));
  }
  return out;
}

std::vector<ResultTable> tables_from_markdown(const std::string& markdown) {
  std::vector<std::string> lines;
  std::stringstream in(markdown);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  static const std::regex separator(R"(^\s*\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?\s*$)");
  std::vector<ResultTable> out;
  for (std::size_t i = 0; i + 1 < lines.size(); ++i) {
    if (trim(lines[i]).rfind('|', 0) != 0 || !std::regex_match(lines[i + 1], separator)) continue;
    ResultTable table;
    for (std::size_t k = i; k-- > 0;)
      if (!trim(lines[k]).empty()) {
        table.title = title_of(lines[k]);
        break;
      }
    const auto header = pipe_cells(lines[i]);
    table.row_header = header.empty() || header[0].empty() ? "row" : plain(header[0]);
    for (std::size_t c = 1; c < header.size(); ++c) {
      table.columns.push_back({plain(header[c]), is_paper_column(header[c])});
    }
    std::size_t k = i + 2;
    for (; k < lines.size() && trim(lines[k]).rfind('|', 0) == 0; ++k) {
      const auto cells = pipe_cells(lines[k]);
      TableRow row;
      row.name = cells.empty() ? "" : plain(cells[0]);
      for (std::size_t c = 1; c <= table.columns.size(); ++c)
        row.cells.push_back(c < cells.size() ? parse_table_cell(cells[c]) : TableCell{"", {}, {}, {}});
      table.rows.push_back(std::move(row));
    }
    out.push_back(std::move(table));
    i = k - 1;
  }
  return out;
}

TableRow& ResultTable::add_row(const std::string& name, const std::vector<std::string>& cells) {
  SEGNAV_CHECK(cells.size() <= columns.size(), "table '" + title + "': row '" + name + "' has " +
                                                   std::to_string(cells.size()) + " cells for " +
                                                   std::to_string(columns.size()) + " columns");
  TableRow row;
  row.name = name;
  for (std::size_t c = 0; c < columns.size(); ++c)
    row.cells.push_back(c < cells.size() ? parse_table_cell(cells[c]) : TableCell{"", {}, {}, {}});
  rows.push_back(std::move(row));
  return rows.back();
}

ResultTable make_table(std::string title, std::string caption, std::string row_header,
                       const std::vector<std::string>& columns) {
  ResultTable table;
  table.title = std::move(title);
  table.caption = std::move(caption);
  table.row_header = std::move(row_header);
  for (const auto& name : columns) table.columns.push_back({name, is_paper_column(name)});
  return table;
}

namespace {

// " a |" for a cell, " |" for an empty one; '|' escaped.
std::string pipe_cell(const std::string& text) {
  if (text.empty()) return " |";
  std::string out = " ";
  for (const char c : text) out += c == '|' ? std::string("\\|") : std::string(1, c);
  return out + " |";
}

}  // namespace

std::string table_markdown(const ResultTable& t) {
  std::string out = "**" + t.title + "**" + t.caption + "\n\n|" + pipe_cell(t.row_header);
  for (const auto& c : t.columns) out += pipe_cell(c.name);
  out += "\n|---|";
  for (std::size_t c = 0; c < t.columns.size(); ++c) out += "---|";
  out += "\n";
  for (const auto& r : t.rows) {
    out += "|" + pipe_cell(row_label(r));
    for (const auto& cell : r.cells) out += pipe_cell(cell.text);
    out += "\n";
  }
  return out + "\n";
}

nlohmann::json tables_to_data(const std::vector<ResultTable>& tables) {
  nlohmann::json out = nlohmann::json::array();
  auto number = [](const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); };
  for (const auto& t : tables) {
    nlohmann::json columns = nlohmann::json::array(), rows = nlohmann::json::array();
    for (const auto& c : t.columns) columns.push_back({{"name", c.name}, {"paper", c.paper}});
    for (const auto& r : t.rows) {
      nlohmann::json cells = nlohmann::json::array();
      for (const auto& c : r.cells)
        cells.push_back({{"text", c.text}, {"mean", number(c.mean)}, {"low", number(c.low)}, {"high", number(c.high)}});
      rows.push_back({{"name", r.name}, {"privileged", r.privileged}, {"cells", cells}});
    }
    out.push_back({{"title", t.title}, {"caption", t.caption}, {"row_header", t.row_header}, {"columns", columns},
                   {"rows", rows}});
  }
  return out;
}

std::vector<ResultTable> tables_from_data(const nlohmann::json& data) {
  std::vector<ResultTable> out;
  auto number = [](const nlohmann::json& v) { return v.is_number() ? std::optional<double>(v.get<double>()) : std::nullopt; };
  for (const auto& t : data) {
    ResultTable table;
    table.title = t.at("title").get<std::string>();
    table.caption = t.value("caption", std::string());
    table.row_header = t.value("row_header", std::string("row"));
    for (const auto& c : t.at("columns")) table.columns.push_back({c.at("name").get<std::string>(), c.value("paper", false)});
    for (const auto& r : t.at("rows")) {
      TableRow row;
      row.name = r.at("name").get<std::string>();
      if (r.contains("privileged"))
        for (const auto& p : r["privileged"]) row.privileged.push_back(p.get<std::string>());
      for (const auto& c : r.at("cells"))
        row.cells.push_back({c.value("text", std::string()), number(c.value("mean", nlohmann::json())),
                             number(c.value("low", nlohmann::json())), number(c.value("high", nlohmann::json()))});
      table.rows.push_back(std::move(row));
    }
    out.push_back(std::move(table));
  }
  return out;
}

ResultTable& ResultReport::table(ResultTable table) {
  prose_before_.push_back(prose_.str());
  prose_.str("");
  tables_.push_back(std::move(table));
  return tables_.back();
}

std::string ResultReport::markdown() const {
  std::string out;
  for (std::size_t k = 0; k < tables_.size(); ++k) out += prose_before_[k] + table_markdown(tables_[k]);
  const std::string tail = prose_.str();
  if (tail.empty() && !tables_.empty()) out.pop_back();  // a section that ends with a table ends with its last row
  return out + tail;
}

std::string tables_csv(const std::vector<ResultTable>& tables, const std::string& caption) {
  std::string out = "# " + caption + "\n";
  out += "table,row,column,cell,mean,low,high\n";
  for (const auto& t : tables)
    for (const auto& r : t.rows)
      for (std::size_t c = 0; c < t.columns.size() && c < r.cells.size(); ++c) {
        const auto& cell = r.cells[c];
        out += csv_field(t.title) + "," + csv_field(row_label(r)) + "," + csv_field(t.columns[c].name) + "," +
               csv_field(cell.text) + "," + number(cell.mean) + "," + number(cell.low) + "," + number(cell.high) + "\n";
      }
  return out;
}

std::string latex_escape(const std::string& text) {
  static const std::vector<std::pair<std::string, std::string>> unicode = {
      {"\xE2\x88\x92", "$-$"}, {"\xC3\x97", "$\\times$"}, {"\xE2\x89\xA5", "$\\geq$"}, {"\xE2\x89\xA4", "$\\leq$"},
      {"\xC2\xB1", "$\\pm$"}, {"\xCE\xB5", "$\\varepsilon$"}, {"a\xCC\x84", "$\\bar{a}$"}, {"\xC4\x81", "$\\bar{a}$"},
      {"\xCF\x80\xCC\x84", "$\\bar{\\pi}$"}, {"\xCF\x80", "$\\pi$"}, {"\xCE\x94", "$\\Delta$"}, {"\xE2\x80\x94", "---"},
      {"\xE2\x80\x93", "--"}, {"\xC2\xB0", "$^\\circ$"}, {"\xE2\x86\x92", "$\\rightarrow$"}, {"\xE2\x80\x89", "\\,"}};
  std::string out;
  bool code = false;  // inside `...`: typewriter
  for (std::size_t i = 0; i < text.size();) {
    if (text[i] == '`') {
      out += code ? "}" : "\\texttt{";
      code = !code;
      ++i;
      continue;
    }
    bool replaced = false;
    for (const auto& [from, to] : unicode)
      if (text.compare(i, from.size(), from) == 0) {
        out += to;
        i += from.size();
        replaced = true;
        break;
      }
    if (replaced) continue;
    const char c = text[i++];
    switch (c) {
      case '\\': out += "\\textbackslash{}"; break;
      case '&': case '%': case '$': case '#': case '_': case '{': case '}': out += std::string("\\") + c; break;
      case '~': out += "\\textasciitilde{}"; break;
      case '^': out += "\\textasciicircum{}"; break;
      default: out += c;
    }
  }
  if (code) out += "}";
  return out;
}

std::string tables_latex(const std::vector<ResultTable>& tables, const std::string& caption) {
  std::string out = "% " + caption + "\n% Needs \\usepackage{booktabs}.\n";
  for (const auto& t : tables) {
    out += "\\begin{table}[t]\n\\centering\n\\caption{" + latex_escape(t.title) +
           ". A cell with an interval reads mean [95\\,\\% interval]; paper columns hold the paper's values. " + latex_escape(caption) + "}\n";
    out += "\\begin{tabular}{l" + std::string(t.columns.size(), 'r') + "}\n\\toprule\n";
    out += latex_escape(t.row_header);
    for (const auto& c : t.columns) out += " & " + latex_escape(c.name);
    out += " \\\\\n\\midrule\n";
    for (const auto& r : t.rows) {
      out += latex_escape(row_label(r));
      for (std::size_t c = 0; c < t.columns.size(); ++c) out += " & " + (c < r.cells.size() ? latex_escape(r.cells[c].text) : "");
      out += " \\\\\n";
    }
    out += "\\bottomrule\n\\end{tabular}\n\\end{table}\n\n";
  }
  return out;
}

}  // namespace segnav::models
