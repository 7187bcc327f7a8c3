// One step of observations for N environments, keyed by sensor name (sensors.h), with shapes and
// element types known up front, plus the step's bookkeeping: episode starts, which environments
// are active, rewards, dones and finished-episode outcomes. Env-major: environment i's reading of
// a sensor is the i-th block of spec.elements() values.
#pragma once

#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sims/core/check.h"
#include "sims/env/sensors.h"
#include "sims/task/metrics.h"

namespace segnav::sim::env {

class SensorBuffer {
 public:
  SensorBuffer() = default;
  SensorBuffer(SensorSpec spec, int envs) : spec_(std::move(spec)), bytes_(spec_.bytes() * static_cast<std::size_t>(envs)) {}

  const SensorSpec& spec() const { return spec_; }
  template <class T>
  std::span<const T> values() const {
    check<T>();
    return {reinterpret_cast<const T*>(bytes_.data()), bytes_.size() / sizeof(T)};
  }
  template <class T>
  std::span<T> values() {
    check<T>();
    return {reinterpret_cast<T*>(bytes_.data()), bytes_.size() / sizeof(T)};
  }
  std::uint8_t* env_bytes(int env) { return bytes_.data() + spec_.bytes() * static_cast<std::size_t>(env); }

 private:
  template <class T>
  void check() const {
    SEGNAV_CHECK(sensor_type_of<T>() == spec_.type, "sensor '" + spec_.name + "' holds " + sensor_type_name(spec_.type) +
                                                        ", read as " + sensor_type_name(sensor_type_of<T>()));
  }
  SensorSpec spec_;
  std::vector<std::uint8_t> bytes_;  // operator new's alignment suits every SensorType
};

struct ObservationBatch {
  int envs = 0, height = 0, width = 0;  // the camera's resolution
  std::map<std::string, SensorBuffer> sensors;
  std::vector<std::uint8_t> episode_start;  // envs: this observation is an episode's first
  std::vector<std::uint8_t> active;         // envs: the environment has an episode (not idle)
  std::vector<float> reward;                // envs: reward of the last step
  std::vector<std::uint8_t> done;           // envs: the last step ended an episode
  std::vector<std::optional<task::EpisodeOutcome>> outcome;  // envs: the finished episode

  bool has(const std::string& name) const { return sensors.count(name) > 0; }
  std::vector<std::string> names() const;
  // The sensor's buffer; throws segnav::Error naming the sensor and those present.
  const SensorBuffer& sensor(const std::string& name) const;
  SensorBuffer& sensor(const std::string& name);
  template <class T>
  std::span<const T> get(const std::string& name) const { return sensor(name).values<T>(); }
  template <class T>
  std::span<T> get(const std::string& name) { return sensor(name).values<T>(); }

  // The same step with only the named sensors (what an agent that reads them is handed). Throws
  // naming `reader` and the first missing sensor.
  ObservationBatch select(const std::vector<std::string>& names, const std::string& reader) const;
};

}  // namespace segnav::sim::env
