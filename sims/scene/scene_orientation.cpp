#include "sims/scene/scene_orientation.h"

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <tuple>
#include <nlohmann/json.hpp>
#include <sstream>

#include "sims/core/check.h"

namespace segnav::sim {
namespace {

namespace fs = std::filesystem;

std::string axis_text(const Eigen::Vector3f& a) {
  static const char* names[] = {"X", "Y", "Z"};
  for (int k = 0; k < 3; ++k)
    if (std::fabs(std::fabs(a[k]) - 1.f) < 1e-4f) return std::string(a[k] > 0 ? "+" : "-") + names[k];
  std::ostringstream out;
  out << "(" << a.x() << ", " << a.y() << ", " << a.z() << ")";
  return out.str();
}

// The front paired with an up given alone: Habitat's for Z-up stages (+Y), -Z otherwise.
Eigen::Vector3f default_front(const Eigen::Vector3f& up) {
  if (std::fabs(up.z()) > 0.9f) return {0, 1, 0};
  if (std::fabs(up.x()) > 0.9f) return {0, 0, -1};
  return std::fabs(up.y()) > 0.9f ? Eigen::Vector3f(0, 0, -1) : Eigen::Vector3f(0, 1, 0);
}

Eigen::Vector3f axis_from_json(const nlohmann::json& j, const std::string& where) {
  SEGNAV_CHECK(j.is_array() && j.size() == 3 && j[0].is_number() && j[1].is_number() && j[2].is_number(),
               where + " must be [x, y, z], got " + j.dump());
  Eigen::Vector3f a(j[0].get<float>(), j[1].get<float>(), j[2].get<float>());
  SEGNAV_CHECK(a.norm() > 1e-6f, where + " is the zero vector");
  return a.normalized();
}

nlohmann::json read_json(const std::string& file) {
  std::ifstream in(file);
  SEGNAV_CHECK(in.good(), file + ": cannot read the config");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(file + ": not valid JSON (" + e.what() + ")");
  }
}

// up/front of a stage config object (either may be absent).
std::optional<Orientation> orientation_from(const nlohmann::json& attributes, const std::string& file,
                                            const std::string& where) {
  if (!attributes.is_object() || (!attributes.contains("up") && !attributes.contains("front"))) return std::nullopt;
  Orientation o;
  o.source = file;
  if (attributes.contains("up")) o.up = axis_from_json(attributes["up"], file + ": " + where + "up");
  o.front = attributes.contains("front") ? axis_from_json(attributes["front"], file + ": " + where + "front")
                                         : default_front(o.up);
  return o;
}

void check_perpendicular(const Orientation& o) {
  SEGNAV_CHECK(std::fabs(o.up.dot(o.front)) < 1e-3f,
               o.source + ": the front axis " + axis_text(o.front) + " is not perpendicular to the up axis " +
                   axis_text(o.up) + "; give --front as well (e.g. --up z --front y)");
}

std::string stem_of(const fs::path& p) {
  const std::string name = p.filename().string();
  return name.substr(0, name.find('.'));
}

}  // namespace

bool Orientation::is_identity() const {
  return (up - Eigen::Vector3f(0, 1, 0)).norm() < 1e-6f && (front - Eigen::Vector3f(0, 0, -1)).norm() < 1e-6f;
}

std::string Orientation::describe() const {
  return "up " + axis_text(up) + ", front " + axis_text(front) + " (" +
         (source == "default" ? std::string("segnav's default") : "from " + source) + ")";
}

Eigen::Vector3f parse_axis(const std::string& text, const std::string& what) {
  std::string t;
  for (char c : text) t += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  float sign = 1.f;
  std::string name = t;
  if (!name.empty() && (name[0] == '-' || name[0] == '+')) {
    sign = name[0] == '-' ? -1.f : 1.f;
    name = name.substr(1);
  }
  if (name == "x") return {sign, 0, 0};
  if (name == "y") return {0, sign, 0};
  if (name == "z") return {0, 0, sign};
  std::istringstream in(t);
  Eigen::Vector3f a;
  char c1 = 0, c2 = 0;
  if (in >> a.x() >> c1 >> a.y() >> c2 >> a.z() && c1 == ',' && c2 == ',' && (in >> std::ws).eof() &&
      a.norm() > 1e-6f)
    return a.normalized();
  throw Error(what + ": '" + text + "' is not an axis; use x, y, z, -x, -y, -z or three components like 0,0,1");
}

Orientation scene_orientation(const std::string& path, const std::string& up, const std::string& front,
                              const std::string& stage_config) {
  Orientation o;
  if (!up.empty() || !front.empty()) {
    o.source = up.empty() ? "--front" : "--up";
    if (!up.empty()) o.up = parse_axis(up, "--up");
    o.front = front.empty() ? default_front(o.up) : parse_axis(front, "--front");
    check_perpendicular(o);
    return o;
  }
  const fs::path scene(path);
  std::vector<std::string> stages;
  if (!stage_config.empty()) {
    SEGNAV_CHECK(fs::is_regular_file(stage_config), stage_config + ": no such stage config (--stage-config)");
    stages.push_back(stage_config);
  } else {
    const fs::path beside = scene.parent_path() / (stem_of(scene) + ".stage_config.json");
    if (fs::is_regular_file(beside)) stages.push_back(beside.string());
  }
  for (const auto& file : stages)
    if (auto found = orientation_from(read_json(file), file, "")) {
      check_perpendicular(*found);
      return *found;
    }
  fs::path dir = fs::absolute(scene).parent_path();
  for (int level = 0; level < 4 && !dir.empty(); ++level, dir = dir.parent_path()) {
    std::error_code ec;
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string name = entry.path().filename().string();
      if (!entry.is_regular_file() || name.size() < 27 ||
          name.compare(name.size() - 26, 26, ".scene_dataset_config.json") != 0)
        continue;
      const auto json = read_json(entry.path().string());
      if (json.contains("stages") && json["stages"].contains("default_attributes"))
        if (auto found = orientation_from(json["stages"]["default_attributes"], entry.path().string(),
                                          "stages.default_attributes.")) {
          check_perpendicular(*found);
          return *found;
        }
    }
    if (dir == dir.root_path()) break;
  }
  return o;
}

void apply_orientation(Scene& scene, const Orientation& o) {
  if (o.is_identity()) return;
  Eigen::Matrix3f file_axes, world_axes;
  file_axes << o.up, o.front, o.up.cross(o.front);
  const Eigen::Vector3f world_up(0, 1, 0), world_front(0, 0, -1);
  world_axes << world_up, world_front, world_up.cross(world_front);
  const Eigen::Matrix3f rotation = world_axes * file_axes.transpose();
  for (auto& p : scene.positions) p = rotation * p;
}

FloorCheck check_floor(const Scene& scene) {
  FloorCheck check;
  // The floor is one plane covering the footprint; a wall's plane covers its length times the
  // storey height, less than the floor of any room deeper than it is tall. So the largest flat
  // plane (surfaces with the same facing, binned every 5 cm along their normal) should face up.
  constexpr float kBin = 0.05f;
  std::map<std::tuple<int, int, long>, double> planes;  // (axis, sign, bin) -> area
  for (const auto& t : scene.triangles) {
    const Eigen::Vector3f& a = scene.positions[t[0]];
    const Eigen::Vector3f n = (scene.positions[t[1]] - a).cross(scene.positions[t[2]] - a);
    const double area = 0.5 * n.norm();
    if (!(area > 0)) continue;
    const Eigen::Vector3f unit = n.normalized();
    for (int k = 0; k < 3; ++k)
      if (std::fabs(unit[k]) > 0.9f)
        planes[{k, unit[k] > 0 ? 1 : -1, std::lround(a[k] / kBin)}] += area;
  }
  Eigen::Vector3i best_sign(1, 1, 1);
  for (const auto& [key, area] : planes) {
    const auto [k, sign, bin] = key;
    // A scan's floor is not quite flat: a plane takes its neighbouring bins too.
    double total = area;
    for (long d : {-1L, 1L}) {
      const auto it = planes.find({k, sign, bin + d});
      if (it != planes.end()) total += it->second;
    }
    if (total > check.axis_area_m2[k]) {
      check.axis_area_m2[k] = total;
      best_sign[k] = sign;
    }
  }
  check.up_area_m2 = check.axis_area_m2.y();
  int best = 1;
  for (int k : {0, 2})
    if (check.axis_area_m2[k] > check.axis_area_m2[best]) best = k;
  if (best != 1 || check.up_area_m2 <= 0) {
    static const char* names[] = {"x", "y", "z"};
    std::ostringstream out;
    out.precision(1);
    out << std::fixed << "no floor found under the chosen up axis: the largest horizontal plane holds "
        << check.up_area_m2 << " m2, but a plane facing world " << (best_sign[best] < 0 ? "-" : "+") << names[best]
        << " holds " << check.axis_area_m2[best] << " m2; the scene may use another up axis (try --up "
        << (best_sign[best] < 0 ? "-" : "") << names[best] << " when it was loaded with Y up)";
    check.warning = out.str();
  }
  return check;
}

}  // namespace segnav::sim
