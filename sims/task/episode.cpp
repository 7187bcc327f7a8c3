#include "sims/task/episode.h"

#include <zlib.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav::sim::task {
namespace {

// `contents` as a gzip stream (level 6, as gzopen's "wb6" writes it).
std::string gzip(const std::string& contents, const std::string& path) {
  z_stream z{};
  SEGNAV_CHECK(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) == Z_OK, path + ": cannot start gzip");
  std::string out(deflateBound(&z, static_cast<uLong>(contents.size())), '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(contents.data()));
  z.avail_in = static_cast<uInt>(contents.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  const int status = deflate(&z, Z_FINISH);
  out.resize(z.total_out);
  deflateEnd(&z);
  SEGNAV_CHECK(status == Z_STREAM_END, path + ": gzip failed");
  return out;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

Eigen::Vector3f vec3(const nlohmann::json& j, const std::string& where) {
  SEGNAV_CHECK(j.is_array() && j.size() == 3, where + " must be [x, y, z]");
  return {j[0].get<float>(), j[1].get<float>(), j[2].get<float>()};
}

nlohmann::json to_json(const Eigen::Vector3f& v) { return {v.x(), v.y(), v.z()}; }

Goal goal_from_json(const nlohmann::json& j, const std::string& where) {
  Goal g;
  SEGNAV_CHECK(j.contains("position"), where + " has no position");
  g.position = vec3(j["position"], where + ".position");
  if (j.contains("radius") && !j["radius"].is_null()) g.radius = j["radius"].get<float>();
  if (j.contains("object_category") && j["object_category"].is_string())
    g.object_category = j["object_category"].get<std::string>();
  if (j.contains("object_id") && j["object_id"].is_number_integer()) g.object_id = j["object_id"].get<int>();
  if (j.contains("object_name") && j["object_name"].is_string()) g.object_name = j["object_name"].get<std::string>();
  if (j.contains("view_points") && j["view_points"].is_array()) {
    int k = 0;
    for (const auto& vp : j["view_points"]) {
      const std::string at = where + ".view_points[" + std::to_string(k++) + "]";
      // Habitat: {"agent_state": {"position": [...], "rotation": [...]}, "iou": ...}
      if (vp.is_object() && vp.contains("agent_state"))
        g.view_points.push_back(vec3(vp["agent_state"]["position"], at + ".agent_state.position"));
      else
        g.view_points.push_back(vec3(vp, at));
    }
  }
  return g;
}

nlohmann::json goal_to_json(const Goal& g) {
  nlohmann::json j = {{"position", to_json(g.position)},
                      {"radius", g.radius ? nlohmann::json(*g.radius) : nlohmann::json(nullptr)}};
  if (!g.object_category.empty()) {
    j["object_category"] = g.object_category;
    j["object_id"] = g.object_id;
    j["object_name"] = g.object_name;
    nlohmann::json vps = nlohmann::json::array();
    for (const auto& vp : g.view_points)
      vps.push_back({{"agent_state", {{"position", to_json(vp)}, {"rotation", {0, 0, 0, 1}}}}, {"iou", nullptr}});
    j["view_points"] = vps;
  }
  return j;
}

}  // namespace

Eigen::Vector4f rotation_from_yaw(float yaw) { return {0.f, std::sin(yaw / 2), 0.f, std::cos(yaw / 2)}; }

float yaw_from_rotation(const Eigen::Vector4f& q) {
  // Rotation of -Z (the forward axis) by q, projected on the ground plane.
  const float x = q[0], y = q[1], z = q[2], w = q[3];
  const float fx = -(2 * (x * z + w * y)), fz = -(1 - 2 * (x * x + y * y));
  return std::atan2(-fx, -fz);
}

std::string read_maybe_gzip(const std::string& path) {
  SEGNAV_CHECK(std::filesystem::exists(path), path + ": no such file");
  gzFile f = gzopen(path.c_str(), "rb");  // reads plain files transparently too
  SEGNAV_CHECK(f != nullptr, path + ": cannot open");
  std::string out;
  char buffer[1 << 16];
  int n;
  while ((n = gzread(f, buffer, sizeof buffer)) > 0) out.append(buffer, static_cast<std::size_t>(n));
  int error = 0;
  const char* message = gzerror(f, &error);
  const std::string error_text = error != Z_OK && error != Z_STREAM_END ? message : "";
  gzclose(f);
  SEGNAV_CHECK(n == 0 && error_text.empty(), path + ": corrupt gzip data (" + error_text + ")");
  return out;
}

void write_maybe_gzip(const std::string& path, const std::string& contents) {
  write_file_atomically(path, ends_with(path, ".gz") ? gzip(contents, path) : contents);
}

EpisodeDataset episodes_from_json(const nlohmann::json& json, const std::string& source) {
  SEGNAV_CHECK(json.is_object() && json.contains("episodes") && json["episodes"].is_array(),
               source + ": not an episode file (expected an object with an \"episodes\" array)");
  EpisodeDataset dataset;
  for (const auto& [key, value] : json.items())
    if (key != "episodes" && key != "goals_by_category") dataset.extra[key] = value;
  const nlohmann::json goals_by_category =
      json.contains("goals_by_category") ? json["goals_by_category"] : nlohmann::json::object();
  int index = 0;
  for (const auto& e : json["episodes"]) {
    const std::string where = source + ": episode " + std::to_string(index++);
    try {
      Episode ep;
      ep.episode_id = e.at("episode_id").is_string() ? e["episode_id"].get<std::string>()
                                                     : std::to_string(e["episode_id"].get<long long>());
      ep.scene_id = e.at("scene_id").get<std::string>();
      ep.start_position = vec3(e.at("start_position"), where + " start_position");
      const auto& r = e.at("start_rotation");
      SEGNAV_CHECK(r.is_array() && r.size() == 4, where + " start_rotation must be [x, y, z, w]");
      ep.start_rotation = {r[0].get<float>(), r[1].get<float>(), r[2].get<float>(), r[3].get<float>()};
      if (e.contains("object_category") && e["object_category"].is_string())
        ep.object_category = e["object_category"].get<std::string>();
      if (e.contains("info") && e["info"].is_object()) {
        ep.info = e["info"];
        if (ep.info.contains("geodesic_distance")) ep.geodesic_distance = ep.info["geodesic_distance"].get<float>();
        if (ep.info.contains("euclidean_distance")) ep.euclidean_distance = ep.info["euclidean_distance"].get<float>();
        ep.info.erase("geodesic_distance");
        ep.info.erase("euclidean_distance");
      }
      int g = 0;
      if (e.contains("goals") && e["goals"].is_array())
        for (const auto& goal : e["goals"])
          ep.goals.push_back(goal_from_json(goal, where + " goals[" + std::to_string(g++) + "]"));
      if (ep.goals.empty() && !ep.object_category.empty()) {
        const std::string key =
            std::filesystem::path(ep.scene_id).filename().string() + "_" + ep.object_category;
        if (goals_by_category.contains(key))
          for (const auto& goal : goals_by_category[key])
            ep.goals.push_back(goal_from_json(goal, where + " goals_by_category[" + key + "]"));
      }
      SEGNAV_CHECK(!ep.goals.empty(), where + " (" + ep.episode_id + ") has no goals");
      dataset.episodes.push_back(std::move(ep));
    } catch (const nlohmann::json::exception& ex) {
      throw Error(where + ": " + ex.what());
    }
  }
  return dataset;
}

nlohmann::json episodes_to_json(const EpisodeDataset& dataset) {
  nlohmann::json out = dataset.extra;
  nlohmann::json episodes = nlohmann::json::array();
  for (const auto& ep : dataset.episodes) {
    nlohmann::json info = ep.info;
    info["geodesic_distance"] = ep.geodesic_distance;
    info["euclidean_distance"] = ep.euclidean_distance;
    nlohmann::json goals = nlohmann::json::array();
    for (const auto& g : ep.goals) goals.push_back(goal_to_json(g));
    nlohmann::json e = {{"episode_id", ep.episode_id},
                        {"scene_id", ep.scene_id},
                        {"start_position", to_json(ep.start_position)},
                        {"start_rotation", {ep.start_rotation[0], ep.start_rotation[1], ep.start_rotation[2], ep.start_rotation[3]}},
                        {"info", info},
                        {"goals", goals}};
    if (!ep.object_category.empty()) e["object_category"] = ep.object_category;
    episodes.push_back(e);
  }
  out["episodes"] = episodes;
  return out;
}

EpisodeDataset read_episodes(const std::string& path) {
  const std::string text = read_maybe_gzip(path);
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path + ": not valid JSON (" + e.what() + ")");
  }
  return episodes_from_json(json, path);
}

void write_episodes(const EpisodeDataset& dataset, const std::string& path) {
  write_maybe_gzip(path, episodes_to_json(dataset).dump());
}

}  // namespace segnav::sim::task
