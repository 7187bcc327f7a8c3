// The scene: triangle meshes where every triangle belongs to an object instance, and every instance
// has one category of the mpcat40 table (categories.h) and a material.
//
// Coordinates are metres, Y up (Habitat's convention); the floor of a generated apartment is y = 0.
// A Scene is plain data: generators and loaders fill it, the renderer and navigation read it.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "sims/scene/categories.h"

namespace segnav::sim {

// A procedural surface pattern evaluated at the hit point (world coordinates), so that colour
// alone never gives a category away.
enum class Pattern : std::uint8_t { kPlain = 0, kChecker = 1, kStripes = 2, kGrain = 3 };

struct Material {
  Eigen::Vector3f color{0.7f, 0.7f, 0.7f};   // linear RGB in [0,1]; multiplies the vertex colour
  Eigen::Vector3f color2{0.5f, 0.5f, 0.5f};  // second colour of the pattern
  Pattern pattern = Pattern::kPlain;
  float pattern_scale = 0.25f;  // metres per pattern period
};

struct Instance {
  std::string name;  // unique within the scene, e.g. "bedroom_1/bed_0"
  CategoryId category = category::kUnlabeled;
  int room = -1;  // index into Scene::rooms, -1 when not in a room (or unknown)
  Material material;
};

// Apartments use the first six kinds; houses (procgen.h) all eight.
enum class RoomKind : std::uint8_t {
  kKitchen, kLivingRoom, kBedroom, kBathroom, kHallway, kOffice, kDining, kLaundry
};
inline constexpr int kRoomKindCount = 8;
const char* room_kind_name(RoomKind kind);

struct Room {
  RoomKind kind = RoomKind::kLivingRoom;
  std::string name;               // "bedroom_1"
  Eigen::Vector2f min_xz{0, 0};   // axis-aligned footprint, metres
  Eigen::Vector2f max_xz{0, 0};
};

// A base-colour image sampled with texture coordinates (textured scene files). Row-major, top row
// first, 3 bytes (r, g, b) per texel; coordinates follow glTF/assimp: u right, v up from the
// bottom-left corner, repeating outside [0, 1].
struct Texture {
  std::string source;  // file name or "embedded:<index>", for messages
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;
};

// A light of the scene (houses; loaded scenes and apartments have none unless asked for). Its
// irradiance at distance d is intensity / d² (inverse-square) times the cosine at the surface,
// and, for a window's daylight, times the cosine about `direction` (light leaves the window into
// the room only). Shadows are hard, from occlusion rays towards `position` for the strongest
// lights at each hit (render/lighting.h). A light shines on the surfaces of its own room (`room`,
// -1: on every surface), the renderer's per-room culling.
struct Light {
  enum class Kind : std::uint8_t { kPoint = 0, kWindow = 1 };
  Kind kind = Kind::kPoint;
  Eigen::Vector3f position{0, 0, 0};
  Eigen::Vector3f intensity{1, 1, 1};   // linear RGB, irradiance at 1 m
  Eigen::Vector3f direction{0, -1, 0};  // kWindow: unit, into the room
  int room = -1;
};

struct Bounds {
  Eigen::Vector3f min{0, 0, 0};
  Eigen::Vector3f max{0, 0, 0};
};

struct Scene {
  std::string name;
  std::vector<Eigen::Vector3f> positions;
  std::vector<Eigen::Vector3f> colors;  // one per position; linear RGB in [0,1]
  std::vector<std::array<std::uint32_t, 3>> triangles;
  std::vector<std::int32_t> triangle_instance;  // one per triangle, index into instances
  std::vector<Instance> instances;
  std::vector<Room> rooms;  // empty for loaded scenes without room information
  // Textures: uvs is empty or one per position; triangle_texture is empty or one per triangle
  // (index into textures, -1 for none). A textured triangle's colour is its vertex colour times
  // the texel (bilinear). Generated houses have procedural ones; apartments have none.
  std::vector<Eigen::Vector2f> uvs;
  std::vector<Texture> textures;
  std::vector<std::int32_t> triangle_texture;
  // Lights and the ambient term the renderer shades with when there are lights; without lights
  // the renderer keeps its fixed directional light (renderer.h).
  std::vector<Light> lights;
  float ambient = 0.2f;

  std::size_t triangle_count() const { return triangles.size(); }
  Bounds bounds() const;

  // Appends an instance and returns its index.
  int add_instance(Instance instance);
  // Appends one triangle of `instance` with a flat vertex colour (counter-clockwise = front).
  void add_triangle(int instance, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                    const Eigen::Vector3f& c, const Eigen::Vector3f& color);
  // Appends a quad a-b-c-d as two triangles.
  void add_quad(int instance, const Eigen::Vector3f& a, const Eigen::Vector3f& b,
                const Eigen::Vector3f& c, const Eigen::Vector3f& d, const Eigen::Vector3f& color);
  // Appends a closed box centred at `center` (its bottom at center.y - half.y), rotated by `yaw`
  // radians about +Y; faces point outwards.
  void add_box(int instance, const Eigen::Vector3f& center, const Eigen::Vector3f& half_extents,
               float yaw, const Eigen::Vector3f& color);
  // Appends all of `other`, re-indexing its instances and rooms.
  void append(const Scene& other);

  // Number of instances per category (categories without instances are absent).
  std::map<CategoryId, int> instances_per_category() const;
  // Triangles per instance.
  std::vector<int> triangles_per_instance() const;
  // The texture of triangle t, or -1.
  std::int32_t texture_of(std::size_t t) const {
    return triangle_texture.empty() ? -1 : triangle_texture[t];
  }

  // Throws segnav::Error naming `source` when the scene is unusable: no triangles, arrays of
  // inconsistent sizes (textures included), out-of-range indices, or no instance with a category other than
  // void/unlabeled.
  void validate(const std::string& source) const;
};

}  // namespace segnav::sim
