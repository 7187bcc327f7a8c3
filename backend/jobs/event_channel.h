// The worker's end of the event stream (events.h): where JobContext writes what the server should
// see. Two ways back:
//   PipeEventSink  a pipe from the server that spawned the worker (the local executor);
//   TcpEventSink   a TCP connection back to the server, for a worker on another node (the Slurm
//                  executor). It opens with a hello carrying the job's secret; the server answers
//                  with how many of this stream's events it already holds, and acknowledges as it
//                  reads. Unacknowledged events are kept, and after a lost connection the sink
//                  reconnects and sends them again from the first the server lacks: events keep
//                  their order and none is lost or stored twice.
//
// TCP handshake, in the events.h framing:
//   worker -> server  kHello {"job", "secret", "stream", "pid", "host"}  (stream: random per process)
//   server -> worker  kHello {"ok": true, "next": N} | {"ok": false, "error": "..."} (then closed)
//   server -> worker  kAck, payload u64 little-endian: events of this stream received so far
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <optional>
#include <string>

#include "backend/jobs/events.h"

namespace segnav::backend::jobs {

class EventSink {
 public:
  virtual ~EventSink() = default;
  // One encoded event; false when the server cannot be reached any more (the job should stop).
  virtual bool send(EventType type, const std::string& payload) = 0;
  // Waits up to timeout_s until the server holds every event sent; false if it does not.
  virtual bool flush(double timeout_s) { (void)timeout_s; return true; }
};

class PipeEventSink : public EventSink {
 public:
  explicit PipeEventSink(int fd) : fd_(fd) {}
  bool send(EventType type, const std::string& payload) override;

 private:
  int fd_;
};

struct TcpEventSinkConfig {
  std::string host;
  int port = 0;
  std::int64_t job = 0;
  std::string secret;
  double reconnect_s = 60;                     // how long a lost server is retried before giving up
  std::size_t max_unacked_bytes = 64u << 20;   // beyond this, sending waits for acknowledgements
};

class TcpEventSink : public EventSink {
 public:
  // Connects and shakes hands; throws segnav::Error when the server refuses or cannot be reached
  // within reconnect_s.
  explicit TcpEventSink(TcpEventSinkConfig config);
  ~TcpEventSink() override;
  bool send(EventType type, const std::string& payload) override;
  bool flush(double timeout_s) override;

  // For tests: closes the socket as a network failure would; the next send reconnects.
  void break_connection();
  std::uint64_t acknowledged() const;
  int connections() const { return connections_; }

 private:
  // Connects (the handshake resends what the server lacks), retrying until give_up_after_s or a
  // refusal; "" when connected, else the last error.
  std::string connect_and_resend(double give_up_after_s);
  void connect_once();            // throws on failure
  bool write_all(const std::string& bytes);
  void read_acks(int timeout_ms);  // consumes acknowledgements that arrived
  void drop_acknowledged();

  TcpEventSinkConfig config_;
  std::string stream_;
  mutable std::mutex mutex_;
  int fd_ = -1;
  std::uint64_t first_unacked_ = 0;  // sequence number of unacked_.front()
  std::uint64_t acked_ = 0;           // events the server holds
  std::deque<std::string> unacked_;   // encoded events first_unacked_, first_unacked_ + 1, ...
  std::size_t unacked_bytes_ = 0;
  EventDecoder from_server_;
  bool broken_ = false;
  int connections_ = 0;
};

// The sink named by the environment: SEGNAV_EVENT_ADDR (host:port) with SEGNAV_EVENT_SECRET, or
// SEGNAV_EVENT_FD; null when neither is set (events are dropped: a job run by hand). Throws when
// the TCP server refuses or cannot be reached.
std::unique_ptr<EventSink> event_sink_from_environment(std::int64_t job);

// This machine's host name (what a worker names in its hello and its log).
std::string host_name();
// `bytes` random bytes as lowercase hex (stream ids, per-job secrets).
std::string random_hex(int bytes);

// The payloads of the handshake and acknowledgement frames.
std::string encode_ack(std::uint64_t received);
std::optional<std::uint64_t> decode_ack(const std::string& payload);

}  // namespace segnav::backend::jobs
