// segnav dataset trajectories | train segdt | export segdt | bench segdt: SegDT, the segmenting
// decision transformer. `eval --agent segdt` lives with the other agents in nav_commands.cpp.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "backend/cli/train_flags.h"
#include "models/core/torch_runtime.h"
#include "models/rl/distributed_config.h"
#include "models/segdt/segdt_online.h"
#include "models/segdt/segdt_trainer.h"
#include "models/segdt/trajectory_recorder.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

void add_trajectories(CLI::App& dataset) {
  auto* cmd = dataset.add_subcommand("trajectories", "teacher trajectories for SegDT's behaviour cloning");
  auto r = std::make_shared<models::segdt::RecordRequest>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("--teacher", r->teacher, "goalreacher (RNN on ground-truth masks) | spf (shortest-path follower)")
      ->capture_default_str();
  cmd->add_option("--teacher-ckpt", r->teacher_checkpoint, "GoalReacher checkpoint")->capture_default_str();
  cmd->add_option("--scenes", r->scenes, "scene set: train | val | test (or a -house set)[:N]")->capture_default_str();
  cmd->add_option("--task-config", r->task_config,
                  "ObjectGoal task config JSON (houses: models/configs/task_objectgoal_house.json)");
  cmd->add_option("--episodes", r->episodes, "episodes in all, spread over the scenes")->capture_default_str();
  cmd->add_option("--seed", r->seed, "episode seed")->capture_default_str();
  cmd->add_option("--width", r->width, "frame width")->capture_default_str();
  cmd->add_option("--height", r->height, "frame height")->capture_default_str();
  cmd->add_flag("--sample", r->sample, "the GoalReacher samples its actions instead of taking the most likely");
  cmd->add_option("--envs", r->envs, "environments run side by side")->capture_default_str();
  cmd->add_option("--threads", r->threads, "threads")->capture_default_str();
  cmd->add_option("--device", r->device, "teacher device: cpu | cuda[:N]")->capture_default_str();
  cmd->add_option("--out", *out, "output folder")->required();
  cmd->callback([r, out] {
    models::configure_torch(r->threads);
    const auto start = std::chrono::steady_clock::now();
    const bool tty = ::isatty(2);
    const auto trajectories = models::segdt::record_trajectories(*r, [tty](int done, int total) {
      if (tty || done % 100 == 0 || done == total) std::cerr << (tty ? "\r" : "") << "episodes " << done << "/" << total << (tty ? "" : "\n") << std::flush;
    });
    if (tty) std::cerr << "\n";
    long long steps = 0, successes = 0;
    double spl = 0;
    for (const auto& t : trajectories) {
      steps += t.steps();
      successes += t.success;
      spl += t.spl;
    }
    const double n = static_cast<double>(trajectories.size());
    const nlohmann::json meta = {{"teacher", r->teacher},
                                 {"teacher_checkpoint", r->teacher == "spf" ? "" : r->teacher_checkpoint},
                                 {"scenes", r->scenes},
                                 {"task_config", r->task_config},
                                 {"seed", r->seed},
                                 {"sample", r->sample},
                                 {"teacher_sr", successes / n},
                                 {"teacher_spl", spl / n}};
    sim::dataset::write_trajectory_dataset(trajectories, *out, meta.dump());
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::cout << "wrote " << trajectories.size() << " episodes (" << steps << " steps; teacher SR "
              << successes / n << ", SPL " << spl / n << ") to " << *out << " in " << seconds << " s\n";
  });
}

void print_progress(const models::segdt::SegDTProgress& p, bool tty) {
  char line[700];
  std::string val;
  if (p.validation.is_object() && p.validation.contains("action_accuracy"))
    val = " | val acc " + std::to_string(p.validation["action_accuracy"].get<double>()).substr(0, 5) + " goal IoU " +
          std::to_string(p.validation["goal_iou"].get<double>()).substr(0, 5);
  if (p.phase == "online") {
    char online[200];
    std::snprintf(online, sizeof online, " | ppo %.3f | SR/SPL SegDT %.2f/%.2f (%d) RNN %.2f/%.2f (%d) | %lld env steps",
                  p.ppo_loss, p.segdt_success, p.segdt_spl, p.segdt_episodes, p.rnn_success, p.rnn_spl, p.rnn_episodes,
                  p.env_steps);
    val += online;
  }
  std::snprintf(line, sizeof line,
                "%s%lld/%lld %s (%.1f%%) | %.2f steps/s | elapsed %s ETA %s | loss %.3f act %.3f value %.3f seg %.3f "
                "acc %.3f goal IoU %.3f lr %.2e%s",
                tty ? "\r" : "", p.step, p.total_steps, p.phase == "online" ? "updates" : "steps", 100.0 * static_cast<double>(p.step) / std::max(1LL, p.total_steps),
                p.steps_per_s, duration(p.elapsed_s).c_str(), duration(p.eta_s).c_str(), p.loss, p.action_loss,
                p.value_loss, p.segmentation_loss, p.action_accuracy, p.goal_iou, p.learning_rate, val.c_str());
  std::fputs(line, stderr);
  if (!tty) std::fputc('\n', stderr);
  std::fflush(stderr);
}

void add_train(CLI::App& train) {
  auto* cmd = train.add_subcommand("segdt", "SegDT: offline behaviour cloning on teacher trajectories, then online "
                                             "fine-tuning on the RNN's rollouts (PPO + distillation)");
  auto phase = std::make_shared<std::string>("offline");
  cmd->add_option("--phase", *phase, "offline | online (starts from the config's online.init)")->capture_default_str();
  std::vector<std::string> keys = {"config", "dataset", "resume", "out", "threads", "device", "max_steps"};
  keys.insert(keys.end(), rank_keys().begin(), rank_keys().end());
  const auto flags = std::make_shared<TrainFlags>(
      *cmd, "runs/segdt", keys,
      std::map<std::string, std::string>{{"config", "SegDT config JSON (models/configs/segdt.json)"},
                                         {"dataset", "trajectory folder (overrides the config's train.dataset)"},
                                         {"max_steps", "stop after this many steps or updates (default: the config's)"}});
  cmd->callback([flags, phase] {
    const auto args = flags->read();
    SEGNAV_CHECK(*phase == "offline" || *phase == "online", "--phase: offline or online, not '" + *phase + "'");
    SEGNAV_CHECK(*phase == "online" || args.distributed.world_size == 1,
                 "--world-size: the offline phase runs in one process (the online phase is DD-PPO)");
    auto o = trainer_options<models::segdt::SegDTTrainOptions>(args);
    o.distributed = args.distributed;
    const auto info = models::configure_torch(args.threads);
    const bool tty = ::isatty(2);
    const bool online = *phase == "online";
    std::cerr << "segnav train segdt --phase " << *phase << ": " << info.intra_op_threads << " torch threads, "
              << (online ? "from " + o.config.online.init + " with the RNN " + o.config.online.teacher
                         : "dataset " + o.config.train.dataset)
              << ", out " << o.out_dir << "\n";
    models::segdt::SegDTHooks hooks;
    hooks.on_progress = [tty](const models::segdt::SegDTProgress& p) { print_progress(p, tty); };  // rank 0
    const auto result = online ? models::segdt::train_segdt_online(o, hooks) : models::segdt::train_segdt_offline(o, hooks);
    if (tty) std::cerr << "\n";
    print_train_result(result);
  });
}

void add_export(CLI::App& exp) {
  add_export_command(exp, "segdt", "a SegDT checkpoint's weights, config and metrics", models::segdt::export_segdt);
}

void add_bench(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("segdt", "SegDT per-step latency with and without the cache, training steps/s");
  struct Args {
    std::string config;
    int threads = 2, repeats = 20, steps = 5;
    std::string device = "cpu";
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--config", args->config, "SegDT config JSON (default: the built-in defaults)");
  cmd->add_option("--threads", args->threads, "torch threads")->capture_default_str();
  cmd->add_option("--repeats", args->repeats, "timed steps per history length")->capture_default_str();
  cmd->add_option("--steps", args->steps, "timed training steps")->capture_default_str();
  cmd->add_option("--device", args->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->add_flag("--json", args->json, "print JSON on one line");
  cmd->callback([args] {
    const auto config = args->config.empty() ? models::segdt::SegDTConfig{} : models::segdt::SegDTConfig::load(args->config);
    const auto result = models::segdt::bench_segdt(config, args->threads, args->repeats, args->steps, args->device);
    print_bench(result, args->json);
  });
}

}  // namespace

void add_segdt_commands(CLI::App& app) {
  add_trajectories(*app.get_subcommand("dataset"));
  add_train(*app.get_subcommand("train"));
  add_export(*app.get_subcommand("export"));
  add_bench(*app.get_subcommand("bench"));
}

}  // namespace segnav::backend::cli
