#include "sims/task/episode.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sims/core/check.h"

namespace segnav::sim::task {
namespace {

std::filesystem::path temp_dir() {
  auto dir = std::filesystem::temp_directory_path() /
             ("segnav_episode_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

EpisodeDataset sample() {
  EpisodeDataset d;
  Episode e;
  e.episode_id = "7";
  e.scene_id = "apt_3.glb";
  e.start_position = {1.5f, 0.f, -2.25f};
  e.start_rotation = rotation_from_yaw(0.7f);
  e.object_category = "chair";
  e.geodesic_distance = 3.5f;
  e.euclidean_distance = 2.75f;
  Goal g;
  g.position = {3.f, 0.4f, -1.f};
  g.object_category = "chair";
  g.object_id = 12;
  g.object_name = "living_room_0/chair_2";
  g.view_points = {{2.5f, 0.f, -1.f}, {3.f, 0.f, -0.5f}};
  e.goals.push_back(g);
  d.episodes.push_back(e);
  d.extra["category_to_task_category_id"] = {{"chair", 0}};
  return d;
}

TEST(Episodes, YawQuaternionRoundTrip) {
  for (float yaw : {-3.f, -1.f, 0.f, 0.5f, 2.f, 3.1f})
    EXPECT_NEAR(std::remainder(yaw_from_rotation(rotation_from_yaw(yaw)) - yaw, 2 * M_PI), 0, 1e-5);
}

TEST(Episodes, WriteThenReadIsIdentical) {
  const auto dir = temp_dir();
  for (const char* name : {"episodes.json.gz", "episodes.json"}) {
    const auto path = (dir / name).string();
    write_episodes(sample(), path);
    const auto back = read_episodes(path);
    EXPECT_EQ(episodes_to_json(back), episodes_to_json(sample())) << name;
    ASSERT_EQ(back.episodes.size(), 1u);
    EXPECT_EQ(back.episodes[0].goals[0].view_points.size(), 2u);
    EXPECT_FLOAT_EQ(back.episodes[0].geodesic_distance, 3.5f);
  }
  std::filesystem::remove_all(dir);
}

TEST(Episodes, ReadsAHandWrittenHabitatObjectNavFile) {
  // Habitat's HM3D v1 layout: goals live in goals_by_category, keyed "<scene file>_<category>".
  const char* habitat = R"({
    "episodes": [{"episode_id": "0", "scene_id": "hm3d/val/00800-TEEsavR23oF/TEEsavR23oF.basis.glb",
      "start_position": [-1.2, 0.05, 3.4], "start_rotation": [0, 0.7071068, 0, 0.7071068],
      "info": {"geodesic_distance": 5.2, "euclidean_distance": 4.0, "closest_goal_object_id": 33},
      "goals": [], "start_room": null, "shortest_paths": null, "object_category": "sofa"}],
    "category_to_task_category_id": {"chair": 0, "sofa": 5},
    "goals_by_category": {"TEEsavR23oF.basis.glb_sofa": [{"position": [2.0, 0.3, 1.0], "radius": null,
      "object_id": 33, "object_name": "sofa_33", "object_category": "sofa", "room_id": null, "room_name": null,
      "view_points": [{"agent_state": {"position": [1.5, 0.05, 1.2], "rotation": [0, 0, 0, 1]}, "iou": 0.4}]}]}
  })";
  const auto d = episodes_from_json(nlohmann::json::parse(habitat), "habitat.json");
  ASSERT_EQ(d.episodes.size(), 1u);
  const auto& e = d.episodes[0];
  EXPECT_EQ(e.object_category, "sofa");
  EXPECT_FLOAT_EQ(e.geodesic_distance, 5.2f);
  EXPECT_NEAR(yaw_from_rotation(e.start_rotation), M_PI / 2, 1e-5);
  ASSERT_EQ(e.goals.size(), 1u);
  EXPECT_EQ(e.goals[0].object_id, 33);
  EXPECT_FALSE(e.goals[0].radius.has_value());
  ASSERT_EQ(e.goals[0].view_points.size(), 1u);
  EXPECT_FLOAT_EQ(e.goals[0].view_points[0].x(), 1.5f);
  EXPECT_EQ(e.info["closest_goal_object_id"], 33);
  EXPECT_TRUE(d.extra.contains("category_to_task_category_id"));
}

TEST(Episodes, ReadsAHabitatPointNavEpisode) {
  const char* habitat = R"({"episodes": [{"episode_id": 3, "scene_id": "x.glb",
      "start_position": [0, 0, 0], "start_rotation": [0, 0, 0, 1],
      "info": {"geodesic_distance": 2.0}, "goals": [{"position": [1, 0, 1], "radius": 0.2}]}]})";
  const auto d = episodes_from_json(nlohmann::json::parse(habitat), "pointnav.json");
  EXPECT_EQ(d.episodes[0].episode_id, "3");
  EXPECT_FLOAT_EQ(*d.episodes[0].goals[0].radius, 0.2f);
}

TEST(Episodes, BadFilesNameTheFileAndTheProblem) {
  const auto dir = temp_dir();
  const auto path = (dir / "broken.json.gz").string();
  { std::ofstream(path) << "{not json"; }
  try {
    read_episodes(path);
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("broken.json.gz"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("not valid JSON"), std::string::npos);
  }
  EXPECT_THROW(episodes_from_json(nlohmann::json::parse(R"({"episodes": [{"episode_id": "1"}]})"), "x"), Error);
  EXPECT_THROW(read_episodes((dir / "missing.json").string()), Error);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace segnav::sim::task
