// Discovery-driven subscribers for the telemetry tools (see telemetry_echo.h).
#include "backend/telemetry/telemetry_echo.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/DomainParticipantListener.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/DataReaderListener.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/topic/Topic.hpp>
#include <fastdds/dds/topic/TypeSupport.hpp>

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <thread>

#include "EpisodePubSubTypes.h"
#include "ImagePubSubTypes.h"
#include "PoseStampedPubSubTypes.h"
#include "StatusPubSubTypes.h"
#include "LayoutPubSubTypes.h"
#include "TrainPubSubTypes.h"
#include "backend/telemetry/telemetry_topics.h"
#include "sims/core/check.h"

namespace segnav::backend::telemetry {

namespace dds = eprosima::fastdds::dds;
using json = nlohmann::ordered_json;

namespace {

json to_json(const std_msgs::msg::dds_::Header_& h) {
  return {{"stamp", {{"sec", h.stamp().sec()}, {"nanosec", h.stamp().nanosec()}}}, {"frame_id", h.frame_id()}};
}
json to_json(const segnav_msgs::msg::dds_::Status_& m) {
  return {{"header", to_json(m.header())}, {"state", m.state()}, {"message", m.message()}};
}
json to_json(const segnav_msgs::msg::dds_::Episode_& m) {
  return {{"header", to_json(m.header())}, {"episode_id", m.episode_id()}, {"scene", m.scene()},
          {"goal_category", m.goal_category()}, {"success", m.success()}, {"spl", m.spl()},
          {"soft_spl", m.soft_spl()}, {"dts", m.dts()}, {"steps", m.steps()},
          {"path_length", m.path_length()}, {"collisions", m.collisions()}, {"predicted_iou", m.predicted_iou()},
          {"baseline_iou", m.baseline_iou()}};
}
json to_json(const segnav_msgs::msg::dds_::Train_& m) {
  return {{"header", to_json(m.header())}, {"step", m.step()}, {"policy_loss", m.policy_loss()},
          {"value_loss", m.value_loss()}, {"entropy", m.entropy()}, {"total_loss", m.total_loss()},
          {"learning_rate", m.learning_rate()}, {"steps_per_second", m.steps_per_second()}};
}
json to_json(const segnav_msgs::msg::dds_::Layout_& m) {
  return {{"header", to_json(m.header())}, {"episode_id", m.episode_id()}, {"step", m.step()},
          {"layout_gap", m.layout_gap()}, {"stde_active", m.stde_active()}, {"goal_row", m.goal_row()},
          {"action_probs", m.action_probs()}, {"counterfactual_probs", m.counterfactual_probs()}};
}
json to_json(const geometry_msgs::msg::dds_::PoseStamped_& m) {
  const auto& p = m.pose().position();
  const auto& q = m.pose().orientation();
  return {{"header", to_json(m.header())},
          {"pose",
           {{"position", {{"x", p.x()}, {"y", p.y()}, {"z", p.z()}}},
            {"orientation", {{"x", q.x()}, {"y", q.y()}, {"z", q.z()}, {"w", q.w()}}}}}};
}
json to_json(const sensor_msgs::msg::dds_::Image_& m) {
  return {{"header", to_json(m.header())}, {"height", m.height()}, {"width", m.width()},
          {"encoding", m.encoding()}, {"is_bigendian", m.is_bigendian()}, {"step", m.step()},
          {"data_length", m.data().size()}};
}

using Sink = std::function<void(EchoSample&&)>;

class ReaderBase : public dds::DataReaderListener {
 public:
  virtual ~ReaderBase() = default;
};

template <class Message>
class Reader : public ReaderBase {
 public:
  Reader(std::string topic, Sink sink) : topic_(std::move(topic)), sink_(std::move(sink)) {}
  void on_data_available(dds::DataReader* reader) override {
    Message msg;
    dds::SampleInfo info;
    while (reader->take_next_sample(&msg, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
      if (!info.valid_data) continue;
      EchoSample sample;
      sample.received = std::chrono::system_clock::now();
      sample.topic = topic_;
      sample.message = to_json(msg);
      sink_(std::move(sample));
    }
  }

 private:
  std::string topic_;
  Sink sink_;
};

// The message types the tools understand, by DDS type name.
struct KnownType {
  std::function<dds::TypeSupport()> type;
  std::function<std::unique_ptr<ReaderBase>(const std::string&, Sink)> reader;
};

template <class PubSub, class Message>
KnownType known() {
  return {[] { return dds::TypeSupport(new PubSub()); },
          [](const std::string& topic, Sink sink) { return std::make_unique<Reader<Message>>(topic, std::move(sink)); }};
}

const std::map<std::string, KnownType>& known_types() {
  static const std::map<std::string, KnownType> types = {
      {"segnav_msgs::msg::dds_::Status_", known<segnav_msgs::msg::dds_::Status_PubSubType, segnav_msgs::msg::dds_::Status_>()},
      {"segnav_msgs::msg::dds_::Episode_", known<segnav_msgs::msg::dds_::Episode_PubSubType, segnav_msgs::msg::dds_::Episode_>()},
      {"segnav_msgs::msg::dds_::Train_", known<segnav_msgs::msg::dds_::Train_PubSubType, segnav_msgs::msg::dds_::Train_>()},
      {"segnav_msgs::msg::dds_::Layout_", known<segnav_msgs::msg::dds_::Layout_PubSubType, segnav_msgs::msg::dds_::Layout_>()},
      {"geometry_msgs::msg::dds_::PoseStamped_",
       known<geometry_msgs::msg::dds_::PoseStamped_PubSubType, geometry_msgs::msg::dds_::PoseStamped_>()},
      {"sensor_msgs::msg::dds_::Image_", known<sensor_msgs::msg::dds_::Image_PubSubType, sensor_msgs::msg::dds_::Image_>()},
  };
  return types;
}

struct Discovered {
  std::string topic;
  std::string type;
  int delta = 0;  // +1 discovered, -1 removed
};

// Queues discovered writers; entities are created on the caller's thread, never in the callback.
class DiscoveryListener : public dds::DomainParticipantListener {
 public:
  void on_publisher_discovery(dds::DomainParticipant*, eprosima::fastrtps::rtps::WriterDiscoveryInfo&& info) override {
    using Status = eprosima::fastrtps::rtps::WriterDiscoveryInfo::DISCOVERY_STATUS;
    int delta = 0;
    if (info.status == Status::DISCOVERED_WRITER) delta = 1;
    else if (info.status == Status::REMOVED_WRITER) delta = -1;
    else return;
    std::string topic = info.info.topicName().to_string();
    if (!detail::parse_topic(topic, nullptr, nullptr)) return;
    {
      std::lock_guard lock(mutex);
      queue.push_back({std::move(topic), info.info.typeName().to_string(), delta});
    }
    cv.notify_all();
  }

  std::mutex mutex;
  std::condition_variable cv;
  std::deque<Discovered> queue;
};

class Participant {
 public:
  Participant(int domain, bool localhost_only, dds::DomainParticipantListener* listener) {
    SEGNAV_CHECK(domain >= 0 && domain <= 232, "DDS domain " + std::to_string(domain) + " is outside 0..232");
    participant_ = dds::DomainParticipantFactory::get_instance()->create_participant(
        domain, detail::participant_qos("segnav/tool", localhost_only), listener, dds::StatusMask::none());
    SEGNAV_CHECK(participant_, "could not create a DDS participant on domain " + std::to_string(domain) +
                                   " (see the Fast DDS log above)");
  }
  ~Participant() {
    participant_->delete_contained_entities();
    dds::DomainParticipantFactory::get_instance()->delete_participant(participant_);
  }
  dds::DomainParticipant* get() const { return participant_; }

 private:
  dds::DomainParticipant* participant_ = nullptr;
};

bool wanted(const EchoOptions& options, const std::string& topic) {
  std::string job, stream;
  if (!detail::parse_topic(topic, &job, &stream)) return false;
  return (options.job.empty() || options.job == job) && (options.stream.empty() || options.stream == stream);
}

}  // namespace

int echo(const EchoOptions& options, const std::function<void(const EchoSample&)>& on_sample,
         const std::atomic<bool>* stop, const std::function<void()>& on_listening) {
  using Clock = std::chrono::steady_clock;
  DiscoveryListener discovery;
  std::mutex sink_mutex;
  int delivered = 0;
  std::atomic<bool> done{false};
  std::atomic<int64_t> last_sample_ns{0};  // steady clock; 0 = none yet
  const Sink sink = [&](EchoSample&& sample) {
    std::lock_guard lock(sink_mutex);
    if (done) return;
    on_sample(sample);
    ++delivered;
    last_sample_ns = Clock::now().time_since_epoch().count();
    if (options.count > 0 && delivered >= options.count) done = true;
  };

  // Readers (listeners) must outlive the participant's entities: declared before it.
  std::vector<std::unique_ptr<ReaderBase>> readers;
  Participant participant(options.domain, options.localhost_only, &discovery);
  dds::Subscriber* subscriber = participant.get()->create_subscriber(dds::SUBSCRIBER_QOS_DEFAULT);
  SEGNAV_CHECK(subscriber, "could not create a DDS subscriber");
  std::set<std::string> subscribed;
  if (on_listening) on_listening();

  const auto start = Clock::now();
  while (!done && !(stop && *stop)) {
    const auto now = Clock::now();
    if (options.timeout_s > 0 && now - start >= std::chrono::duration<double>(options.timeout_s)) break;
    const int64_t last = last_sample_ns;
    if (options.idle_timeout_s > 0 && last != 0 &&
        now - Clock::time_point(Clock::duration(last)) >= std::chrono::duration<double>(options.idle_timeout_s))
      break;
    std::deque<Discovered> found;
    {
      std::unique_lock lock(discovery.mutex);
      discovery.cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return !discovery.queue.empty(); });
      found.swap(discovery.queue);
    }
    for (const Discovered& d : found) {
      if (d.delta <= 0 || subscribed.count(d.topic) || !wanted(options, d.topic)) continue;
      auto known = known_types().find(d.type);
      if (known == known_types().end()) continue;  // a segnav topic of a type this build does not know
      std::string job, stream;
      detail::parse_topic(d.topic, &job, &stream);
      dds::TypeSupport type = known->second.type();
      type.register_type(participant.get());
      dds::Topic* topic = participant.get()->create_topic(d.topic, d.type, dds::TOPIC_QOS_DEFAULT);
      if (!topic) continue;
      readers.push_back(known->second.reader(d.topic, sink));
      if (subscriber->create_datareader(topic, detail::reader_qos(stream), readers.back().get())) subscribed.insert(d.topic);
    }
  }
  {
    std::lock_guard lock(sink_mutex);
    done = true;  // no more deliveries while the participant goes down
  }
  return delivered;
}

std::vector<TopicInfo> list_topics(int domain, double wait_s, bool localhost_only) {
  DiscoveryListener discovery;
  std::map<std::string, TopicInfo> topics;
  {
    Participant participant(domain, localhost_only, &discovery);
    std::this_thread::sleep_for(std::chrono::duration<double>(wait_s));
  }
  std::lock_guard lock(discovery.mutex);
  for (const Discovered& d : discovery.queue) {
    TopicInfo& info = topics[d.topic];
    info.topic = d.topic;
    info.type = d.type;
    info.writers += d.delta;
  }
  std::vector<TopicInfo> out;
  for (auto& [name, info] : topics)
    if (info.writers > 0) out.push_back(info);
  return out;
}

}  // namespace segnav::backend::telemetry
