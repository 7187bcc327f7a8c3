// The server's end of the TCP event streams (event_channel.h): workers on other nodes connect
// back here. A job is expected with its secret when it is submitted to the cluster; a stream that
// opens with a wrong secret, with the secret of a job that has ended (reused), or for a job the
// server does not expect is refused with the reason, and the refusal is logged. The server counts
// each stream's events, acknowledges them as it reads, and on a reconnect of the same stream
// answers with the count it holds, so the worker resends only what is missing. A new stream for a
// job (the job restarted or was requeued) replaces the old one. Runs on the io_context thread.
#pragma once

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "backend/jobs/events.h"

namespace segnav::backend::jobs {

struct EventServerCallbacks {
  std::function<void(std::int64_t job, std::vector<Event>& events)> events;  // in order, each once
  std::function<void(std::int64_t job, bool connected)> connection;          // a stream opened or closed
  std::function<void(const std::string& line)> log;                          // refusals and reconnects
};

class EventServer {
 public:
  // Listens on bind_host:port (0: any free port). Throws segnav::Error when it cannot.
  EventServer(boost::asio::io_context& io, const std::string& bind_host, int port, EventServerCallbacks callbacks);
  ~EventServer();
  int port() const;

  void expect(std::int64_t job, const std::string& secret);
  // The job has ended: its stream is closed and its secret refused from now on.
  void retire(std::int64_t job);
  bool connected(std::int64_t job) const;

 private:
  struct Connection;
  void accept();
  void on_hello(const std::shared_ptr<Connection>& c, const Event& hello);
  void refuse(const std::shared_ptr<Connection>& c, const std::string& reason);
  void read(const std::shared_ptr<Connection>& c);
  void write(const std::shared_ptr<Connection>& c, std::string bytes);
  void closed(const std::shared_ptr<Connection>& c);

  struct Expected {
    std::string secret;
    std::string stream;        // the current stream's id
    std::uint64_t received = 0;  // its events so far
    std::shared_ptr<Connection> connection;
  };
  boost::asio::io_context& io_;
  boost::asio::ip::tcp::acceptor acceptor_;
  EventServerCallbacks callbacks_;
  std::map<std::int64_t, Expected> expected_;
  std::set<std::int64_t> retired_;
  std::set<std::shared_ptr<Connection>> pending_;  // accepted, hello not yet read
};

}  // namespace segnav::backend::jobs
