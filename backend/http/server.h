// The segnav HTTP/WebSocket server (Boost.Beast, one port): the dashboard's static files, the
// REST API of docs/api.md, and /ws/jobs/{id} live streams. Shaped after Beast's advanced_server,
// one file per stage: the listener accepts (listener.h), an HTTP session reads requests
// (http_session.h), answers /api/ through the route table (api_routes.h) and hands WebSocket
// upgrades to a WebSocket session (websocket_session.h); server_app.h holds what they share. One
// io_context thread runs the network, the job supervisor and the store.
#pragma once

#include <cstddef>
#include <string>

namespace segnav::backend::http {

struct ServerConfig {
  std::string host = "127.0.0.1";
  unsigned short port = 8080;   // 0: any free port (printed at start-up)
  std::string data_dir = "data";
  std::string web_root;         // the dashboard folder (web_static/)
  std::string reference_checkpoints;  // *.pt listed by GET /api/checkpoints with the jobs' ones (empty: none)
  std::string token;            // required when host is not 127.0.0.1
  int max_running_jobs = 2;
  int max_queued_jobs = 32;     // POST /api/jobs answers 429 (with Retry-After) while this many wait
  double stop_timeout_s = 5;
  // Where jobs run: "local" (child processes) or "slurm" (sbatch; slurm_executor.h).
  std::string executor = "local";
  std::string slurm_partition, slurm_account;
  std::string callback_host = "127.0.0.1";  // slurm: the address compute nodes reach this server at
  double slurm_poll_s = 1;
  std::size_t body_limit = 1 << 20;      // 413 beyond
  std::size_t header_limit = 16 << 10;   // 431 beyond
  int max_viewers_per_job = 16;          // 429 beyond
  std::size_t viewer_frame_queue = 8;    // frames queued per viewer before the oldest is dropped
};

// Runs until SIGINT/SIGTERM, then stops the running jobs gracefully and returns.
// Throws segnav::Error for an unusable config (a public address without a token, a busy port).
void serve(const ServerConfig& config);

}  // namespace segnav::backend::http
