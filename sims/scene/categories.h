// The one semantic category table of segnav: Matterport's mpcat40 (ids 0..41, where 1..40 are the
// forty object/stuff classes, 0 is void and 41 unlabeled), and the mapping of free-text category
// names (from scene files, HM3D semantic tables, sidecar JSON) onto it.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

namespace segnav::sim {

using CategoryId = std::uint8_t;

struct CategoryInfo {
  CategoryId id;
  std::string_view name;
  std::array<std::uint8_t, 3> color;  // mpcat40 palette, for colourised semantic images
};

inline constexpr int kCategoryCount = 42;

namespace category {
inline constexpr CategoryId kVoid = 0, kWall = 1, kFloor = 2, kChair = 3, kDoor = 4, kTable = 5,
                            kPicture = 6, kCabinet = 7, kCushion = 8, kWindow = 9, kSofa = 10,
                            kBed = 11, kCurtain = 12, kChestOfDrawers = 13, kPlant = 14,
                            kSink = 15, kStairs = 16, kCeiling = 17, kToilet = 18, kStool = 19,
                            kTowel = 20, kMirror = 21, kTvMonitor = 22, kShower = 23,
                            kColumn = 24, kBathtub = 25, kCounter = 26, kFireplace = 27,
                            kLighting = 28, kBeam = 29, kRailing = 30, kShelving = 31,
                            kBlinds = 32, kGymEquipment = 33, kSeating = 34, kBoardPanel = 35,
                            kFurniture = 36, kAppliances = 37, kClothes = 38, kObjects = 39,
                            kMisc = 40, kUnlabeled = 41;
}  // namespace category

// The six ObjectNav goal categories (Habitat ObjectNav challenge / SegDT).
inline constexpr std::array<CategoryId, 6> kGoalCategories = {
    category::kChair, category::kBed, category::kPlant,
    category::kToilet, category::kTvMonitor, category::kSofa};

const CategoryInfo& category_info(CategoryId id);

// Exact table name ("tv_monitor"), case-insensitive; nullopt when it is not a table name.
std::optional<CategoryId> category_from_table_name(std::string_view name);

// Maps a free-text name ("couch", "TV", "Office Chair", "chair_03", "bed.001") onto the table:
// the table names, then the alias file (sims/data/category_aliases.json, compiled in), then the
// same after stripping numeric/copy suffixes and trying each word. nullopt if nothing matches.
std::optional<CategoryId> category_from_name(std::string_view name);

bool is_goal_category(CategoryId id);

}  // namespace segnav::sim
