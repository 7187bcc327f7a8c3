// More shape designs for the goal categories, and the small objects houses are cluttered with.
// Every design keeps the generator's rules: boxes and upright prisms, front towards +z, bottom at
// y = 0, centred on x = 0 (procgen_parts.h).
#include "sims/scene/procgen_parts.h"

namespace segnav::sim::procgen {

namespace {

// A low platform: the base reaches past the mattress, no legs, a panel headboard between posts.
Bed make_platform_bed(Rng& rng, bool allow_double) {
  Bed b;
  Model& m = b.model;
  m.category = category::kBed;
  const bool dbl = allow_double && rng.chance(0.6f);
  const float w = dbl ? rng.uniform(1.4f, 1.8f) : rng.uniform(0.9f, 1.1f);
  const float l = rng.uniform(1.95f, 2.2f), base = rng.uniform(0.12f, 0.2f), mt = rng.uniform(0.18f, 0.26f);
  const float hb = rng.uniform(0.7f, 0.95f), z0 = -l / 2;
  m.add({-w / 2 - 0.08f, 0, z0}, {w / 2 + 0.08f, base, l / 2}, 0.6f);
  m.add({-w / 2, base, z0 + 0.05f}, {w / 2, base + mt, l / 2 - 0.06f}, 1.0f);
  m.add({-w / 2 + 0.05f, 0, z0}, {w / 2 - 0.05f, hb, z0 + 0.05f}, 0.75f);
  for (float s : {-1.0f, 1.0f})
    m.add_round(s * (w / 2 + 0.03f), z0 + 0.025f, 0.05f, 0.025f, 0, hb + 0.08f, 0.5f);
  m.add({-w / 2, base + mt, z0 + 0.7f}, {w / 2, base + mt + 0.04f, l / 2 - 0.04f}, 0.85f);  // duvet
  b.top = base + mt;
  b.length = l;
  b.width = w;
  b.headboard = hb + 0.08f;
  return b;
}

// A frame on tall corner posts with a footboard.
Bed make_post_bed(Rng& rng, bool allow_double) {
  Bed b;
  Model& m = b.model;
  m.category = category::kBed;
  const bool dbl = allow_double && rng.chance(0.6f);
  const float w = dbl ? rng.uniform(1.4f, 1.7f) : rng.uniform(0.9f, 1.05f);
  const float l = rng.uniform(1.95f, 2.15f), fh = rng.uniform(0.3f, 0.4f), mt = rng.uniform(0.16f, 0.22f);
  const float post = rng.uniform(1.1f, 1.9f), foot = fh + mt + rng.uniform(0.1f, 0.3f);
  for (float sx : {-1.0f, 1.0f})
    for (float sz : {-1.0f, 1.0f})
      m.add_round(sx * (w / 2 - 0.03f), sz * (l / 2 - 0.03f), 0.035f, 0.035f, 0, sz < 0 ? post : std::max(foot, post * 0.6f), 0.45f);
  m.add({-w / 2 + 0.06f, 0.15f, -l / 2}, {w / 2 - 0.06f, post * 0.8f, -l / 2 + 0.04f}, 0.7f);  // headboard
  m.add({-w / 2 + 0.06f, 0.15f, l / 2 - 0.04f}, {w / 2 - 0.06f, foot, l / 2}, 0.7f);          // footboard
  m.add({-w / 2 + 0.06f, 0.15f, -l / 2 + 0.04f}, {w / 2 - 0.06f, fh, l / 2 - 0.04f}, 0.65f);
  m.add({-w / 2 + 0.07f, fh, -l / 2 + 0.05f}, {w / 2 - 0.07f, fh + mt, l / 2 - 0.05f}, 1.0f);
  b.top = fh + mt;
  b.length = l;
  b.width = w;
  b.headboard = post;
  return b;
}

// A corner sofa: one end runs forward as a chaise.
Sofa make_sectional(Rng& rng, float max_w) {
  Sofa s;
  Model& m = s.model;
  m.category = category::kSofa;
  const float w = std::min(max_w, rng.uniform(2.0f, 2.8f)), d = rng.uniform(0.85f, 0.95f);
  const float chaise = rng.uniform(1.3f, 1.6f), cw = rng.uniform(0.7f, 0.85f);
  const float sh = rng.uniform(0.38f, 0.45f), back = rng.uniform(0.7f, 0.85f), bd = 0.2f;
  const float side = rng.chance(0.5f) ? 1.0f : -1.0f;
  const float cx0 = side > 0 ? w / 2 - cw : -w / 2, cx1 = side > 0 ? w / 2 : -w / 2 + cw;
  m.add({-w / 2, 0, -d / 2}, {w / 2, sh - 0.12f, d / 2}, 0.7f);                 // base
  m.add({cx0, 0, d / 2}, {cx1, sh - 0.12f, -d / 2 + chaise}, 0.7f);            // chaise base
  m.add({-w / 2, sh - 0.12f, -d / 2}, {w / 2, back, -d / 2 + bd}, 0.9f);       // back
  m.add({-w / 2 + 0.01f, sh - 0.12f, -d / 2 + bd}, {w / 2 - 0.01f, sh, d / 2}, 1.0f);
  m.add({cx0 + 0.01f, sh - 0.12f, d / 2}, {cx1 - 0.01f, sh, -d / 2 + chaise}, 1.0f);
  const float arm_x = side > 0 ? -w / 2 : w / 2 - 0.15f;
  m.add({arm_x, sh - 0.12f, -d / 2 + bd}, {arm_x + 0.15f, sh + 0.12f, d / 2}, 0.85f);
  s.seat = sh;
  s.seat_z0 = -d / 2 + bd;
  s.seat_z1 = d / 2;
  s.inner_w = w - cw - 0.15f;
  // Cushions are laid along the seat from -inner_w / 2: keep them off the chaise end.
  return s;
}

// A loveseat on tall tapered legs with round arms.
Sofa make_loveseat(Rng& rng, float max_w) {
  Sofa s;
  Model& m = s.model;
  m.category = category::kSofa;
  const float w = std::min(max_w, rng.uniform(1.3f, 1.7f)), d = rng.uniform(0.75f, 0.88f);
  const float leg = rng.uniform(0.14f, 0.22f), sh = leg + rng.uniform(0.24f, 0.3f);
  const float arm = 0.16f, back = sh + rng.uniform(0.35f, 0.45f), bd = 0.16f;
  add_legs(m, w / 2, d / 2, leg, 0.04f, 0.35f);
  m.add({-w / 2, leg, -d / 2}, {w / 2, sh - 0.1f, d / 2}, 0.8f);
  m.add({-w / 2 + arm, sh - 0.1f, -d / 2 + bd}, {w / 2 - arm, sh, d / 2}, 1.0f);
  m.add({-w / 2, sh - 0.1f, -d / 2}, {w / 2, back, -d / 2 + bd}, 0.9f);
  for (float side : {-1.0f, 1.0f})
    m.add_round(side * (w / 2 - arm / 2), 0.0f + bd / 2, arm / 2, d / 2 - bd / 2, sh - 0.1f, sh + 0.16f, 0.85f);
  s.seat = sh;
  s.seat_z0 = -d / 2 + bd;
  s.seat_z1 = d / 2;
  s.inner_w = w - 2 * arm;
  return s;
}

// A potted tree: a trunk and a stack of canopy boxes shrinking upwards.
Model make_tree_plant(Rng& rng) {
  Model m;
  m.category = category::kPlant;
  const float pot = rng.uniform(0.14f, 0.22f), ph = rng.uniform(0.3f, 0.45f);
  const float h = rng.uniform(1.3f, 1.9f), trunk = ph + (h - ph) * rng.uniform(0.35f, 0.5f);
  m.add_c(0, 0, pot, pot, 0, ph, 0.55f);  // square planter
  m.add_round(0, 0, 0.02f, 0.02f, ph, trunk, 0.4f);
  const int layers = rng.range(3, 5);
  const float canopy = std::max(pot * 1.6f, rng.uniform(0.3f, 0.45f));
  for (int i = 0; i < layers; ++i) {
    const float a = static_cast<float>(i) / static_cast<float>(layers);
    const float y0 = trunk + (h - trunk) * a, y1 = trunk + (h - trunk) * (a + 1.0f / static_cast<float>(layers));
    const float r = canopy * (1.0f - 0.6f * a);
    m.add_round(rng.uniform(-0.03f, 0.03f), rng.uniform(-0.03f, 0.03f), r, r, y0, y1, rng.uniform(0.7f, 1.0f));
  }
  return m;
}

// A cactus or succulent group: upright prisms of different heights in a wide bowl.
Model make_cactus(Rng& rng) {
  Model m;
  m.category = category::kPlant;
  const float pot = rng.uniform(0.14f, 0.22f), ph = rng.uniform(0.12f, 0.2f);
  m.add_round(0, 0, pot, pot, 0, ph, 0.6f);
  const int stems = rng.range(2, 5);
  for (int i = 0; i < stems; ++i) {
    const float r = rng.uniform(0.03f, 0.06f), lim = pot - r - 0.01f;
    const float x = rng.uniform(-lim, lim), z = rng.uniform(-lim, lim);
    m.add_round(x, z, r, r, ph, ph + rng.uniform(0.2f, 0.9f), rng.uniform(0.6f, 1.0f));
  }
  return m;
}

// A wall-hung toilet: bowl and seat held off the floor by a wall panel with a flush plate.
Model make_wall_hung_toilet(Rng& rng) {
  Model m;
  m.category = category::kToilet;
  const float w = vary(rng, 0.36f), l = vary(rng, 0.55f), h = rng.uniform(0.4f, 0.45f);
  const float panel = 0.16f;
  m.add({-w / 2 - 0.08f, 0, -l / 2}, {w / 2 + 0.08f, rng.uniform(1.0f, 1.2f), -l / 2 + panel}, 0.95f);
  m.add_c(0, -l / 2 + panel - 0.005f + 0.01f, 0.09f, 0.005f, 0.85f, 0.99f, 0.5f);  // flush plate
  m.parts.push_back({{-w / 2, h - 0.22f, -l / 2 + panel}, {w / 2, h - 0.02f, l / 2}, 1.0f, true});
  m.parts.push_back({{-w / 2, h - 0.02f, -l / 2 + panel}, {w / 2, h, l / 2}, 0.8f, true});
  return m;
}

// A squat close-coupled toilet with a rounded tank standing on a wide pedestal.
Model make_round_toilet(Rng& rng) {
  Model m;
  m.category = category::kToilet;
  const float w = vary(rng, 0.42f), l = vary(rng, 0.7f), h = rng.uniform(0.38f, 0.42f);
  const float tank_d = 0.22f;
  m.add_round(0, 0.06f, w / 2 - 0.02f, l / 2 - 0.12f, 0, h - 0.12f, 0.9f);  // pedestal
  m.parts.push_back({{-w / 2, h - 0.12f, -l / 2 + tank_d}, {w / 2, h, l / 2}, 1.0f, true});
  m.parts.push_back({{-w / 2 - 0.02f, h - 0.05f, -l / 2}, {w / 2 + 0.02f, h + rng.uniform(0.3f, 0.4f), -l / 2 + tank_d}, 0.95f, true});
  return m;
}

// A panel on two splayed feet, and an old deep-backed set.
Model make_panel_tv(Rng& rng, float max_w) {
  Model m;
  m.category = category::kTvMonitor;
  const float w = std::min(max_w, rng.uniform(1.0f, 1.6f)), h = w * 0.57f;
  for (float s : {-1.0f, 1.0f}) m.add_c(s * (w / 2 - 0.12f), 0, 0.02f, 0.1f, 0, 0.08f, 0.3f);
  m.add({-w / 2, 0.06f, -0.03f}, {w / 2, 0.06f + h, 0.0f}, 0.1f);
  m.add({-w / 2 + 0.01f, 0.07f, 0.0f}, {w / 2 - 0.01f, 0.05f + h, 0.005f}, 0.04f);
  return m;
}

Model make_box_tv(Rng& rng, float max_w) {
  Model m;
  m.category = category::kTvMonitor;
  const float w = std::min(max_w, rng.uniform(0.5f, 0.75f)), h = w * 0.8f, d = w * rng.uniform(0.7f, 0.9f);
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.02f}, 0.35f);
  m.add({-w / 2 + 0.06f, 0.06f, d / 2 - 0.02f}, {w / 2 - 0.12f, h - 0.06f, d / 2}, 0.08f);  // screen
  m.add_c(w / 2 - 0.06f, d / 2 - 0.01f, 0.02f, 0.01f, 0.2f, h * 0.6f, 0.5f);                // buttons
  return m;
}

}  // namespace

Bed bed_design(Rng& rng, bool allow_double, const ApartmentConfig& c) {
  if (!c.varied_designs) return make_bed(rng, allow_double);
  switch (rng.range(0, 2)) {
    case 0: return make_bed(rng, allow_double);
    case 1: return make_platform_bed(rng, allow_double);
    default: return make_post_bed(rng, allow_double);
  }
}

Sofa sofa_design(Rng& rng, float max_w, const ApartmentConfig& c) {
  if (!c.varied_designs) return make_sofa(rng, max_w);
  switch (rng.range(0, 2)) {
    case 0: return make_sofa(rng, max_w);
    case 1: return max_w >= 2.0f ? make_sectional(rng, max_w) : make_loveseat(rng, max_w);
    default: return make_loveseat(rng, max_w);
  }
}

Model plant_design(Rng& rng, bool small, const ApartmentConfig& c) {
  if (!c.varied_designs || small) return make_plant(rng, small);
  switch (rng.range(0, 2)) {
    case 0: return make_plant(rng, false);
    case 1: return make_tree_plant(rng);
    default: return make_cactus(rng);
  }
}

Model toilet_design(Rng& rng, const ApartmentConfig& c) {
  if (!c.varied_designs) return make_toilet(rng);
  switch (rng.range(0, 2)) {
    case 0: return make_toilet(rng);
    case 1: return make_wall_hung_toilet(rng);
    default: return make_round_toilet(rng);
  }
}

Model tv_design(Rng& rng, float max_w, const ApartmentConfig& c) {
  if (!c.varied_designs) return make_tv(rng, max_w);
  switch (rng.range(0, 2)) {
    case 0: return make_tv(rng, max_w);
    case 1: return make_panel_tv(rng, max_w);
    default: return make_box_tv(rng, max_w);
  }
}

// ---- Clutter ------------------------------------------------------------------------------

Model make_shoes(Rng& rng) {
  Model m;
  m.category = category::kObjects;
  const float l = rng.uniform(0.24f, 0.3f), w = rng.uniform(0.08f, 0.1f), h = rng.uniform(0.07f, 0.12f);
  for (float s : {-1.0f, 1.0f}) {
    m.add_c(s * (w / 2 + 0.02f), 0, w / 2, l / 2, 0, h * 0.6f, 0.7f);
    m.add_c(s * (w / 2 + 0.02f), -l / 4, w / 2, l / 4, h * 0.6f, h, 0.6f);
  }
  return m;
}

Model make_toy(Rng& rng) {
  Model m;
  m.category = category::kObjects;
  switch (rng.range(0, 2)) {
    case 0: {  // stacked blocks
      float y = 0;
      for (int i = rng.range(2, 4); i > 0; --i) {
        const float s = rng.uniform(0.04f, 0.07f);
        m.add_c(rng.uniform(-0.01f, 0.01f), rng.uniform(-0.01f, 0.01f), s, s, y, y + 2 * s, rng.uniform(0.6f, 1.0f));
        y += 2 * s;
      }
      break;
    }
    case 1: {  // a ball
      const float r = rng.uniform(0.06f, 0.12f);
      m.add_round(0, 0, r, r, 0, 2 * r, 1.0f);
      break;
    }
    default: {  // a toy car
      const float l = rng.uniform(0.15f, 0.25f);
      m.add_c(0, 0, l * 0.25f, l / 2, 0.02f, 0.07f, 0.9f);
      m.add_c(0, -l * 0.05f, l * 0.2f, l * 0.25f, 0.07f, 0.11f, 0.7f);
      for (float s : {-1.0f, 1.0f}) m.add_round(s * l * 0.25f, 0, 0.01f, l * 0.4f, 0, 0.04f, 0.2f);
    }
  }
  return m;
}

Model make_box(Rng& rng, float max_w, float max_h) {
  Model m;
  m.category = category::kObjects;
  const float w = std::min(max_w, rng.uniform(0.15f, 0.5f)), d = std::min(max_w, rng.uniform(0.15f, 0.45f));
  const float h = std::min(max_h, rng.uniform(0.1f, 0.4f));
  m.add_c(0, 0, w / 2, d / 2, 0, h, rng.uniform(0.7f, 1.0f));
  if (rng.chance(0.4f)) m.add_c(0, 0, w / 2 + 0.01f, d / 2 + 0.01f, h, h + 0.02f, 0.8f);  // lid
  return m;
}

Model make_book_stack(Rng& rng, float max_w) {
  Model m;
  m.category = category::kObjects;
  float y = 0;
  for (int i = rng.range(1, 5); i > 0; --i) {
    const float w = std::min(max_w, rng.uniform(0.15f, 0.28f)) / 2, d = rng.uniform(0.1f, 0.2f);
    const float t = rng.uniform(0.015f, 0.05f);
    m.add_c(rng.uniform(-0.01f, 0.01f), rng.uniform(-0.01f, 0.01f), w, d, y, y + t, rng.uniform(0.5f, 1.0f));
    y += t;
  }
  return m;
}

Model make_bottle(Rng& rng, float max_h) {
  Model m;
  m.category = category::kObjects;
  const float r = rng.uniform(0.03f, 0.05f), h = std::min(max_h, rng.uniform(0.18f, 0.32f));
  m.add_round(0, 0, r, r, 0, h * 0.7f, 1.0f);
  m.add_round(0, 0, r * 0.4f, r * 0.4f, h * 0.7f, h, 0.8f);
  return m;
}

Model make_rug(Rng& rng, float max_w, float max_d) {
  Model m;
  m.category = category::kObjects;
  const float w = std::min(max_w, rng.uniform(1.0f, 2.4f)), d = std::min(max_d, rng.uniform(0.7f, 1.8f));
  m.add_c(0, 0, w / 2, d / 2, 0, 0.012f, 1.0f);  // under the agent's slab: it walks over rugs
  return m;
}

// A near-miss of chair: a seat with no back.
Model make_stool(Rng& rng) {
  Model m;
  m.category = category::kStool;
  const float r = rng.uniform(0.15f, 0.2f), h = rng.chance(0.5f) ? rng.uniform(0.42f, 0.48f) : rng.uniform(0.62f, 0.75f);
  if (rng.chance(0.5f)) {
    add_legs(m, r, r, h - 0.04f, 0.03f, 0.5f);
    m.add_round(0, 0, r, r, h - 0.04f, h, 1.0f);
  } else {
    m.add_round(0, 0, r * 0.8f, r * 0.8f, 0, 0.03f, 0.4f);
    m.add_round(0, 0, 0.025f, 0.025f, 0.03f, h - 0.05f, 0.5f);
    m.add_round(0, 0, r, r, h - 0.05f, h, 1.0f);
  }
  return m;
}

Model make_washer(Rng& rng) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.58f, 0.62f), d = rng.uniform(0.55f, 0.62f), h = rng.uniform(0.82f, 0.88f);
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.01f}, 1.0f);
  m.add_round(0, d / 2 - 0.005f, w * 0.32f, 0.005f, h * 0.2f, h * 0.2f + w * 0.64f, 0.35f);  // door
  m.add_c(0, d / 2 - 0.005f, w / 2 - 0.04f, 0.005f, h - 0.12f, h - 0.04f, 0.6f);            // panel
  return m;
}

Model make_basket(Rng& rng) {
  Model m;
  m.category = category::kObjects;
  const float r = rng.uniform(0.18f, 0.26f), h = rng.uniform(0.3f, 0.5f);
  m.add_round(0, 0, r, r * 0.75f, 0, h, 0.8f);
  return m;
}

}  // namespace segnav::sim::procgen
