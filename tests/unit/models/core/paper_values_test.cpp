// The papers' numbers compiled in from models/papers/*.json: every table reads, rows are found by
// the names our tables give them, a missing paper, table or row is an error naming it.
#include "models/core/paper_values.h"

#include <gtest/gtest.h>

#include <cmath>
#include <tuple>

#include "tests/support/error_of.h"

namespace segnav::models {
namespace {

using test::error_of;

TEST(PaperValues, EveryPapersTablesReadWithAValuePerColumn) {
  const auto names = paper_names();
  ASSERT_EQ(names, (std::vector<std::string>{"embodiment", "segdt"}));
  for (const auto& [paper, table, rows] : std::vector<std::tuple<std::string, std::string, std::size_t>>{
           {"segdt", "Table 1", 4}, {"segdt", "Table 2", 3}, {"segdt", "Table 3", 2},
           {"embodiment", "Table 2", 17}, {"embodiment", "Table 3", 5}}) {
    const auto& t = paper_table(paper, table);
    EXPECT_EQ(t.rows.size(), rows) << paper << " " << table;
    for (const auto& row : t.rows) {
      EXPECT_EQ(row.values.size(), t.columns.size()) << paper << " " << table << " " << row.ours;
      EXPECT_FALSE(row.paper_row.empty()) << "each row cites the paper's own label";
    }
  }
}

TEST(PaperValues, RowsAreFoundByOurNamesAndGapsAreEmpty) {
  EXPECT_EQ(paper_table("segdt", "Table 1").values("RNN with GT segmentation"), (std::vector<double>{49.1, 36.4, 58.5}));
  EXPECT_EQ(paper_table("segdt", "Table 1").row("RNN with GT segmentation").paper_row, "RL with RNN and GT segmentation");
  const auto gt = paper_table("segdt", "Table 2").values("ground-truth masks");
  ASSERT_EQ(gt.size(), 5u);
  EXPECT_TRUE(std::isnan(gt[0]) && std::isnan(gt[1])) << "the paper measures no mIoU on ground truth";
  EXPECT_DOUBLE_EQ(gt[2], 47.3);
  EXPECT_EQ(paper_table("segdt", "Table 1").find("Random"), nullptr);
  EXPECT_DOUBLE_EQ(paper_table("embodiment", "Table 2").values("mean").at(0), 0.597);
  EXPECT_EQ(paper_table("embodiment", "Table 3").values("optical_flow"), (std::vector<double>{0.211, 0.138}));
}

TEST(PaperValues, AMissingPaperTableOrRowIsAnErrorNamingIt) {
  EXPECT_NE(error_of([] { paper_table("habitat", "Table 1"); }).find("no paper 'habitat'"), std::string::npos);
  EXPECT_NE(error_of([] { paper_table("segdt", "Table 9"); }).find("models/papers/segdt.json: no Table 9"),
            std::string::npos);
  EXPECT_NE(error_of([] { paper_table("segdt", "Table 3").row("DD-PPO"); }).find("Table 3: no row for 'DD-PPO'"),
            std::string::npos);
}

}  // namespace
}  // namespace segnav::models
