// segnav scene generate | info | stats
#include <CLI/CLI.hpp>
#include <algorithm>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "backend/cli/commands.h"
#include "backend/cli/scene_source.h"
#include "backend/http/scene_summary.h"
#include "sims/core/check.h"
#include "sims/env/co_detection.h"
#include "sims/env/scene_library.h"
#include "sims/scene/procgen.h"
#include "sims/scene/scene_io.h"
#include "sims/scene/scene_orientation.h"

namespace segnav::backend::cli {
namespace {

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
      const auto summary = http::scene_info(scene, report, *file);
      // The loader printed its own warnings; the floor check's comes after them.
      if (summary["warnings"].size() > report.warnings.size())
        std::cerr << "warning: " << summary["warnings"].back().get<std::string>() << "\n";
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
