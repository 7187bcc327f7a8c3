// An Embree scene built from a segnav Scene: the one place that owns the Embree device and BVH.
// The renderer traces camera rays through it in packets; navigation and task code ask single-ray
// questions (what is below this point, is this segment free, is this object visible).
//
// Life cycle as in Embree's tutorials: create device, create geometry, fill, commit, release.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>

#include "sims/scene/scene.h"

namespace segnav::sim::render {

struct RayHit {
  float t = 0;                // distance along the (not necessarily unit) direction
  std::int32_t triangle = -1; // -1 when nothing was hit
  std::int32_t instance = -1;
  Eigen::Vector3f normal{0, 0, 0};  // unit geometric normal, facing against the ray
  bool hit() const { return triangle >= 0; }
};

class RayCaster {
 public:
  // Builds the BVH over all triangles of `scene`; the scene must outlive the caster.
  explicit RayCaster(const Scene& scene);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;

  const Scene& scene() const { return scene_; }

  // Closest hit along origin + t*direction for t in [t_near, t_far].
  RayHit intersect(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                   float t_near = 0.f, float t_far = 1e30f) const;
  // True when anything lies on origin + t*direction, t in [t_near, t_far].
  bool occluded(const Eigen::Vector3f& origin, const Eigen::Vector3f& direction,
                float t_near = 0.f, float t_far = 1e30f) const;

  // The Embree handles, for the renderer's packet tracing (opaque here to keep Embree's
  // headers out of every includer).
  void* embree_scene() const;

 private:
  struct Impl;
  const Scene& scene_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace segnav::sim::render
