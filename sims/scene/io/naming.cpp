#include "sims/scene/io/naming.h"

#include <array>
#include <cctype>
#include <charconv>
#include <vector>

namespace segnav::sim::scene_io {
namespace {

std::vector<std::string_view> split(std::string_view s, char sep) {
  std::vector<std::string_view> parts;
  std::size_t start = 0;
  while (true) {
    const auto cut = s.find(sep, start);
    parts.push_back(s.substr(start, cut == std::string_view::npos ? cut : cut - start));
    if (cut == std::string_view::npos) break;
    start = cut + 1;
  }
  return parts;
}

std::optional<Eigen::Vector3f> parse_rgb(std::string_view s) {
  const auto parts = split(s, ',');
  if (parts.size() != 3) return std::nullopt;
  Eigen::Vector3f c;
  for (int k = 0; k < 3; ++k) {
    const auto v = parse_float(parts[static_cast<std::size_t>(k)]);
    if (!v) return std::nullopt;
    c[k] = *v;
  }
  return c;
}

std::string format_rgb(const Eigen::Vector3f& c) {
  return format_float(c.x()) + "," + format_float(c.y()) + "," + format_float(c.z());
}

}  // namespace

std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string format_float(float v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

std::optional<float> parse_float(std::string_view s) {
  float v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc() || res.ptr != s.data() + s.size()) return std::nullopt;
  return v;
}

std::optional<long> parse_int(std::string_view s) {
  long v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (res.ec != std::errc() || res.ptr != s.data() + s.size() || s.empty()) return std::nullopt;
  return v;
}

std::string material_name(const Material& m) {
  return "segnav:" + std::to_string(static_cast<int>(m.pattern)) + ":" +
         format_float(m.pattern_scale) + ":" + format_rgb(m.color) + ":" + format_rgb(m.color2);
}

std::optional<Material> parse_material_name(std::string_view name) {
  const auto parts = split(name, ':');
  if (parts.size() != 5 || parts[0] != "segnav") return std::nullopt;
  const auto pattern = parse_int(parts[1]);
  const auto scale = parse_float(parts[2]);
  const auto c1 = parse_rgb(parts[3]);
  const auto c2 = parse_rgb(parts[4]);
  if (!pattern || *pattern < 0 || *pattern > static_cast<int>(Pattern::kGrain) || !scale || !c1 ||
      !c2)
    return std::nullopt;
  Material m;
  m.pattern = static_cast<Pattern>(*pattern);
  m.pattern_scale = *scale;
  m.color = *c1;
  m.color2 = *c2;
  return m;
}

std::string light_node_name(const Light& l) {
  return "light:" + std::to_string(static_cast<int>(l.kind)) + ":" + std::to_string(l.room) + ":" +
         format_rgb(l.position) + ":" + format_rgb(l.intensity) + ":" + format_rgb(l.direction);
}

std::optional<Light> parse_light_node_name(std::string_view name) {
  const auto parts = split(name, ':');
  if (parts.size() != 6 || parts[0] != "light") return std::nullopt;
  const auto kind = parse_int(parts[1]);
  const auto room = parse_int(parts[2]);
  const auto position = parse_rgb(parts[3]), intensity = parse_rgb(parts[4]), direction = parse_rgb(parts[5]);
  if (!kind || *kind < 0 || *kind > static_cast<int>(Light::Kind::kWindow) || !room || !position || !intensity ||
      !direction)
    return std::nullopt;
  Light l;
  l.kind = static_cast<Light::Kind>(*kind);
  l.room = *room;
  l.position = *position;
  l.intensity = *intensity;
  l.direction = *direction;
  return l;
}

std::string room_node_name(const Room& r) {
  return std::string("room:") + room_kind_name(r.kind) + ":" + r.name + ":" +
         format_float(r.min_xz.x()) + "," + format_float(r.min_xz.y()) + "," +
         format_float(r.max_xz.x()) + "," + format_float(r.max_xz.y());
}

std::optional<Room> parse_room_node_name(std::string_view s) {
  if (!s.starts_with("room:")) return std::nullopt;
  s.remove_prefix(5);
  const auto kind_end = s.find(':');
  const auto bounds_start = s.rfind(':');
  if (kind_end == std::string_view::npos || bounds_start == kind_end) return std::nullopt;
  Room room;
  bool kind_ok = false;
  for (int k = 0; k < kRoomKindCount; ++k)
    if (s.substr(0, kind_end) == room_kind_name(static_cast<RoomKind>(k))) {
      room.kind = static_cast<RoomKind>(k);
      kind_ok = true;
    }
  const auto bounds = split(s.substr(bounds_start + 1), ',');
  if (!kind_ok || bounds.size() != 4) return std::nullopt;
  std::array<float, 4> v{};
  for (std::size_t k = 0; k < 4; ++k) {
    const auto f = parse_float(bounds[k]);
    if (!f) return std::nullopt;
    v[k] = *f;
  }
  room.name = std::string(s.substr(kind_end + 1, bounds_start - kind_end - 1));
  room.min_xz = {v[0], v[1]};
  room.max_xz = {v[2], v[3]};
  return room;
}

std::string instance_node_name(const Scene& scene, std::size_t index) {
  const Instance& inst = scene.instances[index];
  return std::string(category_info(inst.category).name) + "#" + std::to_string(index) + "|" +
         inst.name;
}

std::optional<SegnavInstanceName> parse_instance_node_name(std::string_view s) {
  const auto hash = s.find('#');
  if (hash == std::string_view::npos) return std::nullopt;
  const auto bar = s.find('|', hash);
  if (bar == std::string_view::npos) return std::nullopt;
  const auto category = category_from_table_name(s.substr(0, hash));
  const auto index = parse_int(s.substr(hash + 1, bar - hash - 1));
  if (!category || !index || *index < 0) return std::nullopt;
  return SegnavInstanceName{*category, *index, std::string(s.substr(bar + 1))};
}

}  // namespace segnav::sim::scene_io
