#include "sims/env/observations.h"

namespace segnav::sim::env {

namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const auto& n : names) out += (out.empty() ? "" : ", ") + n;
  return out.empty() ? "none" : out;
}

}  // namespace

std::vector<std::string> ObservationBatch::names() const {
  std::vector<std::string> out;
  for (const auto& [name, buffer] : sensors) out.push_back(name);
  return out;
}

const SensorBuffer& ObservationBatch::sensor(const std::string& name) const {
  const auto it = sensors.find(name);
  SEGNAV_CHECK(it != sensors.end(), "no sensor '" + name + "' in these observations (they hold: " + joined(names()) + ")");
  return it->second;
}

SensorBuffer& ObservationBatch::sensor(const std::string& name) {
  return const_cast<SensorBuffer&>(static_cast<const ObservationBatch&>(*this).sensor(name));
}

ObservationBatch ObservationBatch::select(const std::vector<std::string>& wanted, const std::string& reader) const {
  ObservationBatch out;
  out.envs = envs;
  out.height = height;
  out.width = width;
  out.episode_start = episode_start;
  out.active = active;
  out.reward = reward;
  out.done = done;
  out.outcome = outcome;
  for (const auto& name : wanted) {
    const auto it = sensors.find(name);
    SEGNAV_CHECK(it != sensors.end(), reader + " reads sensor '" + name + "', which its observations do not hold (they hold: " +
                                          joined(names()) + ")");
    out.sensors.emplace(name, it->second);
  }
  return out;
}

}  // namespace segnav::sim::env
