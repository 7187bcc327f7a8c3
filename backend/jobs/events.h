// The worker -> server event stream: length-prefixed frames over a pipe.
//   u32 little-endian payload length | u8 type | payload
// kMetric: JSON {"kind", "step", "time", "values"}; kFrame: a WebSocket binary message as sent to
// viewers (u8 header length H, H bytes of JSON header, JPEG); kLog: one UTF-8 log line;
// kCheckpoint: JSON {"kind", "path", "step", "metrics"}, a checkpoint file the job wrote;
// kTrajectory: JSON {"episode_id", "scene_id", "cap", "trajectory"}, a finished episode's poses.
// kHello and kAck open and acknowledge a TCP stream (event_channel.h); a pipe never carries them.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace segnav::backend::jobs {

enum class EventType : std::uint8_t { kMetric = 1, kFrame = 2, kLog = 3, kCheckpoint = 4, kTrajectory = 5,
                                    kHello = 6, kAck = 7 };

struct Event {
  EventType type;
  std::string payload;
};

inline constexpr std::uint32_t kMaxEventBytes = 16u << 20;

std::string encode_event(EventType type, const std::string& payload);

// Accumulates bytes and yields complete events; a malformed length marks the stream broken.
class EventDecoder {
 public:
  void feed(const char* data, std::size_t size) { buffer_.append(data, size); }
  std::optional<Event> next();
  bool broken() const { return broken_; }

 private:
  std::string buffer_;
  std::size_t offset_ = 0;
  bool broken_ = false;
};

}  // namespace segnav::backend::jobs
