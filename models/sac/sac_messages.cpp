#include "models/sac/sac_messages.h"

#include <cstring>

#include "sims/core/check.h"

namespace segnav::models::sac {

namespace {

constexpr std::int64_t kTransitionMagic = 0x53414354;  // "SACT"
constexpr std::size_t kHeaderBytes = 5 * sizeof(std::int64_t);
constexpr std::int32_t kFlagStart = 1, kFlagEnd = 2;

template <class T>
void put(std::uint8_t*& p, const T& v) {
  std::memcpy(p, &v, sizeof v);
  p += sizeof v;
}

template <class T>
T take(const std::uint8_t*& p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  p += sizeof v;
  return v;
}

}  // namespace

TransitionCodec::TransitionCodec(const SacConfig& config)
    : frame_bytes_(static_cast<std::size_t>(config.task.camera.width) * config.task.camera.height * 3),
      sensor_size_(static_cast<std::size_t>(config.sensor_size())),
      records_(config.train.envs_per_worker * config.train.chunk_steps) {
  record_bytes_ = frame_bytes_ + sizeof(float) * (sensor_size_ + 6) + 2 * sizeof(std::int32_t);
}

torch::Tensor TransitionCodec::empty_message() const {
  return torch::empty({static_cast<std::int64_t>(kHeaderBytes + record_bytes_ * static_cast<std::size_t>(records_))},
                      torch::kUInt8);
}

torch::Tensor TransitionCodec::encode(const TransitionChunk& chunk) const {
  SEGNAV_CHECK(static_cast<int>(chunk.records.size()) == records_,
               "transition chunk: " + std::to_string(chunk.records.size()) + " records, expected " + std::to_string(records_));
  auto message = empty_message();
  auto* p = message.data_ptr<std::uint8_t>();
  put(p, kTransitionMagic);
  put(p, chunk.client);
  put(p, chunk.sequence);
  put(p, chunk.version);
  put(p, static_cast<std::int64_t>(records_));
  for (const auto& r : chunk.records) {
    SEGNAV_CHECK(r.frame.size() == frame_bytes_ && r.sensors.size() == sensor_size_, "transition record: wrong sizes");
    std::memcpy(p, r.frame.data(), frame_bytes_);
    p += frame_bytes_;
    std::memcpy(p, r.sensors.data(), sizeof(float) * sensor_size_);
    p += sizeof(float) * sensor_size_;
    for (float v : {r.action[0], r.action[1], r.reward, r.episode_return, r.success, r.spl}) put(p, v);
    put(p, r.env);
    put(p, static_cast<std::int32_t>((r.episode_start ? kFlagStart : 0) | (r.episode_end ? kFlagEnd : 0)));
  }
  return message;
}

TransitionChunk TransitionCodec::decode(const torch::Tensor& message) const {
  SEGNAV_CHECK(static_cast<std::size_t>(message.numel()) == kHeaderBytes + record_bytes_ * records_,
               "transition chunk: " + std::to_string(message.numel()) + " bytes, expected " +
                   std::to_string(kHeaderBytes + record_bytes_ * records_) + " (do worker and learner run one config?)");
  const auto* p = message.data_ptr<std::uint8_t>();
  SEGNAV_CHECK(take<std::int64_t>(p) == kTransitionMagic, "transition chunk: not a transition message");
  TransitionChunk chunk;
  chunk.client = take<std::int64_t>(p);
  chunk.sequence = take<std::int64_t>(p);
  chunk.version = take<std::int64_t>(p);
  SEGNAV_CHECK(take<std::int64_t>(p) == records_, "transition chunk: wrong record count");
  chunk.records.resize(static_cast<std::size_t>(records_));
  for (auto& r : chunk.records) {
    r.frame.assign(p, p + frame_bytes_);
    p += frame_bytes_;
    r.sensors.resize(sensor_size_);
    std::memcpy(r.sensors.data(), p, sizeof(float) * sensor_size_);
    p += sizeof(float) * sensor_size_;
    r.action[0] = take<float>(p);
    r.action[1] = take<float>(p);
    r.reward = take<float>(p);
    r.episode_return = take<float>(p);
    r.success = take<float>(p);
    r.spl = take<float>(p);
    r.env = take<std::int32_t>(p);
    const auto flags = take<std::int32_t>(p);
    r.episode_start = flags & kFlagStart;
    r.episode_end = flags & kFlagEnd;
  }
  return chunk;
}

torch::Tensor EvaluationReport::empty_message() { return torch::zeros({9}, torch::kDouble); }

torch::Tensor EvaluationReport::encode() const {
  auto m = empty_message();
  auto* p = m.data_ptr<double>();
  const double values[9] = {static_cast<double>(client), static_cast<double>(version), success, spl, soft_spl,
                            steps, collisions, static_cast<double>(scene), static_cast<double>(episode)};
  std::memcpy(p, values, sizeof values);
  return m;
}

EvaluationReport EvaluationReport::decode(const torch::Tensor& m) {
  SEGNAV_CHECK(m.numel() == 9 && m.scalar_type() == torch::kDouble, "evaluation report: wrong size");
  const auto* p = m.data_ptr<double>();
  EvaluationReport r;
  r.client = static_cast<std::int64_t>(p[0]);
  r.version = static_cast<std::int64_t>(p[1]);
  r.success = p[2];
  r.spl = p[3];
  r.soft_spl = p[4];
  r.steps = p[5];
  r.collisions = p[6];
  r.scene = static_cast<std::int64_t>(p[7]);
  r.episode = static_cast<std::int64_t>(p[8]);
  return r;
}

torch::Tensor empty_parameters_message(std::int64_t parameter_count) {
  return torch::empty({static_cast<std::int64_t>(sizeof(std::int64_t)) + 4 * parameter_count}, torch::kUInt8);
}

torch::Tensor encode_parameters(std::int64_t version, const torch::Tensor& flat) {
  auto m = empty_parameters_message(flat.numel());
  auto* p = m.data_ptr<std::uint8_t>();
  std::memcpy(p, &version, sizeof version);
  std::memcpy(p + sizeof version, flat.contiguous().data_ptr<float>(), 4 * static_cast<std::size_t>(flat.numel()));
  return m;
}

std::int64_t parameters_version(const torch::Tensor& message) {
  std::int64_t v;
  std::memcpy(&v, message.data_ptr<std::uint8_t>(), sizeof v);
  return v;
}

torch::Tensor parameters_payload(const torch::Tensor& message) {
  return message.slice(0, sizeof(std::int64_t)).view(torch::kFloat);
}

}  // namespace segnav::models::sac
