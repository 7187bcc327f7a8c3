// The atypical placement mode: with fraction 0 an apartment is the one its seed gives, bit for bit;
// with fraction 1 every bed, toilet and sofa that fits elsewhere stands in a room of another kind,
// on no other furniture, with what lay on it; the atypical scene sets name their own scenes. A goal
// category's placement says whether any instance is left in its usual room kind, episode sets can
// keep only misplaced goals, and episode outcomes carry the placement.
#include <gtest/gtest.h>

#include "sims/env/agents.h"
#include "sims/env/evaluation.h"
#include "sims/env/scene_library.h"
#include "sims/scene/procgen.h"
#include "tests/support/error_of.h"

namespace segnav::sim {
namespace {

struct Box {
  Eigen::Vector3f min = Eigen::Vector3f::Constant(1e30f), max = Eigen::Vector3f::Constant(-1e30f);
};

std::vector<Box> boxes(const Scene& s) {
  std::vector<Box> b(s.instances.size());
  for (std::size_t t = 0; t < s.triangles.size(); ++t)
    for (auto v : s.triangles[t]) {
      auto& x = b[static_cast<std::size_t>(s.triangle_instance[t])];
      x.min = x.min.cwiseMin(s.positions[v]);
      x.max = x.max.cwiseMax(s.positions[v]);
    }
  return b;
}

TEST(Atypical, FractionZeroLeavesTheApartmentAsItsSeedGivesIt) {
  for (std::uint64_t seed : {3u, 100002u}) {
    const Scene a = generate_apartment(seed), b = generate_apartment(seed, ApartmentConfig{});
    ASSERT_EQ(a.positions.size(), b.positions.size());
    for (std::size_t k = 0; k < a.positions.size(); ++k) ASSERT_EQ(a.positions[k], b.positions[k]);
  }
}

TEST(Atypical, GoalObjectsMoveToRoomsOfOtherKindsWithWhatLiesOnThem) {
  ApartmentConfig all;
  all.atypical_fraction = 1.f;
  int moved = 0, kept = 0;
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const Scene typical = generate_apartment(seed), atypical = generate_apartment(seed, all);
    ASSERT_EQ(typical.instances.size(), atypical.instances.size());
    const auto tb = boxes(typical), ab = boxes(atypical);
    for (std::size_t i = 0; i < atypical.instances.size(); ++i) {
      const auto& inst = atypical.instances[i];
      const auto home = typical_room_kind(inst.category);
      if (!home || typical.instances[i].room < 0 ||
          typical.rooms[static_cast<std::size_t>(typical.instances[i].room)].kind != *home)
        continue;
      if (inst.room == typical.instances[i].room) {
        ++kept;  // no room of another kind had space
        continue;
      }
      ++moved;
      const Room& room = atypical.rooms[static_cast<std::size_t>(inst.room)];
      EXPECT_NE(room.kind, *home) << "seed " << seed << " " << inst.name;
      EXPECT_GE(ab[i].min.x(), room.min_xz.x());
      EXPECT_LE(ab[i].max.z(), room.max_xz.y());
      EXPECT_NEAR(ab[i].min.y(), tb[i].min.y(), 1e-5f) << "it stays on the floor";
      // On no other furniture of its new room (things that travelled with it excepted).
      for (std::size_t j = 0; j < atypical.instances.size(); ++j) {
        const auto& other = atypical.instances[j];
        if (j == i || other.room != inst.room || typical.instances[j].room == typical.instances[i].room) continue;
        if (other.category == category::kFloor || other.category == category::kCeiling ||
            other.category == category::kWall || other.category == category::kDoor ||
            other.category == category::kWindow || other.category == category::kLighting)
          continue;
        const bool overlap = ab[i].min.x() < ab[j].max.x() && ab[j].min.x() < ab[i].max.x() &&
                             ab[i].min.z() < ab[j].max.z() && ab[j].min.z() < ab[i].max.z();
        EXPECT_FALSE(overlap) << "seed " << seed << ": " << inst.name << " on " << other.name;
      }
    }
  }
  EXPECT_GT(moved, 20);
  EXPECT_GT(moved, 3 * kept) << "most find a room of another kind";
}

TEST(Atypical, TheAtypicalSetsShareTheSeedsAndNameTheirScenes) {
  const auto val = env::scene_ids(env::scene_set("val:2")), odd = env::scene_ids(env::scene_set("val-atypical:2"));
  EXPECT_EQ(odd, (std::vector<std::string>{"apt_100000_atypical", "apt_100001_atypical"}));
  EXPECT_NE(val, odd);
  EXPECT_TRUE(env::is_scene_set("test-atypical:3"));
  const Scene s = env::load_scene_by_id("apt_100000_atypical");
  EXPECT_EQ(s.name, "apt_100000_atypical");
  ApartmentConfig half;
  half.atypical_fraction = kAtypicalFraction;
  const Scene direct = generate_apartment(100000, half);
  ASSERT_EQ(s.positions.size(), direct.positions.size());
  for (std::size_t k = 0; k < s.positions.size(); ++k) ASSERT_EQ(s.positions[k], direct.positions[k]);
}

TEST(Atypical, AGoalIsPlacedAtypicallyWhenNoInstanceStandsInItsUsualRoomKind) {
  ApartmentConfig all;
  all.atypical_fraction = 1.f;
  int typical = 0, atypical = 0;
  for (std::uint64_t seed = 0; seed < 30; ++seed) {
    const Scene usual = generate_apartment(seed), moved = generate_apartment(seed, all);
    for (CategoryId c : {category::kBed, category::kToilet, category::kSofa}) {
      bool present = false, any_home = false;
      for (const auto& inst : moved.instances)
        if (inst.category == c) {
          present = true;
          any_home = any_home || (inst.room >= 0 && moved.rooms[static_cast<std::size_t>(inst.room)].kind ==
                                                        *typical_room_kind(c));
        }
      if (!present) {
        EXPECT_EQ(goal_placement(moved, c), GoalPlacement::kUnknown) << "nothing to find";
        continue;
      }
      EXPECT_EQ(goal_placement(usual, c), GoalPlacement::kTypical) << "seed " << seed << ": the generator's own layout";
      const auto placement = goal_placement(moved, c);
      EXPECT_EQ(placement, any_home ? GoalPlacement::kTypical : GoalPlacement::kAtypical) << "seed " << seed;
      (placement == GoalPlacement::kAtypical ? atypical : typical)++;
    }
  }
  EXPECT_GT(atypical, 20);
  EXPECT_GT(atypical, 3 * typical) << "most categories find rooms of other kinds";
  Scene roomless = generate_apartment(1, all);
  EXPECT_EQ(goal_placement(roomless, category::kChair), GoalPlacement::kUnknown) << "chairs have no usual room";
  roomless.rooms.clear();
  EXPECT_EQ(goal_placement(roomless, category::kBed), GoalPlacement::kUnknown) << "no rooms, nothing to judge";
  EXPECT_STREQ(goal_placement_name(GoalPlacement::kAtypical), "atypical");
}

TEST(Atypical, EpisodeSetsKeepMisplacedGoalsAndOutcomesSayWhere) {
  const auto config = task::TaskConfig::objectnav();
  env::DatasetRequest request{"val-atypical", 8, 0, 2};
  request.goal_placement = "atypical";
  const auto misplaced = env::generate_dataset(config, request);
  ASSERT_EQ(misplaced.episodes.size(), 8u);
  EXPECT_EQ(misplaced.extra["segnav"]["goal_placement"], "atypical");
  for (const auto& e : misplaced.episodes) {
    const Scene scene = env::load_scene_by_id(e.scene_id);
    EXPECT_EQ(goal_placement(scene, *category_from_table_name(e.object_category)), GoalPlacement::kAtypical)
        << e.scene_id << " " << e.object_category;
  }
  // The follower walks them; each outcome names the placement.
  env::EvaluationConfig ec;
  ec.task = config;
  env::ShortestPathAgent follower;
  const std::vector<task::Episode> two(misplaced.episodes.begin(), misplaced.episodes.begin() + 2);
  const auto result = env::evaluate(ec, two, follower);
  ASSERT_EQ(result.outcomes.size(), 2u);
  for (const auto& o : result.outcomes) EXPECT_EQ(o.goal_placement, "atypical");
  EXPECT_EQ(result.summary.per_placement.at("atypical").first, 2);
  EXPECT_EQ(result.to_json(config.success_distance)["per_goal_placement"]["atypical"]["episodes"], 2);

  request.scenes = "val:3";  // the typical set misplaces nothing
  const auto none = test::error_of([&] { env::generate_dataset(config, request); });
  EXPECT_NE(none.find("whose goal stands atypically"), std::string::npos) << "no misplaced goal in typical scenes: " << none;
  request.goal_placement = "sideways";
  const auto unknown = test::error_of([&] { env::generate_dataset(config, request); });
  EXPECT_NE(unknown.find("typical or atypical, not 'sideways'"), std::string::npos) << "an unknown placement: " << unknown;
}

}  // namespace
}  // namespace segnav::sim
