// Tests of the procedural apartment generator: determinism, no overlapping furniture, every room
// reachable for a 0.18 m agent, room contents by kind, and the layout statistics.
//
// The geometric checks work from the scene's triangles only (not from generator internals), so
// they would catch a generator that says one thing and builds another.
#include "sims/scene/procgen.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "sims/core/check.h"
#include "tests/unit/sims/scene_checks.h"

namespace segnav::sim {
namespace {

using namespace testing_checks;

ApartmentConfig with_rooms(int n) {
  ApartmentConfig c;
  c.rooms = n;
  return c;
}

TEST(Procgen, SameSeedGivesTheSameSceneBitForBit) {
  for (std::uint64_t seed : {0ULL, 7ULL, 123456789ULL}) {
    const Scene a = generate_apartment(seed), b = generate_apartment(seed);
    ASSERT_EQ(a.positions.size(), b.positions.size());
    EXPECT_EQ(a.name, b.name);
    EXPECT_TRUE(std::equal(a.positions.begin(), a.positions.end(), b.positions.begin(),
                           [](const auto& p, const auto& q) { return p == q; }));
    EXPECT_TRUE(std::equal(a.colors.begin(), a.colors.end(), b.colors.begin(),
                           [](const auto& p, const auto& q) { return p == q; }));
    EXPECT_EQ(a.triangles, b.triangles);
    EXPECT_EQ(a.triangle_instance, b.triangle_instance);
    ASSERT_EQ(a.instances.size(), b.instances.size());
    for (std::size_t i = 0; i < a.instances.size(); ++i) {
      EXPECT_EQ(a.instances[i].name, b.instances[i].name);
      EXPECT_EQ(a.instances[i].category, b.instances[i].category);
      EXPECT_EQ(a.instances[i].room, b.instances[i].room);
      EXPECT_EQ(a.instances[i].material.color, b.instances[i].material.color);
      EXPECT_EQ(a.instances[i].material.color2, b.instances[i].material.color2);
      EXPECT_EQ(a.instances[i].material.pattern, b.instances[i].material.pattern);
      EXPECT_EQ(a.instances[i].material.pattern_scale, b.instances[i].material.pattern_scale);
    }
    ASSERT_EQ(a.rooms.size(), b.rooms.size());
    for (std::size_t r = 0; r < a.rooms.size(); ++r) {
      EXPECT_EQ(a.rooms[r].name, b.rooms[r].name);
      EXPECT_EQ(a.rooms[r].min_xz, b.rooms[r].min_xz);
      EXPECT_EQ(a.rooms[r].max_xz, b.rooms[r].max_xz);
    }
  }
}

TEST(Procgen, DifferentSeedsGiveDifferentScenes) {
  const Scene a = generate_apartment(1, with_rooms(5)), b = generate_apartment(2, with_rooms(5));
  const bool same = a.positions.size() == b.positions.size() &&
                    std::equal(a.positions.begin(), a.positions.end(), b.positions.begin(),
                               [](const auto& p, const auto& q) { return p == q; });
  EXPECT_FALSE(same);
  EXPECT_EQ(a.name, "apt_1");
  EXPECT_EQ(apartment_name(42), "apt_42");
}

TEST(Procgen, ScenesAreValidWithRoomsAndUniqueNames) {
  for (int n = 1; n <= 6; ++n)
    for (std::uint64_t seed = 0; seed < 30; ++seed) {
      const Scene s = generate_apartment(seed, with_rooms(n));
      ASSERT_NO_THROW(s.validate(s.name));
      ASSERT_EQ(static_cast<int>(s.rooms.size()), n) << s.name;
      std::set<std::string> names;
      for (const auto& inst : s.instances) {
        EXPECT_TRUE(names.insert(inst.name).second) << "duplicate " << inst.name;
        ASSERT_GE(inst.room, 0) << inst.name;
        ASSERT_LT(inst.room, n) << inst.name;
        EXPECT_EQ(inst.name.rfind(s.rooms[inst.room].name + "/", 0), 0u) << inst.name;
      }
      const Bounds b = s.bounds();
      EXPECT_GE(b.min.y(), -1e-4f);
      for (int r = 0; r < n; ++r) {
        EXPECT_TRUE(room_has(s, r, category::kWall));
        EXPECT_TRUE(room_has(s, r, category::kFloor));
        EXPECT_TRUE(room_has(s, r, category::kCeiling));
        const auto& room = s.rooms[r];
        const float w = room.max_xz.x() - room.min_xz.x(), d = room.max_xz.y() - room.min_xz.y();
        EXPECT_GE(std::min(w, d), ApartmentConfig{}.min_room_size - 1e-3f) << room.name;
      }
    }
}

TEST(Procgen, RoomCountDrawnFromTheSeedCoversTheRange) {
  std::set<std::size_t> counts;
  for (std::uint64_t seed = 0; seed < 60; ++seed) counts.insert(generate_apartment(seed).rooms.size());
  EXPECT_EQ(*counts.begin(), 1u);
  EXPECT_EQ(*counts.rbegin(), 6u);
}

TEST(Procgen, FloorStandingObjectsNeverOverlapAndStayInsideTheirRoom) {
  for (int n = 1; n <= 6; ++n)
    for (std::uint64_t seed = 0; seed < 30; ++seed) {
      const Scene s = generate_apartment(seed, with_rooms(n));
      for (const auto& [i, j] : overlapping_pairs(s))
        ADD_FAILURE() << s.name << ": " << s.instances[i].name << " overlaps " << s.instances[j].name;
      const auto boxes = instance_boxes(s);
      for (std::size_t i = 0; i < boxes.size(); ++i) {
        if (is_structure(s.instances[i].category)) continue;
        const auto& room = s.rooms[s.instances[i].room];
        const float ht = ApartmentConfig{}.wall_thickness / 2 - 1e-3f;
        EXPECT_TRUE(boxes[i].min.x() >= room.min_xz.x() + ht && boxes[i].max.x() <= room.max_xz.x() - ht &&
                    boxes[i].min.z() >= room.min_xz.y() + ht && boxes[i].max.z() <= room.max_xz.y() - ht)
            << s.name << ": " << s.instances[i].name << " is in a wall or outside its room";
      }
    }
}

TEST(Procgen, OverlapCheckCatchesAnOverlap) {
  // The check itself must be able to fail: two boxes on the floor, one through the other.
  Scene s;
  s.rooms.push_back({RoomKind::kBedroom, "bedroom_1", {0, 0}, {4, 4}});
  const int a = s.add_instance({"bedroom_1/bed_0", category::kBed, 0, {}});
  const int b = s.add_instance({"bedroom_1/chair_0", category::kChair, 0, {}});
  s.add_box(a, {1, 0.25f, 1}, {0.5f, 0.25f, 1}, 0, {1, 1, 1});
  s.add_box(b, {1.4f, 0.4f, 1.5f}, {0.25f, 0.4f, 0.25f}, 0, {1, 1, 1});
  EXPECT_EQ(overlapping_pairs(s).size(), 1u);
}

TEST(Procgen, EveryRoomIsReachableThroughDoorways) {
  for (int n = 1; n <= 6; ++n)
    for (std::uint64_t seed = 0; seed < 30; ++seed) {
      const Scene s = generate_apartment(seed, with_rooms(n));
      const auto share = reachable_share(s);
      for (int r = 0; r < n; ++r)
        EXPECT_GE(share[r], 0.6f) << s.name << " (" << n << " rooms): " << s.rooms[r].name
                                  << " is cut off from the rest";
    }
}

TEST(Procgen, ReachabilityCheckCatchesAClosedRoom) {
  // Two rooms with a full wall between them and no doorway: the check must say so.
  Scene s;
  s.rooms.push_back({RoomKind::kBedroom, "bedroom_1", {0, 0}, {3, 3}});
  s.rooms.push_back({RoomKind::kOffice, "office_1", {3, 0}, {6, 3}});
  const int w = s.add_instance({"bedroom_1/wall_0", category::kWall, 0, {}});
  s.add_box(w, {3, 1.3f, 1.5f}, {0.05f, 1.3f, 1.6f}, 0, {1, 1, 1});
  const int f = s.add_instance({"bedroom_1/floor_0", category::kFloor, 0, {}});
  s.add_quad(f, {-0.1f, 0, -0.1f}, {-0.1f, 0, 3.1f}, {6.1f, 0, 3.1f}, {6.1f, 0, -0.1f}, {1, 1, 1});
  const auto share = reachable_share(s);
  EXPECT_LT(std::min(share[0], share[1]), 0.6f);
}

TEST(Procgen, RoomsHoldWhatTheirKindNeeds) {
  std::array<int, kCategoryCount> scenes_with{};
  for (int n = 1; n <= 6; ++n)
    for (std::uint64_t seed = 0; seed < 30; ++seed) {
      const Scene s = generate_apartment(seed, with_rooms(n));
      std::set<CategoryId> present;
      for (const auto& inst : s.instances) present.insert(inst.category);
      for (auto c : present) ++scenes_with[c];
      for (int r = 0; r < n; ++r) {
        const auto& room = s.rooms[r];
        switch (room.kind) {
          case RoomKind::kBedroom:
            EXPECT_TRUE(room_has(s, r, category::kBed)) << s.name << " " << room.name;
            break;
          case RoomKind::kBathroom:
            EXPECT_TRUE(room_has(s, r, category::kToilet)) << s.name << " " << room.name;
            EXPECT_TRUE(room_has(s, r, category::kSink)) << s.name << " " << room.name;
            EXPECT_TRUE(room_has(s, r, category::kBathtub) || room_has(s, r, category::kShower))
                << s.name << " " << room.name;
            break;
          case RoomKind::kLivingRoom:
            EXPECT_TRUE(room_has(s, r, category::kSofa)) << s.name << " " << room.name;
            EXPECT_TRUE(room_has(s, r, category::kTvMonitor)) << s.name << " " << room.name;
            break;
          case RoomKind::kKitchen:
            EXPECT_TRUE(room_has(s, r, category::kCounter)) << s.name << " " << room.name;
            EXPECT_TRUE(room_has(s, r, category::kSink)) << s.name << " " << room.name;
            EXPECT_TRUE(room_has(s, r, category::kAppliances)) << s.name << " " << room.name;
            break;
          case RoomKind::kOffice:
            EXPECT_TRUE(room_has(s, r, category::kTable)) << s.name << " " << room.name;
            EXPECT_TRUE(room_has(s, r, category::kChair)) << s.name << " " << room.name;
            break;
          case RoomKind::kHallway: break;
        }
      }
    }
  // Every ObjectNav goal category shows up in a good share of the 180 scenes.
  for (auto c : kGoalCategories) EXPECT_GE(scenes_with[c], 40) << category_info(c).name;
}

TEST(Procgen, FiveRoomApartmentsStayInTheRendererBudget) {
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    const Scene s = generate_apartment(seed, with_rooms(5));
    EXPECT_GE(s.triangle_count(), 8000u) << s.name;
    EXPECT_LE(s.triangle_count(), 60000u) << s.name;
  }
}

TEST(Procgen, ColoursAndPatternsVaryWithinACategory) {
  std::set<std::uint8_t> patterns;
  std::vector<Eigen::Vector3f> colours;
  for (std::uint64_t seed = 0; seed < 10; ++seed)
    for (const auto& inst : generate_apartment(seed, with_rooms(4)).instances)
      if (inst.category == category::kChair) {
        patterns.insert(static_cast<std::uint8_t>(inst.material.pattern));
        colours.push_back(inst.material.color);
      }
  ASSERT_GE(colours.size(), 5u);
  EXPECT_EQ(patterns.size(), 4u);
  float spread = 0;
  for (const auto& c : colours) spread = std::max(spread, (c - colours.front()).norm());
  EXPECT_GT(spread, 0.3f);
}

TEST(Procgen, BadConfigsAreRejectedWithAMessage) {
  EXPECT_THROW(generate_apartment(0, with_rooms(7)), Error);
  EXPECT_THROW(generate_apartment(0, with_rooms(-1)), Error);
  ApartmentConfig c;
  c.door_width = 3.0f;
  EXPECT_THROW(generate_apartment(0, c), Error);
}

TEST(LayoutStatistics, CountsMatchAHandCount) {
  // bedroom_1: bed, 2 chest_of_drawers, plant, walls; bedroom_2: bed, chair; kitchen_1: chair,
  // plant, floor. One instance outside any room, which must be ignored.
  Scene s;
  s.rooms = {{RoomKind::kBedroom, "bedroom_1", {0, 0}, {3, 3}},
             {RoomKind::kBedroom, "bedroom_2", {3, 0}, {6, 3}},
             {RoomKind::kKitchen, "kitchen_1", {0, 3}, {3, 6}}};
  auto add = [&](CategoryId c, int room) { s.add_instance({"x", c, room, {}}); };
  add(category::kBed, 0);
  add(category::kChestOfDrawers, 0);
  add(category::kChestOfDrawers, 0);
  add(category::kPlant, 0);
  add(category::kWall, 0);
  add(category::kBed, 1);
  add(category::kChair, 1);
  add(category::kChair, 2);
  add(category::kPlant, 2);
  add(category::kFloor, 2);
  add(category::kSofa, -1);

  LayoutStatistics st;
  st.add(s);
  const int bed = static_cast<int>(RoomKind::kBedroom), kit = static_cast<int>(RoomKind::kKitchen);
  EXPECT_EQ(st.scenes, 1);
  EXPECT_EQ(st.rooms[bed], 2);
  EXPECT_EQ(st.rooms[kit], 1);
  EXPECT_EQ(st.rooms[static_cast<int>(RoomKind::kOffice)], 0);
  EXPECT_EQ(st.instances[bed][category::kBed], 2);
  EXPECT_EQ(st.instances[bed][category::kChestOfDrawers], 2);
  EXPECT_EQ(st.rooms_with[bed][category::kChestOfDrawers], 1);
  EXPECT_EQ(st.rooms_with[bed][category::kChair], 1);
  EXPECT_EQ(st.instances[kit][category::kChair], 1);
  EXPECT_EQ(st.instances[bed][category::kSofa] + st.instances[kit][category::kSofa], 0);
  EXPECT_EQ(st.co_occurrence[category::kBed][category::kBed], 2);
  EXPECT_EQ(st.co_occurrence[category::kBed][category::kChestOfDrawers], 1);
  EXPECT_EQ(st.co_occurrence[category::kChestOfDrawers][category::kBed], 1);
  EXPECT_EQ(st.co_occurrence[category::kChair][category::kPlant], 1);
  EXPECT_EQ(st.co_occurrence[category::kPlant][category::kBed], 1);
  EXPECT_EQ(st.co_occurrence[category::kChair][category::kBed], 1);
  EXPECT_EQ(st.co_occurrence[category::kPlant][category::kPlant], 2);
  EXPECT_EQ(st.co_occurrence[category::kWall][category::kBed], 0);
  EXPECT_EQ(st.co_occurrence[category::kBed][category::kWall], 0);
  EXPECT_EQ(st.co_occurrence[category::kFloor][category::kFloor], 0);

  st.add(s);
  EXPECT_EQ(st.scenes, 2);
  EXPECT_EQ(st.rooms[bed], 4);

  const auto j = st.to_json();
  EXPECT_EQ(j["scenes"], 2);
  EXPECT_EQ(j["room_kinds"]["bedroom"]["rooms"], 4);
  EXPECT_EQ(j["room_kinds"]["bedroom"]["instances"]["chest_of_drawers"], 4);
  EXPECT_EQ(j["room_kinds"]["kitchen"]["rooms_with"]["plant"], 2);
  EXPECT_EQ(j["co_occurrence"]["bed"]["chest_of_drawers"], 2);
  EXPECT_FALSE(j["co_occurrence"].contains("wall"));
}

TEST(LayoutStatistics, GeneratedBedroomsPairBedsWithNightstands) {
  LayoutStatistics st;
  for (std::uint64_t seed = 0; seed < 20; ++seed) st.add(generate_apartment(seed, with_rooms(5)));
  const int bed = static_cast<int>(RoomKind::kBedroom);
  ASSERT_GT(st.rooms[bed], 0);
  EXPECT_EQ(st.rooms_with[bed][category::kBed], st.rooms[bed]);
  EXPECT_GT(st.co_occurrence[category::kBed][category::kChestOfDrawers], st.rooms[bed] / 2);
  EXPECT_EQ(st.co_occurrence[category::kBed][category::kToilet], 0);
}

}  // namespace
}  // namespace segnav::sim
