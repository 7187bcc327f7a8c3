// The pictures of the Scenes page: where its views of a scene stand and look, and the top-down
// map with the rooms outlined and named. Plain functions of the scene and its grid.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "sims/nav/nav_grid.h"
#include "sims/nav/top_down_map.h"
#include "sims/render/camera.h"
#include "sims/render/renderer.h"
#include "sims/scene/scene.h"

namespace segnav::backend::http {

// One pose per room (one for the whole scene when it has no rooms): over the most open free cell
// of `grid` in the room's footprint, near its centre (the centre itself without a grid, or when
// the footprint has no free cell), at camera height, looking at the room's corner farthest from
// there.
std::vector<sim::render::CameraPose> room_views(const sim::Scene& scene, const sim::nav::NavGrid* grid);
// Turns `pose` to the most open of eight directions (every 45° from its own yaw, which wins a
// tie): the one whose median depth, rendered small, is the largest, so that a view looks across
// its room rather than into the furniture beside it. The median, not the mean, so that a doorway
// in view (a few far pixels) does not turn the view out of its room; nothing in range counts as
// near, so a view does not look out of the scene through a window.
void face_most_open(sim::render::Renderer& renderer, sim::render::CameraPose& pose);

// How many poses room_views gives.
int view_count(const sim::Scene& scene);

// The camera the views are rendered with, width x height.
sim::render::CameraSpec view_camera(int width, int height);

// The map's background with every room's footprint outlined (a colour per room kind) and its
// name written inside. BGR.
cv::Mat room_map(const sim::Scene& scene, const sim::nav::TopDownMap& map);

// Pixels per metre for a map of `grid` whose longer side is about `long_side_px`.
float map_scale(const sim::nav::NavGrid& grid, int long_side_px);

}  // namespace segnav::backend::http
