// segnav train downstream: one of the embodiment paper's downstream 3D tasks (models/downstream)
// on datasets written by `segnav dataset downstream`, its encoder from the SAC checkpoint or from
// scratch; the final network's val metric is printed and stored in the checkpoint.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "backend/cli/train_flags.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_training.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

namespace dn = models::downstream;

void add_train_downstream(CLI::App& train) {
  auto* cmd = train.add_subcommand("downstream", "a downstream 3D task (pose, depth, normal, optical_flow, scene_flow) "
                                                 "on the SAC encoder or from scratch");
  // The run's flags, then one flag per config key, each overriding the config file only when given.
  const auto run = std::make_shared<TrainFlags>(
      *cmd, "", std::vector<std::string>{"config", "out", "threads", "device"},
      std::map<std::string, std::string>{{"config", "downstream config JSON (the flags below override it)"},
                                         {"out", "checkpoint to write (empty: none)"}});
  const auto keys = std::make_shared<TableFlags<dn::DownstreamConfig>>(*cmd, dn::DownstreamConfig::fields(),
                                                                      dn::DownstreamConfig{});
  cmd->callback([run, keys] {
    const auto options = run->read();
    const auto config = keys->read_onto(options.config.empty() ? dn::DownstreamConfig{}
                                                               : dn::DownstreamConfig::load(options.config));
    config.validate();
    models::configure_torch(options.threads);
    const auto metric = dn::task_metric(config.task_kind());
    dn::DownstreamHooks hooks;
    hooks.on_progress = [&](const dn::DownstreamProgress& p) {
      std::fprintf(stderr, "%s %lld/%lld | loss %.4f (avg %.4f) | lr %.2e | %.0f samples/s | %s%s\n",
                   config.task.c_str(), p.step, p.total_steps, p.loss, p.loss_average, p.learning_rate, p.samples_per_s,
                   duration(p.elapsed_s).c_str(),
                   p.val_metric ? (std::string(" | val ") + metric.name + " " + std::to_string(*p.val_metric)).c_str() : "");
    };
    const auto result = dn::train_downstream(config, options.out, models::parse_device(options.device), hooks);
    std::printf("%s (%s encoder): val %s %.4f (floor %.4f) over %lld samples after %lld steps (%.0f s)%s\n",
                config.task.c_str(), config.init.c_str(), metric.name, result.metric, result.floor,
                static_cast<long long>(result.val_samples), result.steps,
                result.train_seconds, options.out.empty() ? "" : ("; wrote " + options.out).c_str());
    if (result.test_metric)
      std::printf("%s (%s encoder): test %s %.4f over %lld samples\n", config.task.c_str(), config.init.c_str(), metric.name,
                  *result.test_metric, static_cast<long long>(result.test_samples));
  });
}

}  // namespace

void add_downstream_commands(CLI::App& app) { add_train_downstream(*app.get_subcommand("train")); }

}  // namespace segnav::backend::cli
