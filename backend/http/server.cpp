#include "backend/http/server.h"

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <filesystem>
#include <functional>
#include <iostream>

#include "backend/http/listener.h"
#include "backend/http/reference_checkpoints.h"
#include "backend/http/server_app.h"
#include "backend/jobs/local_executor.h"
#include "backend/jobs/slurm_executor.h"
#include "sims/core/check.h"

namespace segnav::backend::http {

void serve(const ServerConfig& config) {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(config.host, ec);
  SEGNAV_CHECK(!ec, "--host '" + config.host + "' is not an IP address");
  SEGNAV_CHECK(address.is_loopback() || !config.token.empty(),
               "binding " + config.host + " exposes the server beyond this machine: pass --token T as well");
  SEGNAV_CHECK(std::filesystem::is_regular_file(std::filesystem::path(config.web_root) / "index.html"),
               "--web '" + config.web_root + "' has no index.html (point it at segnav's web_static folder)");
  std::filesystem::create_directories(std::filesystem::path(config.data_dir) / "episodes");

  asio::io_context io(1);
  App app(config, io);
  app.reference_checkpoints = read_reference_checkpoints(config.reference_checkpoints);
  jobs::SupervisorConfig sc;
  sc.data_dir = std::filesystem::absolute(config.data_dir).string();
  sc.max_running = config.max_running_jobs;
  const std::string executable = std::filesystem::read_symlink("/proc/self/exe").string();
  SEGNAV_CHECK(config.executor == "local" || config.executor == "slurm",
               "--executor must be local or slurm, not '" + config.executor + "'");
  jobs::ExecutorFactory make_executor = [&](jobs::ExecutorCallbacks callbacks) -> std::unique_ptr<jobs::Executor> {
    if (config.executor == "slurm") {
      jobs::SlurmExecutorConfig c;
      c.data_dir = sc.data_dir;
      c.worker_executable = executable;
      c.partition = config.slurm_partition;
      c.account = config.slurm_account;
      c.callback_host = config.callback_host;
      c.poll_s = config.slurm_poll_s;
      c.stop_timeout_s = config.stop_timeout_s;
      auto e = std::make_unique<jobs::SlurmExecutor>(io, c, std::move(callbacks));
      std::cout << "segnav: jobs run on Slurm; workers send events to " << c.callback_host << ":" << e->event_port()
                << std::endl;
      return e;
    }
    return std::make_unique<jobs::LocalExecutor>(io, jobs::LocalExecutorConfig{sc.data_dir, executable, config.stop_timeout_s},
                                                 std::move(callbacks));
  };
  app.supervisor = std::make_unique<jobs::Supervisor>(
      app.store, sc,
      jobs::SupervisorListener{[&app](std::int64_t job, const std::string& text) { app.broadcast_text(job, text); },
                               [&app](std::int64_t job, std::shared_ptr<const std::string> frame) {
                                 app.broadcast_frame(job, std::move(frame));
                               }},
      make_executor);
  auto listener = std::make_shared<Listener>(app, tcp::endpoint(address, config.port));
  listener->start();
  std::cout << "segnav serving http://" << config.host << ":" << listener->port() << "/ (data " << config.data_dir << ")"
            << std::endl;

  // Clean stop: stop the jobs gracefully (their last metrics land), then leave.
  asio::signal_set signals(io, SIGINT, SIGTERM);
  asio::steady_timer drain(io);
  auto deadline = std::chrono::steady_clock::now();
  std::function<void()> wait_for_jobs = [&] {
    if (app.supervisor->running() == 0 ||
        std::chrono::steady_clock::now() - deadline > std::chrono::seconds(static_cast<int>(config.stop_timeout_s) + 5)) {
      io.stop();
      return;
    }
    drain.expires_after(std::chrono::milliseconds(50));
    drain.async_wait([&](beast::error_code) { wait_for_jobs(); });
  };
  signals.async_wait([&](beast::error_code, int) {
    std::cout << "segnav stopping: " << app.supervisor->running() << " running job(s)" << std::endl;
    deadline = std::chrono::steady_clock::now();
    app.supervisor->stop_all();
    wait_for_jobs();
  });
  io.run();
}

}  // namespace segnav::backend::http
