#include "sims/env/sensors.h"

#include <algorithm>
#include <cstring>

#include "sims/core/check.h"
#include "sims/env/co_detection.h"
#include "sims/env/environment.h"
#include "sims/render/renderer.h"

namespace segnav::sim::env {

namespace {

template <class T>
void copy_values(const std::vector<T>& from, const SensorSpec& spec, std::uint8_t* out) {
  SEGNAV_CHECK(from.size() == spec.elements(), "sensor '" + spec.name + "': the environment holds " +
                                                   std::to_string(from.size()) + " values, the spec " +
                                                   std::to_string(spec.elements()) + " (was its output rendered?)");
  std::memcpy(out, from.data(), spec.bytes());
}

template <class T, std::size_t N>
void copy_values(const std::array<T, N>& from, std::uint8_t* out) {
  std::memcpy(out, from.data(), sizeof(T) * N);
}

void copy_scalar(std::int32_t value, std::uint8_t* out) { std::memcpy(out, &value, sizeof value); }

// What each kind is: its name, its element type, channels (images) or length (vectors), whether it is
// ground truth, and the renderer output it reads (0: none).
struct KindInfo {
  SensorKind kind;
  const char* name;
  SensorType type;
  bool image;
  int size;  // channels for an image, length for a vector
  bool ground_truth;
  std::uint32_t output;
};

constexpr KindInfo kKinds[] = {
    {SensorKind::kRgb, "rgb", SensorType::kUInt8, true, 3, false, render::kOutputRgb},
    {SensorKind::kDepth, "depth", SensorType::kFloat32, true, 1, false, render::kOutputDepth},
    {SensorKind::kSemantic, "semantic", SensorType::kUInt8, true, 1, true, render::kOutputCategory},
    {SensorKind::kInstance, "instance", SensorType::kInt32, true, 1, true, render::kOutputInstance},
    {SensorKind::kNormal, "normal", SensorType::kFloat32, true, 3, false, render::kOutputNormal},
    // the goal's pixels in the ground-truth semantics (a wrapper may replace them by a prediction)
    {SensorKind::kGoalMask, "goal_mask", SensorType::kUInt8, true, 1, true, render::kOutputCategory},
    {SensorKind::kGoalCategory, "goal_category", SensorType::kInt32, false, 1, false, 0},
    {SensorKind::kGpsCompass, "gps_compass", SensorType::kFloat32, false, 3, false, 0},
    // the task's goal, given as coordinates, as Habitat's PointGoal task gives it every agent
    {SensorKind::kPointGoal, "point_goal", SensorType::kFloat32, false, 2, false, 0},
    {SensorKind::kPreviousAction, "previous_action", SensorType::kInt32, false, 1, false, 0},
    {SensorKind::kDetections, "detections", SensorType::kInt32, false, kCategoryCount, true, render::kOutputInstance},
    {SensorKind::kVelocity, "velocity", SensorType::kFloat32, false, 2, false, 0},
    {SensorKind::kWaypoints, "waypoints", SensorType::kFloat32, false, 0, true, 0},  // size: 2 x task.waypoints
};

const KindInfo& info(SensorKind kind) {
  for (const auto& k : kKinds)
    if (k.kind == kind) return k;
  throw Error("unknown sensor kind");
}

}  // namespace

const char* sensor_kind_name(SensorKind kind) { return info(kind).name; }

std::size_t sensor_type_size(SensorType type) {
  switch (type) {
    case SensorType::kUInt8: return 1;
    case SensorType::kInt32: return 4;
    case SensorType::kFloat32: return 4;
  }
  return 0;
}

const char* sensor_type_name(SensorType type) {
  switch (type) {
    case SensorType::kUInt8: return "uint8";
    case SensorType::kInt32: return "int32";
    case SensorType::kFloat32: return "float32";
  }
  return "?";
}

std::size_t SensorSpec::elements() const {
  std::size_t n = 1;
  for (int d : shape) n *= static_cast<std::size_t>(d);
  return n;
}

std::size_t SensorSpec::bytes() const { return elements() * sensor_type_size(type); }

std::vector<SensorSpec> offered_sensors(const task::TaskConfig& task) {
  std::vector<SensorSpec> specs;
  const int h = task.camera.height, w = task.camera.width;
  for (const auto& k : kKinds) {
    SensorSpec s;
    s.name = k.name;
    s.kind = k.kind;
    s.type = k.type;
    const int size = k.kind == SensorKind::kWaypoints ? 2 * task.waypoints : k.size;
    s.shape = k.image ? std::vector<int>{h, w, size} : std::vector<int>{size};
    s.ground_truth = k.ground_truth;
    specs.push_back(std::move(s));
  }
  return specs;
}

std::vector<std::string> default_sensors(const task::TaskConfig& task) {
  std::vector<std::string> names;
  if (task.rgb) names.push_back("rgb");
  for (const char* n : {"depth", "semantic", "goal_mask", "goal_category", "gps_compass", "point_goal", "previous_action"})
    names.push_back(n);
  return names;
}

std::vector<SensorSpec> resolve_sensors(const task::TaskConfig& task, const std::vector<std::string>& names) {
  const auto offered = offered_sensors(task);
  std::vector<SensorSpec> specs;
  for (const auto& name : names) {
    if (std::any_of(specs.begin(), specs.end(), [&](const SensorSpec& s) { return s.name == name; })) continue;
    const auto it = std::find_if(offered.begin(), offered.end(), [&](const SensorSpec& s) { return s.name == name; });
    if (it == offered.end()) {
      std::string list;
      for (const auto& s : offered) list += (list.empty() ? "" : ", ") + s.name;
      throw Error("unknown sensor '" + name + "': the " + task::task_kind_name(task.kind) + " task offers " + list);
    }
    specs.push_back(*it);
  }
  return specs;
}

std::uint32_t render_outputs(const std::vector<SensorSpec>& specs) {
  std::uint32_t outputs = 0;
  for (const auto& s : specs) outputs |= info(s.kind).output;
  return outputs;
}

void fill_sensor(const SensorSpec& spec, const Environment& env, std::uint8_t* out) {
  const auto& frame = env.frame();
  switch (spec.kind) {
    case SensorKind::kRgb: return copy_values(frame.rgb, spec, out);
    case SensorKind::kDepth: return copy_values(frame.depth, spec, out);
    case SensorKind::kSemantic: return copy_values(frame.category, spec, out);
    case SensorKind::kInstance: return copy_values(frame.instance, spec, out);
    case SensorKind::kNormal: return copy_values(frame.normal, spec, out);
    case SensorKind::kGoalMask: return copy_values(env.goal_mask(), spec, out);
    case SensorKind::kGoalCategory: return copy_scalar(env.goal_category(), out);
    case SensorKind::kGpsCompass: return copy_values(env.gps_compass(), out);
    case SensorKind::kPointGoal: return copy_values(env.point_goal(), out);
    case SensorKind::kPreviousAction: return copy_scalar(env.previous_action(), out);
    case SensorKind::kDetections:
      return copy_values(detections_in_frame(frame, env.assets().scene, kDetectionMinPixels), spec, out);
    case SensorKind::kVelocity: return copy_values(env.velocity(), out);
    case SensorKind::kWaypoints: return copy_values(env.waypoints(), spec, out);
  }
}

}  // namespace segnav::sim::env
