// The Scenes page's REST endpoints (docs/api.md): GET /api/scenes, /api/scenes/info,
// /api/scenes/view and /api/scenes/map. Checks the query parameters, naming the bad one, and
// answers as data; the server sends the answer.
#pragma once

#include <map>
#include <string>

#include "backend/http/scene_browser.h"

namespace segnav::backend::http {

struct ApiAnswer {
  int status = 200;
  std::string content_type = "application/json";
  std::string cache_control = "no-store";
  std::string body;
};

bool is_scenes_route(const std::string& path);

// Errors as the API's JSON errors: 400 naming the parameter (id, index, width, height), 404 for
// an unknown id or path.
ApiAnswer answer_scenes(SceneBrowser& browser, const std::string& path, const std::map<std::string, std::string>& query);

}  // namespace segnav::backend::http
