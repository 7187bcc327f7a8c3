// Sensors as data (habitat-sim's SensorSpec and ObservationSpace are the model): a spec names a
// sensor, its kind, its per-environment shape and element type. A task offers a set of sensors;
// an agent names the ones it reads; the vectorised environment renders and fills only those, by
// name, into one observation batch (observations.h).
//
// Adding a sensor: a kind here, its spec and fill function in sensors.cpp (docs/sensors.md, "How to add a
// sensor").
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "sims/task/task_config.h"

namespace segnav::sim::env {

class Environment;

enum class SensorKind {
  kRgb,             // H x W x 3 uint8
  kDepth,           // H x W float, metres along the optical axis (0: nothing in range)
  kSemantic,        // H x W uint8, mpcat40 ids: ground truth
  kInstance,        // H x W int32, index into Scene::instances (-1: nothing hit): ground truth
  kNormal,          // H x W x 3 float, world-frame unit normals (0: nothing hit)
  kGoalMask,        // H x W uint8, 1 = goal category: ground truth (a wrapper may replace it by a prediction)
  kGoalCategory,    // 1 int32, mpcat40 id; -1 for PointGoal
  kGpsCompass,      // 3 float: (forward, left) from the episode start in its frame, heading change
  kPointGoal,       // 2 float: goal distance and angle (positive to the left) in the agent frame
  kPreviousAction,  // 1 int32: -1 at an episode start
  kDetections,      // kCategoryCount int32: instances of each category in view (co_detection.h): ground truth
  kVelocity,        // 2 float: the last step's linear (m/s, signed) and angular (rad/s, positive left) velocity
  kWaypoints,       // 2 x task.waypoints float: the shortest path ahead, (forward, left) metres in the agent
                    // frame, task.waypoint_spacing_m apart; the goal repeats past its end: ground truth (the map)
};

enum class SensorType { kUInt8, kInt32, kFloat32 };

struct SensorSpec {
  std::string name;  // the key in the observations
  SensorKind kind = SensorKind::kRgb;
  SensorType type = SensorType::kUInt8;
  std::vector<int> shape;     // per environment: {H, W, C} for images, {n} for vectors
  // privileged: a learned agent is handed it only when it declares it (LearnedAgent::privileged),
  // and never when it acts on predicted masks
  bool ground_truth = false;

  bool image() const { return shape.size() == 3; }
  std::size_t elements() const;  // per environment
  std::size_t bytes() const;     // per environment
};

const char* sensor_kind_name(SensorKind kind);
std::size_t sensor_type_size(SensorType type);
const char* sensor_type_name(SensorType type);
template <class T>
constexpr SensorType sensor_type_of();
template <>
constexpr SensorType sensor_type_of<std::uint8_t>() { return SensorType::kUInt8; }
template <>
constexpr SensorType sensor_type_of<std::int32_t>() { return SensorType::kInt32; }
template <>
constexpr SensorType sensor_type_of<float>() { return SensorType::kFloat32; }

// Every sensor the task can fill, visual ones at the task camera's resolution.
std::vector<SensorSpec> offered_sensors(const task::TaskConfig& task);
// What an environment fills when nobody names its sensors: everything but instance ids and
// normals, RGB only where the task renders it (task.rgb).
std::vector<std::string> default_sensors(const task::TaskConfig& task);
// The offered specs of `names` (duplicates dropped, order kept); throws segnav::Error naming an
// unknown sensor and listing the offered ones.
std::vector<SensorSpec> resolve_sensors(const task::TaskConfig& task, const std::vector<std::string>& names);
// The renderer outputs (render::Output bits) the specs read.
std::uint32_t render_outputs(const std::vector<SensorSpec>& specs);
// Writes the environment's current reading of `spec` (spec.bytes() bytes) to `out`.
void fill_sensor(const SensorSpec& spec, const Environment& env, std::uint8_t* out);

}  // namespace segnav::sim::env
