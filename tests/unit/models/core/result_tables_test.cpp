// Paper-ready tables: from an experiment's JSON and from its Markdown, to CSV and LaTeX.
#include "models/core/result_tables.h"

#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "sims/core/check.h"

namespace segnav::models {
namespace {

nlohmann::json page_tables() {
  return nlohmann::json::parse(R"([{
    "title": "Table 1",
    "columns": ["SR", "SPL"],
    "rows": [
      {"name": "RNN with GT segmentation", "cells": [
        {"ours": {"mean": 0.94, "low": 0.894, "high": 0.976}, "paper": 0.491},
        {"ours": {"mean": 0.838, "low": 0.788, "high": 0.878}, "paper": null}]},
      {"name": "SAC", "privileged": ["waypoints"], "cells": [
        {"ours": null, "paper": 0.5},
        {"ours": {"mean": 0.81}, "paper": null}]}
    ]}])");
}

TEST(ResultTables, ThePagesTablesReadInPercentWithAPaperColumnAfterEachColumn) {
  const auto tables = tables_from_json(page_tables());
  ASSERT_EQ(tables.size(), 1u);
  const auto& t = tables[0];
  ASSERT_EQ(t.columns.size(), 4u);
  EXPECT_EQ(t.columns[1].name, "SR (paper)");
  EXPECT_TRUE(t.columns[1].paper);
  EXPECT_FALSE(t.columns[2].paper);
  EXPECT_EQ(t.rows[0].cells[0].text, "94.0 [89.4, 97.6]");
  EXPECT_DOUBLE_EQ(*t.rows[0].cells[0].low, 89.4);
  EXPECT_EQ(t.rows[0].cells[1].text, "49.1");
  EXPECT_EQ(t.rows[0].cells[3].text, "—");
  EXPECT_EQ(t.rows[1].cells[0].text, "—");
  EXPECT_EQ(t.rows[1].cells[2].text, "81.0");
  EXPECT_EQ(t.rows[1].privileged, std::vector<std::string>{"waypoints"});
}

TEST(ResultTables, TheLatexTableIsBooktabsWithTheCaptionAndEscapedText) {
  const std::string latex = tables_latex(tables_from_json(page_tables()), "Made by `segnav experiment segdt` at commit abc1234");
  const std::string expected =
      "% Made by `segnav experiment segdt` at commit abc1234\n"
      "% Needs \\usepackage{booktabs}.\n"
      "\\begin{table}[t]\n"
      "\\centering\n"
      "\\caption{Table 1. A cell with an interval reads mean [95\\,\\% interval]; paper columns hold the paper's values. Made by "
      "\\texttt{segnav experiment segdt} at commit abc1234}\n"
      "\\begin{tabular}{lrrrr}\n"
      "\\toprule\n"
      "row & SR & SR (paper) & SPL & SPL (paper) \\\\\n"
      "\\midrule\n"
      "RNN with GT segmentation & 94.0 [89.4, 97.6] & 49.1 & 83.8 [78.8, 87.8] & --- \\\\\n"
      "SAC [waypoints] & --- & 50.0 & 81.0 & --- \\\\\n"
      "\\bottomrule\n"
      "\\end{tabular}\n"
      "\\end{table}\n\n";
  EXPECT_EQ(latex, expected);
  EXPECT_EQ(latex_escape("a_b & 5% #1 {x} −0.02 ≥ ε ā `p.pt`"),
            "a\\_b \\& 5\\% \\#1 \\{x\\} $-$0.02 $\\geq$ $\\varepsilon$ $\\bar{a}$ \\texttt{p.pt}");

  // Where a TeX is installed, the table compiles.
  if (std::system("command -v pdflatex > /dev/null 2>&1") != 0) return;
  const auto dir = std::filesystem::temp_directory_path() / ("segnav-latex-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "t.tex") << "\\documentclass{article}\\usepackage{booktabs}\\begin{document}\n" << latex
                               << "\\end{document}\n";
  const int status = std::system(("cd " + dir.string() + " && pdflatex -interaction=nonstopmode -halt-on-error t.tex > /dev/null").c_str());
  EXPECT_EQ(status, 0) << "pdflatex failed on the table; see " << (dir / "t.log");
  if (status == 0) std::filesystem::remove_all(dir);
}

TEST(ResultTables, MarkdownTablesKeepTheirTitlesPaperColumnsAndIntervals) {
  const std::string md =
      "Some text.\n\n"
      "### Table 1: ObjectGoal\n\n"
      "| method | SR | SPL | paper SR / SPL |\n"
      "|---|---|---|---|\n"
      "| **Random** | 0.145 [0.091, 0.206] | 0.076 | — |\n"
      "| sTDE − a | −0.005 [−0.015, 0] | `x` | 49.1 / 36.4 |\n"
      "\n"
      "**epsilon sweep, val-select** (setting III)\n\n"
      "| form | epsilon |\n"
      "|:---|---:|\n"
      "| paper | 2 |\n";
  const auto tables = tables_from_markdown(md);
  ASSERT_EQ(tables.size(), 2u);
  EXPECT_EQ(tables[0].title, "Table 1: ObjectGoal");
  EXPECT_EQ(tables[0].row_header, "method");
  ASSERT_EQ(tables[0].columns.size(), 3u);
  EXPECT_TRUE(tables[0].columns[2].paper);
  EXPECT_FALSE(tables[0].columns[0].paper);
  ASSERT_EQ(tables[0].rows.size(), 2u);
  EXPECT_EQ(tables[0].rows[0].name, "Random");
  EXPECT_DOUBLE_EQ(*tables[0].rows[0].cells[0].mean, 0.145);
  EXPECT_DOUBLE_EQ(*tables[0].rows[0].cells[0].high, 0.206);
  EXPECT_DOUBLE_EQ(*tables[0].rows[0].cells[1].mean, 0.076);
  EXPECT_FALSE(tables[0].rows[0].cells[1].low.has_value());
  EXPECT_DOUBLE_EQ(*tables[0].rows[1].cells[0].mean, -0.005);
  EXPECT_DOUBLE_EQ(*tables[0].rows[1].cells[0].low, -0.015);
  EXPECT_FALSE(tables[0].rows[1].cells[2].mean.has_value());
  EXPECT_EQ(tables[0].rows[1].cells[2].text, "49.1 / 36.4");
  EXPECT_EQ(tables[1].title, "epsilon sweep, val-select");
  EXPECT_EQ(tables[1].rows[0].cells[0].text, "2");

  const std::string csv = tables_csv(tables, "Made by `segnav experiment lstde`");
  EXPECT_EQ(csv.substr(0, csv.find('\n', csv.find('\n') + 1) + 1),
            "# Made by `segnav experiment lstde`\ntable,row,column,cell,mean,low,high\n");
  EXPECT_NE(csv.find("Table 1: ObjectGoal,Random,SR,\"0.145 [0.091, 0.206]\",0.145,0.091,0.206\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("Table 1: ObjectGoal,sTDE − a,paper SR / SPL,49.1 / 36.4,,,\n"), std::string::npos) << csv;
}

// The one Markdown writer: prose and tables in order, each table under its bold title, cells'
// numbers read from their text, and what it writes reads back as the same tables.
TEST(ResultTables, AReportWritesItsTablesAsMarkdownThatReadsBackAsTheSameTables) {
  ResultReport report;
  report << "Produced by a test.\n\n";
  auto& t1 = report.table(make_table("Table 1, val", " (200 episodes).", "setting", {"a SR", "sTDE − a SR", "paper SR"}));
  t1.add_row("I", {"0.303 ± 0.048", "−0.005 [−0.015, 0.010]", "0.71"});
  t1.add_row("random", {"0.020"});
  report << "Between the tables.\n\n";
  auto& t2 = report.table(make_table("epsilon sweep", ":", "form", {"epsilon"}));
  t2.add_row("a|b", {"2"});
  report << "After.\n";
  EXPECT_EQ(report.markdown(),
            "Produced by a test.\n\n"
            "**Table 1, val** (200 episodes).\n\n"
            "| setting | a SR | sTDE − a SR | paper SR |\n|---|---|---|---|\n"
            "| I | 0.303 ± 0.048 | −0.005 [−0.015, 0.010] | 0.71 |\n"
            "| random | 0.020 | | |\n\n"
            "Between the tables.\n\n"
            "**epsilon sweep**:\n\n| form | epsilon |\n|---|---|\n| a\\|b | 2 |\n\n"
            "After.\n");
  ASSERT_EQ(report.tables().size(), 2u);
  const auto& data = report.tables()[0];
  EXPECT_TRUE(data.columns[2].paper);
  EXPECT_FALSE(data.columns[1].paper);
  EXPECT_DOUBLE_EQ(*data.rows[0].cells[1].low, -0.015);
  EXPECT_FALSE(data.rows[0].cells[0].mean.has_value()) << "a mean ± std is text, not an interval";
  EXPECT_EQ(data.rows[1].cells[2].text, "");

  const auto back = tables_from_markdown(report.markdown());
  ASSERT_EQ(back.size(), 2u);
  for (std::size_t k = 0; k < back.size(); ++k) {
    const auto& ours = report.tables()[k];
    EXPECT_EQ(back[k].title, ours.title);
    EXPECT_EQ(back[k].row_header, ours.row_header);
    ASSERT_EQ(back[k].rows.size(), ours.rows.size());
    for (std::size_t r = 0; r < ours.rows.size(); ++r) {
      EXPECT_EQ(back[k].rows[r].name, ours.rows[r].name);
      for (std::size_t c = 0; c < ours.columns.size(); ++c) EXPECT_EQ(back[k].rows[r].cells[c].text, ours.rows[r].cells[c].text);
    }
  }
  // As a job's metric carries them, and back.
  const auto again = tables_from_data(tables_to_data(report.table_list()));
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0].caption, " (200 episodes).");
  EXPECT_EQ(table_markdown(again[0]), table_markdown(report.tables()[0]));
  EXPECT_DOUBLE_EQ(*again[0].rows[0].cells[1].high, 0.010);

  EXPECT_THROW(t2.add_row("x", {"1", "2"}), Error) << "more cells than columns";

  // A report that ends with a table ends with its last row.
  ResultReport last;
  last.table(make_table("T", ".", "row", {"a"})).add_row("r", {"1"});
  EXPECT_EQ(last.markdown(), "**T**.\n\n| row | a |\n|---|---|\n| r | 1 |\n");
}

}  // namespace
}  // namespace segnav::models
