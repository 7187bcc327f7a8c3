// Training checkpoints: model parameters, optimiser state, step counts, the full config and the
// latest metrics in one torch archive, tagged with the model name and a format version. Writes are
// atomic (temporary file in the same folder, fsync, rename): a crash mid-write leaves the previous
// checkpoint as it was. Loading refuses another model's checkpoint or a newer format.
#pragma once

#include <torch/torch.h>

#include <nlohmann/json.hpp>
#include <string>

namespace segnav::models {

inline constexpr int kCheckpointFormat = 1;

struct CheckpointMeta {
  std::string model;     // e.g. "goalreacher"
  int format = kCheckpointFormat;
  long long step = 0;    // environment steps (all ranks)
  long long updates = 0;
  nlohmann::json config;   // the model's whole config (GoalReacherConfig::to_json)
  nlohmann::json metrics;  // latest training metrics
};

void save_checkpoint(const std::string& path, const CheckpointMeta& meta, torch::nn::Module& model,
                     torch::optim::Optimizer* optimizer);
// A trainer's checkpoint: <out_dir>/latest.pt (the folder made when missing); returns its path.
std::string save_latest_checkpoint(const std::string& out_dir, const CheckpointMeta& meta, torch::nn::Module& model,
                                   torch::optim::Optimizer* optimizer);

// Reads the metadata only; throws segnav::Error when the file is not a segnav checkpoint, is
// another model's (expected_model non-empty) or has a newer format.
CheckpointMeta read_checkpoint_meta(const std::string& path, const std::string& expected_model);

// Metadata checked as above, then the parameters (and the optimiser state when given) loaded.
CheckpointMeta load_checkpoint(const std::string& path, const std::string& expected_model, torch::nn::Module& model,
                               torch::optim::Optimizer* optimizer);

// The task a checkpoint was trained on (its config's "task": camera, agent, ...), or null when
// its config records none.
nlohmann::json checkpoint_task(const std::string& path);

// The checkpoint's parameters, config and metrics without the optimiser state, written to `out`
// with metrics.exported_from naming the file: what a reference checkpoint ships. `net` is a module
// of the checkpoint's config, into which its parameters are loaded on the way.
void export_checkpoint(const std::string& checkpoint, const std::string& out, const std::string& model,
                       torch::nn::Module& net);

}  // namespace segnav::models
