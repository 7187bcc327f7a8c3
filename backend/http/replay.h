// Replaying a stored episode: the frames of one step of a job's trajectory (store::Store::trajectory),
// rendered again on the server from the stored camera pose with the job's own task camera and
// scenes. The last scenes used stay loaded, so scrubbing through an episode renders only.
#pragma once

#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "backend/store/store.h"
#include "sims/render/renderer.h"

namespace segnav::backend::http {

class ReplayRenderer {
 public:
  explicit ReplayRenderer(std::string data_dir) : data_dir_(std::move(data_dir)) {}

  // JPEG of `sensor` (rgb | goal_mask | depth) at `step` of `trajectory`, a trajectory of `job`.
  // Throws segnav::Error saying what is wrong (a step out of range, an unknown sensor).
  std::vector<unsigned char> render(const store::Job& job, const nlohmann::json& trajectory, int step,
                                    const std::string& sensor);

 private:
  struct Loaded {
    std::string key;
    std::unique_ptr<sim::Scene> scene;
    std::unique_ptr<sim::render::Renderer> renderer;
  };
  sim::render::Renderer& renderer_for(const store::Job& job, const std::string& scene_id);

  std::string data_dir_;
  std::list<Loaded> cache_;  // most recent first
};

}  // namespace segnav::backend::http
