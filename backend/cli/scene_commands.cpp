// segnav scene generate | info | stats
#include <CLI/CLI.hpp>
#include <algorithm>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "backend/cli/commands.h"
#include "backend/cli/scene_source.h"
#include "sims/core/check.h"
#include "sims/env/co_detection.h"
#include "sims/env/scene_library.h"
#include "sims/scene/procgen.h"
#include "sims/scene/scene_io.h"
#include "sims/scene/scene_orientation.h"

namespace segnav::backend::cli {
namespace {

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
  return {{"name", scene.name},
          {"lights", {{"count", scene.lights.size()}, {"windows", window_lights}, {"ambient", scene.ambient}}},
          {"texture_bytes", texture_bytes},
          {"triangles", scene.triangle_count()},
          {"vertices", scene.positions.size()},
          {"instances", scene.instances.size()},
          {"rooms", rooms},
          {"objects_per_category", objects},
          {"bounds", {{"min", {b.min.x(), b.min.y(), b.min.z()}}, {"max", {b.max.x(), b.max.y(), b.max.z()}}}}};
}

void print_summary(const nlohmann::json& s) {
  std::cout << s["name"].get<std::string>() << ": " << s["triangles"] << " triangles, "
            << s["instances"] << " instances, " << s["rooms"].size() << " rooms\n";
  for (const auto& room : s["rooms"])
    std::cout << "  room " << room["name"].get<std::string>() << " (" << room["kind"].get<std::string>() << ")\n";
  for (const auto& [name, count] : s["objects_per_category"].items())
    std::cout << "  " << name << ": " << count << "\n";
  const auto& b = s["bounds"];
  std::cout << "  bounds " << b["min"].dump() << " .. " << b["max"].dump() << "\n";
  if (s["lights"]["count"].get<int>() > 0)
    std::cout << "  lights: " << s["lights"]["count"] << " (" << s["lights"]["windows"] << " windows), ambient "
              << s["lights"]["ambient"] << "\n";
  if (s.contains("orientation")) std::cout << "  orientation: " << s["orientation"].get<std::string>() << "\n";
  if (s.value("textures", 0) > 0)
    std::cout << "  textures: " << s["textures"] << " (" << s["textured_triangles"] << " textured triangles, "
              << s["texture_bytes"] << " bytes)\n";
  if (!s.value("categories_file", std::string()).empty())
    std::cout << "  categories from " << s["categories_file"].get<std::string>() << "\n";
}

}  // namespace

void add_scene_commands(CLI::App& app) {
  auto* scene = app.add_subcommand("scene", "generate, inspect and measure scenes");
  scene->require_subcommand(1);

  {
    auto* cmd = scene->add_subcommand("generate", "generate a procedural apartment or house as GLB");
    auto seed = std::make_shared<std::uint64_t>(0);
    auto rooms = std::make_shared<int>(0);
    auto out = std::make_shared<std::string>();
    auto preset = std::make_shared<std::string>("apartment");
    cmd->add_option("--seed", *seed, "generator seed")->required();
    cmd->add_option("--preset", *preset, "apartment (1-6 rooms, flat colours) or house (6-14 rooms, textured, lit, cluttered)")
        ->capture_default_str();
    cmd->add_option("--rooms", *rooms, "rooms (apartment 1-6, house 6-14; 0 = drawn from the seed)")->check(CLI::Range(0, 14));
    auto atypical = std::make_shared<float>(0.f);
    cmd->add_option("--out", *out, "output .glb file")->required();
    cmd->add_option("--atypical", *atypical,
                    "fraction of beds, toilets and sofas placed in rooms of other kinds (L-sTDE's atypical layouts)")
        ->check(CLI::Range(0.0, 1.0));
    cmd->callback([=] {
      const sim::Scene s = sim::generate_preset(*preset, *seed, *rooms, *atypical);
      sim::export_glb(s, *out);
      std::cout << "wrote " << *out << ": " << s.rooms.size() << " rooms, " << s.instances.size()
                << " instances, " << s.triangle_count() << " triangles, " << s.lights.size() << " lights, "
                << s.textures.size() << " textures\n";
    });
  }
  {
    auto* cmd = scene->add_subcommand(
        "info", "rooms, objects per category, triangles, bounds, the up axis used and a floor check");
    auto file = std::make_shared<std::string>();
    auto options = std::make_shared<sim::LoadOptions>();
    auto json = std::make_shared<bool>(false);
    cmd->add_option("file", *file, "scene file, or a generated id (apt_<seed>, house_<seed>[_atypical])")->required();
    add_scene_load_options(*cmd, *options);
    cmd->add_flag("--json", *json, "print JSON");
    cmd->callback([=] {
      sim::LoadReport report;
      const sim::Scene scene = sim::env::load_scene_by_id(*file, {"", *options}, &report);
      auto summary = scene_summary(scene);
      const auto floor = sim::check_floor(scene);
      summary["orientation"] = report.orientation;
      summary["categories_file"] = report.categories_file;
      summary["textures"] = scene.textures.size();
      summary["textured_triangles"] = std::count_if(scene.triangle_texture.begin(), scene.triangle_texture.end(),
                                                    [](std::int32_t t) { return t >= 0; });
      summary["floor"] = {{"up_facing_m2", floor.up_area_m2},
                          {"axis_m2", {floor.axis_area_m2.x(), floor.axis_area_m2.y(), floor.axis_area_m2.z()}}};
      summary["warnings"] = report.warnings;
      if (floor.warning) {
        summary["warnings"].push_back(*file + ": " + *floor.warning);
        std::cerr << "warning: " << *file << ": " << *floor.warning << "\n";
      }
      if (*json) std::cout << summary.dump(2) << "\n";
      else print_summary(summary);
    });
  }
  {
    auto* cmd = scene->add_subcommand(
        "stats", "layout statistics (co-occurrence per room kind) of generated apartments, as JSON");
    auto first = std::make_shared<std::uint64_t>(0);
    auto count = std::make_shared<int>(100);
    auto out = std::make_shared<std::string>();
    auto per_observation = std::make_shared<bool>(false);
    auto request = std::make_shared<sim::env::CoDetectionRequest>();
    auto size = std::make_shared<int>(64);
    cmd->add_option("--first-seed", *first, "first seed");
    cmd->add_option("--count", *count, "number of apartments")->check(CLI::Range(1, 100000));
    cmd->add_option("--out", *out, "write to this file instead of standard output");
    cmd->add_flag("--per-observation", *per_observation,
                  "co-detections per view instead (L-sTDE's layout prior): which categories are seen together in one "
                  "frame, over random navigable poses of --scenes");
    cmd->add_option("--scenes", request->scenes, "with --per-observation: the scene list")->capture_default_str();
    cmd->add_option("--frames", request->frames_per_scene, "with --per-observation: frames per scene")->capture_default_str();
    cmd->add_option("--min-pixels", request->min_pixels, "with --per-observation: pixels an instance needs to count")
        ->capture_default_str();
    cmd->add_option("--size", *size, "with --per-observation: frame width and height")->capture_default_str();
    cmd->add_option("--threads", request->threads, "with --per-observation: scenes rendered in parallel")->capture_default_str();
    cmd->callback([=] {
      std::string text;
      if (*per_observation) {
        auto task = sim::task::TaskConfig::objectgoal();
        task.camera.width = task.camera.height = *size;
        text = sim::env::co_detections(task, *request).to_json().dump();
      } else {
        sim::LayoutStatistics stats;
        for (int i = 0; i < *count; ++i) stats.add(sim::generate_apartment(*first + static_cast<std::uint64_t>(i)));
        text = stats.to_json().dump(2);
      }
      if (out->empty()) {
        std::cout << text << "\n";
      } else {
        std::ofstream file(*out);
        SEGNAV_CHECK(file.good(), *out + ": cannot write the statistics file");
        file << text << "\n";
      }
    });
  }
}

}  // namespace segnav::backend::cli
