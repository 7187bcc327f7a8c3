// Internal to segnav_telemetry: topic naming, QoS and participant set-up shared by the publisher
// (telemetry.cpp) and the subscriber tools (telemetry_echo.cpp), so that both sides always match.
#pragma once

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <string>
#include <vector>

namespace segnav::backend::telemetry::detail {

inline constexpr const char* kTopicPrefix = "rt/segnav/";  // "rt/" is ROS 2's topic prefix
// Deep enough that a late subscriber gets every status/episode/train sample of a job so far.
inline constexpr int kHistoryDepth = 5000;
inline constexpr int kSensorDepth = 5;  // ROS 2's sensor data profile

// All streams a job publishes, in a fixed order.
const std::vector<std::string>& all_streams();
// status, episode, train: RELIABLE + TRANSIENT_LOCAL + KEEP_LAST(kHistoryDepth).
// pose, image/*: BEST_EFFORT + VOLATILE + KEEP_LAST(kSensorDepth).
bool is_history_stream(const std::string& stream);

std::string topic_name(const std::string& job, const std::string& stream);
// "rt/segnav/<job>/<stream>" -> job, stream; false if the topic is not a segnav one.
bool parse_topic(const std::string& topic, std::string* job, std::string* stream);
// "/segnav/0/episode" and "segnav_msgs/msg/Episode" for "segnav_msgs::msg::dds_::Episode_".
std::string ros_topic_name(const std::string& topic);
std::string ros_type_name(const std::string& dds_type);

eprosima::fastdds::dds::DomainParticipantQos participant_qos(const std::string& name, bool localhost_only);
eprosima::fastdds::dds::DataWriterQos writer_qos(const std::string& stream);
eprosima::fastdds::dds::DataReaderQos reader_qos(const std::string& stream);

}  // namespace segnav::backend::telemetry::detail
