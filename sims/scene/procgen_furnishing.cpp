// Furnishing a room by its kind through one placement gate (Furnisher::place; see procgen.cpp).
#include "sims/scene/procgen_parts.h"

namespace segnav::sim::procgen {

// ---- Furnishing --------------------------------------------------------------------------

struct Placed {
  Aabb box;
  Aabb local;
  Vector2f origin;
  int quarter = 0;
  float base_y = 0;
  int support = -1;
  int side = -1;  // wall it stands against, -1 if none
};

class Furnisher {
 public:
  Furnisher(Scene& scene, Rng& rng, const ApartmentConfig& config, int room, const Rect& inner,
            const std::vector<Door>& doors, std::array<bool, 4> outer)
      : scene_(scene), rng_(rng), config_(config), room_(room), inner_(inner), doors_(doors),
        outer_(outer) {
    for (const auto& d : doors_) {
      Aabb zone;
      zone.min.y() = 0;
      zone.max.y() = config_.wall_height;
      const float lo = d.lo - kDoorClearSide, hi = d.hi + kDoorClearSide;
      switch (d.side) {
        case 0: zone.min.x() = lo; zone.max.x() = hi; zone.min.z() = inner_.z0; zone.max.z() = inner_.z0 + kDoorClearDepth; break;
        case 2: zone.min.x() = lo; zone.max.x() = hi; zone.min.z() = inner_.z1 - kDoorClearDepth; zone.max.z() = inner_.z1; break;
        case 1: zone.min.z() = lo; zone.max.z() = hi; zone.min.x() = inner_.x1 - kDoorClearDepth; zone.max.x() = inner_.x1; break;
        default: zone.min.z() = lo; zone.max.z() = hi; zone.min.x() = inner_.x0; zone.max.x() = inner_.x0 + kDoorClearDepth; break;
      }
      blocked_.push_back(zone);
    }
    nx_ = std::max(1, static_cast<int>(std::ceil(inner_.w() / kGridCell)));
    nz_ = std::max(1, static_cast<int>(std::ceil(inner_.d() / kGridCell)));
  }

  Rng& rng() { return rng_; }
  const Rect& inner() const { return inner_; }
  const Placed& placed(int i) const { return placed_[i]; }
  float side_length(int side) const { return side % 2 == 0 ? inner_.w() : inner_.d(); }
  bool outer(int side) const { return outer_[side]; }
  const ApartmentConfig& config() const { return config_; }

  // The one gate every object goes through (see the file comment).
  int place(const Model& model, Vector2f origin, int quarter, float base_y, int support = -1,
            int side = -1) {
    if (model.parts.empty()) return -1;
    Placed p;
    p.local = model.bounds();
    p.origin = origin;
    p.quarter = quarter & 3;
    p.base_y = base_y;
    p.support = support;
    p.side = side;
    p.box = world_box(p, p.local);
    if (p.box.min.x() < inner_.x0 - kEps || p.box.max.x() > inner_.x1 + kEps ||
        p.box.min.z() < inner_.z0 - kEps || p.box.max.z() > inner_.z1 + kEps ||
        p.box.max.y() > config_.wall_height - 0.02f)
      return -1;
    for (const auto& z : blocked_)
      if (overlaps(z, p.box)) return -1;
    for (int i = 0; i < static_cast<int>(placed_.size()); ++i)
      if (i != support && overlaps(placed_[i].box, p.box)) return -1;
    if (in_slab(p.box) && !walkable(&p.box)) return -1;

    const auto& name = category_info(model.category).name;
    const int count = per_category_[model.category]++;
    Instance inst;
    inst.name = scene_.rooms[room_].name + "/" + std::string(name) + "_" + std::to_string(count);
    inst.category = model.category;
    inst.room = room_;
    inst.material = random_material(rng_);
    const int id = scene_.add_instance(std::move(inst));
    for (const auto& part : model.parts) {
      const Aabb b = world_box(p, {part.lo, part.hi});
      if (part.round)
        add_prism(scene_, id, b.min, b.max, Vector3f::Constant(part.shade));
      else
        scene_.add_box(id, (b.min + b.max) * 0.5f, (b.max - b.min) * 0.5f, 0.0f,
                       Vector3f::Constant(part.shade));
    }
    placed_.push_back(p);
    return static_cast<int>(placed_.size()) - 1;
  }

  // Back against side `side`, centred at `u` along it.
  int at_wall(const Model& model, int side, float u, float base_y = 0, float gap = 0.01f) {
    const Aabb b = model.bounds();
    return place(model, wall_point(side, u) + front_dir(side) * (gap - b.min.z()), side, base_y,
                 -1, side);
  }

  int any_wall(const Model& model, int tries = 40, float base_y = 0, int only_side = -1) {
    const Aabb b = model.bounds();
    const float half = std::max(-b.min.x(), b.max.x());
    for (int t = 0; t < tries; ++t) {
      const int side = only_side >= 0 ? only_side : rng_.range(0, 3);
      const float lo = side_lo(side) + half, hi = side_hi(side) - half;
      if (hi < lo) continue;
      // Half of the tries hug a corner: furniture in real rooms does.
      float u = rng_.uniform(lo, hi);
      if (rng_.chance(0.3f)) u = rng_.chance(0.5f) ? lo : hi;
      const int i = at_wall(model, side, u, base_y);
      if (i >= 0) return i;
    }
    return -1;
  }

  // Next to `anchor` along the same wall (sign = +1 / -1 along the anchor's right).
  int beside(int anchor, const Model& model, float sign, float gap, float base_y = 0) {
    const Placed& a = placed_[anchor];
    if (a.side < 0) return -1;
    const Aabb b = model.bounds();
    const float a_ext = sign > 0 ? a.local.max.x() : -a.local.min.x();
    const float m_ext = sign > 0 ? -b.min.x() : b.max.x();
    const Vector2f p = a.origin + right_dir(a.quarter) * (sign * (a_ext + gap + m_ext));
    return at_wall(model, a.side, a.side % 2 == 0 ? p.x() : p.y(), base_y);
  }

  // Facing `anchor` from its side `dir` (0 front, 1 right, 2 back, 3 left), shifted by `shift`.
  int facing(int anchor, const Model& model, int dir, float gap, float shift = 0) {
    const Placed& a = placed_[anchor];
    const Vector2f d = rotate(a.quarter, rotate(3 * dir, {0, 1}));
    const float ext = dir == 0 ? a.local.max.z() : dir == 1 ? a.local.max.x()
                    : dir == 2 ? -a.local.min.z() : -a.local.min.x();
    const Aabb b = model.bounds();
    const Vector2f perp(-d.y(), d.x());
    return place(model, a.origin + d * (ext + gap + b.max.z()) + perp * shift,
                 quarter_facing(-d), 0);
  }

  // In front of `anchor`, turned like it (a coffee table before a sofa).
  int in_front(int anchor, const Model& model, float gap) {
    const Placed& a = placed_[anchor];
    const Aabb b = model.bounds();
    return place(model, a.origin + front_dir(a.quarter) * (a.local.max.z() + gap - b.min.z()),
                 a.quarter, 0);
  }

  // On `support`, at `local` in the support's frame, standing at height `y` above its base.
  int on(int support, const Model& model, Vector2f local, float y) {
    if (support < 0) return -1;
    const Placed& s = placed_[support];
    return place(model, s.origin + rotate(s.quarter, local), s.quarter, s.base_y + y, support);
  }

  // On the wall above (or level with) `anchor`, e.g. a picture over a bed.
  int on_wall_above(int anchor, const Model& model, float y) {
    const Placed& a = placed_[anchor];
    if (a.side < 0) return -1;
    const float u = a.side % 2 == 0 ? a.origin.x() : a.origin.y();
    return at_wall(model, a.side, u, y, 0.0f);
  }

  int free_spot(const Model& model, int tries, float margin) {
    const Aabb b = model.bounds();
    for (int t = 0; t < tries; ++t) {
      const int q = rng_.range(0, 1);
      const float hx = q == 0 ? b.max.x() : b.max.z(), hz = q == 0 ? b.max.z() : b.max.x();
      const float x0 = inner_.x0 + margin + hx, x1 = inner_.x1 - margin - hx;
      const float z0 = inner_.z0 + margin + hz, z1 = inner_.z1 - margin - hz;
      if (x1 < x0 || z1 < z0) continue;
      const int i = place(model, {rng_.uniform(x0, x1), rng_.uniform(z0, z1)}, q, 0);
      if (i >= 0) return i;
    }
    return -1;
  }

 private:
  float side_lo(int side) const { return side % 2 == 0 ? inner_.x0 : inner_.z0; }
  float side_hi(int side) const { return side % 2 == 0 ? inner_.x1 : inner_.z1; }
  Vector2f wall_point(int side, float u) const {
    switch (side) {
      case 0: return {u, inner_.z0};
      case 1: return {inner_.x1, u};
      case 2: return {u, inner_.z1};
      default: return {inner_.x0, u};
    }
  }

  static Aabb world_box(const Placed& p, const Aabb& local) {
    const Vector2f a = p.origin + rotate(p.quarter, {local.min.x(), local.min.z()});
    const Vector2f b = p.origin + rotate(p.quarter, {local.max.x(), local.max.z()});
    Aabb w;
    w.min = {std::min(a.x(), b.x()), p.base_y + local.min.y(), std::min(a.y(), b.y())};
    w.max = {std::max(a.x(), b.x()), p.base_y + local.max.y(), std::max(a.y(), b.y())};
    return w;
  }

  // Free floor for the agent: inside the room, away from walls except in doorways, away from
  // every obstacle in the agent's height slab. Doorways and most of the free floor must form one
  // connected region.
  bool walkable(const Aabb* extra) const {
    std::vector<std::uint8_t> free(static_cast<std::size_t>(nx_) * nz_, 1);
    auto cx = [&](int i) { return inner_.x0 + (static_cast<float>(i) + 0.5f) * kGridCell; };
    auto cz = [&](int k) { return inner_.z0 + (static_cast<float>(k) + 0.5f) * kGridCell; };
    auto in_door = [&](int side, float u) {
      for (const auto& d : doors_)
        if (d.side == side && u > d.lo + kAgentRadius && u < d.hi - kAgentRadius) return true;
      return false;
    };
    for (int k = 0; k < nz_; ++k)
      for (int i = 0; i < nx_; ++i) {
        const float x = cx(i), z = cz(k);
        bool blocked = (z - inner_.z0 < kAgentRadius && !in_door(0, x)) ||
                       (inner_.x1 - x < kAgentRadius && !in_door(1, z)) ||
                       (inner_.z1 - z < kAgentRadius && !in_door(2, x)) ||
                       (x - inner_.x0 < kAgentRadius && !in_door(3, z)) || x > inner_.x1 ||
                       z > inner_.z1;
        if (blocked) free[static_cast<std::size_t>(k) * nx_ + i] = 0;
      }
    auto rasterise = [&](const Aabb& b) {
      if (!in_slab(b)) return;
      const int i0 = std::max(0, static_cast<int>(std::floor((b.min.x() - kAgentRadius - inner_.x0) / kGridCell)));
      const int i1 = std::min(nx_ - 1, static_cast<int>(std::floor((b.max.x() + kAgentRadius - inner_.x0) / kGridCell)));
      const int k0 = std::max(0, static_cast<int>(std::floor((b.min.z() - kAgentRadius - inner_.z0) / kGridCell)));
      const int k1 = std::min(nz_ - 1, static_cast<int>(std::floor((b.max.z() + kAgentRadius - inner_.z0) / kGridCell)));
      for (int k = k0; k <= k1; ++k)
        for (int i = i0; i <= i1; ++i) {
          const float x = cx(i), z = cz(k);
          if (x > b.min.x() - kAgentRadius && x < b.max.x() + kAgentRadius &&
              z > b.min.z() - kAgentRadius && z < b.max.z() + kAgentRadius)
            free[static_cast<std::size_t>(k) * nx_ + i] = 0;
        }
    };
    for (const auto& p : placed_) rasterise(p.box);
    if (extra) rasterise(*extra);

    std::vector<int> label(free.size(), -1);
    std::vector<int> sizes;
    std::vector<int> stack;
    int total = 0;
    for (std::size_t c = 0; c < free.size(); ++c) {
      if (!free[c]) continue;
      ++total;
      if (label[c] >= 0) continue;
      const int id = static_cast<int>(sizes.size());
      sizes.push_back(0);
      stack.assign(1, static_cast<int>(c));
      label[c] = id;
      while (!stack.empty()) {
        const int cell = stack.back();
        stack.pop_back();
        ++sizes[id];
        const int i = cell % nx_, k = cell / nx_;
        const int nb[4][2] = {{i - 1, k}, {i + 1, k}, {i, k - 1}, {i, k + 1}};
        for (const auto& n : nb) {
          if (n[0] < 0 || n[0] >= nx_ || n[1] < 0 || n[1] >= nz_) continue;
          const int nc = n[1] * nx_ + n[0];
          if (free[nc] && label[nc] < 0) { label[nc] = id; stack.push_back(nc); }
        }
      }
    }
    if (total == 0) return false;
    int main = -1;
    for (const auto& d : doors_) {
      const float u = (d.lo + d.hi) / 2;
      int i = 0, k = 0;
      // A point just inside the doorway, in the opening the wall inflation leaves free.
      constexpr float kIn = 0.08f;
      switch (d.side) {
        case 0: i = cell_x(u); k = cell_z(inner_.z0 + kIn); break;
        case 2: i = cell_x(u); k = cell_z(inner_.z1 - kIn); break;
        case 1: k = cell_z(u); i = cell_x(inner_.x1 - kIn); break;
        default: k = cell_z(u); i = cell_x(inner_.x0 + kIn); break;
      }
      const int l = label[static_cast<std::size_t>(k) * nx_ + i];
      if (l < 0 || (main >= 0 && l != main)) return false;
      main = l;
    }
    if (main < 0) main = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
    return static_cast<float>(sizes[main]) >= kMinConnectedFloor * static_cast<float>(total);
  }
  int cell_x(float x) const { return std::clamp(static_cast<int>((x - inner_.x0) / kGridCell), 0, nx_ - 1); }
  int cell_z(float z) const { return std::clamp(static_cast<int>((z - inner_.z0) / kGridCell), 0, nz_ - 1); }

  Scene& scene_;
  Rng& rng_;
  const ApartmentConfig& config_;
  int room_;
  Rect inner_;
  std::vector<Door> doors_;
  std::array<bool, 4> outer_;
  std::vector<Aabb> blocked_;
  std::vector<Placed> placed_;
  std::array<int, kCategoryCount> per_category_{};
  int nx_ = 1, nz_ = 1;
};

// A plant in a free spot by a wall; big rooms sometimes get two.
void add_plants(Furnisher& f, int count) {
  for (int i = 0; i < count; ++i) f.any_wall(make_plant(f.rng(), false), 30);
}

void add_shelving(Furnisher& f, const ApartmentConfig& c, bool narrow) {
  const Shelf shelf = make_shelving(f.rng(), c.wall_height - 0.3f, narrow);
  const int s = f.any_wall(shelf.model, 40);
  if (s >= 0 && c.small_objects) {
    f.on(s, make_books(f.rng(), shelf), {0, 0}, 0);
    const float top = shelf.model.height();
    if (f.rng().chance(0.6f))
      f.on(s, make_clutter(f.rng(), shelf.inner_w * 0.5f, shelf.depth * 0.6f, c.wall_height - 0.1f - top),
           {f.rng().uniform(-0.2f, 0.2f) * shelf.inner_w, 0}, top);
  }
}

void add_picture(Furnisher& f, float min_y) {
  Rng& rng = f.rng();
  const Model pic = make_picture(rng);
  f.any_wall(pic, 30, std::max(min_y, rng.uniform(1.2f, 1.6f)));
}

// Windows on the apartment's outer walls, after the furniture so that they fit around it (low
// furniture may stand under a window, a wardrobe may not), with curtains sometimes; a ceiling lamp.
void add_windows_and_lights(Furnisher& f) {
  Rng& rng = f.rng();
  const auto& c = f.config();
  for (int side = 0; side < 4; ++side) {
    if (!f.outer(side) || !rng.chance(0.8f)) continue;
    const float w = std::min(rng.uniform(0.7f, 1.8f), f.side_length(side) - 0.9f);
    const float sill = rng.uniform(0.8f, 1.0f);
    const float h = std::min(c.door_height, c.wall_height - 0.35f) - sill;
    if (w < 0.5f || h < 0.6f) continue;
    const int win = f.any_wall(make_window(rng, w, h), 20, sill, side);
    if (win >= 0 && rng.chance(0.5f)) {
      const float ch = std::min(c.wall_height - 0.15f, sill + h + 0.1f) - 0.3f;
      const Model curtain = make_curtain(rng, ch);
      f.beside(win, curtain, 1.0f, 0.01f, 0.3f);
      f.beside(win, curtain, -1.0f, 0.01f, 0.3f);
    }
  }
  const Model lamp = make_ceiling_lamp(rng);
  f.place(lamp, {(f.inner().x0 + f.inner().x1) / 2, (f.inner().z0 + f.inner().z1) / 2}, 0,
          c.wall_height - 0.03f - lamp.height());
}

void furnish_bedroom(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float small_side = std::min(f.inner().w(), f.inner().d());
  Bed bed = make_bed(rng, small_side > 2.8f);
  int b = f.any_wall(bed.model, 60);
  if (b < 0) { bed = make_bed(rng, false); b = f.any_wall(bed.model, 60); }
  if (b >= 0) {
    if (c.small_objects) {
      const int pillows = bed.width > 1.3f ? 2 : 1;
      const float pw = bed.width / static_cast<float>(pillows) - 0.08f;
      for (int i = 0; i < pillows; ++i) {
        const float x = -bed.width / 2 + bed.width / static_cast<float>(pillows) * (static_cast<float>(i) + 0.5f);
        f.on(b, make_pillow(rng, pw), {x, -bed.length / 2 + 0.3f}, bed.top);
      }
    }
    const float nw = rng.uniform(0.4f, 0.55f), nd = rng.uniform(0.35f, 0.45f), nh = rng.uniform(0.45f, 0.6f);
    const int stands = rng.chance(0.7f) ? 2 : 1;
    for (int i = 0; i < stands; ++i) {
      const float sign = (i == 0) == rng.chance(0.5f) ? 1.0f : -1.0f;
      const int n = f.beside(b, make_drawers(nw, nd, nh, 2), sign, 0.05f);
      if (n >= 0 && c.small_objects && rng.chance(0.8f)) f.on(n, make_lamp(rng, false), {0, 0}, nh);
    }
    f.on_wall_above(b, make_picture(rng), bed.headboard + rng.uniform(0.15f, 0.3f));
  }
  f.any_wall(make_wardrobe(rng, c.wall_height - 0.2f), 50);
  if (rng.chance(0.5f)) f.any_wall(make_drawers(vary(rng, 0.9f), vary(rng, 0.45f), vary(rng, 0.85f), 3), 30);
  if (rng.chance(0.5f)) add_plants(f, 1);
  if (rng.chance(0.4f)) f.any_wall(make_chair(rng), 30);
  if (rng.chance(0.4f)) add_picture(f, 1.2f);
}

void furnish_bathroom(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  f.any_wall(make_toilet(rng), 60);
  // A vanity (cabinet + basin) or a pedestal sink with a cabinet elsewhere.
  int sink = -1;
  float sink_top = 0;
  if (rng.chance(0.6f)) {
    const float w = rng.uniform(0.6f, 1.0f), d = rng.uniform(0.45f, 0.55f), h = rng.uniform(0.78f, 0.86f);
    const int v = f.any_wall(make_low_cabinet(rng, w, d, h), 50);
    if (v >= 0) {
      f.on(v, make_basin(rng, w - 0.1f, d - 0.05f), {0, 0}, h);
      if (c.small_objects && w > 0.8f)
        f.on(v, make_clutter(rng, 0.15f, 0.12f, 0.25f), {w / 2 - 0.1f, -d / 2 + 0.1f}, h);
      sink = v;
      sink_top = h;
    }
  }
  if (sink < 0) {
    const Model ps = make_pedestal_sink(rng);
    sink = f.any_wall(ps, 60);
    sink_top = ps.height();
    f.any_wall(make_upper_cabinet(rng, rng.uniform(0.4f, 0.6f), rng.uniform(0.5f, 0.7f)), 30,
               rng.uniform(1.55f, 1.7f));
  }
  if (sink >= 0)
    f.on_wall_above(sink, make_mirror(rng, rng.uniform(0.45f, 0.7f)), std::max(1.15f, sink_top + 0.3f));
  const bool tub_first = rng.chance(0.6f);
  for (int pass = 0; pass < 2; ++pass) {
    const bool tub = (pass == 0) == tub_first;
    const int i = tub ? f.any_wall(make_bathtub(rng), 60) : f.any_wall(make_shower(rng, c.wall_height - 0.3f), 60);
    if (i >= 0) break;
  }
  if (c.small_objects) f.any_wall(make_towel(rng), 40, rng.uniform(0.9f, 1.1f));
  if (rng.chance(0.3f)) add_plants(f, 1);
}

void furnish_living_room(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float longest = std::max(f.inner().w(), f.inner().d());
  Sofa sofa = make_sofa(rng, longest - 1.2f);
  int s = f.any_wall(sofa.model, 60);
  if (s < 0) { sofa = make_sofa(rng, 1.6f); s = f.any_wall(sofa.model, 60); }
  int table = -1;
  if (s >= 0) {
    if (c.small_objects) {
      const int cushions = rng.range(1, 3);
      const float cw = sofa.inner_w / 3.0f;
      for (int i = 0; i < cushions; ++i) {
        Model cushion;
        cushion.category = category::kCushion;
        const float w = std::min(cw - 0.04f, rng.uniform(0.35f, 0.48f));
        cushion.add_c(0, 0, w / 2, 0.07f, 0, rng.uniform(0.3f, 0.42f));
        const float x = -sofa.inner_w / 2 + cw * (static_cast<float>(i) + 0.5f);
        f.on(s, cushion, {x, sofa.seat_z0 + 0.09f}, sofa.seat);
      }
    }
    const float tw = std::min(1.2f, sofa.inner_w * rng.uniform(0.5f, 0.8f));
    table = f.in_front(s, make_table(tw, rng.uniform(0.5f, 0.7f), rng.uniform(0.38f, 0.46f), true),
                       rng.uniform(0.35f, 0.45f));
    if (table >= 0 && c.small_objects && rng.chance(0.6f))
      f.on(table, rng.chance(0.5f) ? make_bowl(rng) : make_clutter(rng, 0.3f, 0.15f, 0.3f), {0, 0},
           f.placed(table).local.max.y());
    add_picture(f, 1.25f);
  }
  // TV stand opposite the sofa when that wall is free, else any wall.
  const float sw = rng.uniform(1.0f, 1.8f), sd = rng.uniform(0.38f, 0.45f), sh = rng.uniform(0.4f, 0.55f);
  const Model stand = make_low_cabinet(rng, sw, sd, sh);
  int tv_stand = -1;
  if (s >= 0) {
    const Placed& p = f.placed(s);
    const int side = (p.side + 2) % 4;
    const float u = p.side % 2 == 0 ? p.origin.x() : p.origin.y();
    tv_stand = f.at_wall(stand, side, u);
  }
  if (tv_stand < 0) tv_stand = f.any_wall(stand, 50);
  if (tv_stand >= 0) f.on(tv_stand, make_tv(rng, sw - 0.1f), {0, 0}, sh);
  // Armchairs beside the coffee table, facing it; else by a wall.
  const int chairs = rng.range(1, 2);
  for (int i = 0; i < chairs; ++i) {
    const Model chair = make_armchair(rng);
    int a = table >= 0 ? f.facing(table, chair, i == 0 ? 1 : 3, rng.uniform(0.25f, 0.4f)) : -1;
    if (a < 0) a = f.any_wall(chair, 40);
  }
  add_plants(f, rng.range(1, 2));
  add_shelving(f, c, false);
  if (rng.chance(0.5f)) f.any_wall(make_lamp(rng, true), 30);
}

void furnish_kitchen(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  int counter = -1;
  Counter ct;
  // Shorter and shorter runs until one fits between the doorways.
  for (int attempt = 0; attempt < 12 && counter < 0; ++attempt) {
    const int side = rng.range(0, 3);
    const float len = std::min(f.side_length(side) - 0.2f,
                               rng.uniform(1.6f, 3.0f) * (1.0f - 0.06f * static_cast<float>(attempt)));
    if (len < 1.0f) continue;
    ct = make_counter(rng, std::round(len / 0.05f) * 0.05f);
    counter = f.any_wall(ct.model, 30, 0, side);
  }
  if (counter >= 0) {
    // Sink and cooktop on the worktop, at separate ends; upper cabinets on the wall above.
    const float half = ct.length / 2;
    const float sign = rng.chance(0.5f) ? 1.0f : -1.0f;
    f.on(counter, make_basin(rng, 0.6f, ct.depth - 0.1f), {sign * (half - 0.4f), 0}, ct.height);
    if (ct.length >= 1.6f) f.on(counter, make_cooktop(rng), {-sign * (half - 0.4f), 0}, ct.height);
    if (c.small_objects && ct.length >= 2.2f && rng.chance(0.6f))
      f.on(counter, make_microwave(rng), {0, -0.05f}, ct.height);
    if (c.small_objects)
      for (int i = 0; i < 4; ++i)
        f.on(counter, make_clutter(rng, 0.35f, 0.25f, 0.35f), {rng.uniform(-half + 0.2f, half - 0.2f), -0.1f}, ct.height);
    const float top = std::min(c.wall_height - 0.1f, 2.3f);
    const float bottom = 1.55f;
    if (top - bottom > 0.4f)
      f.on_wall_above(counter, make_upper_cabinet(rng, ct.length * rng.uniform(0.6f, 1.0f), top - bottom), bottom);
  }
  const Model fridge = make_fridge(rng, c.wall_height - 0.2f);
  int fr = counter >= 0 ? f.beside(counter, fridge, rng.chance(0.5f) ? 1.0f : -1.0f, 0.02f) : -1;
  if (fr < 0) fr = f.any_wall(fridge, 50);
  // Dining table with chairs around it.
  const float tw = rng.uniform(0.9f, 1.6f), td = rng.uniform(0.7f, 0.9f);
  int table = f.free_spot(make_table(tw, td, rng.uniform(0.72f, 0.77f), false), 40, 0.55f);
  if (table < 0) table = f.any_wall(make_table(tw * 0.8f, td, 0.75f, false), 40);
  if (table >= 0) {
    const int chairs = rng.range(2, 4);
    int placed = 0;
    const int order[4] = {0, 2, 1, 3};
    for (int i = 0; i < 4 && placed < chairs; ++i) {
      const Model chair = make_chair(rng);
      const float shift = order[i] % 2 == 0 && tw > 1.3f ? rng.uniform(-0.2f, 0.2f) : 0.0f;
      if (f.facing(table, chair, order[i], 0.05f, shift) >= 0) ++placed;
    }
    if (c.small_objects && rng.chance(0.6f)) {
      if (rng.chance(0.5f)) f.on(table, make_bowl(rng), {0, 0}, f.placed(table).local.max.y());
      else f.on(table, make_plant(rng, true), {0, 0}, f.placed(table).local.max.y());
    }
  }
  if (rng.chance(0.4f)) f.any_wall(make_low_cabinet(rng, vary(rng, 0.9f), vary(rng, 0.45f), vary(rng, 0.85f)), 30);
  if (rng.chance(0.4f)) add_plants(f, 1);
}

void furnish_office(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float dw = rng.uniform(1.0f, 1.6f), dd = rng.uniform(0.6f, 0.75f), dh = rng.uniform(0.72f, 0.76f);
  const int desk = f.any_wall(make_table(dw, dd, dh, false), 60);
  if (desk >= 0) {
    const Model chair = make_office_chair(rng);
    if (f.facing(desk, chair, 0, 0.05f) < 0) f.any_wall(chair, 40);
    f.on(desk, make_monitor(rng), {rng.uniform(-0.15f, 0.15f), -dd / 2 + 0.15f}, dh);
    if (c.small_objects && rng.chance(0.6f)) f.on(desk, make_lamp(rng, false), {dw / 2 - 0.15f, -dd / 2 + 0.15f}, dh);
    if (c.small_objects && rng.chance(0.4f)) f.on(desk, make_plant(rng, true), {-dw / 2 + 0.15f, -dd / 2 + 0.15f}, dh);
  } else {
    f.any_wall(make_office_chair(rng), 30);
  }
  add_shelving(f, c, false);
  if (rng.chance(0.5f)) add_shelving(f, c, false);
  add_plants(f, 1);
  if (rng.chance(0.5f)) f.any_wall(make_low_cabinet(rng, vary(rng, 0.5f), vary(rng, 0.5f), vary(rng, 0.7f)), 30);
  if (rng.chance(0.5f)) add_picture(f, 1.2f);
}

void furnish_hallway(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  if (rng.chance(0.7f)) add_plants(f, 1);
  if (rng.chance(0.7f)) add_picture(f, 1.3f);
  if (rng.chance(0.5f)) add_shelving(f, c, true);
  if (rng.chance(0.5f)) f.any_wall(make_bench(rng), 30);
}

void furnish_room(Scene& scene, Rng& rng, const ApartmentConfig& c, int room, const Rect& inner,
                  const std::vector<Door>& doors, const std::array<bool, 4>& outer, RoomKind kind) {
  Furnisher f(scene, rng, c, room, inner, doors, outer);
  switch (kind) {
    case RoomKind::kBedroom: furnish_bedroom(f, c); break;
    case RoomKind::kBathroom: furnish_bathroom(f, c); break;
    case RoomKind::kLivingRoom: furnish_living_room(f, c); break;
    case RoomKind::kKitchen: furnish_kitchen(f, c); break;
    case RoomKind::kOffice: furnish_office(f, c); break;
    case RoomKind::kHallway: furnish_hallway(f, c); break;
  }
  add_windows_and_lights(f);
}

}  // namespace segnav::sim::procgen
