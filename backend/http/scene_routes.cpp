#include "backend/http/scene_routes.h"

#include <nlohmann/json.hpp>

namespace segnav::backend::http {
namespace {

// Rendered views: small enough to render on the server's thread without stalling it.
constexpr int kViewSizeDefault = 256, kViewSizeMin = 32, kViewSizeMax = 512;

// A query parameter at fault; the answer names it.
class ParameterError : public Error {
 public:
  ParameterError(std::string field, const std::string& message) : Error(message), field(std::move(field)) {}
  std::string field;
};

ApiAnswer json_answer(int status, const nlohmann::json& body) {
  ApiAnswer answer;
  answer.status = status;
  answer.body = body.dump();
  return answer;
}

ApiAnswer error_answer(int status, const std::string& code, const std::string& message, const std::string& field) {
  nlohmann::json error = {{"code", code}, {"message", message}};
  if (!field.empty()) error["field"] = field;
  return json_answer(status, {{"error", error}});
}

ApiAnswer png_answer(const std::vector<unsigned char>& png, const std::string& id) {
  ApiAnswer answer;
  answer.content_type = "image/png";
  // A file under DATA/scenes may be replaced; a generated scene is the same for ever.
  answer.cache_control = SceneBrowser::is_generated_id(id) ? "max-age=3600" : "no-cache";
  answer.body.assign(png.begin(), png.end());
  return answer;
}

std::string required_id(const std::map<std::string, std::string>& query) {
  const auto it = query.find("id");
  if (it == query.end() || it->second.empty())
    throw ParameterError("id", "give the scene: ?id=house_100000 (a generated id) or ?id=PATH (a file under DATA/scenes)");
  return it->second;
}

int int_parameter(const std::map<std::string, std::string>& query, const std::string& name, int fallback, int lo, int hi) {
  const auto it = query.find(name);
  if (it == query.end()) return fallback;
  const std::string& text = it->second;
  int value = 0;
  std::size_t used = 0;
  try {
    value = std::stoi(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (text.empty() || used != text.size() || value < lo || value > hi)
    throw ParameterError(name, name + " must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) +
                                   "], got '" + text + "'");
  return value;
}

ApiAnswer route(SceneBrowser& browser, const std::string& path, const std::map<std::string, std::string>& query) {
  if (path == "/api/scenes") return json_answer(200, browser.catalogue());
  if (path == "/api/scenes/info") return json_answer(200, browser.info(required_id(query)));
  if (path == "/api/scenes/map") {
    const auto id = required_id(query);
    return png_answer(browser.map(id), id);
  }
  if (path == "/api/scenes/view") {
    const auto id = required_id(query);
    const int width = int_parameter(query, "width", kViewSizeDefault, kViewSizeMin, kViewSizeMax);
    const int height = int_parameter(query, "height", kViewSizeDefault, kViewSizeMin, kViewSizeMax);
    const int views = browser.view_count(id);
    const int index = int_parameter(query, "index", 0, 0, views - 1);
    return png_answer(browser.view(id, index, width, height), id);
  }
  return error_answer(404, "not_found", "no API endpoint " + path, "");
}

}  // namespace

bool is_scenes_route(const std::string& path) { return path == "/api/scenes" || path.rfind("/api/scenes/", 0) == 0; }

ApiAnswer answer_scenes(SceneBrowser& browser, const std::string& path, const std::map<std::string, std::string>& query) {
  try {
    return route(browser, path, query);
  } catch (const ParameterError& e) {
    return error_answer(400, "bad_request", e.what(), e.field);
  } catch (const SceneNotFound& e) {
    return error_answer(404, "not_found", e.what(), "id");
  } catch (const Error& e) {
    // What is wrong lies in the scene the id names: a file the loader refuses, no floor to map.
    return error_answer(400, "bad_request", e.what(), "id");
  }
}

}  // namespace segnav::backend::http
