#include "backend/jobs/sac_clients.h"

#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <chrono>
#include <filesystem>
#include <thread>

#include "sims/core/check.h"

extern char** environ;

namespace segnav::backend::jobs {
namespace {

using models::sac::ClientRole;

class LocalClients {
 public:
  void start(ClientRole role, int count, int port, int threads) {
    const std::string exe = std::filesystem::read_symlink("/proc/self/exe").string();
    for (int i = 0; i < count; ++i) {
      std::vector<std::string> args = {exe, "train", "sac", "--role", models::sac::client_role_name(role),
                                       "--master-addr", "127.0.0.1", "--master-port", std::to_string(port),
                                       "--threads", std::to_string(threads)};
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      posix_spawn_file_actions_t actions;
      posix_spawn_file_actions_init(&actions);
      posix_spawn_file_actions_adddup2(&actions, 2, 1);  // their result lines go to our stderr
      pid_t pid = -1;
      const int rc = ::posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
      posix_spawn_file_actions_destroy(&actions);
      SEGNAV_CHECK(rc == 0, "SAC: cannot start a local " + std::string(models::sac::client_role_name(role)));
      pids_.push_back(pid);
    }
  }
  // Waits up to `grace_s` for every client, then kills the rest.
  void finish(double grace_s) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<long long>(grace_s * 1000));
    for (pid_t pid : pids_) {
      int status = 0;
      while (::waitpid(pid, &status, WNOHANG) == 0) {
        if (std::chrono::steady_clock::now() > deadline) {
          ::kill(pid, SIGKILL);
          ::waitpid(pid, &status, 0);
          break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    pids_.clear();
  }
  ~LocalClients() { finish(0); }

 private:
  std::vector<pid_t> pids_;
};

}  // namespace

models::sac::LearnerResult run_local_learner(const models::sac::LearnerOptions& options, int workers, int evaluators,
                                             int client_threads, models::sac::LearnerHooks hooks) {
  LocalClients clients;
  const auto listening = hooks.on_listening;
  hooks.on_listening = [&](int port) {
    clients.start(ClientRole::kWorker, workers, port, client_threads);
    clients.start(ClientRole::kEvaluator, evaluators, port, client_threads);
    if (listening) listening(port);
  };
  auto result = models::sac::run_learner(options, hooks);
  clients.finish(options.config.train.timeout_s);
  return result;
}

}  // namespace segnav::backend::jobs
