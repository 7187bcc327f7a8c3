#include "sims/task/task_config.h"

#include "sims/core/check.h"
#include "sims/core/config_file.h"
#include "sims/core/fields.h"

namespace segnav::sim::task {

const char* task_kind_name(TaskKind kind) {
  switch (kind) {
    case TaskKind::kObjectGoal: return "objectgoal";
    case TaskKind::kObjectNav: return "objectnav";
    case TaskKind::kPointGoal: return "pointgoal";
  }
  return "unknown";
}

TaskKind task_kind_from_name(const std::string& name) {
  for (auto kind : {TaskKind::kObjectGoal, TaskKind::kObjectNav, TaskKind::kPointGoal})
    if (name == task_kind_name(kind)) return kind;
  throw Error("unknown task '" + name + "': use objectgoal, objectnav or pointgoal");
}

TaskConfig TaskConfig::objectgoal() { return {}; }

TaskConfig TaskConfig::objectnav() {
  TaskConfig c;
  c.kind = TaskKind::kObjectNav;
  c.max_steps = 500;                 // Habitat ObjectNav / L-sTDE: 500 steps
  c.max_start_distance = 30.f;       // anywhere in the apartment
  c.goal_visible_at_start = false;
  c.goal_visible_at_stop = true;
  c.spl_reward = 2.5f;
  return c;
}

TaskConfig TaskConfig::pointgoal() {
  TaskConfig c;
  c.kind = TaskKind::kPointGoal;
  c.max_steps = 500;
  c.success_distance = 0.36f;        // embodied 3D representation learning: success < 0.36 m
  c.max_start_distance = 12.f;
  c.min_start_distance = 1.f;
  c.goal_visible_at_start = false;
  c.spl_reward = 0.f;
  // iGibson's point-nav reward (the embodiment paper, Sec. 3.4): geodesic progress (weight 1),
  // -0.1 per collision, +10 once on success, no time penalty.
  c.slack_reward = 0.f;
  c.success_reward = 10.f;
  c.collision_penalty = 0.1f;
  return c;
}

TaskConfig TaskConfig::for_kind(TaskKind kind) {
  switch (kind) {
    case TaskKind::kObjectGoal: return objectgoal();
    case TaskKind::kObjectNav: return objectnav();
    case TaskKind::kPointGoal: return pointgoal();
  }
  return {};
}

namespace {

using Range = FieldTable<TaskConfig>::Range;

// Every field with its range; to_json, from_json, validate and the form schema read this table.
const FieldTable<TaskConfig>& fields() {
  static const FieldTable<TaskConfig> table = [] {
    FieldTable<TaskConfig> t;
    t.add("max_steps", &TaskConfig::max_steps, "steps before the episode ends", Range{1, 100000})
        .add("success_distance", &TaskConfig::success_distance, "metres from the goal that count as success", Range{0.01, 10})
        .add("max_start_distance", &TaskConfig::max_start_distance, "longest geodesic start distance, metres", Range{0.1, 1000})
        .add("min_start_distance", &TaskConfig::min_start_distance, "shortest geodesic start distance, metres", Range{0, 1000})
        .add("min_goal_pixels", &TaskConfig::min_goal_pixels, "frame fraction the goal covers to be visible", Range{0, 1})
        .add("goal_visible_at_start", &TaskConfig::goal_visible_at_start, "the goal is in the first frame")
        .add("view_points_see_goal", &TaskConfig::view_points_see_goal, "view points behind a wall do not count (houses)")
        .add("goal_visible_at_stop", &TaskConfig::goal_visible_at_stop, "success needs the goal in view")
        .add("slack_reward", &TaskConfig::slack_reward, "reward per step")
        .add("spl_reward", &TaskConfig::spl_reward, "terminal reward x SPL")
        .add("success_reward", &TaskConfig::success_reward, "terminal reward on success (PointGoal)")
        .add("collision_penalty", &TaskConfig::collision_penalty, "penalty per collision (PointGoal)")
        .add("forward_m", &TaskConfig::actions, &nav::ActionSpec::forward_m, "forward step, metres", Range{0.01, 5})
        .add("turn_deg", &TaskConfig::actions, &nav::ActionSpec::turn_deg, "turn step, degrees", Range{0.1, 180})
        .add("look_deg", &TaskConfig::actions, &nav::ActionSpec::look_deg, "look up/down step, degrees", Range{0, 90})
        .add("continuous", &TaskConfig::continuous, "velocity control (PointGoal)")
        .add("time_step_s", &TaskConfig::time_step_s, "seconds per continuous step", Range{0.01, 10})
        .add("max_linear_mps", &TaskConfig::max_linear_mps, "continuous control: top speed, m/s")
        .add("max_angular_dps", &TaskConfig::max_angular_dps, "continuous control: top turn rate, degrees/s")
        .add("waypoints", &TaskConfig::waypoints, "shortest-path waypoints in the waypoints sensor (0: none; SAC then reads RGB, velocity and the goal only)", Range{0, 100})
        .add("waypoint_spacing_m", &TaskConfig::waypoint_spacing_m, "metres between waypoints", Range{0.01, 5})
        .add("width", &TaskConfig::camera, &render::CameraSpec::width, "camera width, pixels")
        .add("height", &TaskConfig::camera, &render::CameraSpec::height, "camera height, pixels")
        .add("hfov_deg", &TaskConfig::camera, &render::CameraSpec::hfov_deg, "horizontal field of view, degrees")
        .add("near_m", &TaskConfig::camera, &render::CameraSpec::near_m, "near clipping distance, metres")
        .add("far_m", &TaskConfig::camera, &render::CameraSpec::far_m, "far clipping distance, metres")
        .add("camera_height", &TaskConfig::camera_height, "camera height above the floor, metres", Range{0.05, 3})
        .add("rgb", &TaskConfig::rgb, "render RGB in the default sensor suite")
        .add("rgb_noise_sigma", &TaskConfig::rgb_noise_sigma, "RGB Gaussian noise, std in [0, 1] intensity (0 = off)", Range{0, 1})
        .add("rgb_noise_photons", &TaskConfig::rgb_noise_photons, "RGB shot noise: photons at full intensity (0 = off)", Range{0, 1e6})
        .add("depth_noise_multiplier", &TaskConfig::depth_noise_multiplier, "Redwood depth noise scale, 1 = the sensor's (0 = off)", Range{0, 100})
        .add("depth_quantization_m", &TaskConfig::depth_quantization_m, "depth rounded to multiples of this, metres (0 = off)", Range{0, 1})
        .add("agent_radius", &TaskConfig::agent, &nav::AgentSpec::radius, "agent radius, metres", Range{0.01, 2})
        .add("agent_height", &TaskConfig::agent, &nav::AgentSpec::height, "agent height, metres", Range{0.1, 3})
        .add("max_climb", &TaskConfig::agent, &nav::AgentSpec::max_climb, "highest step the agent climbs, metres")
        .add("cell_size", &TaskConfig::agent, &nav::AgentSpec::cell_size, "navigation grid cell, metres", Range{0.01, 0.5});
    return t;
  }();
  return table;
}

}  // namespace

void TaskConfig::validate() const {
  fields().check(*this, "task");
  SEGNAV_CHECK(min_start_distance <= max_start_distance,
               "task: min_start_distance (" + std::to_string(min_start_distance) + ") must not exceed max_start_distance (" +
                   std::to_string(max_start_distance) + ")");
  SEGNAV_CHECK(!continuous || kind == TaskKind::kPointGoal, "task: continuous actions exist for pointgoal only");
  camera.validate();
}

nlohmann::json TaskConfig::schema() { return fields().schema(TaskConfig{}); }

nlohmann::json TaskConfig::to_json() const {
  nlohmann::json j = {{"task", task_kind_name(kind)}};
  j.update(fields().write(*this));
  return j;
}

TaskConfig TaskConfig::from_json(const nlohmann::json& json) {
  SEGNAV_CHECK(json.is_object(), "task config must be a JSON object");
  TaskConfig c;
  if (json.contains("task")) {
    SEGNAV_CHECK(json["task"].is_string(), "task: task must be a string");
    c = for_kind(task_kind_from_name(json["task"].get<std::string>()));
  }
  auto rest = json;
  rest.erase("task");
  fields().read(rest, c, "task");
  c.validate();
  return c;
}

TaskConfig TaskConfig::load(const std::string& path, TaskKind expected) {
  auto task = load_config_file<TaskConfig>(path, "task");
  const char* title = expected == TaskKind::kObjectGoal ? "an ObjectGoal" : expected == TaskKind::kObjectNav ? "an ObjectNav" : "a PointGoal";
  SEGNAV_CHECK(task.kind == expected,
               path + ": " + title + " task config expected, not " + task_kind_name(task.kind));
  return task;
}

}  // namespace segnav::sim::task
