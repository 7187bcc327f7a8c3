// Text helpers of scene loading and segnav's naming conventions inside GLB files: how materials, lights, rooms
// and instances are written into node and material names and parsed back (see scene_io.h).
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "sims/scene/scene.h"

namespace segnav::sim::scene_io {

std::string lower(std::string s);
bool ends_with(const std::string& s, const std::string& suffix);

// Shortest text that parses back to the same float, so names round-trip bit-exactly.
std::string format_float(float v);
std::optional<float> parse_float(std::string_view s);
std::optional<long> parse_int(std::string_view s);

// "segnav:<pattern>:<scale>:<r,g,b>:<r2,g2,b2>"
std::string material_name(const Material& m);
std::optional<Material> parse_material_name(std::string_view name);

// "light:<kind>:<room>:<x,y,z>:<r,g,b>:<dx,dy,dz>" and "ambient:<value>": a scene's lights as
// nodes without meshes under the root.
std::string light_node_name(const Light& l);
std::optional<Light> parse_light_node_name(std::string_view name);

// "room:<kind>:<name>:<minx>,<minz>,<maxx>,<maxz>"; the name may itself hold ':'.
std::string room_node_name(const Room& r);
std::optional<Room> parse_room_node_name(std::string_view s);

// "<category table name>#<index>|<name>"
std::string instance_node_name(const Scene& scene, std::size_t index);

struct SegnavInstanceName {
  CategoryId category;
  long index;
  std::string name;
};

std::optional<SegnavInstanceName> parse_instance_node_name(std::string_view s);

}  // namespace segnav::sim::scene_io
