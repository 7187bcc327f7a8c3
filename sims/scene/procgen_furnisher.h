// Private to the generator: the furnisher, the one placement gate every object of a room goes
// through (see procgen.cpp), and the per-kind furnishing steps that apartments and houses share.
#pragma once

#include "sims/scene/procgen_parts.h"

namespace segnav::sim::procgen {

struct Placed {
  Aabb box;
  Aabb local;
  Vector2f origin;
  int quarter = 0;
  float base_y = 0;
  int support = -1;
  int side = -1;  // wall it stands against, -1 if none
  CategoryId category = category::kMisc;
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
  Scene& scene() { return scene_; }
  int room() const { return room_; }
  int placed_count() const { return static_cast<int>(placed_.size()); }
  const std::vector<Door>& doors() const { return doors_; }
  const Rect& inner() const { return inner_; }
  const Placed& placed(int i) const { return placed_[i]; }
  float side_length(int side) const { return side % 2 == 0 ? inner_.w() : inner_.d(); }
  bool outer(int side) const { return outer_[side]; }
  const ApartmentConfig& config() const { return config_; }

  // Takes the objects of this room already in the scene as placed (all but floor, walls, ceiling
  // and door casings, whose clearance the doorway zones keep), each as its bounding box, so that objects added now keep clear of them: the houses'
  // clutter goes in after the atypical mode has moved beds, sofas and toilets between rooms.
  void adopt_scene_objects() {
    std::vector<Aabb> boxes(scene_.instances.size(), Aabb{Vector3f::Constant(1e30f), Vector3f::Constant(-1e30f)});
    for (std::size_t t = 0; t < scene_.triangles.size(); ++t) {
      const auto i = static_cast<std::size_t>(scene_.triangle_instance[t]);
      if (scene_.instances[i].room != room_) continue;
      for (auto v : scene_.triangles[t]) {
        boxes[i].min = boxes[i].min.cwiseMin(scene_.positions[v]);
        boxes[i].max = boxes[i].max.cwiseMax(scene_.positions[v]);
      }
    }
    for (std::size_t i = 0; i < boxes.size(); ++i) {
      const CategoryId c = scene_.instances[i].category;
      if (scene_.instances[i].room != room_ || boxes[i].min.x() > boxes[i].max.x() || c == category::kFloor ||
          c == category::kWall || c == category::kCeiling || c == category::kDoor)
        continue;
      Placed p;
      p.box = boxes[i];
      p.origin = {(p.box.min.x() + p.box.max.x()) / 2, (p.box.min.z() + p.box.max.z()) / 2};
      const Vector3f centre(p.origin.x(), 0, p.origin.y());
      p.local = {p.box.min - centre, p.box.max - centre};
      p.category = c;
      placed_.push_back(p);
      ++per_category_[c];
    }
  }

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
    p.category = model.category;
    p.box = world_box(p, p.local);
    if (p.box.min.x() < inner_.x0 - kEps || p.box.max.x() > inner_.x1 + kEps ||
        p.box.min.z() < inner_.z0 - kEps || p.box.max.z() > inner_.z1 + kEps ||
        p.box.max.y() > config_.wall_height - 0.02f)
      return -1;
    for (const auto& z : blocked_)
      if (overlaps(z, p.box)) return -1;
    for (int i = 0; i < static_cast<int>(placed_.size()); ++i)
      if (i != support && overlaps(placed_[i].box, p.box)) return -1;
    if (in_slab(p.box) && !walkable(&p.box, p.category)) return -1;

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
  bool walkable(const Aabb* extra, CategoryId extra_category = category::kMisc) const {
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
    if (static_cast<float>(sizes[main]) < kMinConnectedFloor * static_cast<float>(total)) return false;
    if (!config_.reachable_goals) return true;
    // Every goal object keeps free floor of the doorways' region within reach.
    auto reachable = [&](const Aabb& b) {
      for (int k = cell_z(b.min.z() - kGoalReach); k <= cell_z(b.max.z() + kGoalReach); ++k)
        for (int i = cell_x(b.min.x() - kGoalReach); i <= cell_x(b.max.x() + kGoalReach); ++i) {
          if (label[static_cast<std::size_t>(k) * nx_ + i] != main) continue;
          const float dx = std::max({b.min.x() - cx(i), 0.f, cx(i) - b.max.x()});
          const float dz = std::max({b.min.z() - cz(k), 0.f, cz(k) - b.max.z()});
          if (dx * dx + dz * dz <= kGoalReach * kGoalReach) return true;
        }
      return false;
    };
    for (const auto& p : placed_)
      if (is_goal_category(p.category) && in_slab(p.box) && !reachable(p.box)) return false;
    return !(extra && is_goal_category(extra_category) && !reachable(*extra));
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

// Per-kind furnishing (procgen_furnishing.cpp).
void furnish_bedroom(Furnisher& f, const ApartmentConfig& c);
void furnish_bathroom(Furnisher& f, const ApartmentConfig& c);
void furnish_living_room(Furnisher& f, const ApartmentConfig& c);
void furnish_kitchen(Furnisher& f, const ApartmentConfig& c);
void furnish_office(Furnisher& f, const ApartmentConfig& c);
void furnish_hallway(Furnisher& f, const ApartmentConfig& c);
void furnish_dining(Furnisher& f, const ApartmentConfig& c);   // procgen_house.cpp
void furnish_laundry(Furnisher& f, const ApartmentConfig& c);  // procgen_house.cpp
// About c.clutter_per_room small objects on the room's surfaces and floor (procgen_house.cpp).
void add_clutter(Furnisher& f, const ApartmentConfig& c, RoomKind kind);
void add_plants(Furnisher& f, int count);
void add_picture(Furnisher& f, float min_y);
void add_shelving(Furnisher& f, const ApartmentConfig& c, bool narrow);
// Windows on the outer walls and a ceiling lamp; with c.lights, their lights too.
void add_windows_and_lights(Furnisher& f);

// Lights (procgen_lights.cpp): a point light under placed ceiling lamp `lamp`; daylight entering
// through placed window `window` on side `side`. Both at unit intensity until light_rooms.
void add_lamp_light(Furnisher& f, int lamp);
void add_window_light(Furnisher& f, int window, int side);
// Sets every light's intensity from the config, dimming the ceiling lights of a
// c.dim_room_fraction of the rooms, from a stream of its own (so lights never move furniture).
void light_rooms(Scene& scene, const ApartmentConfig& c, std::uint64_t seed);

}  // namespace segnav::sim::procgen
