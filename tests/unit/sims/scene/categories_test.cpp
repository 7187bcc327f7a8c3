#include "sims/scene/categories.h"

#include <gtest/gtest.h>

namespace segnav::sim {
namespace {

TEST(Categories, TableIsMpcat40) {
  EXPECT_EQ(category_info(category::kChair).name, "chair");
  EXPECT_EQ(category_info(category::kTvMonitor).name, "tv_monitor");
  EXPECT_EQ(category_info(category::kMisc).name, "misc");
  for (int id = 0; id < kCategoryCount; ++id) EXPECT_EQ(category_info(static_cast<CategoryId>(id)).id, id);
}

TEST(Categories, GoalCategoriesAreTheSixObjectNavGoals) {
  for (auto id : {category::kChair, category::kBed, category::kPlant, category::kToilet,
                  category::kTvMonitor, category::kSofa})
    EXPECT_TRUE(is_goal_category(id));
  EXPECT_FALSE(is_goal_category(category::kWall));
}

TEST(Categories, FreeTextNamesMapOntoTheTable) {
  EXPECT_EQ(category_from_name("couch"), category::kSofa);
  EXPECT_EQ(category_from_name("TV"), category::kTvMonitor);
  EXPECT_EQ(category_from_name("chair.001"), category::kChair);
  EXPECT_EQ(category_from_name("Office_Chair 3"), category::kChair);
  EXPECT_EQ(category_from_name("bedroom_1/bed_0"), category::kBed);
  EXPECT_EQ(category_from_name("potted plant"), category::kPlant);
  EXPECT_EQ(category_from_name("chest_of_drawers#4"), category::kChestOfDrawers);
  EXPECT_EQ(category_from_name("blob_7"), std::nullopt);
  EXPECT_EQ(category_from_name(""), std::nullopt);
}

TEST(Categories, TableNamesAreExact) {
  EXPECT_EQ(category_from_table_name("Tv_Monitor"), category::kTvMonitor);
  EXPECT_EQ(category_from_table_name("couch"), std::nullopt);
}

}  // namespace
}  // namespace segnav::sim
