#include "sims/task/task_config.h"

#include <functional>
#include <map>

#include "sims/core/check.h"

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
  c.success_reward = 2.5f;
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

void TaskConfig::validate() const {
  auto range = [](const char* field, double v, double lo, double hi) {
    SEGNAV_CHECK(v >= lo && v <= hi, std::string("task config: ") + field + " must be in [" +
                                         std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                                         std::to_string(v));
  };
  range("max_steps", max_steps, 1, 100000);
  range("success_distance", success_distance, 0.01, 10);
  range("max_start_distance", max_start_distance, 0.1, 1000);
  range("min_start_distance", min_start_distance, 0, max_start_distance);
  range("min_goal_pixels", min_goal_pixels, 0, 1);
  range("forward_m", actions.forward_m, 0.01, 5);
  range("turn_deg", actions.turn_deg, 0.1, 180);
  range("look_deg", actions.look_deg, 0, 90);
  range("time_step_s", time_step_s, 0.01, 10);
  range("camera_height", camera_height, 0.05, 3);
  range("agent_radius", agent.radius, 0.01, 2);
  range("agent_height", agent.height, 0.1, 3);
  range("cell_size", agent.cell_size, 0.01, 0.5);
  SEGNAV_CHECK(!continuous || kind == TaskKind::kPointGoal,
               "task config: continuous actions exist for pointgoal only");
  camera.validate();
}

namespace {

// One table of (name, reader, writer) keeps from_json and to_json in step.
struct Field {
  std::function<void(TaskConfig&, const nlohmann::json&)> read;
  std::function<nlohmann::json(const TaskConfig&)> write;
};

template <class T>
Field field(T TaskConfig::*member) {
  return {[member](TaskConfig& c, const nlohmann::json& j) { c.*member = j.get<T>(); },
          [member](const TaskConfig& c) { return nlohmann::json(c.*member); }};
}
template <class Outer, class T>
Field nested(Outer TaskConfig::*outer, T Outer::*member) {
  return {[=](TaskConfig& c, const nlohmann::json& j) { (c.*outer).*member = j.get<T>(); },
          [=](const TaskConfig& c) { return nlohmann::json((c.*outer).*member); }};
}

const std::map<std::string, Field>& fields() {
  static const std::map<std::string, Field> table = {
      {"max_steps", field(&TaskConfig::max_steps)},
      {"success_distance", field(&TaskConfig::success_distance)},
      {"max_start_distance", field(&TaskConfig::max_start_distance)},
      {"min_start_distance", field(&TaskConfig::min_start_distance)},
      {"min_goal_pixels", field(&TaskConfig::min_goal_pixels)},
      {"goal_visible_at_start", field(&TaskConfig::goal_visible_at_start)},
      {"goal_visible_at_stop", field(&TaskConfig::goal_visible_at_stop)},
      {"slack_reward", field(&TaskConfig::slack_reward)},
      {"spl_reward", field(&TaskConfig::spl_reward)},
      {"success_reward", field(&TaskConfig::success_reward)},
      {"collision_penalty", field(&TaskConfig::collision_penalty)},
      {"forward_m", nested(&TaskConfig::actions, &nav::ActionSpec::forward_m)},
      {"turn_deg", nested(&TaskConfig::actions, &nav::ActionSpec::turn_deg)},
      {"look_deg", nested(&TaskConfig::actions, &nav::ActionSpec::look_deg)},
      {"continuous", field(&TaskConfig::continuous)},
      {"time_step_s", field(&TaskConfig::time_step_s)},
      {"max_linear_mps", field(&TaskConfig::max_linear_mps)},
      {"max_angular_dps", field(&TaskConfig::max_angular_dps)},
      {"width", nested(&TaskConfig::camera, &render::CameraSpec::width)},
      {"height", nested(&TaskConfig::camera, &render::CameraSpec::height)},
      {"hfov_deg", nested(&TaskConfig::camera, &render::CameraSpec::hfov_deg)},
      {"near_m", nested(&TaskConfig::camera, &render::CameraSpec::near_m)},
      {"far_m", nested(&TaskConfig::camera, &render::CameraSpec::far_m)},
      {"camera_height", field(&TaskConfig::camera_height)},
      {"rgb", field(&TaskConfig::rgb)},
      {"agent_radius", nested(&TaskConfig::agent, &nav::AgentSpec::radius)},
      {"agent_height", nested(&TaskConfig::agent, &nav::AgentSpec::height)},
      {"max_climb", nested(&TaskConfig::agent, &nav::AgentSpec::max_climb)},
      {"cell_size", nested(&TaskConfig::agent, &nav::AgentSpec::cell_size)},
  };
  return table;
}

}  // namespace

nlohmann::json TaskConfig::to_json() const {
  nlohmann::json j = {{"task", task_kind_name(kind)}};
  for (const auto& [name, f] : fields()) j[name] = f.write(*this);
  return j;
}

TaskConfig TaskConfig::from_json(const nlohmann::json& json) {
  SEGNAV_CHECK(json.is_object(), "task config must be a JSON object");
  TaskConfig c;
  if (json.contains("task")) {
    SEGNAV_CHECK(json["task"].is_string(), "task config: task must be a string");
    c = for_kind(task_kind_from_name(json["task"].get<std::string>()));
  }
  for (const auto& [key, value] : json.items()) {
    if (key == "task") continue;
    const auto it = fields().find(key);
    SEGNAV_CHECK(it != fields().end(), "task config: unknown key '" + key + "'");
    const nlohmann::json expected = it->second.write(c);
    const bool type_ok = expected.is_boolean() ? value.is_boolean()
                         : expected.is_number_integer() ? value.is_number_integer()
                         : value.is_number();
    SEGNAV_CHECK(type_ok, "task config: " + key + " must be " +
                              (expected.is_boolean() ? "true or false"
                               : expected.is_number_integer() ? "an integer" : "a number") +
                              ", got " + value.dump());
    it->second.read(c, value);
  }
  c.validate();
  return c;
}

}  // namespace segnav::sim::task
