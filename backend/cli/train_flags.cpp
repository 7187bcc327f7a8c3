#include "backend/cli/train_flags.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>

namespace segnav::backend::cli {

const FieldTable<TrainCommandOptions>& train_command_table() {
  using O = TrainCommandOptions;
  using D = models::rl::DistributedConfig;
  static const auto t = FieldTable<O>()
      .add("config", &O::config, "config JSON")
      .add("dataset", &O::dataset, "dataset folder (overrides the config's train.dataset)")
      .add("resume", &O::resume, "checkpoint to continue from")
      .add("out", &O::out, "folder for latest.pt")
      .add("threads", &O::threads, "torch intra-op threads", {1, 256})
      .add("device", &O::device, "cpu | cuda[:N]")
      .add("max_steps", &O::max_steps, "stop after this many steps (default: the config's)", {-1, 1e15})
      .add("max_updates", &O::max_steps, "stop after this many updates (default: the config's steps)", {-1, 1e15})
      .add("world_size", &O::distributed, &D::world_size, "data-parallel ranks (DD-PPO over Gloo)", {1, 4096})
      .add("rank", &O::distributed, &D::rank, "this process's rank", {0, 4095})
      .add("master_addr", &O::distributed, &D::master_addr, "TCPStore rendezvous address (rank 0 serves it)")
      .add("master_port", &O::distributed, &D::master_port, "TCPStore rendezvous port", {1, 65535})
      .add("dist_timeout", &O::distributed, &D::timeout_s, "seconds before a missing or dead rank fails the others",
           {1, 1e6});
  return t;
}

const std::vector<std::string>& rank_keys() {
  static const std::vector<std::string> keys = {"world_size", "rank", "master_addr", "master_port", "dist_timeout"};
  return keys;
}

TrainFlags::TrainFlags(CLI::App& command, const std::string& out, std::vector<std::string> keys,
                       const std::map<std::string, std::string>& help) {
  TrainCommandOptions defaults;
  defaults.out = out;
  ranks_ = std::find(keys.begin(), keys.end(), "world_size") != keys.end();
  flags_ = std::make_unique<TableFlags<TrainCommandOptions>>(command, train_command_table(), defaults, keys, help);
}

TrainCommandOptions TrainFlags::read() const {
  auto o = flags_->read();
  if (ranks_ && !flags_->given("world_size") && !flags_->given("rank") && models::rl::distributed_from_slurm(o.distributed))
    std::cerr << "under Slurm: rank " << o.distributed.rank << " of " << o.distributed.world_size
              << ", rendezvous at " << o.distributed.master_addr << ":" << o.distributed.master_port << "\n";
  return o;
}

void check_config_given(const TrainCommandOptions& a) {
  SEGNAV_CHECK(!a.config.empty() || !a.resume.empty(), "give --config FILE (or --resume CKPT)");
}

void add_export_command(CLI::App& exports, const std::string& name, const std::string& summary,
                        std::function<void(const std::string& checkpoint, const std::string& out)> write) {
  auto* cmd = exports.add_subcommand(name, summary);
  auto in = std::make_shared<std::string>(), out = std::make_shared<std::string>();
  cmd->add_option("--ckpt", *in, "training checkpoint")->required();
  cmd->add_option("--out", *out, "output file")->required();
  cmd->callback([in, out, write = std::move(write)] {
    write(*in, *out);
    std::cout << "wrote " << *out << " (" << std::filesystem::file_size(*out) << " bytes)\n";
  });
}

}  // namespace segnav::backend::cli
