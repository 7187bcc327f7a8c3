// The three tasks as data: each a TaskConfig with its episode constraints, reward and success
// rule. Defaults live here, in one place, and cite their papers. JSON in and out, validated:
// an unknown key, a wrong type or an out-of-range value is an error naming the field.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "sims/nav/actions.h"
#include "sims/nav/nav_grid.h"
#include "sims/render/camera.h"

namespace segnav::sim::task {

enum class TaskKind { kObjectGoal, kObjectNav, kPointGoal };
const char* task_kind_name(TaskKind kind);
TaskKind task_kind_from_name(const std::string& name);  // throws segnav::Error

struct TaskConfig {
  TaskKind kind = TaskKind::kObjectGoal;
  int max_steps = 64;                 // SegDT goal reaching: 64 steps
  float success_distance = 1.0f;      // SegDT / Habitat ObjectNav: stop within 1.0 m of the goal
  float max_start_distance = 7.0f;    // SegDT: start at most 7 m (geodesic) from the goal
  float min_start_distance = 1.5f;    // never start inside the success region
  float min_goal_pixels = 0.01f;      // fraction of the frame the goal must cover to be "visible"
  // An object's view points (the places within success_distance of it where stopping succeeds)
  // must have no wall between them and the object, as Habitat's sampled view points do; off, a
  // point behind the wall of the next room counts (the apartments' results were measured so).
  bool view_points_see_goal = false;
  bool goal_visible_at_start = true;  // SegDT: the goal object is in the first frame
  bool goal_visible_at_stop = false;  // L-sTDE ObjectNav: success needs the goal in view
  // Rewards. ObjectGoal (SegDT): -Δ(geodesic distance to the success region) + slack per step,
  // terminal spl_reward * SPL. Inside the region walking closer earns nothing, so stopping at once
  // is what pays (measured to the object itself, PPO learned to walk on and lose SPL).
  float slack_reward = -0.01f;
  float spl_reward = 2.5f;
  float success_reward = 2.5f;        // PointGoal: bonus on success
  float collision_penalty = 0.1f;     // PointGoal: per collision
  // Actions.
  nav::ActionSpec actions;
  bool continuous = false;            // PointGoal: (linear, angular) velocity control
  float time_step_s = 0.25f;          // continuous control: seconds per step
  float max_linear_mps = 1.0f;
  float max_angular_dps = 90.f;
  // The PointGoal sensor suite of the embodiment paper (Sec. 3.3): the next `waypoints` points of
  // the shortest path, `waypoint_spacing_m` apart along it (iGibson's waypoint resolution, 0.2 m).
  int waypoints = 10;
  float waypoint_spacing_m = 0.2f;
  // Sensors: SegDT / Habitat ObjectNav HM3D camera (79° hfov, 0.88 m up), resolution scaled down.
  render::CameraSpec camera{.width = 64, .height = 64, .hfov_deg = 79.f, .near_m = 0.01f, .far_m = 10.f};
  float camera_height = 0.88f;
  bool rgb = true;
  // Sensor noise as Habitat's noise models add it (sims/env/sensor_noise.h), all off at 0: RGB
  // Gaussian sigma in [0, 1] intensity units, RGB shot noise's photons at full intensity, the
  // Redwood depth noise's multiplier, and depth rounding in metres.
  float rgb_noise_sigma = 0;
  float rgb_noise_photons = 0;
  float depth_noise_multiplier = 0;
  float depth_quantization_m = 0;
  nav::AgentSpec agent;

  static TaskConfig objectgoal();  // SegDT goal reaching
  static TaskConfig objectnav();   // L-sTDE ObjectNav with exploration
  static TaskConfig pointgoal();   // PointGoal (embodied 3D representation learning)
  static TaskConfig for_kind(TaskKind kind);

  void validate() const;  // throws segnav::Error naming the field
  nlohmann::json to_json() const;
  // Starts from the defaults of json["task"] (or `kind`), then applies the given keys.
  static TaskConfig from_json(const nlohmann::json& json);
  // A task config file of the given kind; errors name the file, and another kind is refused.
  static TaskConfig load(const std::string& path, TaskKind expected);
  // The fields with their ObjectGoal defaults, ranges and help (sims/core/fields.h's form schema).
  static nlohmann::json schema();
};

}  // namespace segnav::sim::task
