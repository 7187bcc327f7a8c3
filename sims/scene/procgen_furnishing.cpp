// Furnishing a room by its kind through one placement gate (Furnisher::place; see procgen.cpp).
#include "sims/scene/procgen_furnisher.h"

namespace segnav::sim::procgen {

// ---- Furnishing --------------------------------------------------------------------------

// A plant in a free spot by a wall; big rooms sometimes get two.
void add_plants(Furnisher& f, int count) {
  for (int i = 0; i < count; ++i) f.any_wall(plant_design(f.rng(), false, f.config()), 30);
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
// With c.lights, each window lets daylight in and each lamp holds a light (unit intensity here;
// light_rooms in procgen_lights.cpp sets them), and long rooms get a lamp every few metres.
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
    if (win >= 0 && c.lights) add_window_light(f, win, side);
    if (win >= 0 && rng.chance(0.5f)) {
      const float ch = std::min(c.wall_height - 0.15f, sill + h + 0.1f) - 0.3f;
      const Model curtain = make_curtain(rng, ch);
      f.beside(win, curtain, 1.0f, 0.01f, 0.3f);
      f.beside(win, curtain, -1.0f, 0.01f, 0.3f);
    }
  }
  const Rect& in = f.inner();
  if (!c.lights) {
    const Model lamp = make_ceiling_lamp(rng);
    f.place(lamp, {(in.x0 + in.x1) / 2, (in.z0 + in.z1) / 2}, 0, c.wall_height - 0.03f - lamp.height());
    return;
  }
  // A lamp every kLampSpacing metres along the room's long axis.
  constexpr float kLampSpacing = 4.0f;
  const bool along_x = in.w() >= in.d();
  const float length = along_x ? in.w() : in.d();
  const int lamps = std::max(1, static_cast<int>(std::ceil(length / kLampSpacing - 0.25f)));
  for (int i = 0; i < lamps; ++i) {
    const Model lamp = make_ceiling_lamp(rng);
    const float a = (static_cast<float>(i) + 0.5f) / static_cast<float>(lamps);
    const Vector2f at = along_x ? Vector2f(in.x0 + a * in.w(), (in.z0 + in.z1) / 2)
                                : Vector2f((in.x0 + in.x1) / 2, in.z0 + a * in.d());
    // Beside something tall (a wardrobe, a tree) the lamp moves along the ceiling a little.
    int placed = -1;
    for (const float shift : {0.0f, 0.5f, -0.5f, 1.0f, -1.0f}) {
      const Vector2f moved = at + (along_x ? Vector2f(shift, 0) : Vector2f(0, shift));
      if ((placed = f.place(lamp, moved, 0, c.wall_height - 0.03f - lamp.height())) >= 0) break;
    }
    if (placed >= 0) add_lamp_light(f, placed);
  }
}

void furnish_bedroom(Furnisher& f, const ApartmentConfig& c) {
  Rng& rng = f.rng();
  const float small_side = std::min(f.inner().w(), f.inner().d());
  Bed bed = bed_design(rng, small_side > 2.8f, c);
  int b = f.any_wall(bed.model, 60);
  if (b < 0) { bed = bed_design(rng, false, c); b = f.any_wall(bed.model, 60); }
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
  f.any_wall(toilet_design(rng, c), 60);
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
  Sofa sofa = sofa_design(rng, longest - 1.2f, c);
  int s = f.any_wall(sofa.model, 60);
  if (s < 0) { sofa = sofa_design(rng, 1.6f, c); s = f.any_wall(sofa.model, 60); }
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
  if (tv_stand >= 0) f.on(tv_stand, tv_design(rng, sw - 0.1f, c), {0, 0}, sh);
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
    case RoomKind::kDining: furnish_dining(f, c); break;
    case RoomKind::kLaundry: furnish_laundry(f, c); break;
  }
  add_windows_and_lights(f);
}

void clutter_rooms(Scene& scene, Rng& rng, const ApartmentConfig& c, const Layout& layout) {
  if (c.clutter_per_room <= 0) return;
  for (std::size_t r = 0; r < layout.rooms.size(); ++r) {
    const Rect& rect = layout.rooms[r];
    const float ht = c.wall_thickness / 2;
    const Rect inner{rect.x0 + ht, rect.z0 + ht, rect.x1 - ht, rect.z1 - ht};
    Furnisher f(scene, rng, c, static_cast<int>(r), inner, layout.doors[r], outer_sides(layout, static_cast<int>(r)));
    f.adopt_scene_objects();
    add_clutter(f, c, layout.kinds[r]);
  }
}

}  // namespace segnav::sim::procgen
