#include "backend/http/scene_summary.h"

#include <algorithm>

#include "sims/scene/scene_orientation.h"

namespace segnav::backend::http {

nlohmann::json scene_summary(const sim::Scene& scene) {
  nlohmann::json objects = nlohmann::json::object();
  for (const auto& [category, count] : scene.instances_per_category())
    objects[std::string(sim::category_info(category).name)] = count;
  nlohmann::json rooms = nlohmann::json::array();
  for (const auto& room : scene.rooms)
    rooms.push_back({{"name", room.name},
                     {"kind", sim::room_kind_name(room.kind)},
                     {"min_xz", {room.min_xz.x(), room.min_xz.y()}},
                     {"max_xz", {room.max_xz.x(), room.max_xz.y()}}});
  const sim::Bounds b = scene.bounds();
  std::size_t texture_bytes = 0;
  for (const auto& t : scene.textures) texture_bytes += t.rgb.size();
  int window_lights = 0;
  for (const auto& l : scene.lights) window_lights += l.kind == sim::Light::Kind::kWindow;
  const auto textured = std::count_if(scene.triangle_texture.begin(), scene.triangle_texture.end(),
                                      [](std::int32_t t) { return t >= 0; });
  return {{"name", scene.name},
          {"lights", {{"count", scene.lights.size()}, {"windows", window_lights}, {"ambient", scene.ambient}}},
          {"textures", scene.textures.size()},
          {"textured_triangles", textured},
          {"texture_bytes", texture_bytes},
          {"triangles", scene.triangle_count()},
          {"vertices", scene.positions.size()},
          {"instances", scene.instances.size()},
          {"rooms", rooms},
          {"objects_per_category", objects},
          {"bounds", {{"min", {b.min.x(), b.min.y(), b.min.z()}}, {"max", {b.max.x(), b.max.y(), b.max.z()}}}}};
}

nlohmann::json scene_info(const sim::Scene& scene, const sim::LoadReport& report, const std::string& source) {
  auto info = scene_summary(scene);
  const auto floor = sim::check_floor(scene);
  info["orientation"] = report.orientation;
  info["categories_file"] = report.categories_file;
  info["floor"] = {{"up_facing_m2", floor.up_area_m2},
                   {"axis_m2", {floor.axis_area_m2.x(), floor.axis_area_m2.y(), floor.axis_area_m2.z()}}};
  info["warnings"] = report.warnings;
  if (floor.warning) info["warnings"].push_back(source + ": " + *floor.warning);
  return info;
}

}  // namespace segnav::backend::http
