// Checks of generated scenes made from their triangles alone (not from generator internals), so
// that they would catch a generator that says one thing and builds another: instance boxes,
// overlapping floor-standing furniture, and the share of each room's free floor a 0.18 m agent
// reaches. Shared by the apartment and house tests.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <utility>
#include <vector>

#include "sims/scene/scene.h"

namespace segnav::sim::testing_checks {

constexpr float kAgentRadius = 0.18f;
constexpr float kSlabLow = 0.05f, kSlabHigh = 1.5f;
constexpr float kCell = 0.05f;

struct Box2 {
  Eigen::Vector3f min, max;
};

inline bool is_structure(CategoryId c) {
  return c == category::kWall || c == category::kFloor || c == category::kCeiling ||
         c == category::kDoor;
}

inline std::vector<Box2> instance_boxes(const Scene& s) {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<Box2> boxes(s.instances.size(), {Eigen::Vector3f::Constant(inf), Eigen::Vector3f::Constant(-inf)});
  for (std::size_t t = 0; t < s.triangles.size(); ++t)
    for (auto v : s.triangles[t]) {
      auto& b = boxes[s.triangle_instance[t]];
      b.min = b.min.cwiseMin(s.positions[v]);
      b.max = b.max.cwiseMax(s.positions[v]);
    }
  return boxes;
}

inline bool floor_standing(const Scene& s, const std::vector<Box2>& boxes, std::size_t i) {
  return !is_structure(s.instances[i].category) && boxes[i].min.y() < 0.01f;
}

inline std::vector<std::pair<int, int>> overlapping_pairs(const Scene& s) {
  const auto boxes = instance_boxes(s);
  std::vector<std::pair<int, int>> out;
  constexpr float kTol = 1e-3f;
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    if (!floor_standing(s, boxes, i)) continue;
    for (std::size_t j = i + 1; j < boxes.size(); ++j) {
      if (!floor_standing(s, boxes, j)) continue;
      const bool apart = boxes[i].max.x() <= boxes[j].min.x() + kTol ||
                         boxes[j].max.x() <= boxes[i].min.x() + kTol ||
                         boxes[i].max.z() <= boxes[j].min.z() + kTol ||
                         boxes[j].max.z() <= boxes[i].min.z() + kTol;
      if (!apart) out.emplace_back(static_cast<int>(i), static_cast<int>(j));
    }
  }
  return out;
}

// Free floor for the agent on a 5 cm grid: inside a room, at least the agent radius (square
// metric) from every triangle in the agent's height slab, labelled by connected region.
struct FreeFloor {
  float x0 = 0, z0 = 0;
  int nx = 0, nz = 0;
  std::vector<std::uint8_t> blocked;
  std::vector<int> room_of, label;
  int main = -1;  // the largest connected free region
  Eigen::Vector2f centre(int i, int k) const {
    return Eigen::Vector2f(x0 + (static_cast<float>(i) + 0.5f) * kCell, z0 + (static_cast<float>(k) + 0.5f) * kCell);
  }
};

inline FreeFloor free_floor(const Scene& s) {
  FreeFloor f;
  const Bounds b = s.bounds();
  f.x0 = b.min.x() - 0.2f, f.z0 = b.min.z() - 0.2f;
  f.nx = static_cast<int>((b.max.x() - f.x0 + 0.2f) / kCell) + 1;
  f.nz = static_cast<int>((b.max.z() - f.z0 + 0.2f) / kCell) + 1;
  const int nx = f.nx, nz = f.nz;
  f.blocked.assign(static_cast<std::size_t>(nx) * nz, 1);
  f.room_of.assign(f.blocked.size(), -1);
  for (int k = 0; k < nz; ++k)
    for (int i = 0; i < nx; ++i) {
      const auto c = f.centre(i, k);
      for (std::size_t r = 0; r < s.rooms.size(); ++r)
        if (c.x() > s.rooms[r].min_xz.x() && c.x() < s.rooms[r].max_xz.x() &&
            c.y() > s.rooms[r].min_xz.y() && c.y() < s.rooms[r].max_xz.y()) {
          f.room_of[static_cast<std::size_t>(k) * nx + i] = static_cast<int>(r);
          f.blocked[static_cast<std::size_t>(k) * nx + i] = 0;
        }
    }
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    const auto cat = s.instances[s.triangle_instance[t]].category;
    if (cat == category::kFloor || cat == category::kCeiling) continue;
    Eigen::Vector3f lo = s.positions[s.triangles[t][0]], hi = lo;
    for (auto v : s.triangles[t]) { lo = lo.cwiseMin(s.positions[v]); hi = hi.cwiseMax(s.positions[v]); }
    if (!(lo.y() < kSlabHigh && hi.y() > kSlabLow)) continue;
    const int i0 = std::max(0, static_cast<int>((lo.x() - kAgentRadius - f.x0) / kCell) - 1);
    const int i1 = std::min(nx - 1, static_cast<int>((hi.x() + kAgentRadius - f.x0) / kCell) + 1);
    const int k0 = std::max(0, static_cast<int>((lo.z() - kAgentRadius - f.z0) / kCell) - 1);
    const int k1 = std::min(nz - 1, static_cast<int>((hi.z() + kAgentRadius - f.z0) / kCell) + 1);
    for (int k = k0; k <= k1; ++k)
      for (int i = i0; i <= i1; ++i) {
        const auto c = f.centre(i, k);
        if (c.x() > lo.x() - kAgentRadius && c.x() < hi.x() + kAgentRadius &&
            c.y() > lo.z() - kAgentRadius && c.y() < hi.z() + kAgentRadius)
          f.blocked[static_cast<std::size_t>(k) * nx + i] = 1;
      }
  }
  f.label.assign(f.blocked.size(), -1);
  std::vector<int> sizes, stack;
  for (std::size_t c = 0; c < f.blocked.size(); ++c) {
    if (f.blocked[c] || f.label[c] >= 0) continue;
    const int id = static_cast<int>(sizes.size());
    sizes.push_back(0);
    f.label[c] = id;
    stack.assign(1, static_cast<int>(c));
    while (!stack.empty()) {
      const int cell = stack.back();
      stack.pop_back();
      ++sizes[id];
      const int i = cell % nx, k = cell / nx;
      const int nb[4][2] = {{i - 1, k}, {i + 1, k}, {i, k - 1}, {i, k + 1}};
      for (const auto& n : nb) {
        if (n[0] < 0 || n[0] >= nx || n[1] < 0 || n[1] >= nz) continue;
        const int nc = n[1] * nx + n[0];
        if (!f.blocked[nc] && f.label[nc] < 0) { f.label[nc] = id; stack.push_back(nc); }
      }
    }
  }
  if (!sizes.empty()) f.main = static_cast<int>(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  return f;
}

// Per room, the share of its free cells that lie in the largest connected free region of the
// whole scene.
inline std::vector<float> reachable_share(const Scene& s) {
  const FreeFloor f = free_floor(s);
  std::vector<float> share(s.rooms.size(), 0.0f);
  if (f.main < 0) return share;
  std::vector<int> free_in(s.rooms.size(), 0), main_in(s.rooms.size(), 0);
  for (std::size_t c = 0; c < f.blocked.size(); ++c) {
    if (f.blocked[c] || f.room_of[c] < 0) continue;
    ++free_in[f.room_of[c]];
    if (f.label[c] == f.main) ++main_in[f.room_of[c]];
  }
  for (std::size_t r = 0; r < s.rooms.size(); ++r)
    share[r] = free_in[r] ? static_cast<float>(main_in[r]) / static_cast<float>(free_in[r]) : 0.0f;
  return share;
}

inline bool room_has(const Scene& s, int room, CategoryId c) {
  for (const auto& inst : s.instances)
    if (inst.room == room && inst.category == c) return true;
  return false;
}

}  // namespace segnav::sim::testing_checks
