// The atypical placement mode: with fraction 0 an apartment is the one its seed gives, bit for bit;
// with fraction 1 every bed, toilet and sofa that fits elsewhere stands in a room of another kind,
// on no other furniture, with what lay on it; the atypical scene sets name their own scenes.
#include <gtest/gtest.h>

#include "sims/env/scene_library.h"
#include "sims/scene/procgen.h"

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

int home_kind(CategoryId c) {
  return c == category::kBed ? static_cast<int>(RoomKind::kBedroom)
         : c == category::kToilet ? static_cast<int>(RoomKind::kBathroom)
         : c == category::kSofa ? static_cast<int>(RoomKind::kLivingRoom) : -1;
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
      const int home = home_kind(inst.category);
      if (home < 0 || typical.instances[i].room < 0 ||
          static_cast<int>(typical.rooms[static_cast<std::size_t>(typical.instances[i].room)].kind) != home)
        continue;
      if (inst.room == typical.instances[i].room) {
        ++kept;  // no room of another kind had space
        continue;
      }
      ++moved;
      const Room& room = atypical.rooms[static_cast<std::size_t>(inst.room)];
      EXPECT_NE(static_cast<int>(room.kind), home) << "seed " << seed << " " << inst.name;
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

}  // namespace
}  // namespace segnav::sim
