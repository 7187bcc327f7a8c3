// Segmentation shards and their index: the file format, writing, reading a dataset back whole.
#include <algorithm>
#include <filesystem>
#include <iterator>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/dataset/segmentation_shards.h"
#include "sims/dataset/shard_file.h"

namespace segnav::sim::dataset {

using detail::count_pixels;
using detail::kLabelCount;
using detail::pixels_of;

namespace {

namespace fs = std::filesystem;

constexpr const char* kIndexFormat = "segnav-seg";
constexpr int kIndexVersion = 1;

// Shard file: a fixed header, then one zlib stream holding, for all its frames in order,
//   every frame's rgb | every frame's semantic | goal category + 1 per frame (0 = none) |
//   one scene id per frame, each ended by '\n'.
// Grouped by channel, a frame's bytes are plain slices, and the stream comes out a few percent
// smaller than frame by frame.
// Header fields: width, height, frame count.
constexpr ShardFormat kShardFormat{"SEGSHARD", 1, 3, "segnav segmentation shard"};
// Shards are compressed between render waves, with the pool idle. On 64x64 frames level 1 runs
// about 2.5x faster than level 6 for files about 30% larger (6.8x vs 8.9x smaller than raw).
constexpr int kZlibLevel = 1;
// Bounds what a (corrupt) header may make the reader allocate for scene ids.
constexpr std::size_t kMaxSceneIdBytes = 4096;

std::string encode_payload(const std::vector<SegFrame>& frames) {
  std::string raw;
  for (const auto& f : frames) raw.append(f.rgb.begin(), f.rgb.end());
  for (const auto& f : frames) raw.append(f.semantic.begin(), f.semantic.end());
  for (const auto& f : frames) raw.push_back(static_cast<char>(f.goal_category + 1));
  for (const auto& f : frames) {
    SEGNAV_CHECK(f.scene_id.find('\n') == std::string::npos && f.scene_id.size() < kMaxSceneIdBytes,
                 "scene id '" + f.scene_id + "' cannot be stored in a shard (newline or too long)");
    raw += f.scene_id;
    raw += '\n';
  }
  return raw;
}

std::string encode_frames(const std::vector<SegFrame>& frames, int width, int height, const std::string& path) {
  return encode_shard(kShardFormat,
                      {static_cast<std::uint32_t>(width), static_cast<std::uint32_t>(height),
                       static_cast<std::uint32_t>(frames.size())},
                      encode_payload(frames), kZlibLevel, path);
}

// The shard's frames, checked against what index.json says about them.
std::vector<SegFrame> read_shard(const std::string& path, int width, int height, int expected_count) {
  const std::string data = read_whole_file(path, "a shard listed in index.json");
  const ShardHeader header = read_shard_header(data, kShardFormat, path);
  const struct {
    std::uint32_t width, height, count;
    std::uint64_t raw_bytes;
  } h{header.fields[0], header.fields[1], header.fields[2], header.raw_bytes};
  SEGNAV_CHECK(static_cast<int>(h.width) == width && static_cast<int>(h.height) == height,
               path + ": frames are " + std::to_string(h.width) + "x" + std::to_string(h.height) +
                   " but index.json says " + std::to_string(width) + "x" + std::to_string(height));
  SEGNAV_CHECK(static_cast<int>(h.count) == expected_count, path + ": holds " + std::to_string(h.count) +
                                                                " frames but index.json says " +
                                                                std::to_string(expected_count));
  const std::size_t pixels = pixels_of(width, height);
  const std::size_t fixed = h.count * (4 * pixels + 1);
  SEGNAV_CHECK(h.raw_bytes >= fixed + h.count && h.raw_bytes <= fixed + h.count * kMaxSceneIdBytes,
               path + ": corrupt shard header (payload size " + std::to_string(h.raw_bytes) + ")");
  const std::string raw = inflate_shard(data, header, kShardFormat, path);

  std::vector<SegFrame> frames(h.count);
  std::size_t at = 0;
  for (auto& f : frames) {
    f.width = width;
    f.height = height;
    f.rgb.assign(raw.begin() + static_cast<std::ptrdiff_t>(at), raw.begin() + static_cast<std::ptrdiff_t>(at + 3 * pixels));
    at += 3 * pixels;
  }
  for (auto& f : frames) {
    f.semantic.assign(raw.begin() + static_cast<std::ptrdiff_t>(at), raw.begin() + static_cast<std::ptrdiff_t>(at + pixels));
    at += pixels;
    for (auto c : f.semantic)
      SEGNAV_CHECK(c < kLabelCount, path + ": corrupt shard (semantic id " + std::to_string(c) + " outside 0..40)");
  }
  for (auto& f : frames) f.goal_category = static_cast<unsigned char>(raw[at++]) - 1;
  for (auto& f : frames) {
    const std::size_t end = raw.find('\n', at);
    SEGNAV_CHECK(end != std::string::npos, path + ": corrupt shard (scene ids cut short)");
    f.scene_id = raw.substr(at, end - at);
    at = end + 1;
  }
  SEGNAV_CHECK(at == raw.size(), path + ": corrupt shard (bytes after the last scene id)");
  return frames;
}

// ---- index ----

struct ShardEntry {
  std::string file;
  int count;
};

struct Index {
  int width = 0, height = 0, count = 0;
  std::vector<ShardEntry> shards;
  std::array<long long, kLabelCount> category_pixels{};
};

Index read_index(const std::string& dir) {
  const std::string path = (fs::path(dir) / kIndexFile).string();
  const auto j = read_dataset_index(dir, kIndexFormat, kIndexVersion,
                                    "write the dataset with `segnav dataset segmentation --out " + dir + "`");
  Index index;
  index.width = index_field<int>(j, "width", path);
  index.height = index_field<int>(j, "height", path);
  index.count = index_field<int>(j, "count", path);
  SEGNAV_CHECK(index.width >= 1 && index.height >= 1 && index.count >= 0,
               path + ": width and height must be at least 1 and count not negative");
  const auto shards = index_field<nlohmann::json>(j, "shards", path);
  SEGNAV_CHECK(shards.is_array(), path + ": 'shards' must be an array");
  int total = 0;
  for (const auto& s : shards) {
    ShardEntry e{index_field<std::string>(s, "file", path), index_field<int>(s, "count", path)};
    SEGNAV_CHECK(!e.file.empty() && e.file.find('/') == std::string::npos && e.count >= 0,
                 path + ": bad shard entry " + s.dump());
    total += e.count;
    index.shards.push_back(std::move(e));
  }
  SEGNAV_CHECK(total == index.count, path + ": shards hold " + std::to_string(total) + " frames but count is " +
                                         std::to_string(index.count));
  const auto pixels = index_field<std::vector<long long>>(j, "category_pixels", path);
  SEGNAV_CHECK(pixels.size() == kLabelCount, path + ": category_pixels must have 41 entries");
  std::copy(pixels.begin(), pixels.end(), index.category_pixels.begin());
  return index;
}

}  // namespace

namespace detail {

void count_pixels(const SegFrame& frame, std::array<long long, kLabelCount>& counts) {
  for (auto c : frame.semantic) ++counts[c];
}

ShardWriter::ShardWriter(std::string dir, int width, int height, int frames_per_shard)
    : dir_(std::move(dir)), width_(width), height_(height), per_shard_(frames_per_shard) {
  std::error_code error;
  fs::create_directories(dir_, error);
  SEGNAV_CHECK(!error && fs::is_directory(dir_), dir_ + ": cannot create the output folder (" + error.message() + ")");
  // A stale index would describe shards this run is about to overwrite.
  fs::remove(fs::path(dir_) / kIndexFile, error);
  SEGNAV_CHECK(!error, dir_ + "/" + kIndexFile + ": cannot remove the old index (" + error.message() + ")");
}

void ShardWriter::add(SegFrame frame) {
  SEGNAV_ASSERT(frame.width == width_ && frame.height == height_);
  count_pixels(frame, pixels_);
  pending_.push_back(std::move(frame));
  if (static_cast<int>(pending_.size()) == per_shard_) flush();
}

void ShardWriter::finish(const std::string& scenes, float hfov_deg) {
  flush();
  nlohmann::json index = {{"format", kIndexFormat}, {"version", kIndexVersion}, {"width", width_},
                          {"height", height_},     {"count", count_},         {"scenes", scenes},
                          {"hfov_deg", hfov_deg},  {"shards", shards_},       {"category_pixels", pixels_}};
  write_file_atomically((fs::path(dir_) / kIndexFile).string(), index.dump(2) + "\n");
  remove_shards_from(dir_, static_cast<int>(shards_.size()));
}

void ShardWriter::flush() {
  if (pending_.empty()) return;
  const std::string name = shard_file_name(static_cast<int>(shards_.size()));
  const std::string path = (fs::path(dir_) / name).string();
  write_file_atomically(path, encode_frames(pending_, width_, height_, path));
  shards_.push_back({{"file", name}, {"count", pending_.size()}});
  count_ += static_cast<int>(pending_.size());
  pending_.clear();
}

}  // namespace detail

SegmentationDataset SegmentationDataset::open(const std::string& dir) {
  const Index index = read_index(dir);
  std::vector<SegFrame> frames;
  frames.reserve(static_cast<std::size_t>(index.count));
  for (const auto& shard : index.shards) {
    auto part = read_shard((fs::path(dir) / shard.file).string(), index.width, index.height, shard.count);
    std::move(part.begin(), part.end(), std::back_inserter(frames));
  }
  // read_shard has checked every frame's size and ids.
  SegmentationDataset data;
  data.width_ = index.width;
  data.height_ = index.height;
  for (const auto& f : frames) count_pixels(f, data.category_pixels_);
  data.frames_ = std::move(frames);
  SEGNAV_CHECK(data.category_pixels_ == index.category_pixels,
               (fs::path(dir) / kIndexFile).string() + ": category_pixels disagree with the shards' frames");
  return data;
}

SegmentationDataset SegmentationDataset::from_frames(std::vector<SegFrame> frames) {
  SegmentationDataset data;
  if (!frames.empty()) {
    data.width_ = frames.front().width;
    data.height_ = frames.front().height;
  }
  const std::size_t pixels = pixels_of(data.width_, data.height_);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const auto& f = frames[i];
    SEGNAV_CHECK(f.width == data.width_ && f.height == data.height_ && f.rgb.size() == 3 * pixels &&
                     f.semantic.size() == pixels,
                 "segmentation frame " + std::to_string(i) + " is " + std::to_string(f.width) + "x" +
                     std::to_string(f.height) + " with " + std::to_string(f.rgb.size()) + " rgb and " +
                     std::to_string(f.semantic.size()) + " semantic bytes; frame 0 is " +
                     std::to_string(data.width_) + "x" + std::to_string(data.height_));
    for (auto c : f.semantic)
      SEGNAV_CHECK(c < kLabelCount, "segmentation frame " + std::to_string(i) + ": semantic id " +
                                        std::to_string(c) + " outside 0..40");
    count_pixels(f, data.category_pixels_);
  }
  data.frames_ = std::move(frames);
  return data;
}

}  // namespace segnav::sim::dataset
