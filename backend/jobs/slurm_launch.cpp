#include "backend/jobs/slurm_launch.h"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "backend/jobs/event_channel.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/process.h"
#include "backend/jobs/slurm_commands.h"
#include "backend/store/store.h"
#include "models/rl/data_parallel.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/core/environment.h"

namespace segnav::backend::jobs {
namespace {

namespace fs = std::filesystem;

volatile std::sig_atomic_t g_srun = -1;       // the running srun's pid
volatile std::sig_atomic_t g_preempt = 0;     // SIGUSR1 seen
volatile std::sig_atomic_t g_terminate = 0;   // SIGTERM/SIGINT seen

void forward(int sig) {
  if (sig == SIGUSR1) g_preempt = 1;
  else g_terminate = 1;
  if (g_srun > 0) ::kill(static_cast<pid_t>(g_srun), sig);  // srun passes it on to every task
}

int run_srun(const std::vector<std::string>& args, const std::vector<std::string>& extra_env) {
  pid_t pid = -1;
  const int rc = spawn_process(args, job_environment(extra_env), nullptr, pid);
  SEGNAV_CHECK(rc == 0, "cannot run srun: " + std::string(std::strerror(rc)));
  g_srun = pid;
  // A signal that came while srun was starting is passed on now.
  if (g_preempt) ::kill(pid, SIGUSR1);
  if (g_terminate) ::kill(pid, SIGTERM);
  const int status = wait_for_exit(pid);
  g_srun = -1;
  return status;
}

}  // namespace

int run_launcher(std::int64_t job_id, const std::string& data_dir) {
  struct sigaction action {};
  action.sa_handler = forward;
  sigemptyset(&action.sa_mask);
  for (int sig : {SIGUSR1, SIGTERM, SIGINT}) ::sigaction(sig, &action, nullptr);

  std::optional<store::Job> job;
  {
    store::Store db((fs::path(data_dir) / "segnav.db").string(), true);
    job = db.job(job_id);
  }
  SEGNAV_CHECK(job.has_value(), "job " + std::to_string(job_id) + " is not in " + data_dir + "/segnav.db");
  const int min_ranks = job->config.value("min_ranks", 1);
  const int max_restarts = job->config.value("max_restarts", 3);
  const std::string slurm_job = env_text("SLURM_JOB_ID", "0");
  const int requeues = env_int("SLURM_RESTART_COUNT", 0);
  const fs::path dir = fs::path(data_dir) / "jobs" / std::to_string(job_id);
  const fs::path state_path = dir / "launch.json";

  nlohmann::json state = {{"restarts", 0}, {"attempts", nlohmann::json::array()}};
  if (std::ifstream in(state_path); in) {
    auto saved = nlohmann::json::parse(in, nullptr, false);
    if (saved.is_object()) state = saved;
  }
  state["max_restarts"] = max_restarts;
  state["min_ranks"] = min_ranks;
  state.erase("error");
  // A requeued job has a fresh allocation: all its tasks again.
  int world = env_int("SLURM_NTASKS", 1);
  const auto save = [&] { write_file_atomically(state_path.string(), state.dump(2)); };
  const auto fail = [&](const std::string& message) {
    std::cerr << "segnav launch: job " << job_id << ": " << message << std::endl;
    state["error"] = message;
    save();
    return 1;
  };

  while (true) {
    const int attempt = static_cast<int>(state["attempts"].size());
    const fs::path rank_dir = dir / "ranks" / (slurm_job + "." + std::to_string(requeues) + "." + std::to_string(attempt));
    fs::remove_all(rank_dir);
    fs::create_directories(rank_dir);
    state["world_size"] = world;
    save();
    std::cerr << "segnav launch: job " << job_id << " (Slurm " << slurm_job << "), attempt " << attempt << ": " << world
              << " rank(s), restarts " << state["restarts"].get<int>() << "/" << max_restarts << std::endl;
    // The rendezvous is served by rank 0, which srun places on this (the batch) node.
    const int status = run_srun({"srun", "--ntasks=" + std::to_string(world), "--kill-on-bad-exit=0",
                                 fs::read_symlink("/proc/self/exe").string(),
                                 "worker", "--job", std::to_string(job_id), "--data", data_dir},
                                {"SEGNAV_RANK_DIR=" + rank_dir.string(), "MASTER_ADDR=" + host_name(),
                                 "MASTER_PORT=" + std::to_string(models::rl::free_loopback_port()),
                                 "SEGNAV_ATTEMPT=" + std::to_string(attempt)});
    // How each rank ended.
    int lost = 0, failed = 0, rank0 = -1;
    bool preempted = g_preempt != 0;
    std::string error;
    for (int r = 0; r < world; ++r) {
      std::ifstream in(rank_dir / ("rank-" + std::to_string(r) + ".json"));
      const auto end = in ? nlohmann::json::parse(in, nullptr, false) : nlohmann::json();
      if (!end.is_object()) {
        ++lost;
        continue;
      }
      preempted |= end.value("preempted", false);
      const int s = end.value("status", 1);
      if (r == 0) rank0 = s;
      if (s != 0 && s != kPeerLostStatus) {
        ++failed;
        if (error.empty()) error = "rank " + std::to_string(r) + ": " + end.value("error", "exit status " + std::to_string(s));
      }
    }
    state["attempts"].push_back({{"world_size", world}, {"srun_status", status}, {"lost", lost}, {"failed", failed},
                                 {"preempted", preempted}, {"requeue", requeues}});
    save();
    if (preempted && failed == 0) {
      const auto r = run_command({"scontrol", "requeue", slurm_job});
      if (r.status != 0) return fail("preempted, but scontrol requeue " + slurm_job + " failed: " + r.output);
      std::cerr << "segnav launch: job " << job_id << " saved its resume state and was requeued" << std::endl;
      // Slurm ends this step for the requeue; leaving first would end the job as if it were done.
      for (int i = 0; i < 1200 && !g_terminate; ++i) ::usleep(100000);
      return 0;
    }
    if (g_terminate) return status == 0 ? 0 : 128 + SIGTERM;
    if (failed > 0) return fail(error);
    // Rank 0 finished the job (a SAC learner goes on without a lost client; a DD-PPO rank 0
    // would have stopped with kPeerLostStatus).
    if (rank0 == 0) return 0;
    if (status == 0 && lost == 0) return 0;
    if (lost == 0) return fail("srun exited with status " + std::to_string(status));
    const int remaining = world - lost;
    if (remaining < min_ranks)
      return fail(std::to_string(lost) + " of " + std::to_string(world) + " rank(s) lost; " + std::to_string(remaining) +
                  " remain, fewer than min_ranks " + std::to_string(min_ranks));
    if (state["restarts"].get<int>() >= max_restarts)
      return fail(std::to_string(lost) + " rank(s) lost after " + std::to_string(max_restarts) +
                  " restart(s), the most max_restarts allows");
    state["restarts"] = state["restarts"].get<int>() + 1;
    std::cerr << "segnav launch: job " << job_id << ": " << lost << " rank(s) lost; restarting with " << remaining
              << " from the last resume state" << std::endl;
    world = remaining;
  }
}

}  // namespace segnav::backend::jobs
