// segnav train goalreacher | bench train: training learned agents from the command line.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "backend/cli/train_flags.h"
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

// The flags of a policy-training command: its config, where it writes, how many updates, its ranks.
std::shared_ptr<TrainFlags> policy_train_flags(CLI::App& cmd, const std::string& out, const std::string& config_help) {
  std::vector<std::string> keys = {"config", "resume", "out", "threads", "device", "max_updates"};
  keys.insert(keys.end(), rank_keys().begin(), rank_keys().end());
  return std::make_shared<TrainFlags>(cmd, out, keys, std::map<std::string, std::string>{{"config", config_help}});
}

// Sets up torch and the run from `a`, trains with progress lines on stderr, prints the result as
// JSON on stdout.
void run_training(const std::string& name, const TrainCommandOptions& a, models::rl::TrainRun& run,
                  const std::function<models::rl::TrainResult(const models::rl::TrainHooks&)>& train) {
  check_config_given(a);
  const auto info = models::configure_torch(a.threads);
  run.resume = a.resume;
  run.out_dir = a.out;
  run.device = a.device;
  run.distributed = a.distributed;
  run.max_updates = a.max_steps;
  const bool tty = ::isatty(2);
  std::cerr << "segnav train " << name << ": rank " << run.distributed.rank << "/" << run.distributed.world_size << ", "
            << info.intra_op_threads << " torch threads, libtorch " << info.version << ", out " << run.out_dir << "\n";
  models::rl::TrainHooks hooks;
  hooks.on_update = [tty](const models::rl::TrainProgress& p) { print_progress(p, tty); };
  const auto result = train(hooks);
  if (tty) std::cerr << "\n";
  print_train_result(result);
}

}  // namespace

void add_train_commands(CLI::App& app) {
  auto* train = app.add_subcommand("train", "train a learned agent");
  train->require_subcommand(1);
  auto* cmd = train->add_subcommand("goalreacher", "GoalReacher: DAgger from the follower, then PPO (DD-PPO ranks)");
  const auto flags = policy_train_flags(*cmd, "runs/goalreacher", "GoalReacher config JSON (models/configs/goalreacher.json)");
  cmd->callback([flags] {
    const auto args = flags->read();
    auto o = std::make_shared<models::rl::TrainOptions>();
    o->config_given = !args.config.empty();
    if (o->config_given) o->config = models::policy::GoalReacherConfig::load(args.config);
    run_training("goalreacher", args, *o, [o](const auto& hooks) { return models::rl::train_goalreacher(*o, hooks); });
  });

  auto* lcmd = train->add_subcommand("lstde", "L-sTDE navigation model: DAgger from the exploring oracle, then PPO, "
                                               "S and G masked as the counterfactual setting asks");
  const auto lflags = policy_train_flags(*lcmd, "runs/lstde", "L-sTDE config JSON (models/configs/lstde.json)");
  auto setting = std::make_shared<std::string>();
  lcmd->add_option("--setting", *setting,
                   "I (fact model), II (the counterfactual model pi-bar: S and G always masked) or III (randomly "
                   "masked); default: the config's");
  lcmd->callback([lflags, setting] {
    const auto args = lflags->read();
    auto o = std::make_shared<models::lstde::LstdeTrainOptions>();
    o->config_given = !args.config.empty();
    if (o->config_given) o->config = models::lstde::LstdeConfig::load(args.config);
    if (!setting->empty()) o->setting = models::lstde::setting_from_name(*setting);
    run_training("lstde", args, *o, [o](const auto& hooks) { return models::lstde::train_lstde(*o, hooks); });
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
  add_export_command(*app.get_subcommand("export"), "lstde", "an L-sTDE checkpoint's weights, config and metrics",
                     models::lstde::export_lstde);
}

}  // namespace segnav::backend::cli
