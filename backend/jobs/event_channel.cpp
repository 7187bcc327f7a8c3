#include "backend/jobs/event_channel.h"

#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <nlohmann/json.hpp>
#include <random>
#include <thread>

#include "sims/core/check.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kAckBatch = 32;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

}  // namespace

std::string random_hex(int bytes) {
  std::random_device device;
  static const char* digits = "0123456789abcdef";
  std::string out;
  for (int i = 0; i < bytes; ++i) {
    const unsigned v = device() & 0xFF;
    out.push_back(digits[v >> 4]);
    out.push_back(digits[v & 15]);
  }
  return out;
}

std::string host_name() {
  char name[256] = {};
  ::gethostname(name, sizeof name - 1);
  return name;
}

bool PipeEventSink::send(EventType type, const std::string& payload) {
  const std::string bytes = encode_event(type, payload);
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    written += static_cast<std::size_t>(n);
  }
  return true;
}

std::string encode_ack(std::uint64_t received) {
  std::string out(8, '\0');
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<char>((received >> (8 * i)) & 0xFF);
  return out;
}

std::optional<std::uint64_t> decode_ack(const std::string& payload) {
  if (payload.size() != 8) return std::nullopt;
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(payload[static_cast<std::size_t>(i)])) << (8 * i);
  return v;
}

TcpEventSink::TcpEventSink(TcpEventSinkConfig config) : config_(std::move(config)), stream_(random_hex(8)) {
  SEGNAV_CHECK(!config_.host.empty() && config_.port > 0 && config_.port < 65536,
               "the event server address must be host:port (SEGNAV_EVENT_ADDR)");
  std::lock_guard<std::mutex> lock(mutex_);
  // A refusal (wrong secret) is final; an unreachable server is retried until reconnect_s.
  if (const std::string error = connect_and_resend(config_.reconnect_s); !error.empty())
    throw Error("job " + std::to_string(config_.job) + ": cannot open the event stream to " + config_.host + ":" +
                std::to_string(config_.port) + ": " + error);
}

TcpEventSink::~TcpEventSink() {
  if (fd_ >= 0) ::close(fd_);
}

void TcpEventSink::connect_once() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  addrinfo* found = nullptr;
  const std::string port = std::to_string(config_.port);
  if (const int rc = ::getaddrinfo(config_.host.c_str(), port.c_str(), &hints, &found); rc != 0)
    throw Error("cannot resolve " + config_.host + ": " + gai_strerror(rc));
  int fd = -1;
  std::string error = "no address";
  for (addrinfo* a = found; a; a = a->ai_next) {
    fd = ::socket(a->ai_family, a->ai_socktype | SOCK_CLOEXEC, a->ai_protocol);
    if (fd < 0) continue;
    if (::connect(fd, a->ai_addr, a->ai_addrlen) == 0) break;
    error = std::strerror(errno);
    ::close(fd);
    fd = -1;
  }
  ::freeaddrinfo(found);
  if (fd < 0) throw Error(error);
  const int one = 1;
  ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
  fd_ = fd;
  from_server_ = EventDecoder();
  const nlohmann::json hello = {{"job", config_.job}, {"secret", config_.secret}, {"stream", stream_},
                                {"pid", static_cast<long long>(::getpid())}, {"host", host_name()}};
  if (!write_all(encode_event(EventType::kHello, hello.dump()))) throw Error("the server closed the connection");
  // The answer: how many of this stream's events the server holds.
  const auto start = Clock::now();
  std::array<char, 4096> buffer{};
  while (seconds_since(start) < 10) {
    if (auto e = from_server_.next()) {
      if (e->type != EventType::kHello) throw Error("the server answered the hello with event type " + std::to_string(int(e->type)));
      const auto reply = nlohmann::json::parse(e->payload, nullptr, false);
      if (!reply.is_object() || !reply.value("ok", false)) {
        ::close(fd_);
        fd_ = -1;
        throw Error("the server refused the stream: " +
                    (reply.is_object() ? reply.value("error", std::string("no reason given")) : e->payload));
      }
      const std::uint64_t next = reply.value("next", std::uint64_t{0});
      if (next > acked_) acked_ = next;
      drop_acknowledged();
      ++connections_;
      // Everything the server lacks, again and in order.
      for (const auto& bytes : unacked_)
        if (!write_all(bytes)) throw Error("the connection broke while resending");
      return;
    }
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, 500) <= 0) continue;
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), 0);
    if (n <= 0) throw Error("the server closed the connection during the handshake");
    from_server_.feed(buffer.data(), static_cast<std::size_t>(n));
  }
  throw Error("no answer to the hello within 10 s");
}

bool TcpEventSink::write_all(const std::string& bytes) {
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + written, bytes.size() - written, MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    written += static_cast<std::size_t>(n);
  }
  return true;
}

void TcpEventSink::read_acks(int timeout_ms) {
  if (fd_ < 0) return;
  std::array<char, 4096> buffer{};
  while (true) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) break;
    const ssize_t n = ::recv(fd_, buffer.data(), buffer.size(), MSG_DONTWAIT);
    if (n <= 0) {
      if (n < 0 && (errno == EAGAIN || errno == EINTR)) break;
      ::close(fd_);  // the server closed its end: reconnect on the next send
      fd_ = -1;
      break;
    }
    from_server_.feed(buffer.data(), static_cast<std::size_t>(n));
    timeout_ms = 0;
  }
  while (auto e = from_server_.next())
    if (e->type == EventType::kAck)
      if (auto v = decode_ack(e->payload); v && *v > acked_) acked_ = *v;
  drop_acknowledged();
}

void TcpEventSink::drop_acknowledged() {
  while (!unacked_.empty() && first_unacked_ < acked_) {
    unacked_bytes_ -= unacked_.front().size();
    unacked_.pop_front();
    ++first_unacked_;
  }
}

std::string TcpEventSink::connect_and_resend(double give_up_after_s) {
  const auto start = Clock::now();
  while (true) {
    try {
      connect_once();
      return "";
    } catch (const Error& e) {
      const std::string error = e.what();
      if (error.find("refused the stream") != std::string::npos || seconds_since(start) > give_up_after_s) return error;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

bool TcpEventSink::send(EventType type, const std::string& payload) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (broken_) return false;
  std::string bytes = encode_event(type, payload);
  unacked_bytes_ += bytes.size();
  unacked_.push_back(std::move(bytes));
  // Acknowledgements are read every kAckBatch events (a poll per event halves the stream's rate),
  // and whenever too much is kept.
  if (unacked_.size() % kAckBatch == 0 || unacked_bytes_ > config_.max_unacked_bytes) read_acks(0);
  // Too much unacknowledged: wait for the server to catch up (it may be reconnecting).
  const auto start = Clock::now();
  while (unacked_bytes_ > config_.max_unacked_bytes && fd_ >= 0 && seconds_since(start) < config_.reconnect_s)
    read_acks(100);
  if (fd_ >= 0 && write_all(unacked_.back())) return true;
  // Lost: reconnect; the handshake resends everything unacknowledged, this event included.
  if (connect_and_resend(config_.reconnect_s).empty()) return true;
  broken_ = true;
  return false;
}

bool TcpEventSink::flush(double timeout_s) {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto start = Clock::now();
  while (!broken_ && !unacked_.empty() && seconds_since(start) < timeout_s) {
    if (fd_ < 0 && !connect_and_resend(timeout_s - seconds_since(start)).empty()) break;
    read_acks(100);
  }
  return unacked_.empty();
}

void TcpEventSink::break_connection() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (fd_ >= 0) {
    ::shutdown(fd_, SHUT_RDWR);
    ::close(fd_);
    fd_ = -1;
  }
}

std::uint64_t TcpEventSink::acknowledged() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return acked_;
}

std::unique_ptr<EventSink> event_sink_from_environment(std::int64_t job) {
  if (const char* addr = std::getenv("SEGNAV_EVENT_ADDR"); addr && *addr) {
    const std::string text = addr;
    const auto colon = text.rfind(':');
    SEGNAV_CHECK(colon != std::string::npos && colon > 0, "SEGNAV_EVENT_ADDR must be host:port, not '" + text + "'");
    TcpEventSinkConfig c;
    c.host = text.substr(0, colon);
    if (c.host.size() > 2 && c.host.front() == '[' && c.host.back() == ']') c.host = c.host.substr(1, c.host.size() - 2);
    c.port = std::atoi(text.c_str() + colon + 1);
    c.job = job;
    const char* secret = std::getenv("SEGNAV_EVENT_SECRET");
    SEGNAV_CHECK(secret && *secret, "SEGNAV_EVENT_ADDR is set but SEGNAV_EVENT_SECRET is not");
    c.secret = secret;
    return std::make_unique<TcpEventSink>(c);
  }
  if (const char* fd = std::getenv("SEGNAV_EVENT_FD"); fd && *fd) return std::make_unique<PipeEventSink>(std::atoi(fd));
  return nullptr;
}

}  // namespace segnav::backend::jobs
