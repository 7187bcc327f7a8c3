#include "backend/http/server_app.h"

#include <sstream>

#include "backend/http/static_files.h"

namespace segnav::backend::http {

Response json_response(const Request& req, bhttp::status status, const nlohmann::json& body) {
  Response res{status, req.version()};
  res.set(bhttp::field::server, "segnav");
  res.set(bhttp::field::content_type, "application/json");
  res.set(bhttp::field::cache_control, "no-store");
  res.keep_alive(req.keep_alive());
  res.body() = body.dump();
  res.prepare_payload();
  return res;
}

Response error_response(const Request& req, bhttp::status status, const std::string& code, const std::string& message,
                        const std::string& field) {
  nlohmann::json error = {{"code", code}, {"message", message}};
  if (!field.empty()) error["field"] = field;
  return json_response(req, status, {{"error", error}});
}

bool authorised(const App& app, const Request& req, const std::string& query_token) {
  if (app.config.token.empty()) return true;
  const auto header = req[bhttp::field::authorization];
  return header == "Bearer " + app.config.token || query_token == app.config.token;
}

std::map<std::string, std::string> parse_query(std::string_view query) {
  std::map<std::string, std::string> out;
  std::stringstream in{std::string(query)};
  std::string pair;
  while (std::getline(in, pair, '&')) {
    const auto eq = pair.find('=');
    out[percent_decode(pair.substr(0, eq), true).value_or("")] =
        eq == std::string::npos ? "" : percent_decode(pair.substr(eq + 1), true).value_or("");
  }
  return out;
}

std::optional<std::int64_t> parse_id(const std::string& text) {
  try {
    std::size_t used = 0;
    const long long v = std::stoll(text, &used);
    if (used == text.size() && v > 0) return v;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

}  // namespace segnav::backend::http
