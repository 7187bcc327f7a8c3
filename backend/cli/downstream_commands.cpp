// segnav train downstream: one of the embodiment paper's downstream 3D tasks (models/downstream)
// on datasets written by `segnav dataset downstream`, its encoder from the SAC checkpoint or from
// scratch; the final network's val metric is printed and stored in the checkpoint.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_training.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

namespace dn = models::downstream;

void add_train_downstream(CLI::App& train) {
  auto* cmd = train.add_subcommand("downstream", "a downstream 3D task (pose, depth, normal, optical_flow, scene_flow) "
                                                 "on the SAC encoder or from scratch");
  auto c = std::make_shared<dn::DownstreamConfig>();
  auto file = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  auto threads = std::make_shared<int>(2);
  auto device = std::make_shared<std::string>("cpu");
  cmd->add_option("--config", *file, "downstream config JSON (the flags below override it)");
  // Flags that override the config only when given.
  auto task = std::make_shared<std::string>(), init = std::make_shared<std::string>(), encoder = std::make_shared<std::string>();
  auto train_data = std::make_shared<std::string>(), val_data = std::make_shared<std::string>();
  auto steps = std::make_shared<long long>(0);
  auto seed = std::make_shared<long long>(-1);
  auto freeze = std::make_shared<bool>(false);
  cmd->add_option("--task", *task, "pose | depth | normal | optical_flow | scene_flow");
  cmd->add_option("--init", *init, "pretrained (the SAC encoder) | scratch");
  cmd->add_option("--encoder", *encoder, "SAC checkpoint (weights when pretrained, sizes always)");
  cmd->add_option("--train-data", *train_data, "training dataset folder (segnav dataset downstream)");
  cmd->add_option("--val-data", *val_data, "validation dataset folder");
  cmd->add_option("--steps", *steps, "optimiser steps");
  cmd->add_option("--seed", *seed, "seed");
  cmd->add_flag("--freeze-encoder", *freeze, "train the decoder only");
  cmd->add_option("--threads", *threads, "torch threads")->capture_default_str();
  cmd->add_option("--device", *device, "cpu | cuda[:N]")->capture_default_str();
  cmd->add_option("--out", *out, "checkpoint to write (empty: none)");
  cmd->callback([=] {
    dn::DownstreamConfig config = file->empty() ? dn::DownstreamConfig{} : dn::DownstreamConfig::load(*file);
    if (!task->empty()) config.task = *task;
    if (!init->empty()) config.init = *init;
    if (!encoder->empty()) config.encoder = *encoder;
    if (!train_data->empty()) config.train_data = *train_data;
    if (!val_data->empty()) config.val_data = *val_data;
    if (*steps > 0) config.steps = *steps;
    if (*seed >= 0) config.seed = static_cast<std::uint64_t>(*seed);
    if (*freeze) config.freeze_encoder = true;
    config.validate();
    models::configure_torch(*threads);
    const auto metric = dn::task_metric(config.task_kind());
    dn::DownstreamHooks hooks;
    hooks.on_progress = [&](const dn::DownstreamProgress& p) {
      std::fprintf(stderr, "%s %lld/%lld | loss %.4f (avg %.4f) | lr %.2e | %.0f samples/s | %s%s\n",
                   config.task.c_str(), p.step, p.total_steps, p.loss, p.loss_average, p.learning_rate, p.samples_per_s,
                   duration(p.elapsed_s).c_str(),
                   p.val_metric ? (std::string(" | val ") + metric.name + " " + std::to_string(*p.val_metric)).c_str() : "");
    };
    const auto result = dn::train_downstream(config, *out, models::parse_device(*device), hooks);
    std::printf("%s (%s encoder): val %s %.4f (floor %.4f) over %lld samples after %lld steps (%.0f s)%s\n",
                config.task.c_str(), config.init.c_str(), metric.name, result.metric, result.floor,
                static_cast<long long>(result.val_samples), result.steps,
                result.train_seconds, out->empty() ? "" : ("; wrote " + *out).c_str());
  });
}

}  // namespace

void add_downstream_commands(CLI::App& app) { add_train_downstream(*app.get_subcommand("train")); }

}  // namespace segnav::backend::cli
