// Procedural houses (procgen.h). A corridor runs the length of the house; a wing of rooms lies on
// each side of it. One wing is public (living room, dining room, kitchen, laundry), the other
// private (bedrooms, bathrooms, an office), and the layout follows the conventions of real homes:
//   - the kitchen is beside the dining room, with a door between them;
//   - bedrooms, offices and the living room open onto the corridor;
//   - a bathroom opens onto the corridor or, as an en-suite, onto the bedroom beside it;
//   - a laundry opens onto the kitchen or the corridor.
// The wings may differ in length, so the footprint is a rectangle or an L. Rooms are then built
// and furnished as in apartments (procgen.cpp, procgen_furnishing.cpp), plus the houses' own
// kinds (dining room, laundry), clutter, more shape designs, lights and textures.
#include <numeric>
#include <string>

#include "sims/scene/procgen_furnisher.h"

namespace segnav::sim::procgen {

void build_room_structure(Scene& scene, Rng& rng, const ApartmentConfig& c, const Layout& L, int r);

namespace {

using K = RoomKind;

// Nominal widths along the corridor (metres), as rooms of these kinds are in homes.
float nominal_width(K kind) {
  switch (kind) {
    case K::kLivingRoom: return 5.2f;
    case K::kDining: return 3.8f;
    case K::kKitchen: return 3.8f;
    case K::kBedroom: return 3.9f;
    case K::kBathroom: return 2.9f;
    case K::kOffice: return 3.3f;
    case K::kLaundry: return 2.9f;
    case K::kHallway: break;
  }
  return 3.0f;
}

// The rooms of each wing, in order along the corridor.
struct Wings {
  std::vector<K> pub, priv;
};

Wings pick_wings(Rng& rng, int band_rooms) {
  Wings w;
  w.pub = {K::kLivingRoom, K::kDining, K::kKitchen};
  w.priv = {K::kBedroom, K::kBathroom};
  bool laundry = false;
  int offices = 0;
  auto length = [](const std::vector<K>& v) {
    float s = 0;
    for (auto k : v) s += nominal_width(k);
    return s;
  };
  for (int i = 5; i < band_rooms; ++i) {
    const float p = rng.uniform();
    if (p < 0.45f) {  // bedrooms: private, unless the private wing is already much the longer
      (length(w.priv) > length(w.pub) + 4.0f ? w.pub : w.priv).push_back(K::kBedroom);
    } else if (p < 0.65f) {
      w.priv.push_back(K::kBathroom);
    } else if (p < 0.85f && offices < 2) {
      ++offices;
      (length(w.priv) > length(w.pub) ? w.pub : w.priv).push_back(K::kOffice);
    } else if (!laundry) {
      laundry = true;
      w.pub.insert(w.pub.begin() + 3, K::kLaundry);  // after the kitchen
    } else {
      w.priv.push_back(K::kBedroom);
    }
  }
  // The private wing: bedrooms first, each bathroom then moved beside a bedroom where one is free.
  std::vector<K> beds, others;
  for (auto k : w.priv) (k == K::kBathroom ? others : beds).push_back(k);
  for (std::size_t i = beds.size(); i-- > 1;) std::swap(beds[i], beds[static_cast<std::size_t>(rng.range(0, static_cast<int>(i)))]);
  std::vector<K> order;
  std::size_t bath = 0;
  for (auto k : beds) {
    order.push_back(k);
    if (k == K::kBedroom && bath < others.size() && rng.chance(0.7f)) order.push_back(others[bath++]);
  }
  while (bath < others.size()) order.insert(order.begin() + rng.range(0, static_cast<int>(order.size())), others[bath++]);
  w.priv = order;
  if (rng.chance(0.5f)) std::reverse(w.pub.begin(), w.pub.end());
  return w;
}

struct BandRoom {
  int index = -1;  // into Layout::rooms
  bool south = true;  // the wing on the corridor's z-min side
};

}  // namespace

// Rooms, kinds and doorways of a house with n rooms (the corridor is one of them).
Layout make_house_layout(Rng& rng, int n, const HouseConfig& c) {
  const Wings wings = pick_wings(rng, n - 1);
  const bool public_south = rng.chance(0.5f);
  const std::vector<K>& south = public_south ? wings.pub : wings.priv;
  const std::vector<K>& north = public_south ? wings.priv : wings.pub;
  auto tidy = [](float v) { return std::round(v / 0.05f) * 0.05f; };
  auto widths = [&](const std::vector<K>& kinds) {
    std::vector<float> w;
    for (auto k : kinds)
      w.push_back(tidy(std::clamp(nominal_width(k) * rng.uniform(0.85f, 1.15f), c.min_room_size, c.max_room_size)));
    return w;
  };
  const std::vector<float> ws = widths(south), wn = widths(north);
  float ls = 0, ln = 0;
  for (float w : ws) ls += w;
  for (float w : wn) ln += w;
  const float ds = tidy(rng.uniform(c.min_band_depth, c.max_band_depth));
  const float dn = tidy(rng.uniform(c.min_band_depth, c.max_band_depth));
  const float cw = c.corridor_width;
  const float length = std::max(ls, ln);
  // The shorter wing starts at the corridor's start or is shifted to its end.
  const float south_x0 = rng.chance(0.5f) ? 0.f : length - ls, north_x0 = rng.chance(0.5f) ? 0.f : length - ln;

  Layout L;
  L.outline = {0, 0, length, ds + cw + dn};
  L.rooms.push_back({0, ds, length, ds + cw});
  L.kinds.push_back(K::kHallway);
  std::vector<BandRoom> band;
  auto lay_wing = [&](const std::vector<K>& kinds, const std::vector<float>& w, float x0, bool is_south) {
    float x = x0;
    for (std::size_t i = 0; i < kinds.size(); ++i) {
      const float x1 = i + 1 == kinds.size() ? x0 + std::accumulate(w.begin(), w.end(), 0.f) : x + w[i];
      L.rooms.push_back(is_south ? Rect{x, 0, x1, ds} : Rect{x, ds + cw, x1, ds + cw + dn});
      L.kinds.push_back(kinds[i]);
      band.push_back({static_cast<int>(L.rooms.size()) - 1, is_south});
      x = x1;
    }
  };
  lay_wing(south, ws, south_x0, true);
  lay_wing(north, wn, north_x0, false);

  // Doorways: to the corridor (side 2 of a south room, side 0 of a north one), or on the side
  // wall shared with the neighbour in the wing (side 1 of the left room, side 3 of the right).
  L.doors.assign(L.rooms.size(), {});
  const float margin = c.wall_thickness / 2 + kDoorCornerMargin + c.door_width / 2;
  auto to_corridor = [&](const BandRoom& b) {
    const Rect& r = L.rooms[b.index];
    const float centre = rng.uniform(r.x0 + margin, r.x1 - margin);
    const float lo = centre - c.door_width / 2, hi = centre + c.door_width / 2;
    L.doors[b.index].push_back({b.south ? 2 : 0, lo, hi});
    L.doors[0].push_back({b.south ? 0 : 2, lo, hi});
  };
  auto to_neighbour = [&](int left, int right) {
    const Rect& r = L.rooms[left];
    const float centre = rng.uniform(r.z0 + margin, r.z1 - margin);
    const float lo = centre - c.door_width / 2, hi = centre + c.door_width / 2;
    L.doors[left].push_back({1, lo, hi});
    L.doors[right].push_back({3, lo, hi});
  };
  // Neighbours in the wing: the band rooms are stored wing by wing, left to right.
  auto neighbour = [&](std::size_t i, int step) -> int {
    const std::size_t j = i + static_cast<std::size_t>(step);
    if (j >= band.size() || band[j].south != band[i].south) return -1;
    return static_cast<int>(j);
  };
  auto kind = [&](int band_index) { return L.kinds[static_cast<std::size_t>(band[static_cast<std::size_t>(band_index)].index)]; };
  auto join = [&](std::size_t i, int j) {
    const int a = band[i].index, b = band[static_cast<std::size_t>(j)].index;
    if (L.rooms[a].x0 < L.rooms[b].x0) to_neighbour(a, b);
    else to_neighbour(b, a);
  };
  for (std::size_t i = 0; i < band.size(); ++i) {
    const K k = L.kinds[static_cast<std::size_t>(band[i].index)];
    const int left = neighbour(i, -1), right = neighbour(i, 1);
    auto beside = [&](K want) {
      if (left >= 0 && kind(left) == want && (right < 0 || kind(right) != want || rng.chance(0.5f))) return left;
      if (right >= 0 && kind(right) == want) return right;
      return -1;
    };
    switch (k) {
      case K::kKitchen: {
        const int dining = beside(K::kDining);
        SEGNAV_ASSERT(dining >= 0);
        join(i, dining);
        if (rng.chance(0.4f)) to_corridor(band[i]);
        break;
      }
      case K::kLaundry: {
        const int kitchen = beside(K::kKitchen);
        if (kitchen >= 0 && rng.chance(0.5f)) join(i, kitchen);
        else to_corridor(band[i]);
        break;
      }
      case K::kBathroom: {
        const int bedroom = beside(K::kBedroom);
        if (bedroom >= 0 && rng.chance(0.5f)) join(i, bedroom);  // en-suite
        else to_corridor(band[i]);
        break;
      }
      case K::kLivingRoom: {
        to_corridor(band[i]);
        const int dining = beside(K::kDining);
        if (dining >= 0 && rng.chance(0.6f)) join(i, dining);
        break;
      }
      default: to_corridor(band[i]); break;
    }
  }
  return L;
}

// ---- The houses' own kinds and clutter ---------------------------------------------------

namespace {

// Where small objects stand: flat tops of these categories.
bool is_surface(CategoryId category) {
  return category == category::kTable || category == category::kCabinet ||
         category == category::kChestOfDrawers || category == category::kCounter;
}

Model small_object(Rng& rng, float max_w, float max_h) {
  switch (rng.range(0, 4)) {
    case 0: return make_book_stack(rng, max_w);
    case 1: return make_bottle(rng, max_h);
    case 2: return make_box(rng, max_w, max_h);
    case 3: return make_clutter(rng, std::min(max_w, 0.3f), std::min(max_w, 0.15f), max_h);
    default: return make_plant(rng, true);
  }
}

Model floor_object(Rng& rng) {
  switch (rng.range(0, 4)) {
    case 0: return make_shoes(rng);
    case 1: return make_toy(rng);
    case 2: return make_box(rng, 0.5f, 0.45f);
    case 3: return make_basket(rng);
    default: return make_book_stack(rng, 0.3f);
  }
}

}  // namespace

void furnish_dining(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float tw = rng.uniform(1.3f, 2.0f), td = rng.uniform(0.8f, 1.0f);
  int table = f.free_spot(make_table(tw, td, rng.uniform(0.72f, 0.77f), false), 60, 0.6f);
  if (table < 0) table = f.free_spot(make_table(tw * 0.7f, td, 0.75f, false), 60, 0.55f);
  if (table >= 0) {
    const int chairs = rng.range(4, 6);
    int placed = 0;
    for (int i = 0; i < 8 && placed < chairs; ++i) {
      const int dir = i % 4;
      const float shift = dir % 2 == 0 ? (i < 4 ? -1.0f : 1.0f) * tw * 0.22f : 0.0f;
      if (f.facing(table, make_chair(rng), dir, 0.05f, shift) >= 0) ++placed;
    }
    if (c.small_objects) f.on(table, rng.chance(0.5f) ? make_bowl(rng) : make_plant(rng, true), {0, 0}, f.placed(table).local.max.y());
  }
  f.any_wall(make_low_cabinet(rng, rng.uniform(1.0f, 1.8f), rng.uniform(0.4f, 0.5f), rng.uniform(0.75f, 0.9f)), 40);
  if (rng.chance(0.6f)) add_plants(f, 1);
  add_picture(f, 1.3f);
}

void furnish_laundry(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const int washer = f.any_wall(make_washer(rng), 60);
  if (washer >= 0) f.beside(washer, make_washer(rng), rng.chance(0.5f) ? 1.0f : -1.0f, 0.02f);
  f.any_wall(make_basin(rng, 0.6f, 0.5f), 30, 0.0f);
  add_shelving(f, c, true);
  f.free_spot(make_basket(rng), 30, 0.3f);
  if (rng.chance(0.5f)) f.any_wall(make_low_cabinet(rng, vary(rng, 0.8f), vary(rng, 0.5f), vary(rng, 0.85f)), 30);
}

// About c.clutter_per_room small objects: on the room's surfaces, on the floor (by the walls or
// anywhere the agent's path stays open), a rug; near-misses of the goal categories (stools,
// benches) in living and dining rooms and kitchens.
void add_clutter(Furnisher& f, const ApartmentConfig& c, RoomKind kind) {
  Rng& rng = f.rng();
  const int target = std::max(0, c.clutter_per_room + rng.range(-3, 3));
  std::vector<int> surfaces;
  for (int i = 0; i < f.placed_count(); ++i) {
    const Placed& p = f.placed(i);
    const float top = p.box.max.y();
    if (p.support < 0 && is_surface(p.category) && top > 0.3f && top < 1.3f) surfaces.push_back(i);
  }
  if (kind != K::kBathroom && kind != K::kLaundry && rng.chance(0.6f))
    f.free_spot(make_rug(rng, f.inner().w() * 0.6f, f.inner().d() * 0.6f), 20, 0.4f);
  if ((kind == K::kLivingRoom || kind == K::kDining || kind == K::kKitchen) && rng.chance(0.5f))
    f.any_wall(make_stool(rng), 30);
  if ((kind == K::kLivingRoom || kind == K::kHallway || kind == K::kBedroom) && rng.chance(0.3f))
    f.any_wall(make_bench(rng), 30);
  int placed = 0;
  for (int attempt = 0; attempt < 4 * target && placed < target; ++attempt) {
    int i = -1;
    if (!surfaces.empty() && rng.chance(0.6f)) {
      const int support = surfaces[static_cast<std::size_t>(rng.range(0, static_cast<int>(surfaces.size()) - 1))];
      const Placed s = f.placed(support);  // a copy: placing grows the list
      const float w = s.local.max.x() - s.local.min.x(), d = s.local.max.z() - s.local.min.z();
      const Model m = small_object(rng, std::min(0.35f, w * 0.5f), c.wall_height - 0.3f - s.box.max.y());
      const Vector2f at(rng.uniform(s.local.min.x() + 0.12f, s.local.max.x() - 0.12f),
                        rng.uniform(s.local.min.z() + 0.1f, s.local.max.z() - 0.1f));
      if (w > 0.3f && d > 0.25f) i = f.on(support, m, at, s.local.max.y());
    } else {
      const Model m = floor_object(rng);
      i = rng.chance(0.6f) ? f.any_wall(m, 6) : f.free_spot(m, 6, 0.25f);
    }
    if (i >= 0) ++placed;
  }
}

// The sides of room r with no other room behind them: where windows go, also in an L.
std::array<bool, 4> outer_sides(const Layout& L, int r) {
  const Rect& a = L.rooms[static_cast<std::size_t>(r)];
  std::array<bool, 4> outer = {true, true, true, true};
  for (std::size_t j = 0; j < L.rooms.size(); ++j) {
    if (static_cast<int>(j) == r) continue;
    const Rect& b = L.rooms[j];
    const bool x_overlap = std::min(a.x1, b.x1) - std::max(a.x0, b.x0) > kEps;
    const bool z_overlap = std::min(a.z1, b.z1) - std::max(a.z0, b.z0) > kEps;
    if (x_overlap && std::abs(a.z0 - b.z1) < kEps) outer[0] = false;
    if (z_overlap && std::abs(a.x1 - b.x0) < kEps) outer[1] = false;
    if (x_overlap && std::abs(a.z1 - b.z0) < kEps) outer[2] = false;
    if (z_overlap && std::abs(a.x0 - b.x1) < kEps) outer[3] = false;
  }
  return outer;
}

}  // namespace segnav::sim::procgen

namespace segnav::sim {

using namespace procgen;

std::string house_name(std::uint64_t seed) { return "house_" + std::to_string(seed); }

Scene generate_house(std::uint64_t seed, const HouseConfig& config) {
  const auto& c = config;
  SEGNAV_CHECK(c.rooms == 0 || (c.rooms >= 6 && c.rooms <= 14),
               "generate_house: rooms = " + std::to_string(c.rooms) + "; use 6..14, or 0 to draw the count from the seed");
  SEGNAV_CHECK(c.corridor_width >= 2 * kAgentRadius + 0.6f && c.corridor_width <= 4.0f,
               "generate_house: corridor_width must be in [" + std::to_string(2 * kAgentRadius + 0.6f) + ", 4] m");
  SEGNAV_CHECK(c.min_band_depth >= c.door_width + 1.0f && c.max_band_depth >= c.min_band_depth && c.max_band_depth <= 10.0f,
               "generate_house: need door_width + 1 <= min_band_depth <= max_band_depth <= 10 m");
  SEGNAV_CHECK(c.min_room_size >= c.door_width + 1.0f && c.max_room_size >= c.min_room_size && c.max_room_size <= 12.0f,
               "generate_house: need door_width + 1 <= min_room_size <= max_room_size <= 12 m");
  SEGNAV_CHECK(c.clutter_per_room >= 0 && c.clutter_per_room <= 100, "generate_house: clutter_per_room must be in [0, 100]");
  SEGNAV_CHECK(c.dim_room_fraction >= 0 && c.dim_room_fraction <= 1, "generate_house: dim_room_fraction must be in [0, 1]");
  SEGNAV_CHECK(c.light_intensity >= 0 && c.daylight_intensity >= 0 && c.ambient >= 0 && c.ambient <= 1,
               "generate_house: light_intensity and daylight_intensity must be >= 0, ambient in [0, 1]");

  Rng rng(seed ^ 0x40115e5eedULL);
  const int n = c.rooms > 0 ? c.rooms : rng.range(6, 14);
  const Layout layout = make_house_layout(rng, n, c);

  Scene scene;
  scene.name = house_name(seed);
  std::array<int, kRoomKindCount> per_kind{};
  for (std::size_t r = 0; r < layout.rooms.size(); ++r) {
    Room room;
    room.kind = layout.kinds[r];
    room.name = std::string(room_kind_name(room.kind)) + "_" + std::to_string(++per_kind[static_cast<int>(room.kind)]);
    room.min_xz = {layout.rooms[r].x0, layout.rooms[r].z0};
    room.max_xz = {layout.rooms[r].x1, layout.rooms[r].z1};
    scene.rooms.push_back(room);
  }
  for (int r = 0; r < static_cast<int>(layout.rooms.size()); ++r) {
    build_room_structure(scene, rng, c, layout, r);
    const Rect& rect = layout.rooms[static_cast<std::size_t>(r)];
    const float ht = c.wall_thickness / 2;
    const Rect inner{rect.x0 + ht, rect.z0 + ht, rect.x1 - ht, rect.z1 - ht};
    furnish_room(scene, rng, c, r, inner, layout.doors[static_cast<std::size_t>(r)], outer_sides(layout, r),
                 layout.kinds[static_cast<std::size_t>(r)]);
  }
  procgen::place_atypically(scene, layout, c.atypical_fraction, seed);
  procgen::clutter_rooms(scene, rng, c, layout);
  if (c.lights) light_rooms(scene, c, seed);
  if (c.textures) texture_scene(scene, seed);
  return scene;
}

}  // namespace segnav::sim
