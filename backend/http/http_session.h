// One HTTP connection: reads requests, answers /api/ through the route table (api_routes.h) and
// the rest from the dashboard folder, and hands /ws/jobs/{id} upgrades to a WebSocketSession.
#pragma once

#include "backend/http/server_app.h"

namespace segnav::backend::http {

// Serves the connection until the peer closes it (or it idles 30 s between requests).
void start_http_session(App& app, tcp::socket socket);

}  // namespace segnav::backend::http
