// The publishing side of DDS telemetry (see telemetry.h).
#include "backend/telemetry/telemetry.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <chrono>
#include <thread>
#include <cstdio>
#include <exception>
#include <map>
#include <mutex>

#include "EpisodePubSubTypes.h"
#include "ImagePubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "LayoutPubSubTypes.h"
#include "TrainPubSubTypes.h"
#include "backend/telemetry/telemetry_topics.h"

namespace segnav::backend::telemetry {

namespace dds = eprosima::fastdds::dds;

namespace {

// ROS time: wall clock (std_msgs/Header stamps are system time in ROS 2).
void stamp(std_msgs::msg::dds_::Header_& header, const char* frame_id) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  header.stamp().sec(static_cast<int32_t>(ns / 1000000000));
  header.stamp().nanosec(static_cast<uint32_t>(ns % 1000000000));
  header.frame_id(frame_id);
}

dds::TypeSupport type_for_stream(const std::string& stream) {
  if (stream == kStatusStream) return dds::TypeSupport(new segnav_msgs::msg::dds_::Status_PubSubType());
  if (stream == kEpisodeStream) return dds::TypeSupport(new segnav_msgs::msg::dds_::Episode_PubSubType());
  if (stream == kTrainStream) return dds::TypeSupport(new segnav_msgs::msg::dds_::Train_PubSubType());
  if (stream == kPoseStream) return dds::TypeSupport(new geometry_msgs::msg::dds_::PoseStamped_PubSubType());
  if (stream == kLayoutStream) return dds::TypeSupport(new segnav_msgs::msg::dds_::Layout_PubSubType());
  return dds::TypeSupport(new sensor_msgs::msg::dds_::Image_PubSubType());
}

}  // namespace

struct Telemetry::Impl {
  TelemetryConfig config;
  std::string error;
  dds::DomainParticipant* participant = nullptr;
  std::map<std::string, dds::DataWriter*> writers;  // by stream; complete only when ok
  dds::Publisher* publisher = nullptr;
  std::mutex extra_mutex;
  std::map<std::string, dds::DataWriter*> extra_images;  // image/<sensor>, see image_writer()
  std::mutex image_mutex;
  std::map<std::string, std::chrono::steady_clock::time_point> last_image;  // by stream
  std::mutex failure_mutex;
  std::map<std::string, long long> failures;  // by stream

  // A sample that could not be written: said on stderr (the job's log) the first time for its
  // stream and then every 1,000th, so a broken writer is visible without flooding the log.
  void write_failed(const std::string& stream, const std::exception_ptr& failure) {
    std::string why = "an unknown exception";
    try {
      std::rethrow_exception(failure);
    } catch (const std::exception& e) {
      why = e.what();
    } catch (...) {
    }
    long long n;
    {
      std::lock_guard lock(failure_mutex);
      n = ++failures[stream];
    }
    if (n == 1 || n % 1000 == 0)
      std::fprintf(stderr, "telemetry: writing %s failed (%lld so far): %s\n", stream.c_str(), n, why.c_str());
  }

  void create() {
    if (config.job.empty() || config.job.find('/') != std::string::npos) {
      error = "telemetry: job id '" + config.job + "' is empty or has a '/'; use a plain id";
      return;
    }
    if (config.domain < 0 || config.domain > 232) {
      error = "telemetry: domain " + std::to_string(config.domain) + " is outside 0..232";
      return;
    }
    auto* factory = dds::DomainParticipantFactory::get_instance();
    participant = factory->create_participant(
        config.domain, detail::participant_qos("segnav/" + config.job, config.localhost_only));
    if (!participant) {
      error = "telemetry: could not create a DDS participant on domain " + std::to_string(config.domain) +
              " (see the Fast DDS log above)";
      return;
    }
    publisher = participant->create_publisher(dds::PUBLISHER_QOS_DEFAULT);
    for (const std::string& stream : detail::all_streams()) {
      if (stream.rfind("image/", 0) == 0 && config.image_rate_hz <= 0) continue;
      dds::TypeSupport type = type_for_stream(stream);
      type.register_type(participant);  // registering the same type twice is fine
      dds::Topic* topic = participant->create_topic(detail::topic_name(config.job, stream), type.get_type_name(),
                                                    dds::TOPIC_QOS_DEFAULT);
      dds::DataWriter* writer =
          (publisher && topic) ? publisher->create_datawriter(topic, detail::writer_qos(stream)) : nullptr;
      if (!writer) {
        error = "telemetry: could not create the DDS writer for " + detail::topic_name(config.job, stream);
        destroy();
        return;
      }
      writers[stream] = writer;
    }
  }

  // The writer of image/<sensor> for an image sensor outside all_streams(), made on first use
  // (null, remembered, when it cannot be: images off, a name that is not plain, DDS refusing).
  dds::DataWriter* image_writer(const std::string& stream) {
    if (dds::DataWriter* w = writer(stream)) return w;
    std::lock_guard lock(extra_mutex);
    if (const auto it = extra_images.find(stream); it != extra_images.end()) return it->second;
    const std::string name = stream.substr(std::string("image/").size());
    const bool plain = !name.empty() && std::all_of(name.begin(), name.end(), [](char c) { return (c >= 'a' && c <= 'z') || c == '_'; });
    dds::DataWriter* w = nullptr;
    if (participant && publisher && plain && config.image_rate_hz > 0) {
      dds::TypeSupport type(new sensor_msgs::msg::dds_::Image_PubSubType());
      type.register_type(participant);
      if (dds::Topic* topic = participant->create_topic(detail::topic_name(config.job, stream), type.get_type_name(),
                                                        dds::TOPIC_QOS_DEFAULT))
        w = publisher->create_datawriter(topic, detail::writer_qos(stream));
    }
    extra_images[stream] = w;
    return w;
  }

  void destroy() {
    if (!participant) return;
    writers.clear();
    extra_images.clear();
    participant->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
    participant = nullptr;
  }

  // The stream's matched subscribers (counts 0 for a stream without a writer).
  dds::PublicationMatchedStatus matched(const std::string& stream) const {
    dds::PublicationMatchedStatus status;
    const dds::DataWriter* w = writer(stream);
    if (!w || w->get_publication_matched_status(status) != eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK)
      return {};
    return status;
  }

  dds::DataWriter* writer(const std::string& stream) const {
    auto it = writers.find(stream);
    return it == writers.end() ? nullptr : it->second;
  }
};

Telemetry::Telemetry(const TelemetryConfig& config) : impl_(std::make_unique<Impl>()) {
  impl_->config = config;
  if (!config.enabled) return;
  try {
    impl_->create();
  } catch (const std::exception& e) {
    impl_->error = std::string("telemetry: ") + e.what();
    impl_->destroy();
  }
}

Telemetry::~Telemetry() {
  try {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(impl_->config.linger_s);
    auto matched = [&] {  // a subscriber has matched one of the history streams, now or before
      for (const auto& [stream, writer] : impl_->writers)
        if (detail::is_history_stream(stream) && impl_->matched(stream).total_count > 0) return true;
      return false;
    };
    while (!impl_->writers.empty() && !matched() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    for (const auto& [stream, writer] : impl_->writers)
      if (detail::is_history_stream(stream)) writer->wait_for_acknowledgments(eprosima::fastrtps::Duration_t(2, 0));
    impl_->destroy();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "telemetry: shutting down failed: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "telemetry: shutting down failed\n");
  }
}

bool Telemetry::ok() const { return impl_->participant != nullptr; }
const std::string& Telemetry::error() const { return impl_->error; }

void Telemetry::status(const std::string& state, const std::string& message) {
  dds::DataWriter* w = impl_->writer(kStatusStream);
  if (!w) return;
  try {
    segnav_msgs::msg::dds_::Status_ msg;
    stamp(msg.header(), "");
    msg.state(state);
    msg.message(message);
    w->write(&msg);
  } catch (...) {
    impl_->write_failed(kStatusStream, std::current_exception());
  }
}

void Telemetry::episode(const EpisodeSample& s) {
  dds::DataWriter* w = impl_->writer(kEpisodeStream);
  if (!w) return;
  try {
    segnav_msgs::msg::dds_::Episode_ msg;
    stamp(msg.header(), "");
    msg.episode_id(s.episode_id);
    msg.scene(s.scene);
    msg.goal_category(s.goal_category);
    msg.success(s.success);
    msg.spl(s.spl);
    msg.soft_spl(s.soft_spl);
    msg.predicted_iou(s.predicted_iou);
    msg.baseline_iou(s.baseline_iou);
    msg.dts(s.dts);
    msg.steps(s.steps);
    msg.path_length(s.path_length);
    msg.collisions(s.collisions);
    w->write(&msg);
  } catch (...) {
    impl_->write_failed(kEpisodeStream, std::current_exception());
  }
}

void Telemetry::train(const TrainSample& s) {
  dds::DataWriter* w = impl_->writer(kTrainStream);
  if (!w) return;
  try {
    segnav_msgs::msg::dds_::Train_ msg;
    stamp(msg.header(), "");
    msg.step(s.step);
    msg.policy_loss(s.policy_loss);
    msg.value_loss(s.value_loss);
    msg.entropy(s.entropy);
    msg.total_loss(s.total_loss);
    msg.learning_rate(s.learning_rate);
    msg.steps_per_second(s.steps_per_second);
    w->write(&msg);
  } catch (...) {
    impl_->write_failed(kTrainStream, std::current_exception());
  }
}

void Telemetry::layout(const LayoutSample& s) {
  dds::DataWriter* w = impl_->writer(kLayoutStream);
  if (!w) return;
  try {
    segnav_msgs::msg::dds_::Layout_ msg;
    stamp(msg.header(), "");
    msg.episode_id(s.episode_id);
    msg.step(s.step);
    msg.layout_gap(s.layout_gap);
    msg.stde_active(s.stde_active);
    msg.goal_row(s.goal_row);
    msg.action_probs(s.action_probs);
    msg.counterfactual_probs(s.counterfactual_probs);
    w->write(&msg);
  } catch (...) {
    impl_->write_failed(kLayoutStream, std::current_exception());
  }
}

void Telemetry::pose(double x, double y, double z, double qx, double qy, double qz, double qw) {
  dds::DataWriter* w = impl_->writer(kPoseStream);
  if (!w) return;
  try {
    geometry_msgs::msg::dds_::PoseStamped_ msg;
    stamp(msg.header(), "map");
    msg.pose().position().x(x);
    msg.pose().position().y(y);
    msg.pose().position().z(z);
    msg.pose().orientation().x(qx);
    msg.pose().orientation().y(qy);
    msg.pose().orientation().z(qz);
    msg.pose().orientation().w(qw);
    w->write(&msg);
  } catch (...) {
    impl_->write_failed(kPoseStream, std::current_exception());
  }
}

bool Telemetry::image(const std::string& stream, int height, int width, const std::string& encoding,
                      const uint8_t* data, size_t bytes) {
  dds::DataWriter* w = impl_->image_writer("image/" + stream);
  if (!w || height <= 0 || width <= 0 || (!data && bytes > 0)) return false;
  const size_t channels = encoding == "rgb8" ? 3 : encoding == "mono8" ? 1 : 0;
  if (channels == 0 || bytes != static_cast<size_t>(height) * static_cast<size_t>(width) * channels) return false;
  {
    // Throttle before copying anything: callers may offer every rendered frame.
    std::lock_guard lock(impl_->image_mutex);
    const auto now = std::chrono::steady_clock::now();
    const auto period = std::chrono::duration<double>(1.0 / impl_->config.image_rate_hz);
    auto [it, first] = impl_->last_image.try_emplace(stream, now);
    if (!first) {
      if (now - it->second < period) return false;
      it->second = now;
    }
  }
  try {
    sensor_msgs::msg::dds_::Image_ msg;
    stamp(msg.header(), "camera");
    msg.height(static_cast<uint32_t>(height));
    msg.width(static_cast<uint32_t>(width));
    msg.encoding(encoding);
    msg.is_bigendian(0);
    msg.step(static_cast<uint32_t>(width * channels));
    msg.data().assign(data, data + bytes);
    return w->write(&msg);
  } catch (...) {
    impl_->write_failed("image/" + stream, std::current_exception());
    return false;
  }
}

void Telemetry::offer_image(const std::string& stream) { impl_->image_writer("image/" + stream); }

int Telemetry::subscribers(const std::string& stream) const {
  return impl_->matched(stream).current_count;
}

bool Telemetry::wait_for_subscriber(double seconds) const {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  for (;;) {
    for (const auto& [stream, writer] : impl_->writers)
      if (impl_->matched(stream).current_count > 0) return true;
    if (std::chrono::steady_clock::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

}  // namespace segnav::backend::telemetry
