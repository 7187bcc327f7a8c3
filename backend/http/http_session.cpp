#include "backend/http/http_session.h"

#include <fstream>
#include <regex>
#include <sstream>

#include "backend/http/api_routes.h"
#include "backend/http/static_files.h"
#include "backend/http/websocket_session.h"

namespace segnav::backend::http {
namespace {

Response handle_static(const App& app, const Request& req, const std::string& path) {
  if (req.method() != bhttp::verb::get && req.method() != bhttp::verb::head)
    return error_response(req, bhttp::status::method_not_allowed, "method_not_allowed", "static files are GET only");
  const auto file = resolve_static_path(app.config.web_root, path);
  if (!file) return error_response(req, bhttp::status::not_found, "not_found", "no file " + path);
  std::ifstream in(*file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  Response res{bhttp::status::ok, req.version()};
  res.set(bhttp::field::server, "segnav");
  res.set(bhttp::field::content_type, mime_type(*file));
  res.set(bhttp::field::cache_control, "no-cache");
  res.keep_alive(req.keep_alive());
  res.body() = req.method() == bhttp::verb::head ? std::string() : bytes.str();
  res.prepare_payload();
  return res;
}


class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(App& app, tcp::socket socket) : app_(app), stream_(std::move(socket)) {}
  void start() { read(); }

 private:
  void read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(app_.config.header_limit));
    parser_->body_limit(app_.config.body_limit);
    stream_.expires_after(std::chrono::seconds(30));
    bhttp::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec == bhttp::error::end_of_stream || ec == beast::error::timeout) return close();
    if (ec == bhttp::error::header_limit || ec == bhttp::error::body_limit) {
      Request probe;
      probe.version(11);
      probe.keep_alive(false);
      const bool header = ec == bhttp::error::header_limit;
      return send(error_response(probe, header ? bhttp::status::request_header_fields_too_large : bhttp::status::payload_too_large,
                                 header ? "headers_too_large" : "body_too_large",
                                 header ? "request headers exceed " + std::to_string(app_.config.header_limit) + " bytes"
                                        : "request body exceeds " + std::to_string(app_.config.body_limit) + " bytes"));
    }
    if (ec) return close();
    Request req = parser_->release();
    const std::string target(req.target());
    const auto q = target.find('?');
    const std::string raw_path = target.substr(0, q);
    const auto query = parse_query(q == std::string::npos ? "" : std::string_view(target).substr(q + 1));
    const auto path = percent_decode(raw_path);
    if (!path || path->empty() || path->front() != '/')
      return send(error_response(req, bhttp::status::bad_request, "bad_request", "malformed request target"));

    static const std::regex ws_route(R"(/ws/jobs/(\d+))");
    std::smatch m;
    if (websocket::is_upgrade(req)) {
      if (!std::regex_match(*path, m, ws_route))
        return send(error_response(req, bhttp::status::not_found, "not_found", "no stream " + *path));
      const auto id = parse_id(m[1].str());
      if (!authorised(app_, req, query.count("token") ? query.at("token") : ""))
        return send(error_response(req, bhttp::status::unauthorized, "unauthorized", "this server needs a token"));
      if (!id || !app_.supervisor->job(*id))
        return send(error_response(req, bhttp::status::not_found, "not_found", "no job " + m[1].str()));
      if (app_.viewer_count(*id) >= app_.config.max_viewers_per_job)
        return send(error_response(req, bhttp::status::too_many_requests, "too_many_viewers",
                                   "job " + m[1].str() + " already has " + std::to_string(app_.config.max_viewers_per_job) + " viewers"));
      stream_.expires_never();
      std::make_shared<WebSocketSession>(app_, stream_.release_socket(), *id)->start(std::move(req));
      return;
    }
    if (std::regex_match(*path, m, ws_route))
      return send(error_response(req, bhttp::status::upgrade_required, "upgrade_required",
                                 *path + " is a WebSocket stream: open it with an Upgrade: websocket request"));
    Response res;
    try {
      res = path->rfind("/api/", 0) == 0 ? handle_api(app_, req, *path, query) : handle_static(app_, req, *path);
    } catch (const std::exception& e) {
      res = error_response(req, bhttp::status::internal_server_error, "internal", e.what());
    }
    send(std::move(res));
  }

  void send(Response res) {
    auto shared = std::make_shared<Response>(std::move(res));
    bhttp::async_write(stream_, *shared, [self = shared_from_this(), shared](beast::error_code ec, std::size_t) {
      if (ec || shared->need_eof()) return self->close();
      self->read();
    });
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  App& app_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<bhttp::request_parser<bhttp::string_body>> parser_;
};

}  // namespace

void start_http_session(App& app, tcp::socket socket) { std::make_shared<HttpSession>(app, std::move(socket))->start(); }

}  // namespace segnav::backend::http
