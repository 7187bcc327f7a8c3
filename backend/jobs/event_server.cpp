#include "backend/jobs/event_server.h"

#include <array>
#include <deque>
#include <nlohmann/json.hpp>

#include "backend/jobs/event_channel.h"
#include "sims/core/check.h"

namespace segnav::backend::jobs {

namespace asio = boost::asio;
using tcp = asio::ip::tcp;

struct EventServer::Connection {
  explicit Connection(asio::io_context& io) : socket(io), hello_timer(io) {}
  tcp::socket socket;
  asio::steady_timer hello_timer;
  EventDecoder decoder;
  std::array<char, 1 << 16> buffer{};
  std::deque<std::string> outbox;
  std::int64_t job = -1;  // set by an accepted hello
  std::string peer;
  bool closing = false;
};

namespace {

// Equal strings, in time that does not depend on where they differ.
bool same_secret(const std::string& a, const std::string& b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size() && i < b.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
}

}  // namespace

EventServer::EventServer(asio::io_context& io, const std::string& bind_host, int port, EventServerCallbacks callbacks)
    : io_(io), acceptor_(io), callbacks_(std::move(callbacks)) {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(bind_host, ec);
  SEGNAV_CHECK(!ec, "the event server's bind address '" + bind_host + "' is not an IP address");
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(port));
  acceptor_.open(endpoint.protocol(), ec);
  if (!ec) acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) acceptor_.bind(endpoint, ec);
  if (!ec) acceptor_.listen(asio::socket_base::max_listen_connections, ec);
  SEGNAV_CHECK(!ec, "cannot listen for worker event streams on " + bind_host + ":" + std::to_string(port) + ": " +
                        ec.message());
  accept();
}

EventServer::~EventServer() {
  boost::system::error_code ec;
  acceptor_.close(ec);
  // Handlers still queued find their connection closing and leave this object alone.
  for (auto& [id, e] : expected_)
    if (e.connection) {
      e.connection->closing = true;
      e.connection->socket.close(ec);
    }
  for (const auto& c : pending_) {
    c->closing = true;
    c->hello_timer.cancel();
    c->socket.close(ec);
  }
}

int EventServer::port() const { return acceptor_.local_endpoint().port(); }

void EventServer::expect(std::int64_t job, const std::string& secret) {
  retired_.erase(job);
  expected_[job] = Expected{secret, "", 0, nullptr};
}

void EventServer::retire(std::int64_t job) {
  const auto it = expected_.find(job);
  if (it == expected_.end()) return;
  if (it->second.connection) {
    it->second.connection->closing = true;
    boost::system::error_code ec;
    it->second.connection->socket.close(ec);
  }
  expected_.erase(it);
  retired_.insert(job);
}

bool EventServer::connected(std::int64_t job) const {
  const auto it = expected_.find(job);
  return it != expected_.end() && it->second.connection != nullptr;
}

void EventServer::accept() {
  auto c = std::make_shared<Connection>(io_);
  acceptor_.async_accept(c->socket, [this, c](const boost::system::error_code& ec) {
    if (ec == asio::error::operation_aborted) return;
    if (!ec) {
      boost::system::error_code ignored;
      const auto remote = c->socket.remote_endpoint(ignored);
      c->peer = remote.address().to_string() + ":" + std::to_string(remote.port());
      c->socket.set_option(tcp::no_delay(true), ignored);
      pending_.insert(c);
      // A connection that says nothing is dropped.
      c->hello_timer.expires_after(std::chrono::seconds(10));
      c->hello_timer.async_wait([this, c](const boost::system::error_code& tec) {
        if (!tec && c->job < 0 && !c->closing) refuse(c, "no hello within 10 s");
      });
      read(c);
    }
    accept();
  });
}

void EventServer::read(const std::shared_ptr<Connection>& c) {
  c->socket.async_read_some(asio::buffer(c->buffer), [this, c](const boost::system::error_code& ec, std::size_t n) {
    // A connection closed on purpose (refused, replaced, retired, or the server going away) is
    // done with; its handler touches nothing else.
    if (c->closing) return;
    if (n > 0) {
      c->decoder.feed(c->buffer.data(), n);
      std::vector<Event> events;
      while (auto e = c->decoder.next()) {
        if (c->job < 0) {
          if (e->type != EventType::kHello) {
            refuse(c, "the stream did not open with a hello");
            return;
          }
          on_hello(c, *e);
          if (c->closing) return;
          continue;
        }
        if (e->type == EventType::kHello || e->type == EventType::kAck) continue;
        events.push_back(std::move(*e));
      }
      if (c->decoder.broken()) {
        if (callbacks_.log) callbacks_.log("event stream from " + c->peer + ": malformed frame; connection closed");
        closed(c);
        return;
      }
      if (!events.empty()) {
        auto it = expected_.find(c->job);
        if (it == expected_.end() || it->second.connection != c) return;  // retired or replaced meanwhile
        it->second.received += events.size();
        const std::uint64_t received = it->second.received;
        const std::int64_t job = c->job;
        if (callbacks_.events) callbacks_.events(job, events);
        // Acknowledged only once handled (the metrics are in the store).
        write(c, encode_event(EventType::kAck, encode_ack(received)));
      }
    }
    if (ec) {
      closed(c);
      return;
    }
    read(c);
  });
}

void EventServer::on_hello(const std::shared_ptr<Connection>& c, const Event& hello) {
  const auto j = nlohmann::json::parse(hello.payload, nullptr, false);
  if (!j.is_object() || !j.contains("job") || !j["job"].is_number_integer() || !j.contains("secret") ||
      !j["secret"].is_string() || !j.contains("stream") || !j["stream"].is_string()) {
    refuse(c, "malformed hello");
    return;
  }
  const std::int64_t job = j["job"].get<std::int64_t>();
  const std::string secret = j["secret"].get<std::string>(), stream = j["stream"].get<std::string>();
  const std::string who = "job " + std::to_string(job) + " from " + c->peer + " (host " + j.value("host", "?") +
                          ", pid " + std::to_string(j.value("pid", 0)) + ")";
  if (retired_.count(job)) {
    refuse(c, "job " + std::to_string(job) + " has ended; its secret is not accepted again (" + who + ")");
    return;
  }
  auto it = expected_.find(job);
  if (it == expected_.end()) {
    refuse(c, "job " + std::to_string(job) + " is not running on this server (" + who + ")");
    return;
  }
  if (!same_secret(secret, it->second.secret)) {
    refuse(c, "wrong secret for job " + std::to_string(job) + " (" + who + ")");
    return;
  }
  Expected& e = it->second;
  if (e.connection && e.connection != c) {
    e.connection->closing = true;
    boost::system::error_code ec;
    e.connection->socket.close(ec);
  }
  if (e.stream != stream) {
    if (!e.stream.empty() && callbacks_.log) callbacks_.log("event stream: a new stream for " + who + " replaces the last");
    e.stream = stream;
    e.received = 0;
  } else if (callbacks_.log) {
    callbacks_.log("event stream: " + who + " reconnected; it resends from event " + std::to_string(e.received));
  }
  e.connection = c;
  c->job = job;
  c->hello_timer.cancel();
  pending_.erase(c);
  write(c, encode_event(EventType::kHello, nlohmann::json{{"ok", true}, {"next", e.received}}.dump()));
  if (callbacks_.connection) callbacks_.connection(job, true);
}

void EventServer::refuse(const std::shared_ptr<Connection>& c, const std::string& reason) {
  if (callbacks_.log) callbacks_.log("event stream refused: " + reason);
  c->closing = true;
  c->hello_timer.cancel();
  pending_.erase(c);
  // The reason goes back to the worker, then the connection closes.
  auto bytes = std::make_shared<std::string>(encode_event(EventType::kHello, nlohmann::json{{"ok", false}, {"error", reason}}.dump()));
  asio::async_write(c->socket, asio::buffer(*bytes), [c, bytes](const boost::system::error_code&, std::size_t) {
    boost::system::error_code ec;
    c->socket.shutdown(tcp::socket::shutdown_both, ec);
    c->socket.close(ec);
  });
}

void EventServer::write(const std::shared_ptr<Connection>& c, std::string bytes) {
  c->outbox.push_back(std::move(bytes));
  if (c->outbox.size() > 1) return;  // a write is in flight; it continues with this one
  auto next = [this, c](auto& self) -> void {
    asio::async_write(c->socket, asio::buffer(c->outbox.front()), [this, c, self](const boost::system::error_code& ec, std::size_t) {
      if (ec) return;  // the read side notices and closes
      c->outbox.pop_front();
      if (!c->outbox.empty()) self(self);
    });
  };
  next(next);
}

void EventServer::closed(const std::shared_ptr<Connection>& c) {
  pending_.erase(c);
  boost::system::error_code ec;
  c->socket.close(ec);
  if (c->job < 0) return;
  const auto it = expected_.find(c->job);
  if (it != expected_.end() && it->second.connection == c) {
    it->second.connection = nullptr;
    if (callbacks_.connection) callbacks_.connection(c->job, false);
  }
}

}  // namespace segnav::backend::jobs
