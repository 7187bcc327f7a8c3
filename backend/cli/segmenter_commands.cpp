// segnav train | eval | bench | export segmenter: the single-frame segmenter.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "backend/cli/provenance.h"
#include "backend/cli/task_options.h"
#include "backend/cli/train_flags.h"
#include "models/core/test_ledger.h"
#include "models/core/torch_runtime.h"
#include "models/seg/segmenter_trainer.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

void print_progress(const models::seg::SegmenterProgress& p, bool tty) {
  char line[320];
  std::string val;
  if (p.validation.is_object() && p.validation["miou_goal"].is_number())
    val = " | val mIoU goal " + std::to_string(p.validation["miou_goal"].get<double>()).substr(0, 5);
  std::snprintf(line, sizeof line,
                "%s%lld/%lld steps (%.1f%%) | %.1f images/s | elapsed %s ETA %s | loss %.3f (avg %.3f) ce %.3f bce %.3f "
                "dice %.3f lr %.2e%s",
                tty ? "\r" : "", p.step, p.total_steps, 100.0 * static_cast<double>(p.step) / std::max(1LL, p.total_steps),
                p.images_per_s, duration(p.elapsed_s).c_str(), duration(p.eta_s).c_str(), p.loss, p.loss_average,
                p.class_loss, p.mask_loss, p.dice, p.learning_rate, val.c_str());
  std::fputs(line, stderr);
  if (!tty) std::fputc('\n', stderr);
  std::fflush(stderr);
}

void add_train(CLI::App& train) {
  auto* cmd = train.add_subcommand("segmenter", "the single-frame Mask2Former-style segmenter on a segmentation dataset");
  const auto flags = std::make_shared<TrainFlags>(
      *cmd, "runs/segmenter", std::vector<std::string>{"config", "dataset", "resume", "out", "threads", "device", "max_steps"},
      std::map<std::string, std::string>{{"config", "segmenter config JSON (models/configs/segmenter.json)"}});
  cmd->callback([flags] {
    const auto args = flags->read();
    const auto o = trainer_options<models::seg::SegmenterTrainOptions>(args);
    const auto info = models::configure_torch(args.threads);
    const bool tty = ::isatty(2);
    std::cerr << "segnav train segmenter: " << info.intra_op_threads << " torch threads, dataset "
              << o.config.train.dataset << ", out " << o.out_dir << "\n";
    models::seg::SegmenterHooks hooks;
    hooks.on_progress = [tty](const models::seg::SegmenterProgress& p) { print_progress(p, tty); };
    const auto result = models::seg::train_segmenter(o, hooks);
    if (tty) std::cerr << "\n";
    print_train_result(result);
  });
}

void print_miou(const nlohmann::json& r) {
  auto number = [](const nlohmann::json& v) { return v.is_number() ? v.get<double>() : std::nan(""); };
  std::printf("%-16s %10s %10s\n", "category", "segmenter", "colour");
  const auto& seg = r["segmenter"];
  const auto& col = r["colour_baseline"];
  for (const auto& [name, iou] : seg["per_category"].items()) {
    const double c = col.is_object() ? number(col["per_category"][name]) : std::nan("");
    if (std::isnan(number(iou)) && std::isnan(c)) continue;
    std::printf("%-16s %10.3f %10.3f\n", name.c_str(), number(iou), c);
  }
  std::printf("%-16s %10.3f %10.3f\n", "mIoU goal (6)", number(seg["miou_goal"]), col.is_object() ? number(col["miou_goal"]) : std::nan(""));
  std::printf("%-16s %10.3f %10.3f\n", "mIoU all", number(seg["miou_all"]), col.is_object() ? number(col["miou_all"]) : std::nan(""));
  if (seg.contains("intervals")) {
    const auto& i = seg["intervals"];
    std::printf("95 %% intervals (scenes resampled, %d scenes): mIoU goal [%.3f, %.3f], mIoU all [%.3f, %.3f]\n",
                i["clusters"].get<int>(), number(i["miou_goal"]["low"]), number(i["miou_goal"]["high"]),
                number(i["miou_all"]["low"]), number(i["miou_all"]["high"]));
  }
  std::printf("%d frames, %.2f ms per frame\n", r["frames"].get<int>(), r["ms_per_frame"].get<double>());
}

void add_eval(CLI::App& eval) {
  auto* cmd = eval.add_subcommand(
      "segmenter", "segmenter mIoU (six goal categories, all 40, per category) on shortest-path-follower trajectories");
  auto task = std::make_shared<TaskOptions>();
  struct Args {
    std::string ckpt, episodes, scene_dir, device = "cpu", again;
    int threads = 2, max_frames = 0;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  task->add_options(*cmd);
  cmd->add_option("--ckpt", args->ckpt, "segmenter checkpoint")->required();
  cmd->add_option("--episodes", args->episodes, "episode file (.json.gz) whose follower trajectories give the frames")
      ->required();
  cmd->add_option("--scene-dir", args->scene_dir, "folder the episodes' scene ids are relative to");
  cmd->add_option("--max-frames-per-episode", args->max_frames, "0: every step")->capture_default_str();
  cmd->add_option("--threads", args->threads, "threads")->capture_default_str();
  cmd->add_option("--device", args->device, "cpu | cuda[:N]")->capture_default_str();
  cmd->add_flag("--json", args->json, "print JSON on one line");
  cmd->add_option("--again", args->again, "on test scenes: evaluate the segmenter on test again, for this reason "
                                          "(recorded in its test ledger)");
  cmd->callback([task, args] {
    // The test ledger (models/core/test_ledger.h): refused before any frame when evaluated on test before.
    const auto dataset = sim::task::read_episodes(args->episodes);
    const std::vector<std::string> tested =
        models::touches_test_split(dataset.episodes) ? std::vector<std::string>{args->ckpt} : std::vector<std::string>{};
    models::check_test_evaluation(tested, args->again);
    models::configure_torch(args->threads);
    auto segmenter = models::seg::Segmenter::load(args->ckpt, args->device);
    auto config = task->load();
    if (task->width == 0) config.camera.width = segmenter->config().model.resolution;
    if (task->height == 0) config.camera.height = segmenter->config().model.resolution;
    const auto frames = sim::dataset::spf_trajectory_frames(config, dataset.episodes, args->scene_dir, args->threads,
                                                            args->max_frames);
    auto result = models::seg::evaluate_segmenter(*segmenter, frames, 32, [](int done, int total) {
      std::cerr << "\rframes " << done << "/" << total << std::flush;
    });
    std::cerr << "\n";
    result["episodes_file"] = args->episodes;
    result["episodes"] = dataset.episodes.size();
    result["width"] = config.camera.width;
    result["height"] = config.camera.height;
    if (!tested.empty()) {
      nlohmann::json recorded = {{"frames", result["frames"]}, {"episodes", result["episodes"]}};
      for (const auto& [key, value] : result["segmenter"].items())
        if (value.is_number() || key == "intervals") recorded[key] = value;  // not the per-category table
      models::record_test_evaluation(tested, command_line(), source_commit(), recorded, args->again);
    }
    if (args->json) std::cout << result.dump() << "\n";
    else print_miou(result);
  });
}

void add_bench(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("segmenter", "segmenter one-frame inference latency and training images/s");
  struct Args {
    std::string config;
    int threads = 2, frames = 50, steps = 10;
    bool json = false;
  };
  auto args = std::make_shared<Args>();
  cmd->add_option("--config", args->config, "segmenter config JSON (default: built-in defaults)");
  cmd->add_option("--threads", args->threads, "torch threads")->capture_default_str();
  cmd->add_option("--frames", args->frames, "timed one-frame inferences")->capture_default_str();
  cmd->add_option("--steps", args->steps, "timed training steps (batch of the config)")->capture_default_str();
  cmd->add_flag("--json", args->json, "print JSON on one line");
  cmd->callback([args] {
    const auto config = args->config.empty() ? models::seg::SegmenterConfig{} : models::seg::SegmenterConfig::load(args->config);
    const auto result = models::seg::bench_segmenter(config, args->threads, args->frames, args->steps);
    print_bench(result, args->json);
  });
}

void add_export(CLI::App& app) {
  auto* exp = app.add_subcommand("export", "checkpoints for inference, without optimiser state");
  exp->require_subcommand(1);
  add_export_command(*exp, "segmenter", "a segmenter checkpoint's weights, config and colour floor",
                     models::seg::export_segmenter);
}

}  // namespace

void add_segmenter_commands(CLI::App& app) {
  add_export(app);
  add_train(*app.get_subcommand("train"));
  add_eval(*app.get_subcommand("eval"));
  add_bench(*app.get_subcommand("bench"));
}

}  // namespace segnav::backend::cli
