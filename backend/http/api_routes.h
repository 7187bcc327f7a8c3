// The REST API of docs/api.md as a route table: each route is a path pattern, the methods it
// answers (405 for any other) and its handler. Routes under /api/jobs/{id} name a job, which must
// exist (404) before the method is looked at. POST and DELETE need the server's token when it has one.
#pragma once

#include <map>
#include <string>

#include "backend/http/server_app.h"

namespace segnav::backend::http {

Response handle_api(App& app, const Request& req, const std::string& path, const std::map<std::string, std::string>& query);

}  // namespace segnav::backend::http
