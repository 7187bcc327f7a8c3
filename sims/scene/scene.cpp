#include "sims/scene/scene.h"

#include <Eigen/Geometry>
#include <cmath>

#include "sims/core/check.h"

namespace segnav::sim {

namespace {
// Keeps the optional per-vertex and per-triangle texture arrays in step with what was appended.
void pad_texture_arrays(Scene& s) {
  if (!s.uvs.empty()) s.uvs.resize(s.positions.size(), Eigen::Vector2f::Zero());
  if (!s.triangle_texture.empty()) s.triangle_texture.resize(s.triangles.size(), -1);
}
}  // namespace

const char* room_kind_name(RoomKind kind) {
  switch (kind) {
    case RoomKind::kKitchen: return "kitchen";
    case RoomKind::kLivingRoom: return "living_room";
    case RoomKind::kBedroom: return "bedroom";
    case RoomKind::kBathroom: return "bathroom";
    case RoomKind::kHallway: return "hallway";
    case RoomKind::kOffice: return "office";
    case RoomKind::kDining: return "dining_room";
    case RoomKind::kLaundry: return "laundry";
  }
  return "unknown";
}

Bounds Scene::bounds() const {
  Bounds b;
  if (positions.empty()) return b;
  b.min = b.max = positions.front();
  for (const auto& p : positions) {
    b.min = b.min.cwiseMin(p);
    b.max = b.max.cwiseMax(p);
  }
  return b;
}

int Scene::add_instance(Instance instance) {
  instances.push_back(std::move(instance));
  return static_cast<int>(instances.size()) - 1;
}

void Scene::add_triangle(int instance, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                         const Eigen::Vector3f& c, const Eigen::Vector3f& color) {
  SEGNAV_ASSERT(instance >= 0 && instance < static_cast<int>(instances.size()));
  const auto base = static_cast<std::uint32_t>(positions.size());
  positions.insert(positions.end(), {a, b, c});
  colors.insert(colors.end(), {color, color, color});
  triangles.push_back({base, base + 1, base + 2});
  triangle_instance.push_back(instance);
  pad_texture_arrays(*this);
}

void Scene::add_quad(int instance, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                     const Eigen::Vector3f& c, const Eigen::Vector3f& d,
                     const Eigen::Vector3f& color) {
  SEGNAV_ASSERT(instance >= 0 && instance < static_cast<int>(instances.size()));
  const auto base = static_cast<std::uint32_t>(positions.size());
  positions.insert(positions.end(), {a, b, c, d});
  colors.insert(colors.end(), {color, color, color, color});
  triangles.push_back({base, base + 1, base + 2});
  triangles.push_back({base, base + 2, base + 3});
  triangle_instance.push_back(instance);
  triangle_instance.push_back(instance);
  pad_texture_arrays(*this);
}

void Scene::add_box(int instance, const Eigen::Vector3f& center, const Eigen::Vector3f& half,
                    float yaw, const Eigen::Vector3f& color) {
  const Eigen::Matrix3f r = Eigen::AngleAxisf(yaw, Eigen::Vector3f::UnitY()).toRotationMatrix();
  auto corner = [&](float sx, float sy, float sz) -> Eigen::Vector3f {
    return center + r * Eigen::Vector3f(sx * half.x(), sy * half.y(), sz * half.z());
  };
  const Eigen::Vector3f p000 = corner(-1, -1, -1), p001 = corner(-1, -1, 1),
                        p010 = corner(-1, 1, -1), p011 = corner(-1, 1, 1),
                        p100 = corner(1, -1, -1), p101 = corner(1, -1, 1),
                        p110 = corner(1, 1, -1), p111 = corner(1, 1, 1);
  add_quad(instance, p001, p101, p111, p011, color);  // +z
  add_quad(instance, p100, p000, p010, p110, color);  // -z
  add_quad(instance, p101, p100, p110, p111, color);  // +x
  add_quad(instance, p000, p001, p011, p010, color);  // -x
  add_quad(instance, p011, p111, p110, p010, color);  // +y
  add_quad(instance, p000, p100, p101, p001, color);  // -y
}

void Scene::append(const Scene& other) {
  const auto vertex_base = static_cast<std::uint32_t>(positions.size());
  const auto instance_base = static_cast<std::int32_t>(instances.size());
  const auto room_base = static_cast<int>(rooms.size());
  const auto texture_base = static_cast<std::int32_t>(textures.size());
  const std::size_t triangle_base = triangles.size();
  if (!other.uvs.empty() && uvs.empty()) uvs.resize(positions.size(), Eigen::Vector2f::Zero());
  if (!other.triangle_texture.empty() && triangle_texture.empty()) triangle_texture.resize(triangles.size(), -1);
  positions.insert(positions.end(), other.positions.begin(), other.positions.end());
  colors.insert(colors.end(), other.colors.begin(), other.colors.end());
  for (const auto& t : other.triangles)
    triangles.push_back({t[0] + vertex_base, t[1] + vertex_base, t[2] + vertex_base});
  for (auto i : other.triangle_instance) triangle_instance.push_back(i + instance_base);
  for (auto inst : other.instances) {
    if (inst.room >= 0) inst.room += room_base;
    instances.push_back(std::move(inst));
  }
  rooms.insert(rooms.end(), other.rooms.begin(), other.rooms.end());
  for (auto light : other.lights) {
    if (light.room >= 0) light.room += room_base;
    lights.push_back(light);
  }
  textures.insert(textures.end(), other.textures.begin(), other.textures.end());
  if (!other.uvs.empty()) uvs.insert(uvs.end(), other.uvs.begin(), other.uvs.end());
  if (!other.triangle_texture.empty()) {
    triangle_texture.resize(triangle_base);
    for (auto t : other.triangle_texture) triangle_texture.push_back(t < 0 ? -1 : t + texture_base);
  }
  pad_texture_arrays(*this);
}

std::map<CategoryId, int> Scene::instances_per_category() const {
  std::map<CategoryId, int> counts;
  for (const auto& inst : instances) ++counts[inst.category];
  return counts;
}

std::vector<int> Scene::triangles_per_instance() const {
  std::vector<int> counts(instances.size(), 0);
  for (auto i : triangle_instance) ++counts[static_cast<std::size_t>(i)];
  return counts;
}

void Scene::validate(const std::string& source) const {
  SEGNAV_CHECK(!triangles.empty(),
               source + ": the scene has no triangles; check that the file holds triangle meshes "
                        "(points and lines are ignored)");
  SEGNAV_CHECK(colors.size() == positions.size(),
               source + ": " + std::to_string(colors.size()) + " vertex colours for " +
                   std::to_string(positions.size()) + " vertices");
  SEGNAV_CHECK(triangle_instance.size() == triangles.size(),
               source + ": " + std::to_string(triangle_instance.size()) +
                   " triangle instance ids for " + std::to_string(triangles.size()) +
                   " triangles");
  for (const auto& t : triangles)
    for (auto v : t)
      SEGNAV_CHECK(v < positions.size(), source + ": a triangle refers to vertex " +
                                             std::to_string(v) + " of " +
                                             std::to_string(positions.size()));
  for (auto i : triangle_instance)
    SEGNAV_CHECK(i >= 0 && static_cast<std::size_t>(i) < instances.size(),
                 source + ": a triangle refers to instance " + std::to_string(i) + " of " +
                     std::to_string(instances.size()));
  SEGNAV_CHECK(uvs.empty() || uvs.size() == positions.size(),
               source + ": " + std::to_string(uvs.size()) + " texture coordinates for " +
                   std::to_string(positions.size()) + " vertices");
  SEGNAV_CHECK(triangle_texture.empty() || triangle_texture.size() == triangles.size(),
               source + ": " + std::to_string(triangle_texture.size()) + " triangle texture ids for " +
                   std::to_string(triangles.size()) + " triangles");
  for (auto t : triangle_texture)
    SEGNAV_CHECK(t < static_cast<std::int32_t>(textures.size()) && (t < 0 || !uvs.empty()),
                 source + ": a triangle refers to texture " + std::to_string(t) + " of " +
                     std::to_string(textures.size()) + (uvs.empty() ? " and the scene has no texture coordinates" : ""));
  for (const auto& tex : textures)
    SEGNAV_CHECK(tex.width > 0 && tex.height > 0 &&
                     tex.rgb.size() == 3 * static_cast<std::size_t>(tex.width) * static_cast<std::size_t>(tex.height),
                 source + ": texture " + tex.source + " holds " + std::to_string(tex.rgb.size()) + " bytes for " +
                     std::to_string(tex.width) + "x" + std::to_string(tex.height) + " texels");
  for (const auto& light : lights)
    SEGNAV_CHECK(light.room >= -1 && light.room < static_cast<int>(rooms.size()) &&
                     light.intensity.minCoeff() >= 0,
                 source + ": a light refers to room " + std::to_string(light.room) + " of " +
                     std::to_string(rooms.size()) + " or has a negative intensity");
  bool any_category = false;
  for (const auto& inst : instances)
    any_category |= inst.category != category::kVoid && inst.category != category::kUnlabeled;
  SEGNAV_CHECK(any_category,
               source + ": no object has a category; name nodes, meshes or materials after "
                        "mpcat40 categories (e.g. 'chair_1'), or pass a sidecar mapping with "
                        "--categories FILE.json ({\"node or material name\": \"category\"})");
}

}  // namespace segnav::sim
