// The apartment layout: rooms from a BSP of the outline, their kinds, doorways on a spanning tree.
#include "sims/scene/procgen_parts.h"

namespace segnav::sim::procgen {

// ---- Layout ------------------------------------------------------------------------------



std::vector<RoomKind> pick_kinds(Rng& rng, int n) {
  using K = RoomKind;
  switch (n) {
    case 1: {
      const K one[] = {K::kLivingRoom, K::kBedroom, K::kOffice, K::kKitchen};
      return {one[rng.range(0, 3)]};
    }
    case 2: return {K::kLivingRoom, rng.chance(0.5f) ? K::kBedroom : K::kKitchen};
    case 3: return {K::kLivingRoom, K::kBedroom, rng.chance(0.7f) ? K::kBathroom : K::kKitchen};
    default: break;
  }
  std::vector<K> kinds = {K::kLivingRoom, K::kKitchen, K::kBedroom, K::kBathroom};
  const K extra[] = {K::kBedroom, K::kOffice, K::kHallway};
  while (static_cast<int>(kinds.size()) < n) kinds.push_back(extra[rng.range(0, 2)]);
  return kinds;
}

// Shared wall between rooms a and b: the side of a it lies on and the shared interval.
struct Shared {
  int side_a = -1;
  float lo = 0, hi = 0;
};

Shared shared_wall(const Rect& a, const Rect& b) {
  Shared s;
  auto z_overlap = [&] { s.lo = std::max(a.z0, b.z0); s.hi = std::min(a.z1, b.z1); };
  auto x_overlap = [&] { s.lo = std::max(a.x0, b.x0); s.hi = std::min(a.x1, b.x1); };
  if (std::abs(a.x1 - b.x0) < kEps) { s.side_a = 1; z_overlap(); }
  else if (std::abs(a.x0 - b.x1) < kEps) { s.side_a = 3; z_overlap(); }
  else if (std::abs(a.z1 - b.z0) < kEps) { s.side_a = 2; x_overlap(); }
  else if (std::abs(a.z0 - b.z1) < kEps) { s.side_a = 0; x_overlap(); }
  if (s.hi <= s.lo) s.side_a = -1;
  return s;
}

Layout make_layout(Rng& rng, int n, const ApartmentConfig& c) {
  const float lo_side = c.min_room_size, hi_side = c.max_room_size;
  const float need = c.door_width + 2 * (c.wall_thickness / 2 + kDoorCornerMargin);
  for (int attempt = 0; attempt < 400; ++attempt) {
    Layout L;
    const float area = static_cast<float>(n) * rng.uniform(10.0f, 18.0f);
    const float aspect = rng.uniform(1.0f, 1.6f);
    float w = std::sqrt(area * aspect), d = area / w;
    if (rng.chance(0.5f)) std::swap(w, d);
    if (n == 1) {
      w = std::clamp(w, lo_side, hi_side);
      d = std::clamp(d, lo_side, hi_side);
    }
    // Tidy 5 cm numbers: walls on the same line then share exactly the same coordinate.
    w = std::round(w / 0.05f) * 0.05f;
    d = std::round(d / 0.05f) * 0.05f;
    L.outline = {0, 0, w, d};
    L.rooms = {L.outline};
    while (static_cast<int>(L.rooms.size()) < n) {
      int best = -1;
      for (int i = 0; i < static_cast<int>(L.rooms.size()); ++i) {
        const auto& r = L.rooms[i];
        if (std::max(r.w(), r.d()) < 2 * lo_side) continue;
        if (best < 0 || r.area() > L.rooms[best].area()) best = i;
      }
      if (best < 0) break;
      const Rect r = L.rooms[best];
      const bool along_x = r.w() >= r.d();
      const float len = along_x ? r.w() : r.d();
      float a = lo_side, b = len - lo_side;
      if (len - hi_side > a && len - hi_side < hi_side) a = len - hi_side;
      if (hi_side < b && hi_side > a) b = hi_side;
      const float t = std::round(rng.uniform(a, b) / 0.05f) * 0.05f;
      Rect p = r, q = r;
      if (along_x) { p.x1 = r.x0 + t; q.x0 = p.x1; }
      else { p.z1 = r.z0 + t; q.z0 = p.z1; }
      L.rooms[best] = p;
      L.rooms.push_back(q);
    }
    if (static_cast<int>(L.rooms.size()) != n) continue;
    bool sizes_ok = true;
    for (const auto& r : L.rooms)
      sizes_ok &= std::min(r.w(), r.d()) >= lo_side - kEps && std::max(r.w(), r.d()) <= hi_side + kEps;
    if (!sizes_ok) continue;

    // Kinds by shape: the bathroom is the smallest room, a hallway the most elongated one, the
    // living room the largest; the rest in random order.
    std::vector<RoomKind> wanted = pick_kinds(rng, n);
    std::vector<int> free_rooms(n);
    for (int i = 0; i < n; ++i) free_rooms[i] = i;
    L.kinds.assign(n, RoomKind::kBedroom);
    auto take = [&](auto better) {
      int best = 0;
      for (int i = 1; i < static_cast<int>(free_rooms.size()); ++i)
        if (better(L.rooms[free_rooms[i]], L.rooms[free_rooms[best]])) best = i;
      const int room = free_rooms[best];
      free_rooms.erase(free_rooms.begin() + best);
      return room;
    };
    auto elongation = [](const Rect& r) { return std::max(r.w(), r.d()) / std::min(r.w(), r.d()); };
    std::vector<RoomKind> rest;
    for (auto k : wanted) {
      if (k == RoomKind::kBathroom)
        L.kinds[take([](const Rect& a, const Rect& b) { return a.area() < b.area(); })] = k;
      else if (k == RoomKind::kHallway)
        L.kinds[take([&](const Rect& a, const Rect& b) { return elongation(a) > elongation(b); })] = k;
      else if (k == RoomKind::kLivingRoom)
        L.kinds[take([](const Rect& a, const Rect& b) { return a.area() > b.area(); })] = k;
      else
        rest.push_back(k);
    }
    for (auto k : rest) {
      const int pick = rng.range(0, static_cast<int>(free_rooms.size()) - 1);
      L.kinds[free_rooms[pick]] = k;
      free_rooms.erase(free_rooms.begin() + pick);
    }

    // Spanning tree (Prim) over walls long enough for a doorway. Hallways and living rooms are
    // preferred as hubs, bathrooms stay leaves where they can.
    int root = 0;
    for (int i = 0; i < n; ++i)
      if (L.kinds[i] == RoomKind::kHallway || (L.kinds[i] == RoomKind::kLivingRoom &&
                                               L.kinds[root] != RoomKind::kHallway))
        root = i;
    std::vector<bool> in_tree(n, false);
    in_tree[root] = true;
    L.doors.assign(n, {});
    bool connected = true;
    for (int added = 1; added < n; ++added) {
      struct Edge { int a, b; Shared s; float weight; };
      std::vector<Edge> edges;
      float total = 0;
      for (int a = 0; a < n; ++a) {
        if (!in_tree[a]) continue;
        for (int b = 0; b < n; ++b) {
          if (in_tree[b]) continue;
          const Shared s = shared_wall(L.rooms[a], L.rooms[b]);
          if (s.side_a < 0 || s.hi - s.lo < need) continue;
          float weight = s.hi - s.lo;
          if (L.kinds[a] == RoomKind::kHallway || L.kinds[a] == RoomKind::kLivingRoom) weight *= 3;
          if (L.kinds[a] == RoomKind::kBathroom) weight *= 0.1f;
          edges.push_back({a, b, s, weight});
          total += weight;
        }
      }
      if (edges.empty()) { connected = false; break; }
      float pick = rng.uniform() * total;
      std::size_t e = 0;
      while (e + 1 < edges.size() && pick >= edges[e].weight) pick -= edges[e++].weight;
      const Edge& edge = edges[e];
      const float margin = c.wall_thickness / 2 + kDoorCornerMargin + c.door_width / 2;
      const float centre = rng.uniform(edge.s.lo + margin, edge.s.hi - margin);
      const float dlo = centre - c.door_width / 2, dhi = centre + c.door_width / 2;
      L.doors[edge.a].push_back({edge.s.side_a, dlo, dhi});
      L.doors[edge.b].push_back({(edge.s.side_a + 2) % 4, dlo, dhi});
      in_tree[edge.b] = true;
    }
    if (connected) return L;
  }
  throw Error("generate_apartment: could not lay out " + std::to_string(n) +
              " rooms with sides in [" + std::to_string(c.min_room_size) + ", " +
              std::to_string(c.max_room_size) + "] m and " + std::to_string(c.door_width) +
              " m doorways; widen min_room_size..max_room_size or narrow door_width");
}

}  // namespace segnav::sim::procgen
