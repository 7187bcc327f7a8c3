// Object models for the generator: furniture and small objects built from boxes and prisms.
#include "sims/scene/procgen_parts.h"

namespace segnav::sim::procgen {

// ---- Object builders ---------------------------------------------------------------------


Bed make_bed(Rng& rng, bool allow_double) {
  Bed b;
  Model& m = b.model;
  m.category = category::kBed;
  const bool dbl = allow_double && rng.chance(0.6f);
  const float w = dbl ? rng.uniform(1.4f, 1.8f) : rng.uniform(0.9f, 1.1f);
  const float l = rng.uniform(1.9f, 2.15f);
  const float fh = rng.uniform(0.25f, 0.38f), mt = rng.uniform(0.16f, 0.25f);
  const float hb = rng.uniform(0.85f, 1.2f);
  const float z0 = -l / 2;
  m.add({-w / 2 - 0.03f, 0, z0}, {w / 2 + 0.03f, hb, z0 + 0.06f}, 0.8f);  // headboard
  add_legs(m, w / 2, l / 2, 0.1f, 0.06f);
  m.add({-w / 2, 0.1f, z0 + 0.06f}, {w / 2, fh, l / 2}, 0.7f);                    // frame
  m.add({-w / 2 + 0.02f, fh, z0 + 0.08f}, {w / 2 - 0.02f, fh + mt, l / 2 - 0.02f}, 1.0f);
  m.add({-w / 2, fh + mt, z0 + 0.55f}, {w / 2, fh + mt + 0.03f, l / 2}, 0.9f);    // blanket
  b.top = fh + mt;
  b.length = l;
  b.width = w;
  b.headboard = hb;
  return b;
}

Model make_pillow(Rng& rng, float max_w) {
  Model m;
  m.category = category::kCushion;
  const float w = std::min(max_w, rng.uniform(0.45f, 0.6f));
  m.add_c(0, 0, w / 2, rng.uniform(0.15f, 0.2f), 0, rng.uniform(0.08f, 0.14f));
  return m;
}

Model make_drawers(float w, float d, float h, int drawers) {
  Model m;
  m.category = category::kChestOfDrawers;
  m.add({-w / 2, 0.05f, -d / 2}, {w / 2, h, d / 2 - 0.015f}, 1.0f);
  m.add({-w / 2 + 0.02f, 0, -d / 2 + 0.02f}, {w / 2 - 0.02f, 0.05f, d / 2 - 0.04f}, 0.5f);
  const float dh = (h - 0.08f) / static_cast<float>(drawers);
  for (int i = 0; i < drawers; ++i) {
    const float y0 = 0.06f + dh * static_cast<float>(i);
    m.add({-w / 2 + 0.02f, y0 + 0.01f, d / 2 - 0.015f}, {w / 2 - 0.02f, y0 + dh - 0.01f, d / 2},
          0.85f);
  }
  return m;
}

Model make_lamp(Rng& rng, bool floor) {
  Model m;
  m.category = category::kLighting;
  const float h = floor ? rng.uniform(1.35f, 1.7f) : rng.uniform(0.3f, 0.5f);
  const float base = floor ? rng.uniform(0.14f, 0.18f) : rng.uniform(0.05f, 0.08f);
  const float shade = floor ? rng.uniform(0.16f, 0.24f) : rng.uniform(0.1f, 0.15f);
  const float sh = floor ? rng.uniform(0.25f, 0.35f) : rng.uniform(0.14f, 0.2f);
  m.add_round(0, 0, base, base, 0, 0.03f, 0.5f);
  m.add_round(0, 0, 0.015f, 0.015f, 0.03f, h - sh, 0.6f);
  m.add_round(0, 0, shade, shade, h - sh, h, 1.0f);
  return m;
}

Model make_wardrobe(Rng& rng, float max_h) {
  Model m;
  m.category = category::kCabinet;
  const float w = rng.uniform(0.8f, 1.6f), d = rng.uniform(0.52f, 0.62f);
  const float h = std::min(max_h, rng.uniform(1.8f, 2.2f));
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.02f}, 1.0f);
  const int doors = w > 1.2f ? 3 : 2;
  const float dw = (w - 0.02f) / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -w / 2 + 0.01f + dw * static_cast<float>(i);
    m.add({x0 + 0.005f, 0.08f, d / 2 - 0.02f}, {x0 + dw - 0.005f, h - 0.02f, d / 2}, 0.85f);
  }
  return m;
}

Model make_picture(Rng& rng) {
  Model m;
  m.category = category::kPicture;
  const float w = rng.uniform(0.35f, 1.0f), h = rng.uniform(0.3f, 0.8f);
  m.add({-w / 2, 0, -0.015f}, {w / 2, h, 0.01f}, 0.5f);                           // frame
  m.add({-w / 2 + 0.04f, 0.04f, 0.01f}, {w / 2 - 0.04f, h - 0.04f, 0.015f}, 1.0f);  // canvas
  return m;
}

Model make_plant(Rng& rng, bool small) {
  Model m;
  m.category = category::kPlant;
  const float pot = small ? rng.uniform(0.06f, 0.1f) : rng.uniform(0.11f, 0.2f);
  const float ph = small ? rng.uniform(0.08f, 0.14f) : rng.uniform(0.22f, 0.45f);
  const float h = small ? rng.uniform(0.2f, 0.35f) : rng.uniform(0.6f, 1.5f);
  m.add_round(0, 0, pot, pot, 0, ph, 0.6f);
  m.add_round(0, 0, pot * 0.85f, pot * 0.85f, ph, ph + 0.02f, 0.3f);  // soil
  m.add_round(0, 0, 0.012f, 0.012f, ph, ph + (h - ph) * 0.7f, 0.5f);   // stem
  const int leaves = small ? rng.range(4, 8) : rng.range(10, 22);
  const float spread = small ? pot * 1.6f : std::max(pot * 1.8f, 0.25f);
  for (int i = 0; i < leaves; ++i) {
    const float y = ph + (h - ph) * rng.uniform(0.2f, 0.9f);
    const float cx = rng.uniform(-spread, spread) * 0.7f, cz = rng.uniform(-spread, spread) * 0.7f;
    const float lx = rng.uniform(0.03f, spread * 0.5f), lz = rng.uniform(0.03f, spread * 0.5f);
    const float ly = rng.uniform(0.01f, 0.05f) * (small ? 0.6f : 1.0f);
    m.add_c(cx, cz, lx, lz, y, std::min(h, y + ly * 2), rng.uniform(0.7f, 1.0f));
  }
  return m;
}

Model make_chair(Rng& rng) {
  Model m;
  m.category = category::kChair;
  const float w = vary(rng, 0.46f), d = vary(rng, 0.46f), sh = rng.uniform(0.42f, 0.48f);
  const float bh = rng.uniform(0.35f, 0.5f);
  add_legs(m, w / 2, d / 2, sh - 0.04f, 0.04f);
  m.add({-w / 2, sh - 0.04f, -d / 2}, {w / 2, sh, d / 2}, 1.0f);
  m.add({-w / 2, sh, -d / 2}, {w / 2, sh + bh, -d / 2 + 0.04f}, 0.9f);
  return m;
}

Model make_armchair(Rng& rng) {
  Model m;
  m.category = category::kChair;
  const float w = vary(rng, 0.8f), d = vary(rng, 0.8f), sh = rng.uniform(0.38f, 0.45f);
  const float arm = 0.12f;
  add_legs(m, w / 2, d / 2, 0.08f, 0.05f, 0.4f);
  m.add({-w / 2, 0.08f, -d / 2}, {w / 2, sh - 0.1f, d / 2}, 0.8f);
  m.add({-w / 2 + arm, sh - 0.1f, -d / 2 + 0.18f}, {w / 2 - arm, sh, d / 2}, 1.0f);
  m.add({-w / 2, sh - 0.1f, -d / 2}, {w / 2, sh + rng.uniform(0.35f, 0.5f), -d / 2 + 0.18f}, 0.9f);
  for (float s : {-1.0f, 1.0f})
    m.add({s > 0 ? w / 2 - arm : -w / 2, sh - 0.1f, -d / 2 + 0.18f},
          {s > 0 ? w / 2 : -w / 2 + arm, sh + 0.18f, d / 2}, 0.85f);
  return m;
}

Model make_office_chair(Rng& rng) {
  Model m;
  m.category = category::kChair;
  const float w = vary(rng, 0.5f), sh = rng.uniform(0.44f, 0.52f);
  m.add_c(0, 0, w / 2, 0.025f, 0, 0.05f, 0.3f);  // star base, as a cross
  m.add_c(0, 0, 0.025f, w / 2, 0, 0.05f, 0.3f);
  m.add_round(0, 0, 0.03f, 0.03f, 0.05f, sh - 0.06f, 0.4f);
  m.add_c(0, 0, w / 2 * 0.9f, w / 2 * 0.9f, sh - 0.06f, sh, 1.0f);
  m.add({-w / 2 * 0.85f, sh, -w / 2 * 0.9f}, {w / 2 * 0.85f, sh + rng.uniform(0.4f, 0.6f),
                                              -w / 2 * 0.9f + 0.06f}, 0.9f);
  return m;
}


Sofa make_sofa(Rng& rng, float max_w) {
  Sofa s;
  Model& m = s.model;
  m.category = category::kSofa;
  const float w = std::min(max_w, rng.uniform(1.5f, 2.4f)), d = rng.uniform(0.82f, 0.98f);
  const float sh = rng.uniform(0.4f, 0.48f), back = rng.uniform(0.75f, 0.95f);
  const float arm = rng.uniform(0.1f, 0.22f), bd = 0.2f;
  add_legs(m, w / 2, d / 2, 0.08f, 0.05f, 0.3f);
  m.add({-w / 2, 0.08f, -d / 2}, {w / 2, sh - 0.12f, d / 2}, 0.8f);  // base
  m.add({-w / 2, sh - 0.12f, -d / 2}, {w / 2, back, -d / 2 + bd}, 0.9f);
  for (float side : {-1.0f, 1.0f})
    m.add({side > 0 ? w / 2 - arm : -w / 2, sh - 0.12f, -d / 2 + bd},
          {side > 0 ? w / 2 : -w / 2 + arm, sh + 0.15f, d / 2}, 0.85f);
  const int seats = w > 1.9f ? 3 : 2;
  const float iw = w - 2 * arm, sw = iw / static_cast<float>(seats);
  for (int i = 0; i < seats; ++i) {
    const float x0 = -w / 2 + arm + sw * static_cast<float>(i);
    m.add({x0 + 0.005f, sh - 0.12f, -d / 2 + bd}, {x0 + sw - 0.005f, sh, d / 2}, 1.0f);
  }
  s.seat = sh;
  s.seat_z0 = -d / 2 + bd;
  s.seat_z1 = d / 2;
  s.inner_w = iw;
  return s;
}

Model make_table(float w, float d, float h, bool shelf) {
  Model m;
  m.category = category::kTable;
  m.add({-w / 2, h - 0.04f, -d / 2}, {w / 2, h, d / 2}, 1.0f);
  add_legs(m, w / 2 - 0.03f, d / 2 - 0.03f, h - 0.04f, 0.05f);
  if (shelf) m.add({-w / 2 + 0.05f, 0.12f, -d / 2 + 0.05f}, {w / 2 - 0.05f, 0.15f, d / 2 - 0.05f}, 0.8f);
  return m;
}

Model make_low_cabinet(Rng& rng, float w, float d, float h) {
  Model m;
  m.category = category::kCabinet;
  m.add({-w / 2, 0.06f, -d / 2}, {w / 2, h, d / 2 - 0.015f}, 1.0f);
  m.add({-w / 2 + 0.03f, 0, -d / 2 + 0.03f}, {w / 2 - 0.03f, 0.06f, d / 2 - 0.05f}, 0.4f);
  const int doors = std::max(1, static_cast<int>(w / 0.45f));
  const float dw = w / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -w / 2 + dw * static_cast<float>(i);
    m.add({x0 + 0.01f, 0.08f, d / 2 - 0.015f}, {x0 + dw - 0.01f, h - 0.02f, d / 2},
          rng.uniform(0.75f, 0.9f));
  }
  return m;
}

Model make_tv(Rng& rng, float max_w) {
  Model m;
  m.category = category::kTvMonitor;
  const float w = std::min(max_w, rng.uniform(0.8f, 1.4f)), h = w * 0.58f;
  m.add_c(0, 0, std::min(0.2f, w / 4), 0.1f, 0, 0.02f, 0.3f);  // foot
  m.add_c(0, -0.02f, 0.03f, 0.02f, 0.02f, 0.1f, 0.3f);          // neck
  m.add({-w / 2, 0.1f, -0.05f}, {w / 2, 0.1f + h, 0.0f}, 0.15f);  // panel
  m.add({-w / 2 + 0.02f, 0.12f, 0.0f}, {w / 2 - 0.02f, 0.08f + h, 0.01f}, 0.05f);  // screen
  return m;
}

Model make_monitor(Rng& rng) {
  Model m;
  m.category = category::kTvMonitor;
  const float w = rng.uniform(0.45f, 0.7f), h = w * 0.6f;
  m.add_c(0, 0, 0.1f, 0.08f, 0, 0.015f, 0.3f);
  m.add_c(0, -0.04f, 0.025f, 0.015f, 0.015f, 0.12f, 0.3f);
  m.add({-w / 2, 0.1f, -0.02f}, {w / 2, 0.1f + h, 0.01f}, 0.1f);
  return m;
}


Shelf make_shelving(Rng& rng, float max_h, bool narrow) {
  Shelf s;
  Model& m = s.model;
  m.category = category::kShelving;
  const float w = narrow ? rng.uniform(0.6f, 0.9f) : rng.uniform(0.7f, 1.3f);
  const float d = narrow ? rng.uniform(0.25f, 0.32f) : rng.uniform(0.28f, 0.4f);
  const float h = std::min(max_h, narrow ? rng.uniform(0.8f, 1.2f) : rng.uniform(1.2f, 2.0f));
  const float t = 0.02f;
  m.add({-w / 2, 0, -d / 2}, {-w / 2 + t, h, d / 2}, 0.9f);
  m.add({w / 2 - t, 0, -d / 2}, {w / 2, h, d / 2}, 0.9f);
  m.add({-w / 2 + t, 0, -d / 2}, {w / 2 - t, h, -d / 2 + 0.01f}, 0.7f);  // back
  const int n = std::max(2, static_cast<int>(h / rng.uniform(0.3f, 0.42f)));
  const float gap = (h - t) / static_cast<float>(n);
  for (int i = 0; i <= n; ++i) {
    const float y = gap * static_cast<float>(i);
    m.add({-w / 2 + t, y, -d / 2 + 0.01f}, {w / 2 - t, y + t, d / 2}, 1.0f);
    if (i < n) s.boards.push_back(y + t);
  }
  s.spacing = gap - t;
  s.inner_w = w - 2 * t;
  s.depth = d - 0.01f;
  return s;
}

// Rows of books on the boards of a shelving unit, in the shelving's frame.
Model make_books(Rng& rng, const Shelf& shelf) {
  Model m;
  m.category = category::kObjects;
  const float z0 = -shelf.depth / 2 + 0.015f;
  for (float y : shelf.boards) {
    if (!rng.chance(0.75f)) continue;
    float x = -shelf.inner_w / 2 + rng.uniform(0.0f, 0.15f);
    const float end = shelf.inner_w / 2 - rng.uniform(0.0f, 0.3f);
    while (true) {
      const float bw = rng.uniform(0.02f, 0.05f);
      if (x + bw > end) break;
      const float bh = std::min(shelf.spacing - 0.03f, rng.uniform(0.15f, 0.3f));
      const float bd = std::min(shelf.depth - 0.03f, rng.uniform(0.14f, 0.22f));
      if (bh > 0.05f) m.add({x, y, z0}, {x + bw, y + bh, z0 + bd}, rng.uniform(0.35f, 1.0f));
      x += bw + (rng.chance(0.1f) ? rng.uniform(0.03f, 0.12f) : 0.002f);
    }
  }
  return m;
}

Model make_toilet(Rng& rng) {
  Model m;
  m.category = category::kToilet;
  const float w = vary(rng, 0.38f), l = vary(rng, 0.68f), h = rng.uniform(0.38f, 0.44f);
  const float tank_d = 0.18f, tank_h = rng.uniform(0.7f, 0.85f);
  m.add({-w / 2 + 0.06f, 0, -l / 2 + tank_d}, {w / 2 - 0.06f, h - 0.12f, l / 2 - 0.1f}, 0.9f);
  m.parts.push_back({{-w / 2, h - 0.12f, -l / 2 + tank_d}, {w / 2, h - 0.02f, l / 2}, 1.0f, true});  // bowl
  m.parts.push_back({{-w / 2, h - 0.02f, -l / 2 + tank_d}, {w / 2, h, l / 2}, 0.8f, true});          // seat
  m.add({-w / 2 - 0.02f, h - 0.1f, -l / 2}, {w / 2 + 0.02f, tank_h, -l / 2 + tank_d}, 0.95f);
  return m;
}

Model make_basin(Rng& rng, float max_w, float max_d) {
  Model m;
  m.category = category::kSink;
  const float w = std::min(max_w, rng.uniform(0.4f, 0.6f)), d = std::min(max_d, rng.uniform(0.35f, 0.45f));
  m.add({-w / 2, 0, -d / 2 + 0.06f}, {w / 2, 0.12f, d / 2}, 1.0f);
  m.add_round(0, -d / 2 + 0.03f, 0.02f, 0.02f, 0, 0.22f, 0.4f);  // faucet
  m.add({-0.015f, 0.19f, -d / 2 + 0.03f}, {0.015f, 0.22f, -d / 2 + 0.15f}, 0.4f);
  return m;
}

Model make_pedestal_sink(Rng& rng) {
  Model m;
  m.category = category::kSink;
  const float w = rng.uniform(0.45f, 0.6f), d = rng.uniform(0.38f, 0.48f), h = rng.uniform(0.8f, 0.88f);
  m.add_round(0, -d / 2 + 0.12f, 0.08f, 0.08f, 0, h - 0.15f, 0.8f);
  m.add({-w / 2, h - 0.15f, -d / 2}, {w / 2, h, d / 2}, 1.0f);
  m.add_round(0, -d / 2 + 0.04f, 0.02f, 0.02f, h, h + 0.15f, 0.4f);
  return m;
}

Model make_mirror(Rng& rng, float w) {
  Model m;
  m.category = category::kMirror;
  const float h = rng.uniform(0.5f, 0.9f);
  m.add({-w / 2, 0, -0.01f}, {w / 2, h, 0.02f}, 1.0f);
  return m;
}

Model make_bathtub(Rng& rng) {
  Model m;
  m.category = category::kBathtub;
  const float l = rng.uniform(1.5f, 1.75f), w = rng.uniform(0.7f, 0.8f), h = rng.uniform(0.5f, 0.6f);
  const float t = 0.06f;
  // Long side against the wall: local x is the length.
  m.add({-l / 2, 0, -w / 2}, {l / 2, 0.1f, w / 2}, 0.9f);
  m.add({-l / 2, 0.1f, -w / 2}, {l / 2, h, -w / 2 + t}, 1.0f);
  m.add({-l / 2, 0.1f, w / 2 - t}, {l / 2, h, w / 2}, 1.0f);
  m.add({-l / 2, 0.1f, -w / 2 + t}, {-l / 2 + t, h, w / 2 - t}, 1.0f);
  m.add({l / 2 - t, 0.1f, -w / 2 + t}, {l / 2, h, w / 2 - t}, 1.0f);
  m.add_round(-l / 2 + 0.15f, -w / 2 + 0.03f, 0.02f, 0.02f, h, h + 0.15f, 0.4f);
  return m;
}

Model make_shower(Rng& rng, float max_h) {
  Model m;
  m.category = category::kShower;
  const float s = rng.uniform(0.8f, 0.95f), h = std::min(max_h, rng.uniform(1.9f, 2.1f));
  m.add({-s / 2, 0, -s / 2}, {s / 2, 0.08f, s / 2}, 1.0f);                      // tray
  m.add({-s / 2, 0.08f, s / 2 - 0.01f}, {s / 2, h, s / 2}, 0.95f);             // glass front
  m.add({s / 2 - 0.01f, 0.08f, -s / 2}, {s / 2, h, s / 2 - 0.01f}, 0.95f);     // glass side
  m.add_round(0, -s / 2 + 0.02f, 0.015f, 0.015f, 1.0f, h - 0.05f, 0.4f);        // riser
  m.add({-0.1f, h - 0.1f, -s / 2 + 0.03f}, {0.1f, h - 0.07f, -s / 2 + 0.25f}, 0.5f);  // head
  return m;
}

Model make_towel(Rng& rng) {
  Model m;
  m.category = category::kTowel;
  const float w = rng.uniform(0.35f, 0.65f), h = rng.uniform(0.45f, 0.7f);
  m.add({-w / 2 - 0.05f, h - 0.03f, -0.01f}, {w / 2 + 0.05f, h, 0.04f}, 0.4f);  // rail
  m.add({-w / 2, 0, 0.0f}, {w / 2, h - 0.01f, 0.035f}, 1.0f);
  return m;
}


Counter make_counter(Rng& rng, float length) {
  Counter c;
  Model& m = c.model;
  m.category = category::kCounter;
  const float d = rng.uniform(0.58f, 0.65f), h = rng.uniform(0.88f, 0.94f);
  m.add({-length / 2 + 0.01f, 0, -d / 2}, {length / 2 - 0.01f, 0.1f, d / 2 - 0.06f}, 0.4f);
  m.add({-length / 2 + 0.01f, 0.1f, -d / 2}, {length / 2 - 0.01f, h - 0.04f, d / 2 - 0.02f}, 0.9f);
  m.add({-length / 2, h - 0.04f, -d / 2}, {length / 2, h, d / 2}, 1.0f);  // worktop
  const int doors = std::max(1, static_cast<int>(length / 0.6f));
  const float dw = (length - 0.02f) / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -length / 2 + 0.01f + dw * static_cast<float>(i);
    m.add({x0 + 0.005f, 0.12f, d / 2 - 0.02f}, {x0 + dw - 0.005f, h - 0.06f, d / 2 - 0.002f}, 0.8f);
  }
  c.height = h;
  c.length = length;
  c.depth = d;
  return c;
}

Model make_cooktop(Rng& rng) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.55f, 0.65f), d = 0.45f;
  m.add_c(0, 0, w / 2, d / 2, 0, 0.02f, 0.2f);
  for (float sx : {-1.0f, 1.0f})
    for (float sz : {-1.0f, 1.0f}) m.add_round(sx * w / 4, sz * d / 4, 0.08f, 0.08f, 0.02f, 0.03f, 0.05f);
  return m;
}

Model make_fridge(Rng& rng, float max_h) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.58f, 0.8f), d = rng.uniform(0.62f, 0.72f);
  const float h = std::min(max_h, rng.uniform(1.6f, 2.0f));
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.04f}, 1.0f);
  const float split = h * rng.uniform(0.55f, 0.7f);
  m.add({-w / 2 + 0.01f, 0.02f, d / 2 - 0.04f}, {w / 2 - 0.01f, split - 0.01f, d / 2 - 0.01f}, 0.95f);
  m.add({-w / 2 + 0.01f, split + 0.01f, d / 2 - 0.04f}, {w / 2 - 0.01f, h - 0.02f, d / 2 - 0.01f}, 0.95f);
  m.add({w / 2 - 0.08f, split - 0.4f, d / 2 - 0.01f}, {w / 2 - 0.05f, split + 0.3f, d / 2}, 0.3f);
  return m;
}

Model make_microwave(Rng& rng) {
  Model m;
  m.category = category::kAppliances;
  const float w = rng.uniform(0.45f, 0.55f), d = rng.uniform(0.32f, 0.4f), h = rng.uniform(0.26f, 0.32f);
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.01f}, 0.9f);
  m.add({-w / 2 + 0.03f, 0.03f, d / 2 - 0.01f}, {w / 2 - 0.15f, h - 0.03f, d / 2}, 0.1f);
  return m;
}

Model make_upper_cabinet(Rng& rng, float w, float h) {
  Model m;
  m.category = category::kCabinet;
  const float d = rng.uniform(0.3f, 0.36f);
  m.add({-w / 2, 0, -d / 2}, {w / 2, h, d / 2 - 0.015f}, 1.0f);
  const int doors = std::max(1, static_cast<int>(w / 0.5f));
  const float dw = w / static_cast<float>(doors);
  for (int i = 0; i < doors; ++i) {
    const float x0 = -w / 2 + dw * static_cast<float>(i);
    m.add({x0 + 0.005f, 0.01f, d / 2 - 0.015f}, {x0 + dw - 0.005f, h - 0.01f, d / 2}, 0.85f);
  }
  return m;
}

Model make_bowl(Rng& rng) {
  Model m;
  m.category = category::kObjects;
  const float r = rng.uniform(0.08f, 0.14f);
  m.add_round(0, 0, r * 0.6f, r * 0.6f, 0, 0.02f, 0.7f);
  m.add_round(0, 0, r, r, 0.02f, rng.uniform(0.06f, 0.1f), 1.0f);
  return m;
}

// A few jars, bottles or vases standing together in a w x d patch (one instance: a cluster).
Model make_clutter(Rng& rng, float w, float d, float max_h) {
  Model m;
  m.category = category::kObjects;
  const int n = rng.range(2, 4);
  const float slot = w / static_cast<float>(n);
  for (int i = 0; i < n; ++i) {
    const float r = std::min({slot / 2 - 0.005f, d / 2, rng.uniform(0.03f, 0.07f)});
    const float x = -w / 2 + slot * (static_cast<float>(i) + 0.5f);
    const float h = std::min(max_h, rng.uniform(0.08f, 0.3f));
    m.add_round(x, 0, r, r, 0, h, rng.uniform(0.5f, 1.0f));
    if (rng.chance(0.5f)) m.add_round(x, 0, r * 0.4f, r * 0.4f, h, std::min(max_h, h + 0.05f), 0.4f);
  }
  return m;
}

Model make_bench(Rng& rng) {
  Model m;
  m.category = category::kSeating;
  const float w = rng.uniform(0.8f, 1.3f), d = rng.uniform(0.32f, 0.42f), h = rng.uniform(0.42f, 0.48f);
  m.add({-w / 2, h - 0.05f, -d / 2}, {w / 2, h, d / 2}, 1.0f);
  m.add({-w / 2, 0, -d / 2}, {-w / 2 + 0.05f, h - 0.05f, d / 2}, 0.7f);
  m.add({w / 2 - 0.05f, 0, -d / 2}, {w / 2, h - 0.05f, d / 2}, 0.7f);
  m.add({-w / 2 + 0.05f, 0.1f, -d / 2 + 0.03f}, {w / 2 - 0.05f, 0.13f, d / 2 - 0.03f}, 0.8f);
  return m;
}

Model make_window(Rng& rng, float w, float h) {
  Model m;
  m.category = category::kWindow;
  const float f = rng.uniform(0.04f, 0.07f), d = 0.05f;
  m.add({-w / 2, 0, 0}, {-w / 2 + f, h, d}, 0.9f);
  m.add({w / 2 - f, 0, 0}, {w / 2, h, d}, 0.9f);
  m.add({-w / 2 + f, h - f, 0}, {w / 2 - f, h, d}, 0.9f);
  m.add({-w / 2 + f, 0, 0}, {w / 2 - f, f, d}, 0.9f);
  if (w > 1.0f) m.add({-f / 2, f, 0}, {f / 2, h - f, d}, 0.9f);  // mullion
  m.add({-w / 2 + f, f, 0.02f}, {w / 2 - f, h - f, 0.03f}, 0.3f);   // glass
  m.add({-w / 2 - 0.03f, -0.03f, 0}, {w / 2 + 0.03f, 0, rng.uniform(0.08f, 0.14f)}, 0.8f);  // sill
  return m;
}

Model make_curtain(Rng& rng, float h) {
  Model m;
  m.category = category::kCurtain;
  const float w = rng.uniform(0.2f, 0.4f);
  const int folds = rng.range(2, 4);
  const float fw = w / static_cast<float>(folds);
  for (int i = 0; i < folds; ++i) {
    const float x0 = -w / 2 + fw * static_cast<float>(i);
    const float z = i % 2 == 0 ? 0.06f : 0.08f;
    m.add({x0, 0, 0.03f}, {x0 + fw, h, z}, rng.uniform(0.8f, 1.0f));
  }
  return m;
}

Model make_ceiling_lamp(Rng& rng) {
  Model m;
  m.category = category::kLighting;
  const float r = rng.uniform(0.12f, 0.3f), h = rng.uniform(0.12f, 0.3f);
  m.add_round(0, 0, r, r, 0, h * 0.7f, 1.0f);
  m.add_round(0, 0, r * 0.6f, r * 0.6f, h * 0.7f, h, 0.8f);
  m.add_round(0, 0, 0.01f, 0.01f, h, h + 0.02f, 0.3f);
  return m;
}

}  // namespace segnav::sim::procgen
