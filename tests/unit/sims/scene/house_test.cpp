// Tests of the house generator over 30 seeds, from the scenes' triangles: room counts and kinds,
// the layout conventions (read off the doorways' geometry), reachability, furniture apart,
// clutter on surfaces or floors, goal categories reachable and in several designs, lights,
// textures, determinism at any thread count, the house scene sets, bad configs, the apartments
// left exactly as they were, and the colour floor on rendered house frames.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <future>
#include <map>
#include <set>

#include <unistd.h>

#include <filesystem>

#include "sims/core/check.h"
#include "sims/dataset/colour_classifier.h"
#include "sims/dataset/segmentation_data.h"
#include "sims/task/confusion_matrix.h"
#include "sims/env/scene_library.h"
#include "sims/scene/procgen.h"
#include "tests/unit/sims/scene_checks.h"

namespace segnav::sim {
namespace {

using namespace testing_checks;

constexpr int kSeeds = 30;

const std::vector<Scene>& houses() {
  static const std::vector<Scene> all = [] {
    std::vector<Scene> v;
    for (int s = 0; s < kSeeds; ++s) v.push_back(generate_house(static_cast<std::uint64_t>(1000 + s)));
    return v;
  }();
  return all;
}

// FNV-1a over everything a generated scene holds.
std::uint64_t scene_hash(const Scene& s, bool with_house_data) {
  std::uint64_t h = 1469598103934665603ULL;
  auto bytes = [&](const void* p, std::size_t n) {
    const auto* c = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) { h ^= c[i]; h *= 1099511628211ULL; }
  };
  for (const auto& p : s.positions) bytes(p.data(), 12);
  for (const auto& c : s.colors) bytes(c.data(), 12);
  for (const auto& t : s.triangles) bytes(t.data(), 12);
  bytes(s.triangle_instance.data(), 4 * s.triangle_instance.size());
  for (const auto& i : s.instances) {
    bytes(i.name.data(), i.name.size());
    bytes(&i.category, sizeof i.category);
    bytes(&i.room, sizeof i.room);
    bytes(i.material.color.data(), 12);
    bytes(i.material.color2.data(), 12);
    bytes(&i.material.pattern, 1);
    bytes(&i.material.pattern_scale, 4);
  }
  for (const auto& r : s.rooms) {
    bytes(r.name.data(), r.name.size());
    bytes(&r.kind, 1);
    bytes(r.min_xz.data(), 8);
    bytes(r.max_xz.data(), 8);
  }
  if (!with_house_data) return h;
  for (const auto& uv : s.uvs) bytes(uv.data(), 8);
  bytes(s.triangle_texture.data(), 4 * s.triangle_texture.size());
  for (const auto& t : s.textures) bytes(t.rgb.data(), t.rgb.size());
  for (const auto& l : s.lights) {
    bytes(&l.kind, 1);
    bytes(l.position.data(), 12);
    bytes(l.intensity.data(), 12);
    bytes(l.direction.data(), 12);
    bytes(&l.room, 4);
  }
  bytes(&s.ambient, 4);
  return h;
}

// The rooms each room's doorways lead into: a door casing lies on its room's face of the wall;
// a point a little past it, across the wall, lies in the room on the other side.
std::vector<std::set<int>> door_graph(const Scene& s) {
  const auto boxes = instance_boxes(s);
  std::vector<std::set<int>> graph(s.rooms.size());
  auto room_at = [&](float x, float z) {
    for (std::size_t r = 0; r < s.rooms.size(); ++r)
      if (x > s.rooms[r].min_xz.x() && x < s.rooms[r].max_xz.x() && z > s.rooms[r].min_xz.y() && z < s.rooms[r].max_xz.y())
        return static_cast<int>(r);
    return -1;
  };
  for (std::size_t i = 0; i < s.instances.size(); ++i) {
    const Instance& inst = s.instances[i];
    if (inst.category != category::kDoor || inst.room < 0) continue;
    const Box2& b = boxes[i];
    const Room& own = s.rooms[static_cast<std::size_t>(inst.room)];
    const Eigen::Vector3f c = (b.min + b.max) / 2;
    const Eigen::Vector2f centre = (own.min_xz + own.max_xz) / 2;
    const bool thin_in_x = b.max.x() - b.min.x() < b.max.z() - b.min.z();
    float x = c.x(), z = c.z();
    if (thin_in_x) x += c.x() > centre.x() ? 0.3f : -0.3f;
    else z += c.z() > centre.y() ? 0.3f : -0.3f;
    const int other = room_at(x, z);
    if (other >= 0 && other != inst.room) {
      graph[static_cast<std::size_t>(inst.room)].insert(other);
      graph[static_cast<std::size_t>(other)].insert(inst.room);
    }
  }
  return graph;
}

bool is_small_object(const Scene& s, const Box2& b, std::size_t i) {
  const CategoryId c = s.instances[i].category;
  if (c == category::kObjects || c == category::kStool || c == category::kCushion) return true;
  return c == category::kPlant && b.max.y() - b.min.y() < 0.5f;
}

TEST(House, RoomsNumberSixToFourteenWithTheKindsOfAHome) {
  std::set<std::size_t> counts;
  for (const Scene& s : houses()) {
    ASSERT_NO_THROW(s.validate(s.name));
    ASSERT_GE(s.rooms.size(), 6u) << s.name;
    ASSERT_LE(s.rooms.size(), 14u) << s.name;
    counts.insert(s.rooms.size());
    std::map<RoomKind, int> kinds;
    for (const auto& r : s.rooms) ++kinds[r.kind];
    for (RoomKind k : {RoomKind::kLivingRoom, RoomKind::kKitchen, RoomKind::kDining, RoomKind::kBedroom,
                       RoomKind::kBathroom, RoomKind::kHallway})
      EXPECT_GE(kinds[k], 1) << s.name << " has no " << room_kind_name(k);
  }
  EXPECT_GE(counts.size(), 6u) << "room counts drawn from the seed should spread over the range";
  int offices = 0, laundries = 0;
  for (const Scene& s : houses())
    for (const auto& r : s.rooms) offices += r.kind == RoomKind::kOffice, laundries += r.kind == RoomKind::kLaundry;
  EXPECT_GT(offices, 0);
  EXPECT_GT(laundries, 0);
}

TEST(House, DoorwaysFollowTheConventionsOfHomes) {
  int ensuites = 0;
  for (const Scene& s : houses()) {
    const auto graph = door_graph(s);
    auto kind = [&](int r) { return s.rooms[static_cast<std::size_t>(r)].kind; };
    auto next_to = [&](std::size_t r, RoomKind k) {
      return std::any_of(graph[r].begin(), graph[r].end(), [&](int o) { return kind(o) == k; });
    };
    for (std::size_t r = 0; r < s.rooms.size(); ++r) {
      const RoomKind k = s.rooms[r].kind;
      ASSERT_FALSE(graph[r].empty()) << s.name << ": " << s.rooms[r].name << " has no doorway";
      if (k == RoomKind::kKitchen) EXPECT_TRUE(next_to(r, RoomKind::kDining)) << s.name << ": kitchen without a door to dining";
      if (k == RoomKind::kBedroom) EXPECT_TRUE(next_to(r, RoomKind::kHallway)) << s.name << ": " << s.rooms[r].name << " not off a corridor";
      if (k == RoomKind::kBathroom) {
        for (int o : graph[r])
          EXPECT_TRUE(kind(o) == RoomKind::kHallway || kind(o) == RoomKind::kBedroom)
              << s.name << ": " << s.rooms[r].name << " opens onto " << s.rooms[static_cast<std::size_t>(o)].name;
        ensuites += next_to(r, RoomKind::kBedroom);
      }
    }
    // One connected house.
    std::vector<int> seen(s.rooms.size(), 0), stack = {0};
    seen[0] = 1;
    while (!stack.empty()) {
      const int r = stack.back();
      stack.pop_back();
      for (int o : graph[static_cast<std::size_t>(r)])
        if (!seen[static_cast<std::size_t>(o)]) seen[static_cast<std::size_t>(o)] = 1, stack.push_back(o);
    }
    EXPECT_EQ(std::count(seen.begin(), seen.end(), 1), static_cast<long>(s.rooms.size())) << s.name;
  }
  EXPECT_GT(ensuites, 0) << "some bathrooms should be en-suite";
}

TEST(House, EveryRoomIsReachableAndFurnitureNeverOverlaps) {
  for (const Scene& s : houses()) {
    EXPECT_TRUE(overlapping_pairs(s).empty()) << s.name;
    const auto share = reachable_share(s);
    for (std::size_t r = 0; r < share.size(); ++r) EXPECT_GE(share[r], 0.6f) << s.name << " " << s.rooms[r].name;
  }
}

TEST(House, EveryGoalCategoryCanBeReachedWithinTheSuccessDistance) {
  // Every goal category a house holds has an instance the agent can stop within 1 m of, and
  // nearly every instance is such (clutter may wall off a plant in a corner, as in real homes).
  constexpr float kSuccess = 1.0f;  // SegDT / Habitat ObjectNav
  int goals = 0, reachable = 0;
  for (const Scene& s : houses()) {
    const FreeFloor f = free_floor(s);
    const auto boxes = instance_boxes(s);
    std::map<CategoryId, bool> category_reachable;
    for (std::size_t i = 0; i < s.instances.size(); ++i) {
      const CategoryId category = s.instances[i].category;
      if (!is_goal_category(category)) continue;
      const Box2& b = boxes[i];
      bool near = false;
      for (int k = 0; k < f.nz && !near; ++k)
        for (int x = 0; x < f.nx && !near; ++x) {
          const std::size_t c = static_cast<std::size_t>(k) * f.nx + x;
          if (f.blocked[c] || f.label[c] != f.main) continue;
          const auto p = f.centre(x, k);
          const float dx = std::max({b.min.x() - p.x(), 0.f, p.x() - b.max.x()});
          const float dz = std::max({b.min.z() - p.y(), 0.f, p.y() - b.max.z()});
          near = dx * dx + dz * dz < kSuccess * kSuccess;
        }
      category_reachable[category] = category_reachable[category] || near;
      ++goals;
      reachable += near;
    }
    for (const auto& [category, ok] : category_reachable)
      EXPECT_TRUE(ok) << s.name << ": no " << category_info(category).name << " can be reached";
  }
  EXPECT_GT(goals, kSeeds * 6);
  EXPECT_GE(static_cast<double>(reachable) / goals, 0.95);
}

TEST(House, RoomsHoldFifteenSmallObjectsOnAverageOnSurfacesOrFloorsOnly) {
  int small = 0, rooms = 0, near_misses = 0;
  for (const Scene& s : houses()) {
    const auto boxes = instance_boxes(s);
    rooms += static_cast<int>(s.rooms.size());
    for (std::size_t i = 0; i < s.instances.size(); ++i) {
      near_misses += s.instances[i].category == category::kStool || s.instances[i].category == category::kSeating;
      if (!is_small_object(s, boxes[i], i)) continue;
      ++small;
      // Standing on the floor, or with its bottom centre on or in another object (a table top, a
      // shelf board): never floating.
      const Box2& b = boxes[i];
      const Eigen::Vector3f foot((b.min.x() + b.max.x()) / 2, b.min.y(), (b.min.z() + b.max.z()) / 2);
      bool supported = b.min.y() < 0.02f;
      for (std::size_t j = 0; j < boxes.size() && !supported; ++j) {
        if (j == i || s.instances[j].category == category::kWall || s.instances[j].category == category::kFloor) continue;
        const Box2& o = boxes[j];
        supported = foot.x() >= o.min.x() && foot.x() <= o.max.x() && foot.z() >= o.min.z() && foot.z() <= o.max.z() &&
                    foot.y() >= o.min.y() - 0.01f && foot.y() <= o.max.y() + 0.01f;
      }
      EXPECT_TRUE(supported) << s.name << ": " << s.instances[i].name << " floats at y = " << b.min.y();
    }
  }
  EXPECT_GE(static_cast<double>(small) / rooms, 15.0);
  EXPECT_GT(near_misses, kSeeds);  // stools and benches, near-misses of chair and sofa
}

TEST(House, EveryGoalCategoryComesInAtLeastThreeDesigns) {
  // Designs differ in their parts: in the triangle count and in the set of part shades (vertex
  // colours) of their instances.
  std::map<CategoryId, std::set<std::pair<int, std::set<float>>>> shapes;
  for (const Scene& s : houses()) {
    const auto per = s.triangles_per_instance();
    std::vector<std::set<float>> shades(s.instances.size());
    for (std::size_t t = 0; t < s.triangles.size(); ++t)
      shades[static_cast<std::size_t>(s.triangle_instance[t])].insert(s.colors[s.triangles[t][0]].x());
    for (std::size_t i = 0; i < s.instances.size(); ++i)
      if (is_goal_category(s.instances[i].category)) shapes[s.instances[i].category].insert({per[i], shades[i]});
  }
  for (CategoryId g : kGoalCategories) EXPECT_GE(shapes[g].size(), 3u) << category_info(g).name;
}

TEST(House, EveryRoomIsLitSomeDimmerAndWindowsLetDaylightIn) {
  int dim_rooms = 0, windows = 0, rooms = 0;
  for (const Scene& s : houses()) {
    std::vector<float> brightest(s.rooms.size(), 0.f);
    for (const auto& l : s.lights) {
      ASSERT_GE(l.room, 0);
      ASSERT_LT(l.room, static_cast<int>(s.rooms.size()));
      if (l.kind == Light::Kind::kWindow) {
        ++windows;
        EXPECT_NEAR(l.direction.norm(), 1.f, 1e-5f);
        continue;
      }
      brightest[static_cast<std::size_t>(l.room)] = std::max(brightest[static_cast<std::size_t>(l.room)], l.intensity.x());
    }
    for (float b : brightest) {
      EXPECT_GT(b, 0.f) << s.name << ": a room without a ceiling light";
      dim_rooms += b < 0.6f * HouseConfig().light_intensity;
      ++rooms;
    }
    EXPECT_GT(s.ambient, 0.f);
  }
  EXPECT_GT(windows, kSeeds);
  EXPECT_GT(dim_rooms, rooms / 8);
  EXPECT_LT(dim_rooms, rooms / 2);
}

TEST(House, EverySurfaceIsTexturedButWindowsLampsAndMirrors) {
  for (const Scene& s : houses()) {
    ASSERT_EQ(s.uvs.size(), s.positions.size());
    ASSERT_EQ(s.triangle_texture.size(), s.triangles.size());
    EXPECT_EQ(s.textures.size(), 12u);
    for (std::size_t t = 0; t < s.triangles.size(); ++t) {
      const CategoryId c = s.instances[static_cast<std::size_t>(s.triangle_instance[t])].category;
      const bool untextured = c == category::kWindow || c == category::kLighting || c == category::kMirror;
      ASSERT_EQ(s.triangle_texture[t] < 0, untextured) << s.name << " triangle " << t;
    }
  }
}

TEST(House, TheSameSeedGivesTheSameHouseBitForBitAtAnyThreadCount) {
  std::vector<std::uint64_t> serial;
  for (int s = 0; s < 4; ++s) serial.push_back(scene_hash(generate_house(static_cast<std::uint64_t>(s)), true));
  std::vector<std::future<std::uint64_t>> parallel;
  for (int s = 0; s < 4; ++s)
    parallel.push_back(std::async(std::launch::async, [s] { return scene_hash(generate_house(static_cast<std::uint64_t>(s)), true); }));
  for (int s = 0; s < 4; ++s) EXPECT_EQ(parallel[static_cast<std::size_t>(s)].get(), serial[static_cast<std::size_t>(s)]) << s;
  EXPECT_NE(serial[0], serial[1]);
  EXPECT_EQ(generate_house(3).name, "house_3");
}

TEST(House, ApartmentsStayByteForByteAsTheyWere) {
  // Hashes of apartments as generated before houses existed (same seeds, same configs).
  const std::pair<std::uint64_t, std::uint64_t> plain[] = {{0, 0x70daf4ff1bfeaac8ULL},      {7, 0xd501d49ef24e74c2ULL},
                                                           {123, 0x1524b311aab28a9aULL},    {100000, 0xc8fc0af2028cfbc5ULL},
                                                           {200005, 0x50013ce4ff665691ULL}};
  const std::pair<std::uint64_t, std::uint64_t> atypical[] = {{7, 0x136bb11cd90a6ed4ULL},      {123, 0x16639eeeb0400fcfULL},
                                                              {100000, 0xc4c857a9fcea561bULL}, {200005, 0x987474cfaa66b552ULL}};
  for (const auto& [seed, hash] : plain) {
    const Scene s = generate_apartment(seed);
    EXPECT_EQ(scene_hash(s, false), hash) << "apt_" << seed;
    EXPECT_TRUE(s.lights.empty() && s.textures.empty() && s.uvs.empty());
  }
  ApartmentConfig c;
  c.atypical_fraction = kAtypicalFraction;
  for (const auto& [seed, hash] : atypical) EXPECT_EQ(scene_hash(generate_apartment(seed, c), false), hash) << "apt_" << seed << "_atypical";
}

TEST(House, AnApartmentMayAskForLightsAndTextures) {
  ApartmentConfig c;
  c.lights = true;
  c.textures = true;
  const Scene s = generate_apartment(5, c);
  EXPECT_FALSE(s.lights.empty());
  EXPECT_FALSE(s.textures.empty());
  EXPECT_NO_THROW(s.validate(s.name));
}

TEST(House, HouseSetsHaveDisjointSeedsAndAtypicalTwins) {
  const auto train = env::scene_ids(env::scene_set("train-house"));
  const auto val = env::scene_ids(env::scene_set("val-house"));
  const auto test = env::scene_ids(env::scene_set("test-house:5"));
  EXPECT_EQ(train.size(), 200u);
  EXPECT_EQ(val.front(), "house_100000");
  EXPECT_EQ(test.size(), 5u);
  EXPECT_EQ(test.front(), "house_200000");
  std::set<std::string> all(train.begin(), train.end());
  for (const auto& id : val) EXPECT_TRUE(all.insert(id).second) << id;
  EXPECT_EQ(env::scene_ids(env::scene_set("val-house-atypical")).front(), "house_100000_atypical");
  EXPECT_TRUE(env::is_scene_set("test-house-atypical:3"));
  const Scene typical = env::load_scene_by_id("house_100001");
  const Scene moved = env::load_scene_by_id("house_100001_atypical");
  EXPECT_EQ(moved.name, "house_100001_atypical");
  EXPECT_EQ(typical.rooms.size(), moved.rooms.size());
  int atypical_goals = 0;
  for (CategoryId g : {category::kBed, category::kToilet, category::kSofa})
    atypical_goals += goal_placement(moved, g) == GoalPlacement::kAtypical;
  for (std::uint64_t seed = 100002; seed < 100006 && atypical_goals == 0; ++seed) {
    const Scene m = env::load_scene_by_id("house_" + std::to_string(seed) + "_atypical");
    for (CategoryId g : {category::kBed, category::kToilet, category::kSofa}) atypical_goals += goal_placement(m, g) == GoalPlacement::kAtypical;
  }
  EXPECT_GT(atypical_goals, 0);
}

TEST(House, BadPresetsAndConfigValuesAreRefusedNamingTheField) {
  auto message = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message([] { generate_preset("castle", 1); }).find("preset"), std::string::npos);
  EXPECT_NE(message([] { generate_preset("house", 1, 5); }).find("rooms"), std::string::npos);
  EXPECT_NE(message([] { generate_preset("apartment", 1, 9); }).find("rooms"), std::string::npos);
  HouseConfig c;
  c.corridor_width = 0.3f;
  EXPECT_NE(message([&] { generate_house(1, c); }).find("corridor_width"), std::string::npos);
  c = {};
  c.clutter_per_room = -1;
  EXPECT_NE(message([&] { generate_house(1, c); }).find("clutter_per_room"), std::string::npos);
  c = {};
  c.dim_room_fraction = 2;
  EXPECT_NE(message([&] { generate_house(1, c); }).find("dim_room_fraction"), std::string::npos);
  EXPECT_NE(message([] { env::scene_set("val-houses"); }).find("val-house"), std::string::npos);
}

}  // namespace
}  // namespace segnav::sim

namespace segnav::sim {
namespace {

// The colour floor: colour alone (ColourClassifier, fitted on house frames) finds the goal
// categories in unseen houses poorly, since every category draws its colours and textures from
// the same palettes.
TEST(House, ColourAloneFindsTheGoalCategoriesPoorly) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::temp_directory_path() / ("segnav_house_colour_" + std::to_string(::getpid()));
  dataset::SegDatasetRequest train;
  train.scenes = "train-house:20";
  train.count = 800;
  dataset::SegDatasetRequest val = train;
  val.scenes = "val-house:6";
  val.count = 240;
  dataset::write_segmentation_dataset(train, (dir / "train").string());
  dataset::write_segmentation_dataset(val, (dir / "val").string());
  dataset::ColourClassifier colour;
  colour.fit(dataset::SegmentationDataset::open((dir / "train").string()));
  const auto frames = dataset::SegmentationDataset::open((dir / "val").string());
  task::ConfusionMatrix matrix;
  std::vector<std::uint8_t> predicted;
  for (int i = 0; i < frames.size(); ++i) {
    const auto& f = frames.frame(i);
    predicted.resize(f.semantic.size());
    colour.predict(f.rgb.data(), f.semantic.size(), predicted.data());
    matrix.add(predicted.data(), f.semantic.data(), f.semantic.size());
  }
  fs::remove_all(dir);
  std::vector<int> goals(kGoalCategories.begin(), kGoalCategories.end());
  const double miou = matrix.mean_iou(goals);
  EXPECT_LE(miou, 0.15);
  EXPECT_GT(matrix.pixel_accuracy(), 0.0);  // the frames were read and scored
}

}  // namespace
}  // namespace segnav::sim
