// Procedural apartments: deterministic per seed, 1-6 typed rooms joined by doorways, furnished by
// room type with realistic co-occurrence, varied sizes, colours and surface patterns, no
// overlapping objects. Also the layout statistics (category counts and co-occurrence per room
// kind) measured on generated scenes, from which L-sTDE estimates its Dirichlet priors.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "sims/scene/scene.h"

namespace segnav::sim {

struct ApartmentConfig {
  int rooms = 0;               // 1..6; 0 = drawn from the seed
  float wall_height = 2.6f;    // metres
  float wall_thickness = 0.1f;
  float door_width = 1.0f;     // wide enough for a 0.18 m radius agent with margin
  float door_height = 2.1f;
  float min_room_size = 2.6f;  // shortest side of a room, metres
  float max_room_size = 5.5f;
  bool small_objects = true;   // cushions, books, lamps, towels, ... on and around furniture
  // L-sTDE's atypical layouts: this fraction of beds, toilets and sofas stands in a room of
  // another kind (procgen_atypical.cpp); 0 leaves the apartment as its seed gives it.
  float atypical_fraction = 0.f;
  // What houses turn on (HouseConfig sets them; an apartment may ask for any of them, and with all
  // of them off it is the same scene, bit for bit, as before they existed):
  bool lights = false;          // ceiling lights and window daylight (Scene::lights)
  bool textures = false;        // procedural textures on every surface (procgen_textures.cpp)
  bool varied_designs = false;  // three or more shape designs for every goal category
  int clutter_per_room = 0;     // mean number of extra small objects per room (books, shoes, ...)
  bool reachable_goals = false; // furniture never walls off a goal object (chair, bed, sofa, ...)
  // The lights, when `lights` is on: irradiance at 1 m of a ceiling light and of a window's
  // daylight along its normal, the ambient term, and the share of rooms whose ceiling lights
  // are dimmed to a fifth to a half (some rooms in real homes are dim).
  float light_intensity = 2.6f;
  float daylight_intensity = 1.6f;
  float ambient = 0.12f;
  float dim_room_fraction = 0.3f;
};

// Houses: 6-14 rooms along corridors, laid out as homes are (a public wing with living, dining
// and kitchen, a private one with bedrooms and bathrooms off the corridor), textured, lit,
// cluttered. The apartment generator's furnishing is reused room by room.
struct HouseConfig : ApartmentConfig {
  HouseConfig() {
    rooms = 0;                 // 6..14; 0 = drawn from the seed
    min_room_size = 2.8f;
    max_room_size = 6.0f;
    lights = true;
    textures = true;
    varied_designs = true;
    reachable_goals = true;
    clutter_per_room = 16;     // on top of the apartment furnishing's own small objects
  }
  float corridor_width = 1.6f;  // metres
  float min_band_depth = 3.2f;  // depth of the rooms on either side of the corridor
  float max_band_depth = 5.5f;
};


// The fraction the atypical scene sets use (L-sTDE issue: default 0.5).
inline constexpr float kAtypicalFraction = 0.5f;

// The room kind the generator furnishes a category in (beds in bedrooms, toilets in bathrooms,
// sofas in living rooms): what the atypical mode moves them out of. nullopt for other categories.
std::optional<RoomKind> typical_room_kind(CategoryId category);

// How a scene places a goal category, judged by room kinds: atypical when no instance of it stands
// in a room of its typical kind (experience points to the wrong room), typical when one does,
// unknown when the category has no typical kind or the scene has no rooms.
enum class GoalPlacement { kUnknown, kTypical, kAtypical };
GoalPlacement goal_placement(const Scene& scene, CategoryId category);
const char* goal_placement_name(GoalPlacement placement);  // "", "typical", "atypical"

// Same seed and config -> the same scene, bit for bit, on every machine.
Scene generate_apartment(std::uint64_t seed, const ApartmentConfig& config = {});

// Scene name used for generated apartments ("apt_<seed>").
std::string apartment_name(std::uint64_t seed);

Scene generate_house(std::uint64_t seed, const HouseConfig& config = {});
std::string house_name(std::uint64_t seed);  // "house_<seed>"

// The named presets of commands and jobs: "apartment" (ApartmentConfig) or "house" (HouseConfig),
// with `rooms` (0 = from the seed) and the atypical fraction. Throws segnav::Error naming the
// preset or the field that is out of range.
inline constexpr const char* kScenePresets = "apartment, house";
Scene generate_preset(const std::string& preset, std::uint64_t seed, int rooms = 0, float atypical_fraction = 0.f);


// Counts measured on scenes (generated or loaded ones with rooms): for every room kind, the number
// of rooms, the number of instances of each category, the number of rooms containing each
// category, and for every category pair the number of rooms containing both.
struct LayoutStatistics {
  int scenes = 0;
  std::array<int, kRoomKindCount> rooms{};
  std::array<std::array<int, kCategoryCount>, kRoomKindCount> instances{};
  std::array<std::array<int, kCategoryCount>, kRoomKindCount> rooms_with{};
  std::array<std::array<int, kCategoryCount>, kCategoryCount> co_occurrence{};  // same room
  void add(const Scene& scene);
  nlohmann::json to_json() const;
};

}  // namespace segnav::sim
