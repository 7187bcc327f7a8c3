// The subscribing side of DDS telemetry, for tools (segnav telemetry echo | list, segnav bench dds):
// discovers segnav topics on a domain and hands every sample over as JSON, fields by name as
// ros2 topic echo shows them (images: everything but the pixel bytes, plus data_length).
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace segnav::backend::telemetry {

struct EchoOptions {
  int domain = 0;
  std::string job;           // empty: every job
  std::string stream;        // "episode", "image/rgb", ...; empty: every stream
  int count = 0;             // stop after this many samples; 0: no limit
  double timeout_s = 0.0;    // stop after this long; 0: no limit
  double idle_timeout_s = 0.0;  // stop when nothing arrived for this long after a first sample; 0: off
  bool localhost_only = true;
};

struct EchoSample {
  std::string topic;  // rt/segnav/<job>/<stream>
  nlohmann::ordered_json message;  // fields in message order
  std::chrono::system_clock::time_point received;  // taken before the JSON conversion
};

// Subscribes (status/episode/train reliable + transient local, so history arrives too; pose and
// images best effort) and calls on_sample from one thread at a time until a stop condition or
// *stop. Returns the number of samples delivered. Throws segnav::Error if DDS cannot start.
// on_listening runs once, when the participant is on the domain (from then on, a writer that
// appears is found; one that came and went before is not).
int echo(const EchoOptions& options, const std::function<void(const EchoSample&)>& on_sample,
         const std::atomic<bool>* stop = nullptr, const std::function<void()>& on_listening = {});

struct TopicInfo {
  std::string topic;  // rt/segnav/<job>/<stream>
  std::string type;   // segnav_msgs::msg::dds_::Episode_
  int writers = 0;
};

// The segnav topics whose writers were discovered on the domain within wait_s, sorted by name.
std::vector<TopicInfo> list_topics(int domain, double wait_s, bool localhost_only = true);

}  // namespace segnav::backend::telemetry
