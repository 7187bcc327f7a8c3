// Hand-built scenes for the navigation tests: a floor quad and wall boxes, with the analytic
// shortest-path lengths that the tests compare against.
#pragma once

#include <Eigen/Core>
#include <cmath>

#include "sims/scene/scene.h"

namespace segnav::sim::nav::test {

inline const Eigen::Vector3f kGrey(0.6f, 0.6f, 0.6f);
inline constexpr float kWallHeight = 2.5f;

inline int add_floor(Scene& s, float x0, float z0, float x1, float z1, float y = 0.f) {
  const int floor = s.add_instance({"floor", category::kFloor, -1, {}});
  // Counter-clockwise seen from above (+Y), so the normal points up.
  s.add_quad(floor, {x0, y, z0}, {x0, y, z1}, {x1, y, z1}, {x1, y, z0}, kGrey);
  return floor;
}

// A wall box over [x0, x1] x [z0, z1], standing on y = 0.
inline void add_wall(Scene& s, int instance, float x0, float z0, float x1, float z1,
                     float top = kWallHeight, float bottom = 0.f) {
  s.add_box(instance, {0.5f * (x0 + x1), 0.5f * (bottom + top), 0.5f * (z0 + z1)},
            {0.5f * (x1 - x0), 0.5f * (top - bottom), 0.5f * (z1 - z0)}, 0.f, kGrey);
}

// An L-shaped corridor about 1 m wide: leg A is x in [0, 4], z in [0, kz]; leg B is x in [kx, 4],
// z in [0, 4]. The inside of the L is one solid block; its inner corner is (kx, kz).
//
// Where the wall faces lie on the 5 cm grid matters: free cells are the centres where the disk
// fits, so the clearance the grid keeps is the radius rounded up to the next cell centre, which
// costs up to one cell of clearance and, around a corner, up to cell x turning angle of length.
// The default corner sits on cell borders (the worst case); (2.99, 1.01) puts the last free
// centres 5 mm beyond the radius (the best case) so that the test sees the search's own error.
inline Scene l_corridor(float kx = 3.f, float kz = 1.f) {
  Scene s;
  s.name = "l_corridor";
  add_floor(s, -0.2f, -0.2f, 4.2f, 4.2f);
  const int wall = s.add_instance({"wall", category::kWall, -1, {}});
  add_wall(s, wall, -0.2f, -0.2f, 4.2f, 0.f);  // south
  add_wall(s, wall, 4.f, 0.f, 4.2f, 4.2f);     // east
  add_wall(s, wall, kx, 4.f, 4.f, 4.2f);       // north end of leg B
  add_wall(s, wall, -0.2f, 0.f, 0.f, kz);      // west end of leg A
  add_wall(s, wall, -0.2f, kz, kx, 4.2f);      // the block inside the L
  return s;
}

// Two 5 x 5 m rooms side by side (x in [0, 5] and [5, 10], z in [0, 5]), split by a wall at
// x in [wall_x0, wall_x1] with one door at z in [door_z0, door_z0 + door_width]. Instance 2 is
// a chair-sized box in the right room at (7.5, 1.0). (See l_corridor on grid alignment: the
// defaults are the worst case, (4.91, 5.09, 1.99) the best.)
inline Scene two_rooms(float door_width = 1.f, float wall_x0 = 4.9f, float wall_x1 = 5.1f,
                       float door_z0 = 2.f) {
  Scene s;
  s.name = "two_rooms";
  add_floor(s, -0.2f, -0.2f, 10.2f, 5.2f);
  const int wall = s.add_instance({"wall", category::kWall, -1, {}});
  const int chair = s.add_instance({"chair_0", category::kChair, -1, {}});
  add_wall(s, wall, -0.2f, -0.2f, 10.2f, 0.f);
  add_wall(s, wall, -0.2f, 5.f, 10.2f, 5.2f);
  add_wall(s, wall, -0.2f, 0.f, 0.f, 5.f);
  add_wall(s, wall, 10.f, 0.f, 10.2f, 5.f);
  add_wall(s, wall, wall_x0, 0.f, wall_x1, door_z0);
  if (door_z0 + door_width < 5.f) add_wall(s, wall, wall_x0, door_z0 + door_width, wall_x1, 5.f);
  add_wall(s, chair, 7.25f, 0.75f, 7.75f, 1.25f, 0.9f);
  return s;
}

// Shortest path for a disk of radius c from a to b around one convex corner k of an obstacle,
// turning counter-clockwise (seen with x right, z up): tangent, arc, tangent.
inline float wrap_ccw(const Eigen::Vector2f& a, const Eigen::Vector2f& k, const Eigen::Vector2f& b,
                      float c) {
  const Eigen::Vector2f u = k - a, v = b - k;
  const float la = u.norm(), lb = v.norm();
  const float in = std::atan2(u.y(), u.x()) - std::asin(c / la);
  const float out = std::atan2(v.y(), v.x()) + std::asin(c / lb);
  return std::sqrt(la * la - c * c) + std::sqrt(lb * lb - c * c) + c * (out - in);
}

// From a (below the door, left room) to b (mirror image on the right) around the door jamb end
// [k1, k2] (two corners at the same z): tangent to k1, arc to heading +x, the jamb end, arc,
// tangent from k2.
inline float wrap_jamb(const Eigen::Vector2f& a, const Eigen::Vector2f& k1,
                       const Eigen::Vector2f& k2, const Eigen::Vector2f& b, float c) {
  auto leg = [c](const Eigen::Vector2f& u) {
    const float l = u.norm();
    return std::sqrt(l * l - c * c) + c * (std::atan2(std::abs(u.y()), std::abs(u.x())) + std::asin(c / l));
  };
  return leg(k1 - a) + (k2 - k1).norm() + leg(k2 - b);
}

}  // namespace segnav::sim::nav::test
