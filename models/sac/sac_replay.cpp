#include "models/sac/sac_replay.h"

#include <cstring>
#include <fstream>

#include "sims/core/atomic_file.h"

#include "sims/core/check.h"

namespace segnav::models::sac {

std::size_t ReplayBuffer::step_bytes(int height, int width, int sensor_size) {
  return static_cast<std::size_t>(height) * width * 3 + sizeof(float) * (sensor_size + 3) + 1 + 2 * sizeof(std::int64_t);
}

ReplayBuffer::ReplayBuffer(int capacity, int memory_mb, int batch_size, int frame_stack, int height, int width,
                           int sensor_size, std::uint64_t seed)
    : frame_stack_(frame_stack), height_(height), width_(width), sensor_size_(sensor_size),
      frame_bytes_(static_cast<std::size_t>(height) * width * 3), rng_(seed) {
  const std::size_t per_step = step_bytes(height, width, sensor_size);
  const auto fits = static_cast<std::int64_t>(static_cast<std::size_t>(memory_mb) * 1024 * 1024 / per_step);
  capacity_ = static_cast<int>(std::min<std::int64_t>(capacity, fits));
  // A batch needs its windows: batch_size steps plus the frames before and after them.
  const std::int64_t needed = static_cast<std::int64_t>(batch_size) + frame_stack + 1;
  SEGNAV_CHECK(capacity_ >= needed,
               "replay: " + std::to_string(memory_mb) + " MB holds " + std::to_string(fits) + " steps of " +
                   std::to_string(per_step) + " bytes (" + std::to_string(height) + "x" + std::to_string(width) +
                   " RGB + sensors) and the capacity is " + std::to_string(capacity) + ": fewer than one batch of " +
                   std::to_string(batch_size) + " with its " + std::to_string(frame_stack) +
                   "-frame windows; raise sac.replay_memory_mb or sac.replay_capacity, or lower sac.batch_size");
  const auto n = static_cast<std::size_t>(capacity_);
  frames_.resize(n * frame_bytes_);
  sensors_.resize(n * static_cast<std::size_t>(sensor_size));
  actions_.resize(n * 2);
  rewards_.resize(n);
  ends_.resize(n);
  prev_.assign(n, -1);
  next_.assign(n, -1);
}

bool ReplayBuffer::complete(std::int64_t id) const {
  const auto s = static_cast<std::size_t>(slot(id));
  return ends_[s] || holds(next_[s]);
}

void ReplayBuffer::add(std::int64_t stream, const ReplayStep& step) {
  std::lock_guard lock(mutex_);
  const std::int64_t id = next_id_++;
  const auto s = static_cast<std::size_t>(slot(id));
  std::memcpy(frames_.data() + s * frame_bytes_, step.frame, frame_bytes_);
  std::memcpy(sensors_.data() + s * static_cast<std::size_t>(sensor_size_), step.sensors, sizeof(float) * sensor_size_);
  actions_[2 * s] = step.action[0];
  actions_[2 * s + 1] = step.action[1];
  rewards_[s] = step.reward;
  ends_[s] = step.episode_end;
  prev_[s] = next_[s] = -1;
  auto it = last_of_stream_.find(stream);
  if (!step.episode_start && it != last_of_stream_.end() && holds(it->second)) {
    const auto ps = static_cast<std::size_t>(slot(it->second));
    if (!ends_[ps]) {
      prev_[s] = it->second;
      next_[ps] = id;
    }
  }
  last_of_stream_[stream] = id;
}

std::int64_t ReplayBuffer::size() const {
  std::lock_guard lock(mutex_);
  return std::min<std::int64_t>(next_id_, capacity_);
}

namespace {

constexpr char kReplayMagic[8] = {'S', 'G', 'N', 'V', 'R', 'P', 'L', '1'};

template <class T>
void put(std::string& out, const T& v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);
}
template <class T>
void put_range(std::string& out, const std::vector<T>& v, std::size_t count) {
  out.append(reinterpret_cast<const char*>(v.data()), count * sizeof(T));
}
template <class T>
void get(std::istream& in, T& v) {
  in.read(reinterpret_cast<char*>(&v), sizeof v);
}
template <class T>
void get_range(std::istream& in, std::vector<T>& v, std::size_t count) {
  in.read(reinterpret_cast<char*>(v.data()), static_cast<std::streamsize>(count * sizeof(T)));
}

}  // namespace

void ReplayBuffer::save(const std::string& path) const {
  std::lock_guard lock(mutex_);
  const auto held = static_cast<std::size_t>(std::min<std::int64_t>(next_id_, capacity_));
  std::string out(kReplayMagic, sizeof kReplayMagic);
  for (int v : {capacity_, frame_stack_, height_, width_, sensor_size_}) put(out, v);
  put(out, next_id_);
  for_each_array(held, [&](const auto& v, std::size_t count) { put_range(out, v, count); });
  write_file_atomically(path, out);
}

void ReplayBuffer::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  SEGNAV_CHECK(in, "replay: cannot open " + path);
  char magic[sizeof kReplayMagic];
  in.read(magic, sizeof magic);
  SEGNAV_CHECK(in && std::memcmp(magic, kReplayMagic, sizeof magic) == 0, "replay: " + path + " is not a saved replay");
  int geometry[5];
  for (int& v : geometry) get(in, v);
  const int expected[5] = {capacity_, frame_stack_, height_, width_, sensor_size_};
  SEGNAV_CHECK(std::equal(geometry, geometry + 5, expected),
               "replay: " + path + " holds another geometry (capacity " + std::to_string(geometry[0]) + ", " +
                   std::to_string(geometry[2]) + "x" + std::to_string(geometry[3]) + ") than this run's (capacity " +
                   std::to_string(capacity_) + ", " + std::to_string(height_) + "x" + std::to_string(width_) + ")");
  std::int64_t next_id = 0;
  get(in, next_id);
  const auto held = static_cast<std::size_t>(std::min<std::int64_t>(next_id, capacity_));
  std::lock_guard lock(mutex_);
  for_each_array(held, [&](auto& v, std::size_t count) { get_range(in, v, count); });
  SEGNAV_CHECK(in, "replay: " + path + " is truncated");
  next_id_ = next_id;
  last_of_stream_.clear();
}

std::int64_t ReplayBuffer::added() const {
  std::lock_guard lock(mutex_);
  return next_id_;
}

std::int64_t ReplayBuffer::samplable() const {
  std::lock_guard lock(mutex_);
  std::int64_t n = 0;
  for (std::int64_t id = std::max<std::int64_t>(0, next_id_ - capacity_); id < next_id_; ++id) n += complete(id);
  return n;
}

SacBatch ReplayBuffer::sample(int batch_size) {
  const int w = frame_stack_ + 1;
  SacBatch b;
  b.frames = torch::empty({batch_size, w, height_, width_, 3}, torch::kUInt8);
  b.sensors = torch::empty({batch_size, w, sensor_size_});
  b.actions = torch::empty({batch_size, 2});
  b.reward = torch::empty({batch_size});
  b.done = torch::empty({batch_size});
  auto* frames = b.frames.data_ptr<std::uint8_t>();
  auto* sensors = b.sensors.data_ptr<float>();
  auto* actions = b.actions.data_ptr<float>();
  auto* reward = b.reward.data_ptr<float>();
  auto* done = b.done.data_ptr<float>();
  std::lock_guard lock(mutex_);
  const std::int64_t first = std::max<std::int64_t>(0, next_id_ - capacity_);
  SEGNAV_CHECK(next_id_ - first >= batch_size, "replay: " + std::to_string(next_id_ - first) +
                                                   " steps held, fewer than a batch of " + std::to_string(batch_size));
  std::uniform_int_distribution<std::int64_t> pick(first, next_id_ - 1);
  std::vector<std::int64_t> window(static_cast<std::size_t>(w));
  for (int i = 0; i < batch_size; ++i) {
    std::int64_t id = pick(rng_);
    for (int tries = 0; !complete(id); ++tries) {
      SEGNAV_CHECK(tries < 100000, "replay: no complete transition to sample");
      id = pick(rng_);
    }
    // The window: F steps back along the stream (the earliest held one repeated before it), the
    // next step (or this one again where the episode ended: its target ignores it).
    const auto s = static_cast<std::size_t>(slot(id));
    window[static_cast<std::size_t>(frame_stack_ - 1)] = id;
    for (int k = frame_stack_ - 2; k >= 0; --k) {
      const std::int64_t later = window[static_cast<std::size_t>(k + 1)];
      const std::int64_t prev = prev_[static_cast<std::size_t>(slot(later))];
      window[static_cast<std::size_t>(k)] = holds(prev) ? prev : later;
    }
    window[static_cast<std::size_t>(w - 1)] = ends_[s] ? id : next_[s];
    for (int k = 0; k < w; ++k) {
      const auto ks = static_cast<std::size_t>(slot(window[static_cast<std::size_t>(k)]));
      std::memcpy(frames + (static_cast<std::size_t>(i) * w + k) * frame_bytes_, frames_.data() + ks * frame_bytes_,
                  frame_bytes_);
      std::memcpy(sensors + (static_cast<std::size_t>(i) * w + k) * sensor_size_,
                  sensors_.data() + ks * static_cast<std::size_t>(sensor_size_), sizeof(float) * sensor_size_);
    }
    actions[2 * i] = actions_[2 * s];
    actions[2 * i + 1] = actions_[2 * s + 1];
    reward[i] = rewards_[s];
    done[i] = ends_[s] ? 1.f : 0.f;
  }
  return b;
}

}  // namespace segnav::models::sac
