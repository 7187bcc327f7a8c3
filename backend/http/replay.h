// Replaying a stored episode: the frames of one step of a job's trajectory (store::Store::trajectory),
// rendered again on the server from the stored camera pose with the job's own task camera and
// scenes. The last scenes used stay loaded, so scrubbing through an episode renders only. It runs
// on the server's thread: a scene's first frame loads it, and its first map builds its navigation
// grid (a few hundred milliseconds once).
#pragma once

#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "backend/store/store.h"
#include "sims/nav/nav_grid.h"
#include "sims/nav/top_down_map.h"
#include "sims/render/renderer.h"

namespace segnav::backend::http {

class ReplayRenderer {
 public:
  explicit ReplayRenderer(std::string data_dir) : data_dir_(std::move(data_dir)) {}

  // JPEG of `sensor` at `step` of `trajectory`, a trajectory of `job`: rgb, goal_mask or depth as
  // the agent saw them, or map: the scene's top-down map with the path up to the step and the
  // agent's pose (PNG for the map).
  // Throws segnav::Error saying what is wrong (a step out of range, an unknown sensor).
  std::vector<unsigned char> render(const store::Job& job, const nlohmann::json& trajectory, int step,
                                    const std::string& sensor);

 private:
  struct Loaded {
    std::string key;
    std::unique_ptr<sim::Scene> scene;
    std::unique_ptr<sim::render::Renderer> renderer;
    std::unique_ptr<sim::nav::NavGrid> grid;  // built on the first map asked for
    std::unique_ptr<sim::nav::TopDownMap> map;
  };
  Loaded& scene_for(const store::Job& job, const std::string& scene_id);

  std::string data_dir_;
  std::list<Loaded> cache_;  // most recent first
};

}  // namespace segnav::backend::http
