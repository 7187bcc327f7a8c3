// DDS telemetry of one job process, published with Fast DDS under ROS 2 conventions:
// topics rt/segnav/<job>/<stream> (ROS name /segnav/<job>/<stream>), types <pkg>::msg::dds_::Name_.
// Callers pass plain structs; the generated DDS types stay inside the library (docs/telemetry.md
// lists the topics, message shapes and QoS).
//
// Error policy: telemetry must never fail a job. The constructor never throws (ok() and error()
// say whether the participant came up), and the publish calls never throw and are no-ops when
// telemetry is disabled or did not come up.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace segnav::backend::telemetry {

struct TelemetryConfig {
  bool enabled = true;         // false: no participant is created, nothing is published
  int domain = 0;              // DDS domain id (ROS_DOMAIN_ID), 0..232
  std::string job = "0";       // topics are rt/segnav/<job>/...; no '/' in it
  double image_rate_hz = 2.0;  // per image stream; <= 0 turns images off
  bool localhost_only = true;  // UDP on 127.0.0.1 only (+ shared memory), like ROS_LOCALHOST_ONLY=1
  // On shutdown, keep the history (status, episode, train) for up to this long while no subscriber
  // has matched yet, so that one started with or just after a short job still gets it; 0: do not wait.
  double linger_s = 0.0;
};

// segnav_msgs/msg/Episode
struct EpisodeSample {
  std::string episode_id;
  std::string scene;
  std::string goal_category;
  bool success = false;
  double spl = 0.0;
  double soft_spl = 0.0;
  double dts = 0.0;  // distance to success, metres
  int32_t steps = 0;
  double path_length = 0.0;  // metres
  int32_t collisions = 0;
  double predicted_iou = -1.0;  // goal-mask IoU of the agent's own masks (SegDT), the episode's pixels pooled; -1: none
  double baseline_iou = -1.0;   // the same for the single-frame segmenter's; -1: none
};

// segnav_msgs/msg/Train
struct TrainSample {
  int64_t step = 0;  // environment steps so far
  double policy_loss = 0.0;
  double value_loss = 0.0;
  double entropy = 0.0;
  double total_loss = 0.0;
  double learning_rate = 0.0;
  double steps_per_second = 0.0;
};

// segnav_msgs/msg/Layout (L-sTDE evaluation)
struct LayoutSample {
  std::string episode_id;
  int32_t step = 0;
  double layout_gap = 0.0;
  bool stde_active = false;
  std::vector<double> goal_row;  // per mpcat40 category
  std::vector<double> action_probs, counterfactual_probs;  // a and a-bar over the actions (a-bar: may be empty)
};

// The stream names, i.e. the last part of rt/segnav/<job>/<stream>.
inline constexpr const char* kStatusStream = "status";
inline constexpr const char* kEpisodeStream = "episode";
inline constexpr const char* kTrainStream = "train";
inline constexpr const char* kPoseStream = "pose";
inline constexpr const char* kLayoutStream = "layout";
inline constexpr const char* kRgbStream = "image/rgb";
inline constexpr const char* kGoalMaskStream = "image/goal_mask";

// One DomainParticipant per process (make one Telemetry per job process). Thread-safe.
// The destructor waits (at most ~2 s) until matched reliable subscribers have acknowledged
// status/episode/train, so a final status published just before exit is not lost.
class Telemetry {
 public:
  explicit Telemetry(const TelemetryConfig& config);
  ~Telemetry();
  Telemetry(const Telemetry&) = delete;
  Telemetry& operator=(const Telemetry&) = delete;

  bool ok() const;                   // the participant and all writers exist
  const std::string& error() const;  // why not (empty when ok() or disabled)

  void status(const std::string& state, const std::string& message);
  void episode(const EpisodeSample& sample);
  void train(const TrainSample& sample);
  void layout(const LayoutSample& sample);
  // Agent pose in the scene frame ("map"): position in metres, orientation as a unit quaternion.
  void pose(double x, double y, double z, double qx, double qy, double qz, double qw);
  // stream: "rgb", "goal_mask", "predicted_mask", or another image sensor's name (its topic
  // image/<name> is made on first use); encoding: "rgb8" or "mono8"; data: height rows of width pixels,
  // densely packed (bytes == height * width * channels). Throttled to image_rate_hz per stream:
  // calls in between are dropped cheaply (before any copy). Returns whether it was published.
  bool image(const std::string& stream, int height, int width, const std::string& encoding,
             const uint8_t* data, size_t bytes);
  // Makes the topic of an image stream now rather than at its first image, so that subscribers
  // discover it before images flow (they are best effort: one sent before the match is lost).
  void offer_image(const std::string& stream);

  // Subscribers currently matched on a stream ("pose", "episode", ...); 0 when unknown/disabled.
  int subscribers(const std::string& stream) const;
  // Blocks until a subscriber has matched any of this job's topics or `seconds` have passed;
  // returns whether one has. Per-step streams are best effort: what is published before a
  // subscriber has matched never reaches it, so a short job that must be seen whole waits first.
  bool wait_for_subscriber(double seconds) const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace segnav::backend::telemetry
