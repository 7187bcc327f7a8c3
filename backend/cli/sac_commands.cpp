// segnav train sac | export sac | bench sac: SAC PointGoal with
// distributed rollout workers (models/sac).
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "backend/cli/train_flags.h"
#include "backend/jobs/sac_clients.h"
#include "models/core/torch_runtime.h"
#include "models/sac/sac_distributed.h"
#include "models/sac/sac_evaluation.h"
#include "models/sac/sac_selection.h"
#include "models/sac/sac_update.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

using models::sac::ClientRole;

void print_sac_progress(const models::sac::SacProgress& p, bool tty) {
  std::string workers;
  for (const auto& [id, rate] : p.worker_steps_per_s) {
    char w[48];
    std::snprintf(w, sizeof w, "%sw%lld %.0f", workers.empty() ? "" : ", ", static_cast<long long>(id), rate);
    workers += w;
  }
  char line[512];
  std::snprintf(line, sizeof line,
                "%s%s %lld/%lld updates | %.1f upd/s | %lld env steps, %.0f/s (%s) | return %.2f SR %.3f SPL %.3f "
                "(%d ep) | eval SR %.3f SPL %.3f (%d ep) | critic %.4f actor %.3f alpha %.4f H %.2f | transport %.1f%% | "
                "replay %.0f%% | elapsed %s ETA %s",
                tty ? "\r" : "", p.phase.c_str(), p.updates, p.total_updates, p.updates_per_s, p.env_steps,
                p.env_steps_per_s, workers.c_str(), p.train_return, p.train_success, p.train_spl, p.train_episodes,
                p.eval_success, p.eval_spl, p.eval_episodes, p.last.critic_loss, p.last.actor_loss, p.last.alpha,
                p.last.entropy, 100 * p.transport_fraction, 100 * p.replay_fill, duration(p.elapsed_s).c_str(),
                duration(p.eta_s).c_str());
  std::fputs(line, stderr);
  if (!tty) std::fputc('\n', stderr);
  std::fflush(stderr);
}

// The options of train sac beside the shared ones (train_flags.h): the role and the learner's store.
struct SacTrainArgs {
  std::string role = "learner";
  std::string master_addr = "127.0.0.1";
  int master_port = 0;
  int workers = -1, evaluators = -1;
  double join_timeout_s = 60;
};

using jobs::run_local_learner;

void add_train_sac(CLI::App& train) {
  auto* cmd = train.add_subcommand("sac", "SAC PointGoal: a learner with rollout workers and evaluation agents "
                                          "(c10d TCPStore + Gloo links)");
  auto a = std::make_shared<SacTrainArgs>();
  const auto flags = std::make_shared<TrainFlags>(
      *cmd, "runs/sac", std::vector<std::string>{"config", "resume", "out", "threads", "device", "max_updates"},
      std::map<std::string, std::string>{{"config", "SAC config JSON (models/configs/sac.json)"},
                                         {"resume", "learner checkpoint to continue from (the replay starts empty)"},
                                         {"threads", "torch threads"},
                                         {"device", "learner: cpu | cuda[:N]"},
                                         {"max_updates", "learner: stop after this many more updates"}});
  cmd->add_option("--role", a->role, "learner | worker | evaluator")->capture_default_str();
  cmd->add_option("--workers", a->workers, "local rollout workers the learner starts (default: the config's)");
  cmd->add_option("--evaluators", a->evaluators, "local evaluation agents the learner starts (default: the config's)");
  cmd->add_option("--master-addr", a->master_addr, "the learner's store address")->capture_default_str();
  cmd->add_option("--master-port", a->master_port, "the learner's store port (learner: 0 picks a free one)")
      ->capture_default_str();
  cmd->add_option("--join-timeout", a->join_timeout_s, "client: seconds to wait for the learner")->capture_default_str();
  cmd->callback([a, flags] {
    const auto run = flags->read();
    if (a->role == "worker" || a->role == "evaluator") {
      SEGNAV_CHECK(run.config.empty() && run.resume.empty(),
                   "train sac --role " + a->role + ": clients read the config from the learner; drop --config/--resume");
      SEGNAV_CHECK(a->master_port > 0, "train sac --role " + a->role + ": give the learner's --master-port");
      models::sac::ClientOptions o;
      o.role = a->role == "worker" ? ClientRole::kWorker : ClientRole::kEvaluator;
      o.master_addr = a->master_addr;
      o.master_port = a->master_port;
      o.join_timeout_s = a->join_timeout_s;
      o.threads = run.threads;
      models::configure_torch(run.threads);
      std::cout << models::sac::run_client(o).to_json().dump() << "\n";
      return;
    }
    SEGNAV_CHECK(a->role == "learner", "train sac --role: learner, worker or evaluator, not '" + a->role + "'");
    SEGNAV_CHECK(!run.config.empty() || !run.resume.empty(), "train sac: give --config FILE (or --resume CKPT)");
    models::sac::LearnerOptions o;
    o.config_given = !run.config.empty();
    if (o.config_given) o.config = models::sac::SacConfig::load(run.config);
    o.resume = run.resume;
    o.out_dir = run.out;
    o.device = run.device;
    o.master_addr = a->master_addr;
    o.master_port = a->master_port;
    o.max_updates = run.max_steps;
    const auto info = models::configure_torch(run.threads);
    const int workers = a->workers >= 0 ? a->workers : o.config.train.workers;
    const int evaluators = a->evaluators >= 0 ? a->evaluators : o.config.train.evaluators;
    const bool tty = ::isatty(2);
    std::cerr << "segnav train sac: learner, " << info.intra_op_threads << " torch threads, libtorch " << info.version
              << ", " << workers << " local workers, " << evaluators << " local evaluators, out " << o.out_dir << "\n";
    models::sac::LearnerHooks hooks;
    hooks.on_listening = [&](int port) {
      std::cerr << "segnav train sac: store on " << o.master_addr << ":" << port
                << " (remote clients: segnav train sac --role worker --master-addr ADDR --master-port " << port << ")\n";
    };
    hooks.on_progress = [tty](const models::sac::SacProgress& p) { print_sac_progress(p, tty); };
    hooks.on_log = [tty](const std::string& line) { std::cerr << (tty ? "\n" : "") << "segnav train sac: " << line << "\n"; };
    const auto result = run_local_learner(o, workers, evaluators, o.config.train.worker_threads, hooks);
    if (tty) std::cerr << "\n";
    std::cout << result.to_json().dump() << "\n";
  });
}

void add_export_sac(CLI::App& app) {
  auto* cmd = app.get_subcommand("export")->add_subcommand(
      "sac", "a SAC learner checkpoint's acting part (encoder + actor), or the best of a run's snapshots on val");
  struct Args {
    std::string ckpt, out, encoder, select, selection_json;
    models::sac::SnapshotSelectionRequest request;
  };
  auto a = std::make_shared<Args>();
  auto* ckpt = cmd->add_option("--ckpt", a->ckpt, "learner checkpoint (runs/sac/latest.pt)");
  auto* select = cmd->add_option("--select", a->select,
                                 "instead of --ckpt: a folder of snapshots (runs/sac/snapshots); each runs the same "
                                 "PointGoal episodes and the highest SPL is exported");
  ckpt->excludes(select);
  cmd->add_option("--out", a->out, "policy file")->required();
  cmd->add_option("--encoder", a->encoder, "also write the encoder alone here (the downstream tasks start from it)");
  cmd->add_option("--select-on,--scenes", a->request.scenes,
                  "--select: scenes scored on (the selection split by default; never test, which is for the final number)")
      ->capture_default_str();
  cmd->add_option("--episodes-per-scene", a->request.episodes_per_scene, "--select: episodes per scene")
      ->capture_default_str();
  cmd->add_option("--seed", a->request.seed, "--select: episode seed")->capture_default_str();
  cmd->add_option("--envs", a->request.envs, "--select: environments run side by side")->capture_default_str();
  cmd->add_option("--threads", a->request.threads, "--select: torch and episode-generation threads")->capture_default_str();
  cmd->add_option("--selection-json", a->selection_json, "--select: write every snapshot's scores here");
  cmd->callback([a] {
    SEGNAV_CHECK(!a->ckpt.empty() || !a->select.empty(), "export sac: give --ckpt CKPT or --select FOLDER");
    std::string source = a->ckpt;
    if (!a->select.empty()) {
      SEGNAV_CHECK(a->request.scenes.rfind("test", 0) != 0,
                   "export sac --select: choose on val, not on '" + a->request.scenes + "' (test is evaluated once, after)");
      models::configure_torch(a->request.threads);
      a->request.checkpoints = models::sac::list_snapshots(a->select);
      std::cerr << "export sac: scoring " << a->request.checkpoints.size() << " snapshots on " << a->request.scenes
                << " x " << a->request.episodes_per_scene << " episodes\n";
      const auto selection = models::sac::select_snapshot(a->request, [](const models::sac::SnapshotScore& s) {
        std::cerr << "  " << s.checkpoint << ": " << s.updates << " updates, SR " << s.success["mean"].dump() << " SPL "
                  << s.spl["mean"].dump() << " (" << static_cast<int>(s.seconds) << " s)\n";
      });
      std::cout << selection.markdown();
      if (!a->selection_json.empty()) {
        std::ofstream file(a->selection_json);
        SEGNAV_CHECK(file, "export sac --selection-json: cannot write " + a->selection_json);
        file << selection.to_json().dump(2) << "\n";
      }
      source = selection.scores[selection.best].checkpoint;
      std::cout << "best by SPL on " << a->request.scenes << ": " << source << "\n";
    }
    models::sac::export_sac_policy(source, a->out);
    std::cout << "wrote " << a->out << " (" << std::filesystem::file_size(a->out) << " bytes)\n";
    if (!a->encoder.empty()) {
      auto loaded = models::sac::load_sac_policy(a->out);
      models::sac::save_encoder(loaded.policy->encoder, a->encoder);
      std::cout << "wrote " << a->encoder << " (" << std::filesystem::file_size(a->encoder) << " bytes)\n";
    }
  });
}

void add_bench_sac(CLI::App& app) {
  auto* cmd = app.get_subcommand("bench")->add_subcommand(
      "sac", "distributed SAC throughput: env steps/s per worker and in all, learner updates/s, transport share");
  struct Args {
    std::string config;
    std::vector<int> workers{1, 2};
    long long updates = 60;
    int threads = 2;
    bool json = false, learner_only = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--config", a->config, "SAC config JSON (default: built-in defaults)");
  cmd->add_option("--workers", a->workers, "worker counts to measure")->capture_default_str();
  cmd->add_option("--updates", a->updates, "timed learner updates after the warm-up")->capture_default_str();
  cmd->add_option("--threads", a->threads, "learner torch threads")->capture_default_str();
  cmd->add_flag("--json", a->json, "print JSON on one line");
  cmd->add_flag("--learner-only", a->learner_only, "time the learner's updates alone, on random batches");
  cmd->callback([a] {
    auto config = a->config.empty() ? models::sac::SacConfig{} : models::sac::SacConfig::load(a->config);
    if (a->learner_only) {
      const auto info = models::configure_torch(a->threads);
      models::sac::SacLearner learner(config, torch::kCPU);
      const int b = config.sac.batch_size, f = config.model.frame_stack, h = config.task.camera.height,
                w = config.task.camera.width;
      models::sac::SacBatch batch{torch::randint(0, 255, {b, f + 1, h, w, 3}, torch::kUInt8),
                                  torch::randn({b, f + 1, config.sensor_size()}), torch::rand({b, 2}) * 2 - 1,
                                  torch::randn({b}), torch::zeros({b})};
      learner.update(batch);  // warm-up
      const auto start = std::chrono::steady_clock::now();
      for (long long u = 0; u < a->updates; ++u) learner.update(batch);
      const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      print_bench({{"bench", "sac-learner"}, {"torch_threads", info.intra_op_threads}, {"batch_size", b},
                   {"resolution", w}, {"base_channels", config.model.base_channels}, {"updates", a->updates},
                   {"updates_per_s", static_cast<double>(a->updates) / s}, {"ms_per_update", 1000 * s / a->updates}},
                  a->json);
      return;
    }
    config.train.updates = a->updates;
    config.train.evaluators = 0;
    config.train.log_every = std::max<long long>(1, a->updates);
    config.train.checkpoint_every = 1000000000;
    config.validate();
    const auto info = models::configure_torch(a->threads);
    nlohmann::json runs = nlohmann::json::array();
    for (int w : a->workers) {
      SEGNAV_CHECK(w >= 1, "bench sac --workers: counts of at least 1");
      models::sac::LearnerOptions o;
      o.config = config;
      o.config.train.workers = w;
      o.out_dir = (std::filesystem::temp_directory_path() / ("segnav-bench-sac-" + std::to_string(::getpid()))).string();
      const auto result = run_local_learner(o, w, 0, config.train.worker_threads, {});
      std::filesystem::remove_all(o.out_dir);
      const auto& p = result.last;
      nlohmann::json per_worker = nlohmann::json::array();
      for (const auto& c : result.clients)
        if (c.role == ClientRole::kWorker) per_worker.push_back(static_cast<double>(c.transitions) / result.seconds);
      runs.push_back({{"workers", w},
                      {"env_steps_per_s", p.learning_s > 0 ? p.learning_env_steps / p.learning_s : 0.0},
                      {"env_steps_per_s_per_worker", per_worker},
                      {"updates_per_s", p.learning_s > 0 ? static_cast<double>(a->updates) / p.learning_s : 0.0},
                      {"transport_fraction", p.transport_fraction},
                      {"warm_up_s", result.seconds - p.learning_s},
                      {"seconds", result.seconds}});
    }
    nlohmann::json out = {{"bench", "sac"},
                          {"torch_threads", info.intra_op_threads},
                          {"envs_per_worker", config.train.envs_per_worker},
                          {"batch_size", config.sac.batch_size},
                          {"resolution", config.task.camera.width},
                          {"runs", runs}};
    print_bench(out, a->json);
  });
}

}  // namespace

void add_sac_commands(CLI::App& app) {
  add_train_sac(*app.get_subcommand("train"));
  add_export_sac(app);
  add_bench_sac(app);
}

}  // namespace segnav::backend::cli
