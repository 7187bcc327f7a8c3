// LayoutStatistics (procgen.h): category counts and co-occurrence per room kind, measured on scenes.
#include "sims/scene/procgen.h"

namespace segnav::sim {

// ---- Statistics --------------------------------------------------------------------------

namespace {
bool is_structure(CategoryId c) {
  return c == category::kWall || c == category::kFloor || c == category::kCeiling ||
         c == category::kDoor || c == category::kVoid || c == category::kUnlabeled;
}
}  // namespace

void LayoutStatistics::add(const Scene& scene) {
  ++scenes;
  std::vector<std::array<int, kCategoryCount>> counts(scene.rooms.size());
  for (auto& c : counts) c.fill(0);
  for (const auto& inst : scene.instances)
    if (inst.room >= 0 && inst.room < static_cast<int>(scene.rooms.size()) && inst.category < kCategoryCount)
      ++counts[inst.room][inst.category];
  for (std::size_t r = 0; r < scene.rooms.size(); ++r) {
    const int kind = static_cast<int>(scene.rooms[r].kind);
    if (kind < 0 || kind >= kRoomKindCount) continue;
    ++rooms[kind];
    for (int a = 0; a < kCategoryCount; ++a) {
      if (counts[r][a] == 0) continue;
      instances[kind][a] += counts[r][a];
      ++rooms_with[kind][a];
      if (is_structure(static_cast<CategoryId>(a))) continue;
      for (int b = 0; b < kCategoryCount; ++b)
        if (counts[r][b] > 0 && !is_structure(static_cast<CategoryId>(b))) ++co_occurrence[a][b];
    }
  }
}

nlohmann::json LayoutStatistics::to_json() const {
  nlohmann::json j;
  j["scenes"] = scenes;
  nlohmann::json kinds = nlohmann::json::object();
  for (int k = 0; k < kRoomKindCount; ++k) {
    nlohmann::json kj;
    kj["rooms"] = rooms[k];
    nlohmann::json inst = nlohmann::json::object(), with = nlohmann::json::object();
    for (int c = 0; c < kCategoryCount; ++c) {
      const std::string name(category_info(static_cast<CategoryId>(c)).name);
      if (instances[k][c]) inst[name] = instances[k][c];
      if (rooms_with[k][c]) with[name] = rooms_with[k][c];
    }
    kj["instances"] = inst;
    kj["rooms_with"] = with;
    kinds[room_kind_name(static_cast<RoomKind>(k))] = kj;
  }
  j["room_kinds"] = kinds;
  nlohmann::json co = nlohmann::json::object();
  for (int a = 0; a < kCategoryCount; ++a) {
    nlohmann::json row = nlohmann::json::object();
    for (int b = 0; b < kCategoryCount; ++b)
      if (co_occurrence[a][b]) row[std::string(category_info(static_cast<CategoryId>(b)).name)] = co_occurrence[a][b];
    if (!row.empty()) co[std::string(category_info(static_cast<CategoryId>(a)).name)] = row;
  }
  j["co_occurrence"] = co;
  return j;
}

}  // namespace segnav::sim
