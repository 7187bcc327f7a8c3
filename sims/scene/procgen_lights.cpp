// The generator's lights: a point light under every ceiling lamp and daylight at every window
// (Scene::Light), then their intensities, with some rooms dimmer than others.
#include "sims/scene/procgen_furnisher.h"

namespace segnav::sim::procgen {

// How far below a lamp's shade its light hangs, and how far into the room a window's daylight
// starts: far enough that shadow rays towards them never end on the lamp or the glass itself.
constexpr float kBelowLamp = 0.04f;
constexpr float kInsideWindow = 0.3f;

void add_lamp_light(Furnisher& f, int lamp) {
  const Aabb& b = f.placed(lamp).box;
  Light light;
  light.kind = Light::Kind::kPoint;
  light.position = {(b.min.x() + b.max.x()) / 2, b.min.y() - kBelowLamp, (b.min.z() + b.max.z()) / 2};
  light.room = f.room();
  f.scene().lights.push_back(light);
}

void add_window_light(Furnisher& f, int window, int side) {
  const Aabb& b = f.placed(window).box;
  const Vector2f into = front_dir(side);
  Light light;
  light.kind = Light::Kind::kWindow;
  light.direction = {into.x(), 0, into.y()};
  light.position = (b.min + b.max) * 0.5f + light.direction * kInsideWindow;
  light.room = f.room();
  f.scene().lights.push_back(light);
}

void light_rooms(Scene& scene, const ApartmentConfig& c, std::uint64_t seed) {
  Rng rng(seed ^ 0x11647a9e5ULL);
  std::vector<float> dim(scene.rooms.size(), 1.0f);
  for (auto& d : dim)
    if (rng.chance(c.dim_room_fraction)) d = rng.uniform(0.2f, 0.5f);
  // Daylight is a little warm, lamps a little warmer still; each lamp varies by ±10 %.
  const Vector3f lamp_tint(1.0f, 0.93f, 0.82f), day_tint(1.0f, 0.98f, 0.94f);
  for (auto& light : scene.lights) {
    const float room_dim = light.room >= 0 ? dim[static_cast<std::size_t>(light.room)] : 1.0f;
    if (light.kind == Light::Kind::kPoint)
      light.intensity = lamp_tint * (c.light_intensity * room_dim * rng.uniform(0.9f, 1.1f));
    else
      light.intensity = day_tint * (c.daylight_intensity * rng.uniform(0.6f, 1.2f));
  }
  scene.ambient = c.ambient;
}

}  // namespace segnav::sim::procgen
