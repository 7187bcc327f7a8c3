// The tensors that travel over a PairLink, each a flat uint8 buffer whose size both sides derive
// from the run's config (the learner publishes it in the store):
//   transitions (worker -> learner): a header {client, sequence, parameter version, records}
//     and envs x chunk_steps records, one per environment step: the observation's newest frame
//     and sensor vector, the action, the reward, the episode's return/success/SPL where it ended,
//     the environment index and flags (episode start, episode end);
//   evaluation (evaluator -> learner): one finished episode under a parameter version;
//   parameters (learner -> client): a version and the acting parameters (encoder, actor).
#pragma once

#include <torch/torch.h>

#include <cstdint>
#include <vector>

#include "models/sac/sac_config.h"

namespace segnav::models::sac {

struct TransitionRecord {
  std::vector<std::uint8_t> frame;  // H x W x 3
  std::vector<float> sensors;       // S
  float action[2] = {0, 0};
  float reward = 0;
  float episode_return = 0, success = 0, spl = 0;  // where episode_end
  std::int32_t env = 0;
  bool episode_start = false, episode_end = false;
};

struct TransitionChunk {
  std::int64_t client = 0, sequence = 0, version = 0;
  std::vector<TransitionRecord> records;
};

class TransitionCodec {
 public:
  explicit TransitionCodec(const SacConfig& config);
  std::size_t record_bytes() const { return record_bytes_; }
  int records_per_chunk() const { return records_; }
  torch::Tensor empty_message() const;  // the receive buffer
  torch::Tensor encode(const TransitionChunk& chunk) const;
  TransitionChunk decode(const torch::Tensor& message) const;  // throws segnav::Error on a bad header

 private:
  std::size_t frame_bytes_, sensor_size_, record_bytes_;
  int records_;
};

struct EvaluationReport {
  std::int64_t client = 0, version = 0;
  double success = 0, spl = 0, soft_spl = 0, steps = 0, collisions = 0;
  std::int64_t scene = 0, episode = 0;
  torch::Tensor encode() const;
  static EvaluationReport decode(const torch::Tensor& message);
  static torch::Tensor empty_message();
};

// [version (int64) | float32 parameters]
torch::Tensor encode_parameters(std::int64_t version, const torch::Tensor& flat);
torch::Tensor empty_parameters_message(std::int64_t parameter_count);
std::int64_t parameters_version(const torch::Tensor& message);
torch::Tensor parameters_payload(const torch::Tensor& message);  // a float view into the message

}  // namespace segnav::models::sac
