// The atypical placement mode (L-sTDE's test where experience misleads): after an apartment is
// furnished as usual, a fraction of its beds, toilets and sofas leave the room kind they belong to
// and stand in a room of another kind (a bed in the kitchen, a toilet in the living room), with
// whatever lies on them (pillows, cushions). A separate random stream draws the plan, so the rest
// of the apartment is the one its seed gives.
#include <algorithm>
#include <set>

#include "sims/scene/procgen_parts.h"

namespace segnav::sim {

std::optional<RoomKind> typical_room_kind(CategoryId c) {
  if (c == category::kBed) return RoomKind::kBedroom;
  if (c == category::kToilet) return RoomKind::kBathroom;
  if (c == category::kSofa) return RoomKind::kLivingRoom;
  return std::nullopt;
}

GoalPlacement goal_placement(const Scene& scene, CategoryId category) {
  const auto kind = typical_room_kind(category);
  if (!kind || scene.rooms.empty()) return GoalPlacement::kUnknown;
  bool any = false;
  for (const auto& inst : scene.instances) {
    if (inst.category != category) continue;
    any = true;
    if (inst.room >= 0 && static_cast<std::size_t>(inst.room) < scene.rooms.size() &&
        scene.rooms[static_cast<std::size_t>(inst.room)].kind == *kind)
      return GoalPlacement::kTypical;
  }
  return any ? GoalPlacement::kAtypical : GoalPlacement::kUnknown;
}

const char* goal_placement_name(GoalPlacement placement) {
  switch (placement) {
    case GoalPlacement::kTypical: return "typical";
    case GoalPlacement::kAtypical: return "atypical";
    default: return "";
  }
}

}  // namespace segnav::sim

namespace segnav::sim::procgen {
namespace {

struct Box2 {
  float x0, z0, x1, z1;
  bool overlaps(const Box2& o, float margin) const {
    return x0 < o.x1 + margin && o.x0 < x1 + margin && z0 < o.z1 + margin && o.z0 < z1 + margin;
  }
};

bool is_structure(CategoryId c) {
  return c == category::kFloor || c == category::kCeiling || c == category::kWall || c == category::kDoor ||
         c == category::kWindow || c == category::kLighting;
}

// Clearance in front of a door: 1 m into the room across the opening.
Box2 door_zone(const Rect& r, const Door& d) {
  constexpr float kDepth = 1.0f;
  switch (d.side) {
    case 0: return {d.lo, r.z0, d.hi, r.z0 + kDepth};
    case 1: return {r.x1 - kDepth, d.lo, r.x1, d.hi};
    case 2: return {d.lo, r.z1 - kDepth, d.hi, r.z1};
    default: return {r.x0, d.lo, r.x0 + kDepth, d.hi};
  }
}

}  // namespace

void place_atypically(Scene& scene, const Layout& layout, float fraction, std::uint64_t seed) {
  if (!(fraction > 0)) return;
  Rng plan(seed ^ 0xa7791ca1ULL);
  const std::size_t n = scene.instances.size();
  std::vector<Bounds> box(n, Bounds{Eigen::Vector3f::Constant(1e30f), Eigen::Vector3f::Constant(-1e30f)});
  std::vector<std::vector<std::uint32_t>> vertices(n);
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto i = static_cast<std::size_t>(scene.triangle_instance[t]);
    for (auto v : scene.triangles[t]) {
      box[i].min = box[i].min.cwiseMin(scene.positions[v]);
      box[i].max = box[i].max.cwiseMax(scene.positions[v]);
      vertices[i].push_back(v);
    }
  }
  auto footprint = [&](std::size_t i) { return Box2{box[i].min.x(), box[i].min.z(), box[i].max.x(), box[i].max.z()}; };
  for (std::size_t i = 0; i < n; ++i) {
    Instance& inst = scene.instances[i];
    const int home = inst.room;
    const auto kind = typical_room_kind(inst.category);
    if (home < 0 || !kind || *kind != layout.kinds[static_cast<std::size_t>(home)] || vertices[i].empty()) continue;
    if (plan.uniform() >= fraction) continue;
    // What lies on the object travels with it.
    const Box2 own = footprint(i);
    std::vector<std::size_t> group = {i};
    for (std::size_t j = 0; j < n; ++j) {
      if (j == i || scene.instances[j].room != home || vertices[j].empty() || is_structure(scene.instances[j].category))
        continue;
      const float cx = 0.5f * (box[j].min.x() + box[j].max.x()), cz = 0.5f * (box[j].min.z() + box[j].max.z());
      if (cx > own.x0 && cx < own.x1 && cz > own.z0 && cz < own.z1 && box[j].min.y() > box[i].min.y() + 0.05f)
        group.push_back(j);
    }
    std::vector<int> targets;
    for (std::size_t r = 0; r < layout.kinds.size(); ++r)
      if (layout.kinds[r] != *kind) targets.push_back(static_cast<int>(r));
    for (std::size_t k = targets.size(); k > 1; --k) std::swap(targets[k - 1], targets[static_cast<std::size_t>(plan.range(0, static_cast<int>(k) - 1))]);
    bool moved = false;
    for (int target : targets) {
      const Rect& rect = layout.rooms[static_cast<std::size_t>(target)];
      const float w = own.x1 - own.x0, d = own.z1 - own.z0, margin = 0.15f;
      if (rect.w() < w + 2 * margin || rect.d() < d + 2 * margin) continue;
      for (int attempt = 0; attempt < 60 && !moved; ++attempt) {
        const float x0 = plan.uniform(rect.x0 + margin, rect.x1 - margin - w);
        const float z0 = plan.uniform(rect.z0 + margin, rect.z1 - margin - d);
        const Box2 spot{x0, z0, x0 + w, z0 + d};
        bool free = true;
        for (const auto& door : layout.doors[static_cast<std::size_t>(target)])
          free = free && !spot.overlaps(door_zone(rect, door), 0.f);
        for (std::size_t j = 0; j < n && free; ++j)
          if (scene.instances[j].room == target && !vertices[j].empty() && !is_structure(scene.instances[j].category))
            free = !spot.overlaps(footprint(j), 0.05f);
        if (!free) continue;
        const Eigen::Vector3f delta(x0 - own.x0, 0.f, z0 - own.z0);
        for (std::size_t g : group) {
          for (auto v : std::set<std::uint32_t>(vertices[g].begin(), vertices[g].end())) scene.positions[v] += delta;
          box[g].min += delta;
          box[g].max += delta;
          scene.instances[g].room = target;
        }
        moved = true;
      }
      if (moved) break;
    }
  }
}

}  // namespace segnav::sim::procgen
