// Scan-scale scenes from small ones: every triangle split into four at its edge midpoints, `times`
// times over (4^times as many triangles). The surfaces stay where they were, and so do their
// categories, instances, colours, texture coordinates and lights; only the triangle count grows,
// to what real scans have (HM3D and HSSD scenes: hundreds of thousands to millions). A generated
// house (about 25,000 triangles) subdivided 3 times has 1.6 million.
#pragma once

#include "sims/scene/scene.h"

namespace segnav::sim {

// Midpoints are shared by the triangles on both sides of an edge. Throws segnav::Error when the
// result would pass 2^31 vertices or triangles.
Scene subdivided(const Scene& scene, int times);

}  // namespace segnav::sim
