// Episodes in Habitat's ObjectNav / PointNav dataset format (JSON, gzip-compressed when the file
// name ends in .gz), so that Habitat-written episode files for a loaded scene are readable and ours
// open in Habitat. Positions are in the scene's coordinates, Y up; rotations are quaternions
// [x, y, z, w].
//
// ObjectNav goals may sit inline in each episode ("goals") or, as in Habitat's HM3D/MP3D v1 files,
// in "goals_by_category" keyed "<scene file name>_<category>"; both are read, inline is written.
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

namespace segnav::sim::task {

struct Goal {
  Eigen::Vector3f position{0, 0, 0};
  std::optional<float> radius;           // Habitat writes null for ObjectNav goals
  std::string object_category;           // ObjectNav only
  int object_id = -1;                    // instance index in the scene, -1 when unknown
  std::string object_name;
  std::vector<Eigen::Vector3f> view_points;  // agent positions from which the goal counts as reached
};

struct Episode {
  std::string episode_id;
  std::string scene_id;
  Eigen::Vector3f start_position{0, 0, 0};
  Eigen::Vector4f start_rotation{0, 0, 0, 1};  // x, y, z, w
  std::string object_category;  // ObjectNav: the goal category; empty for PointNav
  std::vector<Goal> goals;
  float geodesic_distance = 0;  // info.geodesic_distance
  float euclidean_distance = 0;
  nlohmann::json info = nlohmann::json::object();  // everything else under "info", kept as is
};

struct EpisodeDataset {
  std::vector<Episode> episodes;
  // Top-level keys other than episodes/goals_by_category (e.g. category_to_task_category_id),
  // kept so a read-write round trip loses nothing.
  nlohmann::json extra = nlohmann::json::object();
};

// Reads a .json or .json.gz file. Throws segnav::Error naming the file and the episode/field.
EpisodeDataset read_episodes(const std::string& path);
void write_episodes(const EpisodeDataset& dataset, const std::string& path);

EpisodeDataset episodes_from_json(const nlohmann::json& json, const std::string& source);
nlohmann::json episodes_to_json(const EpisodeDataset& dataset);

// Yaw (radians about +Y) <-> quaternion [x, y, z, w].
Eigen::Vector4f rotation_from_yaw(float yaw);
float yaw_from_rotation(const Eigen::Vector4f& q);

// gzip helpers (zlib), used for episode files and datasets.
std::string read_maybe_gzip(const std::string& path);
void write_maybe_gzip(const std::string& path, const std::string& contents);

}  // namespace segnav::sim::task
