// What the server's parts share (server.cpp, the sessions, the API routes): Beast's request and
// response types, the App every session reaches, and the JSON replies.
#pragma once

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "backend/http/scene_browser.h"
#include "backend/http/server.h"
#include "backend/jobs/supervisor.h"
#include "backend/media/replay_renderer.h"
#include "backend/store/store.h"

namespace segnav::backend::http {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Request = bhttp::request<bhttp::string_body>;
using Response = bhttp::response<bhttp::string_body>;

inline constexpr const char* kVersion = "0.1.0";

class WebSocketSession;

// Everything the sessions share; lives on the io_context thread.
struct App {
  ServerConfig config;
  asio::io_context& io;
  store::Store store;
  std::unique_ptr<jobs::Supervisor> supervisor;
  nlohmann::json reference_checkpoints = nlohmann::json::array();  // read at start-up
  std::unique_ptr<media::ReplayRenderer> replay;                           // episodes rendered again
  std::unique_ptr<SceneBrowser> scenes;                             // the Scenes page's scenes
  std::map<std::int64_t, std::vector<std::weak_ptr<WebSocketSession>>> viewers;
  App(const ServerConfig& c, asio::io_context& io_context)
      : config(c), io(io_context), store((std::filesystem::path(c.data_dir) / "segnav.db").string()) {}
  void broadcast_text(std::int64_t job, const std::string& text);
  void broadcast_frame(std::int64_t job, std::shared_ptr<const std::string> frame);
  int viewer_count(std::int64_t job);
};

Response json_response(const Request& req, bhttp::status status, const nlohmann::json& body);
// {"error": {"code", "message"[, "field"]}}
Response error_response(const Request& req, bhttp::status status, const std::string& code, const std::string& message,
                        const std::string& field = "");
// "Authorization: Bearer T" (or ?token=T on WebSocket URLs, which browsers cannot give headers).
bool authorised(const App& app, const Request& req, const std::string& query_token);
std::map<std::string, std::string> parse_query(std::string_view query);
// A positive integer id, or nothing.
std::optional<std::int64_t> parse_id(const std::string& text);

}  // namespace segnav::backend::http
