// segnav serve | worker
#include <CLI/CLI.hpp>
#include <filesystem>

#include "backend/cli/commands.h"
#include "backend/http/server.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/slurm_launch.h"

#ifndef SEGNAV_REFERENCE_CHECKPOINTS
#define SEGNAV_REFERENCE_CHECKPOINTS "models/checkpoints"
#endif
#ifndef SEGNAV_WEB_ROOT
#define SEGNAV_WEB_ROOT "web_static"
#endif

namespace segnav::backend::cli {

void add_serve_commands(CLI::App& app) {
  auto* serve = app.add_subcommand("serve", "the dashboard and API server (HTTP + WebSocket on one port)");
  auto config = std::make_shared<http::ServerConfig>();
  config->web_root = SEGNAV_WEB_ROOT;
  config->reference_checkpoints = SEGNAV_REFERENCE_CHECKPOINTS;
  serve->add_option("--host", config->host, "address to bind (anything but 127.0.0.1 needs --token)")->capture_default_str();
  serve->add_option("--port", config->port, "port (0: any free port)")->capture_default_str();
  serve->add_option("--data", config->data_dir, "data folder: segnav.db, job logs, episodes")->capture_default_str();
  serve->add_option("--token", config->token, "require Authorization: Bearer TOKEN on POST/DELETE and WebSockets");
  serve->add_option("--web", config->web_root, "dashboard folder")->capture_default_str();
  serve->add_option("--checkpoints", config->reference_checkpoints,
                    "folder of reference checkpoints (*.pt) to list with the jobs' ones (\"\": none)")
      ->capture_default_str();
  serve->add_option("--max-jobs", config->max_running_jobs, "jobs running at once; the rest queue")
      ->capture_default_str()->check(CLI::Range(1, 64));
  serve->add_option("--max-queued", config->max_queued_jobs, "jobs that may wait; beyond, POST /api/jobs answers 429")
      ->capture_default_str()->check(CLI::Range(0, 100000));
  serve->add_option("--stop-timeout", config->stop_timeout_s, "seconds between SIGTERM and SIGKILL on stop")
      ->capture_default_str()->check(CLI::Range(0.1, 600.0));
  serve->add_option("--executor", config->executor, "where jobs run: local (child processes) or slurm (sbatch)")
      ->capture_default_str()->check(CLI::IsMember({"local", "slurm"}));
  serve->add_option("--slurm-partition", config->slurm_partition, "slurm: sbatch --partition (empty: the cluster's default)");
  serve->add_option("--slurm-account", config->slurm_account, "slurm: sbatch --account");
  serve->add_option("--callback-host", config->callback_host,
                    "slurm: the address compute nodes reach this server at, for the workers' event streams")
      ->capture_default_str();
  serve->add_option("--slurm-poll", config->slurm_poll_s, "slurm: seconds between state queries (scontrol)")
      ->capture_default_str()->check(CLI::Range(0.1, 600.0));
  serve->callback([config] { http::serve(*config); });

  auto* worker = app.add_subcommand("worker", "run one job (started by the server)");
  auto job = std::make_shared<std::int64_t>(0);
  auto data = std::make_shared<std::string>("data");
  worker->add_option("--job", *job, "job id")->required();
  worker->add_option("--data", *data, "data folder")->capture_default_str();
  worker->callback([job, data] { std::exit(jobs::run_worker(*job, *data)); });

  auto* launch = app.add_subcommand("launch", "a Slurm job's batch step: its tasks under srun, requeue and restarts");
  launch->add_option("--job", *job, "job id")->required();
  launch->add_option("--data", *data, "data folder (on a file system the nodes share)")->capture_default_str();
  launch->callback([job, data] { std::exit(jobs::run_launcher(*job, *data)); });
}

}  // namespace segnav::backend::cli
