// What the training and export commands share, declared once: the options of every
// `segnav train NAME` as one FieldTable (sims/core/fields.h), whose flags each command takes a
// subset of (field_flags.h), and `segnav export NAME` as --ckpt and --out around one exporter.
#pragma once

#include <functional>
#include <iostream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "backend/cli/field_flags.h"
#include "models/rl/distributed_config.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {

struct TrainCommandOptions {
  std::string config, dataset, resume, out, device = "cpu";
  int threads = 2;
  long long max_steps = -1;  // --max-steps or --max-updates, in the command's unit; -1: the config's
  models::rl::DistributedConfig distributed;
};

// config, dataset, resume, out, threads, device, max_steps, max_updates, and the rank fields
// world_size, rank, master_addr, master_port, dist_timeout (DD-PPO over Gloo).
const FieldTable<TrainCommandOptions>& train_command_table();
// The rank fields, for a command that trains over ranks.
const std::vector<std::string>& rank_keys();

// A training command's flags: `keys` of the table, with `out` as --out's default and `help`
// overriding the table's help (at least "config": which config it reads).
class TrainFlags {
 public:
  TrainFlags(CLI::App& command, const std::string& out, std::vector<std::string> keys,
             const std::map<std::string, std::string>& help);
  // The options given. A command with rank flags, given none of them under srun, takes its rank
  // from Slurm (SLURM_PROCID, SLURM_NTASKS, the node list) and says so on stderr.
  TrainCommandOptions read() const;

 private:
  std::unique_ptr<TableFlags<TrainCommandOptions>> flags_;
  bool ranks_ = false;
};

// segnav export NAME --ckpt FILE --out FILE: `write` makes the inference file from the training
// checkpoint; the command prints its size.
void add_export_command(CLI::App& exports, const std::string& name, const std::string& summary,
                        std::function<void(const std::string& checkpoint, const std::string& out)> write);

// A training run starts from --config or continues from --resume: an error naming both otherwise.
void check_config_given(const TrainCommandOptions& a);

// A supervised trainer's options (the segmenter's, SegDT's) from the command's: its config from
// --config (without it, --resume's checkpoint's), --dataset over the config's train.dataset.
template <class TrainerOptions>
TrainerOptions trainer_options(const TrainCommandOptions& a) {
  check_config_given(a);
  TrainerOptions o;
  o.config_given = !a.config.empty();
  if (o.config_given) o.config = decltype(o.config)::load(a.config);
  if (!a.dataset.empty()) o.config.train.dataset = a.dataset;
  o.resume = a.resume;
  o.out_dir = a.out;
  o.device = a.device;
  o.max_steps = a.max_steps;
  return o;
}

// A training run's result as one JSON line on stdout: its last progress, checkpoint and seconds.
template <class Result>
void print_train_result(const Result& result) {
  auto out = result.last.to_json();
  out["checkpoint"] = result.checkpoint;
  out["seconds"] = result.seconds;
  std::cout << out.dump() << "\n";
}

}  // namespace segnav::backend::cli
