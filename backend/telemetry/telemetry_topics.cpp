// Topic naming, QoS and participant set-up (see telemetry_topics.h).
#include "backend/telemetry/telemetry_topics.h"

#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastdds/rtps/transport/shared_mem/SharedMemTransportDescriptor.h>
#include <memory>

namespace segnav::backend::telemetry::detail {

namespace dds = eprosima::fastdds::dds;

const std::vector<std::string>& all_streams() {
  static const std::vector<std::string> streams = {"status", "episode", "train",
                                                   "pose", "layout", "image/rgb", "image/goal_mask",
                                                   "image/predicted_mask"};
  return streams;
}

bool is_history_stream(const std::string& stream) {
  return stream == "status" || stream == "episode" || stream == "train";
}

std::string topic_name(const std::string& job, const std::string& stream) {
  return kTopicPrefix + job + "/" + stream;
}

bool parse_topic(const std::string& topic, std::string* job, std::string* stream) {
  const std::string prefix = kTopicPrefix;
  if (topic.rfind(prefix, 0) != 0) return false;
  const size_t slash = topic.find('/', prefix.size());
  if (slash == std::string::npos || slash == prefix.size() || slash + 1 == topic.size()) return false;
  if (job) *job = topic.substr(prefix.size(), slash - prefix.size());
  if (stream) *stream = topic.substr(slash + 1);
  return true;
}

std::string ros_topic_name(const std::string& topic) {
  return topic.rfind("rt/", 0) == 0 ? topic.substr(2) : topic;
}

std::string ros_type_name(const std::string& dds_type) {
  // pkg::msg::dds_::Name_ -> pkg/msg/Name
  const std::string dds_part = "::dds_::";
  const size_t at = dds_type.find(dds_part);
  if (at == std::string::npos || dds_type.back() != '_') return dds_type;
  const std::string scoped =
      dds_type.substr(0, at) + "::" + dds_type.substr(at + dds_part.size(), dds_type.size() - at - dds_part.size() - 1);
  std::string out;
  for (size_t i = 0; i < scoped.size(); ++i) {
    if (scoped.compare(i, 2, "::") == 0) {
      out += '/';
      ++i;
    } else {
      out += scoped[i];
    }
  }
  return out;
}

dds::DomainParticipantQos participant_qos(const std::string& name, bool localhost_only) {
  dds::DomainParticipantQos qos = dds::PARTICIPANT_QOS_DEFAULT;
  qos.name(name);
  if (localhost_only) {
    // The same as ROS_LOCALHOST_ONLY=1 does in rmw_fastrtps: shared memory between processes on
    // this host, UDP only on the loopback interface (so nothing leaves the machine).
    auto udp = std::make_shared<eprosima::fastdds::rtps::UDPv4TransportDescriptor>();
    udp->interfaceWhiteList.emplace_back("127.0.0.1");
    auto shm = std::make_shared<eprosima::fastdds::rtps::SharedMemTransportDescriptor>();
    qos.transport().use_builtin_transports = false;
    qos.transport().user_transports.push_back(shm);
    qos.transport().user_transports.push_back(udp);
  }
  return qos;
}

namespace {

template <class Qos>
void set_stream_qos(Qos& qos, const std::string& stream) {
  if (is_history_stream(stream)) {
    qos.reliability().kind = dds::RELIABLE_RELIABILITY_QOS;
    qos.durability().kind = dds::TRANSIENT_LOCAL_DURABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = kHistoryDepth;
    // The defaults (max_samples_per_instance 400) would cap the history below its depth. The
    // samples are allocated as they come (allocated_samples is the initial pool only).
    qos.resource_limits().max_samples = kHistoryDepth;
    qos.resource_limits().max_instances = 1;
    qos.resource_limits().max_samples_per_instance = kHistoryDepth;
    qos.resource_limits().allocated_samples = 64;
  } else {
    qos.reliability().kind = dds::BEST_EFFORT_RELIABILITY_QOS;
    qos.durability().kind = dds::VOLATILE_DURABILITY_QOS;
    qos.history().kind = dds::KEEP_LAST_HISTORY_QOS;
    qos.history().depth = kSensorDepth;
  }
  // Images and strings are unbounded: let sample buffers grow to the largest sample seen.
  qos.endpoint().history_memory_policy = eprosima::fastrtps::rtps::PREALLOCATED_WITH_REALLOC_MEMORY_MODE;
}

}  // namespace

dds::DataWriterQos writer_qos(const std::string& stream) {
  dds::DataWriterQos qos = dds::DATAWRITER_QOS_DEFAULT;
  set_stream_qos(qos, stream);
  return qos;
}

dds::DataReaderQos reader_qos(const std::string& stream) {
  dds::DataReaderQos qos = dds::DATAREADER_QOS_DEFAULT;
  set_stream_qos(qos, stream);
  return qos;
}

}  // namespace segnav::backend::telemetry::detail
