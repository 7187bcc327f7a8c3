#include "sims/dataset/trajectory_data.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "sims/core/check.h"
#include "sims/dataset/shard_file.h"

namespace segnav::sim::dataset {
namespace {

namespace fs = std::filesystem;

// Header fields: width, height, actions, episodes. The payload holds the episodes in order, each
// as: scene id '\n', episode id '\n', goal + 1 (u8), success (u8), SPL (f32), steps T (u32), then
// rgb T*H*W*3 | depth T*H*W u16 mm | semantic T*H*W | action T | previous action + 1 T |
// step T u16 | probs T*A f32 | value T f32 | reward T f32.
constexpr ShardFormat kFormat{"SEGTRAJS", 1, 4, "segnav trajectory shard"};
constexpr const char* kIndexFormat = "segnav-trajectories";
constexpr int kIndexVersion = 1;
constexpr int kZlibLevel = 1;  // as the segmentation shards: fast, ~7x smaller than raw
constexpr std::size_t kMaxIdBytes = 4096;
constexpr int kMaxSteps = 32767;

void put_line(std::string& out, const std::string& s, const std::string& what) {
  SEGNAV_CHECK(s.find('\n') == std::string::npos && s.size() < kMaxIdBytes,
               what + " '" + s + "' cannot be stored in a shard (newline or too long)");
  out += s;
  out += '\n';
}

std::string encode_episode(const Trajectory& t) {
  std::string out;
  put_line(out, t.scene_id, "scene id");
  put_line(out, t.episode_id, "episode id");
  out.push_back(static_cast<char>(t.goal_category + 1));
  out.push_back(static_cast<char>(t.success ? 1 : 0));
  put_f32(out, t.spl);
  const int T = t.steps();
  put_u32(out, static_cast<std::uint32_t>(T));
  out.append(t.rgb.begin(), t.rgb.end());
  for (float d : t.depth) {
    const float mm = std::clamp(std::round(d * 1000.f), 0.f, 65535.f);
    const auto v = static_cast<std::uint16_t>(mm);
    out.push_back(static_cast<char>(v & 0xff));
    out.push_back(static_cast<char>(v >> 8));
  }
  out.append(t.semantic.begin(), t.semantic.end());
  for (auto a : t.action) out.push_back(static_cast<char>(a));
  for (auto a : t.previous_action) out.push_back(static_cast<char>(a + 1));
  for (auto s : t.step) {
    out.push_back(static_cast<char>(s & 0xff));
    out.push_back(static_cast<char>((s >> 8) & 0xff));
  }
  for (float p : t.probs) put_f32(out, p);
  for (float v : t.value) put_f32(out, v);
  for (float r : t.reward) put_f32(out, r);
  return out;
}

// Reads a payload front to back; running out of bytes is corruption, named with the file.
class Cursor {
 public:
  Cursor(const std::string& raw, const std::string& path) : raw_(raw), path_(path) {}
  const char* take(std::size_t n) {
    SEGNAV_CHECK(raw_.size() - at_ >= n, path_ + ": corrupt shard (episode data cut short)");
    const char* p = raw_.data() + at_;
    at_ += n;
    return p;
  }
  std::string line() {
    const std::size_t end = raw_.find('\n', at_);
    SEGNAV_CHECK(end != std::string::npos && end - at_ < kMaxIdBytes, path_ + ": corrupt shard (ids cut short)");
    std::string s = raw_.substr(at_, end - at_);
    at_ = end + 1;
    return s;
  }
  std::size_t at() const { return at_; }
  bool done() const { return at_ == raw_.size(); }

 private:
  const std::string& raw_;
  const std::string& path_;
  std::size_t at_ = 0;
};

Trajectory decode_episode(Cursor& c, int width, int height, int actions, const std::string& path) {
  Trajectory t;
  t.width = width;
  t.height = height;
  t.num_actions = actions;
  t.scene_id = c.line();
  t.episode_id = c.line();
  const char* head = c.take(10);
  t.goal_category = static_cast<unsigned char>(head[0]) - 1;
  t.success = head[1] != 0;
  std::string h(head, 10);
  t.spl = get_f32(h, 2);
  const auto T = static_cast<std::size_t>(get_le(h, 6, 4));
  SEGNAV_CHECK(T >= 1 && T <= static_cast<std::size_t>(kMaxSteps), path + ": corrupt shard (episode of " +
                                                                        std::to_string(T) + " steps)");
  const std::size_t px = t.pixels();
  const char* p = c.take(T * px * 3);
  t.rgb.assign(p, p + T * px * 3);
  p = c.take(T * px * 2);
  t.depth.resize(T * px);
  for (std::size_t i = 0; i < T * px; ++i)
    t.depth[i] = static_cast<float>(static_cast<unsigned char>(p[2 * i]) | (static_cast<unsigned char>(p[2 * i + 1]) << 8)) /
                 1000.f;
  p = c.take(T * px);
  t.semantic.assign(p, p + T * px);
  for (auto s : t.semantic) SEGNAV_CHECK(s <= 40, path + ": corrupt shard (semantic id " + std::to_string(s) + ")");
  p = c.take(T);
  for (std::size_t i = 0; i < T; ++i) {
    t.action.push_back(static_cast<std::int8_t>(p[i]));
    SEGNAV_CHECK(t.action.back() >= 0 && t.action.back() < actions, path + ": corrupt shard (action " +
                                                                        std::to_string(t.action.back()) + ")");
  }
  p = c.take(T);
  for (std::size_t i = 0; i < T; ++i) t.previous_action.push_back(static_cast<std::int8_t>(static_cast<unsigned char>(p[i]) - 1));
  p = c.take(2 * T);
  for (std::size_t i = 0; i < T; ++i)
    t.step.push_back(static_cast<std::int16_t>(static_cast<unsigned char>(p[2 * i]) | (static_cast<unsigned char>(p[2 * i + 1]) << 8)));
  auto floats = [&](std::size_t n, std::vector<float>& out) {
    const std::string bytes(c.take(4 * n), 4 * n);
    out.resize(n);
    for (std::size_t i = 0; i < n; ++i) out[i] = get_f32(bytes, 4 * i);
  };
  floats(T * static_cast<std::size_t>(actions), t.probs);
  floats(T, t.value);
  floats(T, t.reward);
  return t;
}

}  // namespace

void Trajectory::add_step(const std::uint8_t* rgb_hw3, const float* depth_hw, const std::uint8_t* semantic_hw,
                          int action_taken, int previous, int step_index, const float* action_probs, float value_estimate,
                          float step_reward) {
  SEGNAV_ASSERT(width > 0 && height > 0 && num_actions > 0);
  SEGNAV_CHECK(steps() < kMaxSteps, "trajectory of more than 32767 steps");
  const std::size_t px = pixels();
  rgb.insert(rgb.end(), rgb_hw3, rgb_hw3 + 3 * px);
  depth.insert(depth.end(), depth_hw, depth_hw + px);
  for (std::size_t i = 0; i < px; ++i) semantic.push_back(semantic_hw[i] <= 40 ? semantic_hw[i] : 0);
  action.push_back(static_cast<std::int8_t>(action_taken));
  previous_action.push_back(static_cast<std::int8_t>(previous));
  step.push_back(static_cast<std::int16_t>(step_index));
  probs.insert(probs.end(), action_probs, action_probs + num_actions);
  value.push_back(value_estimate);
  reward.push_back(step_reward);
}

long long TrajectoryDataset::total_steps() const {
  long long n = 0;
  for (const auto& t : trajectories) n += t.steps();
  return n;
}

void write_trajectory_dataset(const std::vector<Trajectory>& trajectories, const std::string& out_dir,
                              const std::string& meta_json, int episodes_per_shard) {
  SEGNAV_CHECK(!trajectories.empty(), "trajectory dataset: no episodes to write");
  SEGNAV_CHECK(episodes_per_shard >= 1, "trajectory dataset: episodes_per_shard must be at least 1");
  const auto& first = trajectories.front();
  for (const auto& t : trajectories)
    SEGNAV_CHECK(t.width == first.width && t.height == first.height && t.num_actions == first.num_actions &&
                     t.steps() >= 1,
                 "trajectory dataset: every episode needs one frame size, one action count and a step");
  nlohmann::json meta;
  try {
    meta = nlohmann::json::parse(meta_json.empty() ? "{}" : meta_json);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(std::string("trajectory dataset: meta is not valid JSON (") + e.what() + ")");
  }
  std::error_code error;
  fs::create_directories(out_dir, error);
  SEGNAV_CHECK(!error && fs::is_directory(out_dir), out_dir + ": cannot create the output folder (" + error.message() + ")");
  fs::remove(fs::path(out_dir) / kIndexFile, error);
  nlohmann::json shards = nlohmann::json::array();
  long long steps = 0;
  for (std::size_t begin = 0; begin < trajectories.size(); begin += static_cast<std::size_t>(episodes_per_shard)) {
    const std::size_t end = std::min(trajectories.size(), begin + static_cast<std::size_t>(episodes_per_shard));
    std::string payload;
    for (std::size_t i = begin; i < end; ++i) {
      payload += encode_episode(trajectories[i]);
      steps += trajectories[i].steps();
    }
    const std::string name = shard_file_name(static_cast<int>(shards.size()));
    const std::string path = (fs::path(out_dir) / name).string();
    write_file_atomically(path, encode_shard(kFormat,
                                            {static_cast<std::uint32_t>(first.width), static_cast<std::uint32_t>(first.height),
                                             static_cast<std::uint32_t>(first.num_actions),
                                             static_cast<std::uint32_t>(end - begin)},
                                            payload, kZlibLevel, path));
    shards.push_back({{"file", name}, {"episodes", end - begin}});
  }
  nlohmann::json index = {{"format", kIndexFormat}, {"version", kIndexVersion},   {"width", first.width},
                          {"height", first.height}, {"num_actions", first.num_actions},
                          {"episodes", trajectories.size()}, {"steps", steps}, {"shards", shards}, {"meta", meta}};
  write_file_atomically((fs::path(out_dir) / kIndexFile).string(), index.dump(2) + "\n");
  remove_shards_from(out_dir, static_cast<int>(shards.size()));
}

TrajectoryDataset TrajectoryDataset::open(const std::string& dir) {
  const std::string path = (fs::path(dir) / kIndexFile).string();
  const auto j = read_dataset_index(dir, kIndexFormat, kIndexVersion,
                                    "record the dataset with `segnav dataset trajectories --out " + dir + "`");
  TrajectoryDataset data;
  data.width = index_field<int>(j, "width", path);
  data.height = index_field<int>(j, "height", path);
  data.num_actions = index_field<int>(j, "num_actions", path);
  SEGNAV_CHECK(data.width >= 1 && data.height >= 1 && data.width <= 4096 && data.height <= 4096 &&
                   data.num_actions >= 1 && data.num_actions <= 64,
               path + ": width, height (1..4096) or num_actions (1..64) out of range");
  data.meta_json = j.contains("meta") ? j["meta"].dump() : "{}";
  const auto shards = index_field<nlohmann::json>(j, "shards", path);
  SEGNAV_CHECK(shards.is_array(), path + ": 'shards' must be an array");
  for (const auto& s : shards) {
    const auto file = index_field<std::string>(s, "file", path);
    const auto episodes = index_field<int>(s, "episodes", path);
    SEGNAV_CHECK(!file.empty() && file.find('/') == std::string::npos && episodes >= 1,
                 path + ": bad shard entry " + s.dump());
    const std::string shard = (fs::path(dir) / file).string();
    const std::string bytes = read_whole_file(shard, "a shard listed in index.json");
    const auto header = read_shard_header(bytes, kFormat, shard);
    SEGNAV_CHECK(static_cast<int>(header.fields[0]) == data.width && static_cast<int>(header.fields[1]) == data.height &&
                     static_cast<int>(header.fields[2]) == data.num_actions,
                 shard + ": frame size or action count disagrees with index.json");
    SEGNAV_CHECK(static_cast<int>(header.fields[3]) == episodes,
                 shard + ": holds " + std::to_string(header.fields[3]) + " episodes but index.json says " +
                     std::to_string(episodes));
    // Bounds the allocation a corrupt header could ask for: no episode exceeds kMaxSteps.
    const std::size_t step_bytes = static_cast<std::size_t>(data.width) * data.height * 6 + 4 * (data.num_actions + 3) + 4;
    SEGNAV_CHECK(header.raw_bytes <= static_cast<std::uint64_t>(episodes) * (kMaxSteps * step_bytes + 2 * kMaxIdBytes + 10),
                 shard + ": corrupt shard header (payload size " + std::to_string(header.raw_bytes) + ")");
    const std::string raw = inflate_shard(bytes, header, kFormat, shard);
    Cursor cursor(raw, shard);
    for (int e = 0; e < episodes; ++e)
      data.trajectories.push_back(decode_episode(cursor, data.width, data.height, data.num_actions, shard));
    SEGNAV_CHECK(cursor.done(), shard + ": corrupt shard (bytes after the last episode)");
  }
  SEGNAV_CHECK(static_cast<long long>(data.trajectories.size()) == index_field<long long>(j, "episodes", path),
               path + ": shards hold " + std::to_string(data.trajectories.size()) + " episodes but 'episodes' says " +
                   j["episodes"].dump());
  SEGNAV_CHECK(!data.trajectories.empty(), path + ": the dataset has no episodes");
  return data;
}

}  // namespace segnav::sim::dataset
