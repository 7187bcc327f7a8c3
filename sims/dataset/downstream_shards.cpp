// Downstream shards and their index: the file format, writing, reading a dataset back whole.
#include <cmath>
#include <filesystem>
#include <iterator>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/dataset/downstream_shards.h"
#include "sims/dataset/shard_file.h"

namespace segnav::sim::dataset {

using detail::frames_per_sample;
using detail::poses_per_sample;

namespace {

namespace fs = std::filesystem;

constexpr const char* kIndexFormat = "segnav-downstream";
constexpr int kIndexVersion = 1;

// Shard file: a fixed header, then one zlib stream holding, for all its samples in order,
//   every sample's RGB frames | every sample's camera poses (x, y, z, yaw, pitch, roll) | per kind: pose label (1 byte) / depth (f32), normal (3 f32),
//   valid (1 byte) / optical flow (2 f32), scene flow (3 f32), valid | one scene id per sample,
//   each ended by '\n'. Floats are little-endian f32, per pixel, row-major.
// Header fields: kind (0 pose, 1 geometry, 2 motion), width, height, sample count.
constexpr ShardFormat kShardFormat{"SGNDOWN1", 1, 4, "segnav downstream shard"};
constexpr int kZlibLevel = 1;  // as the segmentation shards: fast, the float maps compress little anyway
constexpr std::size_t kMaxSceneIdBytes = 4096;
constexpr std::size_t kPoseFloats = 6;
// Bounds a stored camera coordinate or angle: anything past it is a corrupt shard.
constexpr float kMaxPoseValue = 1e6f;

std::size_t pixels_of(int width, int height) { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }

// Payload bytes of one sample, scene id aside.
std::size_t sample_bytes(DownstreamKind kind, std::size_t pixels) {
  const std::size_t rgb = static_cast<std::size_t>(frames_per_sample(kind)) * 3 * pixels +
                          static_cast<std::size_t>(poses_per_sample(kind)) * kPoseFloats * 4;
  switch (kind) {
    case DownstreamKind::kPose: return rgb + 1;
    case DownstreamKind::kGeometry: return rgb + 4 * 4 * pixels + pixels;
    case DownstreamKind::kMotion: return rgb + 5 * 4 * pixels + pixels;
  }
  return rgb;
}

void put_floats(std::string& out, const std::vector<float>& v) {
  for (float x : v) put_f32(out, x);
}

std::string encode_payload(DownstreamKind kind, const std::vector<DownstreamSample>& samples) {
  std::string raw;
  for (const auto& s : samples)
    for (const auto& f : s.frames) raw.append(f.begin(), f.end());
  for (const auto& s : samples)
    for (const auto& p : s.poses)
      for (float v : {p.position.x(), p.position.y(), p.position.z(), p.yaw, p.pitch, p.roll}) put_f32(raw, v);
  if (kind == DownstreamKind::kPose) {
    for (const auto& s : samples) raw.push_back(static_cast<char>(s.pose_label));
  } else {
    const bool geometry = kind == DownstreamKind::kGeometry;
    for (const auto& s : samples) put_floats(raw, geometry ? s.depth : s.optical_flow);
    for (const auto& s : samples) put_floats(raw, geometry ? s.normal : s.scene_flow);
    for (const auto& s : samples) raw.append(s.valid.begin(), s.valid.end());
  }
  for (const auto& s : samples) {
    SEGNAV_CHECK(s.scene_id.find('\n') == std::string::npos && s.scene_id.size() < kMaxSceneIdBytes,
                 "scene id '" + s.scene_id + "' cannot be stored in a shard (newline or too long)");
    raw += s.scene_id;
    raw += '\n';
  }
  return raw;
}

// `n` floats at `at`, each in [lo, hi] (a corrupt value is an error naming the file).
std::vector<float> read_floats(const std::string& raw, std::size_t& at, std::size_t n, float lo, float hi,
                               const std::string& path, const char* what) {
  std::vector<float> v(n);
  for (auto& x : v) {
    x = get_f32(raw, at);
    at += 4;
    SEGNAV_CHECK(x >= lo && x <= hi, path + ": corrupt shard (" + what + " value " + std::to_string(x) + ")");
  }
  return v;
}

struct Shape {
  DownstreamKind kind;
  int width, height;
};

// The shard's samples, checked against what index.json says about them.
std::vector<DownstreamSample> read_shard(const std::string& path, const Shape& shape, int expected_count) {
  const std::string data = read_whole_file(path, "a shard listed in index.json");
  const ShardHeader header = read_shard_header(data, kShardFormat, path);
  const std::uint32_t kind = header.fields[0], width = header.fields[1], height = header.fields[2],
                      count = header.fields[3];
  SEGNAV_CHECK(kind == static_cast<std::uint32_t>(shape.kind),
               path + ": holds kind " + std::to_string(kind) + " but index.json says " +
                   downstream_kind_name(shape.kind));
  SEGNAV_CHECK(static_cast<int>(width) == shape.width && static_cast<int>(height) == shape.height,
               path + ": samples are " + std::to_string(width) + "x" + std::to_string(height) +
                   " but index.json says " + std::to_string(shape.width) + "x" + std::to_string(shape.height));
  SEGNAV_CHECK(static_cast<int>(count) == expected_count, path + ": holds " + std::to_string(count) +
                                                              " samples but index.json says " +
                                                              std::to_string(expected_count));
  const std::size_t pixels = pixels_of(shape.width, shape.height);
  const std::size_t fixed = count * sample_bytes(shape.kind, pixels);
  SEGNAV_CHECK(header.raw_bytes >= fixed + count && header.raw_bytes <= fixed + count * kMaxSceneIdBytes,
               path + ": corrupt shard header (payload size " + std::to_string(header.raw_bytes) + ")");
  const std::string raw = inflate_shard(data, header, kShardFormat, path);

  std::vector<DownstreamSample> samples(count);
  std::size_t at = 0;
  auto bytes = [&](std::size_t n) {
    std::vector<std::uint8_t> v(raw.begin() + static_cast<std::ptrdiff_t>(at),
                                raw.begin() + static_cast<std::ptrdiff_t>(at + n));
    at += n;
    return v;
  };
  for (auto& s : samples)
    for (int f = 0; f < frames_per_sample(shape.kind); ++f) s.frames.push_back(bytes(3 * pixels));
  for (auto& s : samples)
    for (int k = 0; k < poses_per_sample(shape.kind); ++k) {
      const auto v = read_floats(raw, at, kPoseFloats, -kMaxPoseValue, kMaxPoseValue, path, "camera pose");
      s.poses.push_back({{v[0], v[1], v[2]}, v[3], v[4], v[5]});
    }
  if (shape.kind == DownstreamKind::kPose) {
    for (auto& s : samples) {
      s.pose_label = static_cast<unsigned char>(raw[at++]);
      SEGNAV_CHECK(s.pose_label < kPoseClasses,
                   path + ": corrupt shard (pose label " + std::to_string(s.pose_label) + " outside 0..63)");
    }
  } else if (shape.kind == DownstreamKind::kGeometry) {
    for (auto& s : samples) s.depth = read_floats(raw, at, pixels, 0.f, 1.f, path, "depth");
    for (auto& s : samples) s.normal = read_floats(raw, at, 3 * pixels, -1.f, 1.f, path, "normal");
  } else {
    for (auto& s : samples) s.optical_flow = read_floats(raw, at, 2 * pixels, -1.f, 1.f, path, "optical flow");
    for (auto& s : samples) s.scene_flow = read_floats(raw, at, 3 * pixels, -1.f, 1.f, path, "scene flow");
  }
  if (shape.kind != DownstreamKind::kPose)
    for (auto& s : samples) {
      s.valid = bytes(pixels);
      for (auto v : s.valid) SEGNAV_CHECK(v <= 1, path + ": corrupt shard (valid mask byte " + std::to_string(v) + ")");
    }
  for (auto& s : samples) {
    const std::size_t end = raw.find('\n', at);
    SEGNAV_CHECK(end != std::string::npos, path + ": corrupt shard (scene ids cut short)");
    s.scene_id = raw.substr(at, end - at);
    at = end + 1;
  }
  SEGNAV_CHECK(at == raw.size(), path + ": corrupt shard (bytes after the last scene id)");
  return samples;
}

}  // namespace

namespace detail {

int frames_per_sample(DownstreamKind kind) {
  switch (kind) {
    case DownstreamKind::kPose: return 2;
    case DownstreamKind::kGeometry: return 1;
    case DownstreamKind::kMotion: return 4;
  }
  return 0;
}

DownstreamShardWriter::DownstreamShardWriter(const DownstreamRequest& request, std::string dir)
    : request_(request), dir_(std::move(dir)) {
  std::error_code error;
  fs::create_directories(dir_, error);
  SEGNAV_CHECK(!error && fs::is_directory(dir_), dir_ + ": cannot create the output folder (" + error.message() + ")");
  // A stale index would describe shards this run is about to overwrite.
  fs::remove(fs::path(dir_) / kIndexFile, error);
  SEGNAV_CHECK(!error, dir_ + "/" + kIndexFile + ": cannot remove the old index (" + error.message() + ")");
}

int poses_per_sample(DownstreamKind kind) { return kind == DownstreamKind::kMotion ? 5 : frames_per_sample(kind); }

void DownstreamShardWriter::add(DownstreamSample sample) {
  // The shard layout takes every sample's sizes from its kind and the image size.
  const std::size_t pixels = pixels_of(request_.width, request_.height);
  const bool pose = request_.kind == DownstreamKind::kPose, geometry = request_.kind == DownstreamKind::kGeometry;
  SEGNAV_ASSERT(static_cast<int>(sample.frames.size()) == frames_per_sample(request_.kind) &&
                static_cast<int>(sample.poses.size()) == poses_per_sample(request_.kind));
  for (const auto& f : sample.frames) SEGNAV_ASSERT(f.size() == 3 * pixels);
  SEGNAV_ASSERT(pose ? sample.pose_label >= 0 && sample.pose_label < kPoseClasses : sample.valid.size() == pixels);
  SEGNAV_ASSERT(!geometry || (sample.depth.size() == pixels && sample.normal.size() == 3 * pixels));
  SEGNAV_ASSERT(pose || geometry || (sample.optical_flow.size() == 2 * pixels && sample.scene_flow.size() == 3 * pixels));
  pending_.push_back(std::move(sample));
  if (static_cast<int>(pending_.size()) == request_.samples_per_shard) flush();
}

void DownstreamShardWriter::finish() {
  flush();
  const auto& r = request_;
  const nlohmann::json index = {
      {"format", kIndexFormat},       {"version", kIndexVersion},         {"kind", downstream_kind_name(r.kind)},
      {"width", r.width},             {"height", r.height},               {"count", count_},
      {"scenes", r.scenes},           {"seed", r.seed},                   {"depth_max_m", r.depth_max_m},
      {"hfov_deg", r.hfov_deg},       {"camera_height", r.camera_height}, {"clip_speed_m", r.clip_speed_m},
      {"clip_turn_deg", r.clip_turn_deg}, {"shards", shards_}};
  write_file_atomically((fs::path(dir_) / kIndexFile).string(), index.dump(2) + "\n");
  remove_shards_from(dir_, static_cast<int>(shards_.size()));
}

void DownstreamShardWriter::flush() {
  if (pending_.empty()) return;
  const std::string name = shard_file_name(static_cast<int>(shards_.size()));
  const std::string path = (fs::path(dir_) / name).string();
  const std::vector<std::uint32_t> fields = {static_cast<std::uint32_t>(request_.kind),
                                             static_cast<std::uint32_t>(request_.width),
                                             static_cast<std::uint32_t>(request_.height),
                                             static_cast<std::uint32_t>(pending_.size())};
  write_file_atomically(path, encode_shard(kShardFormat, fields, encode_payload(request_.kind, pending_), kZlibLevel, path));
  shards_.push_back({{"file", name}, {"count", pending_.size()}});
  count_ += static_cast<int>(pending_.size());
  pending_.clear();
}

}  // namespace detail

DownstreamDataset DownstreamDataset::open(const std::string& dir) {
  const std::string path = (fs::path(dir) / kIndexFile).string();
  const auto j = read_dataset_index(dir, kIndexFormat, kIndexVersion,
                                    "write the dataset with `segnav dataset downstream --out " + dir + "`");
  DownstreamDataset data;
  try {
    data.kind_ = downstream_kind_from_string(index_field<std::string>(j, "kind", path));
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
  data.width_ = index_field<int>(j, "width", path);
  data.height_ = index_field<int>(j, "height", path);
  data.depth_max_m_ = index_field<float>(j, "depth_max_m", path);
  data.scenes_ = index_field<std::string>(j, "scenes", path);
  const int count = index_field<int>(j, "count", path);
  SEGNAV_CHECK(data.width_ >= 1 && data.height_ >= 1 && count >= 0,
               path + ": width and height must be at least 1 and count not negative");
  const auto shards = index_field<nlohmann::json>(j, "shards", path);
  SEGNAV_CHECK(shards.is_array(), path + ": 'shards' must be an array");
  const Shape shape{data.kind_, data.width_, data.height_};
  for (const auto& s : shards) {
    const auto file = index_field<std::string>(s, "file", path);
    const int n = index_field<int>(s, "count", path);
    SEGNAV_CHECK(!file.empty() && file.find('/') == std::string::npos && n >= 0, path + ": bad shard entry " + s.dump());
    auto part = read_shard((fs::path(dir) / file).string(), shape, n);
    std::move(part.begin(), part.end(), std::back_inserter(data.samples_));
  }
  SEGNAV_CHECK(data.size() == count, path + ": shards hold " + std::to_string(data.size()) +
                                         " samples but count is " + std::to_string(count));
  return data;
}

}  // namespace segnav::sim::dataset
