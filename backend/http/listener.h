// Accepts connections on the server's address, each on a strand of its own, as HttpSessions.
#pragma once

#include "backend/http/http_session.h"
#include "backend/http/server_app.h"
#include "sims/core/check.h"

namespace segnav::backend::http {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(App& app, tcp::endpoint endpoint) : app_(app), acceptor_(app.io) {
    beast::error_code ec;
    acceptor_.open(endpoint.protocol(), ec);
    acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
    acceptor_.bind(endpoint, ec);
    SEGNAV_CHECK(!ec, "cannot listen on " + endpoint.address().to_string() + ":" + std::to_string(endpoint.port()) + ": " +
                          ec.message() + " (is another segnav serve running? pick another --port)");
    acceptor_.listen(asio::socket_base::max_listen_connections, ec);
    SEGNAV_CHECK(!ec, "cannot listen: " + ec.message());
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  void start() { accept(); }

 private:
  void accept() {
    acceptor_.async_accept(asio::make_strand(app_.io), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
      if (!ec) start_http_session(self->app_, std::move(socket));
      self->accept();
    });
  }
  App& app_;
  tcp::acceptor acceptor_;
};

}  // namespace segnav::backend::http
