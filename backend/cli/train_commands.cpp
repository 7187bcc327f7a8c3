// segnav train goalreacher | bench train: training learned agents from the command line.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "models/core/torch_runtime.h"
#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_training.h"
#include "models/rl/trainer.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

void print_progress(const models::rl::TrainProgress& p, bool tty) {
  char line[320];
  std::snprintf(line, sizeof line,
                "%s%lld/%lld steps (%.1f%%) | %.0f steps/s | elapsed %s ETA %s | %s beta %.2f | SR %.3f SPL %.3f "
                "(%d ep) | loss %.4f pi %.4f v %.4f H %.3f acc %.3f",
                tty ? "\r" : "", p.step, p.total_steps, 100.0 * static_cast<double>(p.step) / std::max(1LL, p.total_steps),
                p.steps_per_s, duration(p.elapsed_s).c_str(), duration(p.eta_s).c_str(), p.phase.c_str(), p.beta,
                p.success, p.spl, p.episodes, p.total_loss, p.policy_loss, p.value_loss, p.entropy, p.accuracy);
  std::fputs(line, stderr);
  if (!tty) std::fputc('\n', stderr);
  std::fflush(stderr);
}

}  // namespace

void add_distributed_options(CLI::App& cmd, models::rl::DistributedConfig& d) {
  cmd.add_option("--world-size", d.world_size, "data-parallel ranks (DD-PPO over Gloo)")->capture_default_str();
  cmd.add_option("--rank", d.rank, "this process's rank")->capture_default_str();
  cmd.add_option("--master-addr", d.master_addr, "TCPStore rendezvous address (rank 0 serves it)")->capture_default_str();
  cmd.add_option("--master-port", d.master_port, "TCPStore rendezvous port")->capture_default_str();
  cmd.add_option("--dist-timeout", d.timeout_s, "seconds before a missing or dead rank fails the others")
      ->capture_default_str();
  // Under srun no rank flags are needed: SLURM_PROCID, SLURM_NTASKS and the node list say it all.
  cmd.parse_complete_callback([&cmd, &d] {
    if (cmd.count("--world-size") == 0 && cmd.count("--rank") == 0 && models::rl::distributed_from_slurm(d))
      std::cerr << "under Slurm: rank " << d.rank << " of " << d.world_size << ", rendezvous at " << d.master_addr << ":"
                << d.master_port << "\n";
  });
}

namespace {

// The options every policy-training command takes.
struct TrainArgs {
  std::string config, resume, out, device = "cpu";
  int threads = 2;
  long long max_updates = -1;
  models::rl::DistributedConfig distributed;
};

void add_train_options(CLI::App& cmd, TrainArgs& a, const std::string& config_help) {
  cmd.add_option("--config", a.config, config_help);
  cmd.add_option("--resume", a.resume, "checkpoint to continue from");
  cmd.add_option("--out", a.out, "folder for latest.pt / best.pt")->capture_default_str();
  cmd.add_option("--threads", a.threads, "torch intra-op threads")->capture_default_str();
  cmd.add_option("--device", a.device, "cpu | cuda[:N]")->capture_default_str();
  cmd.add_option("--max-updates", a.max_updates, "stop after this many updates (default: the config's steps)");
  add_distributed_options(cmd, a.distributed);
}

// Sets up torch and the run from `a`, trains with progress lines on stderr, prints the result as
// JSON on stdout.
void run_training(const std::string& name, const TrainArgs& a, models::rl::TrainRun& run,
                  const std::function<models::rl::TrainResult(const models::rl::TrainHooks&)>& train) {
  SEGNAV_CHECK(!a.config.empty() || !a.resume.empty(), "give --config FILE (or --resume CKPT)");
  const auto info = models::configure_torch(a.threads);
  run.resume = a.resume;
  run.out_dir = a.out;
  run.device = a.device;
  run.distributed = a.distributed;
  run.max_updates = a.max_updates;
  const bool tty = ::isatty(2);
  std::cerr << "segnav train " << name << ": rank " << run.distributed.rank << "/" << run.distributed.world_size << ", "
            << info.intra_op_threads << " torch threads, libtorch " << info.version << ", out " << run.out_dir << "\n";
  models::rl::TrainHooks hooks;
  hooks.on_update = [tty](const models::rl::TrainProgress& p) { print_progress(p, tty); };
  const auto result = train(hooks);
  if (tty) std::cerr << "\n";
  nlohmann::json out = result.last.to_json();
  out["checkpoint"] = result.checkpoint;
  out["seconds"] = result.seconds;
  std::cout << out.dump() << "\n";
}

}  // namespace

void add_train_commands(CLI::App& app) {
  auto* train = app.add_subcommand("train", "train a learned agent");
  train->require_subcommand(1);
  auto* cmd = train->add_subcommand("goalreacher", "GoalReacher: DAgger from the follower, then PPO (DD-PPO ranks)");
  auto args = std::make_shared<TrainArgs>();
  args->out = "runs/goalreacher";
  add_train_options(*cmd, *args, "GoalReacher config JSON (models/configs/goalreacher.json)");
  cmd->callback([args] {
    auto o = std::make_shared<models::rl::TrainOptions>();
    o->config_given = !args->config.empty();
    if (o->config_given) o->config = models::policy::GoalReacherConfig::load(args->config);
    run_training("goalreacher", *args, *o, [o](const auto& hooks) { return models::rl::train_goalreacher(*o, hooks); });
  });

  auto* lcmd = train->add_subcommand("lstde", "L-sTDE navigation model: DAgger from the exploring oracle, then PPO, "
                                               "S and G masked as the counterfactual setting asks");
  auto largs = std::make_shared<TrainArgs>();
  largs->out = "runs/lstde";
  auto setting = std::make_shared<std::string>();
  add_train_options(*lcmd, *largs, "L-sTDE config JSON (models/configs/lstde.json)");
  lcmd->add_option("--setting", *setting,
                   "I (fact model), II (the counterfactual model pi-bar: S and G always masked) or III (randomly "
                   "masked); default: the config's");
  lcmd->callback([largs, setting] {
    auto o = std::make_shared<models::lstde::LstdeTrainOptions>();
    o->config_given = !largs->config.empty();
    if (o->config_given) o->config = models::lstde::LstdeConfig::load(largs->config);
    if (!setting->empty()) o->setting = models::lstde::setting_from_name(*setting);
    run_training("lstde", *largs, *o, [o](const auto& hooks) { return models::lstde::train_lstde(*o, hooks); });
  });

  auto* bench = app.get_subcommand("bench");
  auto* b = bench->add_subcommand("train", "training loop env steps/s (collect + learn) for 1..N ranks, per phase");
  struct BenchArgs {
    std::string config, algo = "ppo", init;
    std::vector<int> ranks{1, 2};
    bool serial = false;
    int updates = 3, threads = 2, envs = 0, rollout = 0;
    bool json = false;
  };
  auto bargs = std::make_shared<BenchArgs>();
  b->add_option("--config", bargs->config, "GoalReacher config JSON (default: built-in defaults)");
  b->add_option("--algo", bargs->algo, "ppo | dagger")->capture_default_str();
  b->add_option("--ranks", bargs->ranks, "world sizes to measure (ranks run as threads, Gloo on loopback)")
      ->capture_default_str();
  b->add_option("--updates", bargs->updates, "timed updates after one warm-up")->capture_default_str();
  b->add_option("--threads", bargs->threads, "threads in all (split over the ranks)")->capture_default_str();
  b->add_option("--envs", bargs->envs, "environments per rank (default: the config's)");
  b->add_option("--rollout", bargs->rollout, "rollout steps T (default: the config's)");
  b->add_option("--init", bargs->init,
                "GoalReacher checkpoint to start from (default: a fresh network, whose episodes last a few steps)");
  b->add_flag("--serial", bargs->serial, "collect, then learn, in turn (train.overlap false)");
  b->add_flag("--json", bargs->json, "print JSON on one line");
  b->callback([bargs] {
    auto config = bargs->config.empty() ? models::policy::GoalReacherConfig{}
                                        : models::policy::GoalReacherConfig::load(bargs->config);
    if (bargs->envs > 0) config.train.envs = bargs->envs;
    if (bargs->rollout > 0) config.train.rollout_steps = bargs->rollout;
    if (bargs->serial) config.train.overlap = false;
    config.validate();
    auto result = models::rl::bench_train(config, bargs->ranks, bargs->updates, bargs->threads, bargs->algo, bargs->init);
    print_bench(result, bargs->json);
  });
}

void add_export_lstde(CLI::App& app) {
  auto* exported = app.get_subcommand("export")->add_subcommand("lstde", "an L-sTDE checkpoint's weights, config and metrics");
  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  exported->add_option("--ckpt", *in, "training checkpoint")->required();
  exported->add_option("--out", *out, "output file")->required();
  exported->callback([in, out] {
    models::lstde::export_lstde(*in, *out);
    std::cout << "wrote " << *out << " (" << std::filesystem::file_size(*out) << " bytes)\n";
  });
}

}  // namespace segnav::backend::cli
