#include "sims/dataset/shard_file.h"

#include <zlib.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "sims/core/check.h"

namespace segnav::sim::dataset {

namespace fs = std::filesystem;

std::size_t shard_header_bytes(const ShardFormat& format) {
  return 8 + 4 + 4 * static_cast<std::size_t>(format.fields) + 2 * 8;
}

void put_u32(std::string& out, std::uint32_t v) {
  for (int b = 0; b < 4; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int b = 0; b < 8; ++b) out.push_back(static_cast<char>((v >> (8 * b)) & 0xff));
}
void put_f32(std::string& out, float v) { put_u32(out, std::bit_cast<std::uint32_t>(v)); }

std::uint64_t get_le(const std::string& in, std::size_t at, int bytes) {
  std::uint64_t v = 0;
  for (int b = 0; b < bytes; ++b) v |= static_cast<std::uint64_t>(static_cast<unsigned char>(in[at + b])) << (8 * b);
  return v;
}
float get_f32(const std::string& in, std::size_t at) {
  return std::bit_cast<float>(static_cast<std::uint32_t>(get_le(in, at, 4)));
}

std::string read_whole_file(const std::string& path, const std::string& what) {
  std::ifstream in(path, std::ios::binary);
  SEGNAV_CHECK(in.good(), path + ": no such file (" + what + ")");
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  SEGNAV_CHECK(!in.bad(), path + ": read failed");
  return data;
}

std::string shard_file_name(int index) {
  char name[32];
  std::snprintf(name, sizeof name, "shard_%05d.bin", index);
  return name;
}

void remove_shards_from(const std::string& dir, int first) {
  for (int k = first;; ++k) {
    std::error_code error;
    if (!fs::remove(fs::path(dir) / shard_file_name(k), error)) break;
  }
}

nlohmann::json read_dataset_index(const std::string& dir, const std::string& format, int version,
                                  const std::string& how_to_make) {
  const std::string path = (fs::path(dir) / kIndexFile).string();
  SEGNAV_CHECK(fs::exists(path), path + ": no such file; " + how_to_make);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_whole_file(path, "the dataset index"));
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path + ": not valid JSON (" + e.what() + ")");
  }
  const auto found = index_field<std::string>(j, "format", path);
  SEGNAV_CHECK(found == format, path + ": format '" + found + "' is not " + format);
  const int v = index_field<int>(j, "version", path);
  SEGNAV_CHECK(v == version, path + ": version " + std::to_string(v) + " is not supported (this build reads version " +
                                 std::to_string(version) + ")");
  return j;
}

std::string encode_shard(const ShardFormat& format, const std::vector<std::uint32_t>& fields,
                         const std::string& payload, int level, const std::string& path) {
  SEGNAV_ASSERT(static_cast<int>(fields.size()) == format.fields && std::strlen(format.magic) == 8);
  uLongf compressed_size = compressBound(payload.size());
  std::string compressed(compressed_size, '\0');
  const int rc = compress2(reinterpret_cast<Bytef*>(compressed.data()), &compressed_size,
                           reinterpret_cast<const Bytef*>(payload.data()), payload.size(), level);
  SEGNAV_CHECK(rc == Z_OK, path + ": compression failed (zlib error " + std::to_string(rc) + ")");
  compressed.resize(compressed_size);
  std::string out(format.magic, 8);
  put_u32(out, format.version);
  for (auto f : fields) put_u32(out, f);
  put_u64(out, payload.size());
  put_u64(out, compressed.size());
  return out + compressed;
}

ShardHeader read_shard_header(const std::string& data, const ShardFormat& format, const std::string& path) {
  const std::size_t header_bytes = shard_header_bytes(format);
  SEGNAV_CHECK(data.size() >= header_bytes, path + ": truncated shard (" + std::to_string(data.size()) +
                                                " bytes, shorter than its " + std::to_string(header_bytes) +
                                                "-byte header)");
  SEGNAV_CHECK(std::equal(format.magic, format.magic + 8, data.begin()),
               path + ": not a " + format.description + " (bad magic)");
  ShardHeader h;
  h.version = static_cast<std::uint32_t>(get_le(data, 8, 4));
  SEGNAV_CHECK(h.version == format.version, path + ": shard version " + std::to_string(h.version) +
                                                " is not supported (this build reads version " +
                                                std::to_string(format.version) + ")");
  std::size_t at = 12;
  for (int f = 0; f < format.fields; ++f, at += 4) h.fields.push_back(static_cast<std::uint32_t>(get_le(data, at, 4)));
  h.raw_bytes = get_le(data, at, 8);
  h.compressed_bytes = get_le(data, at + 8, 8);
  return h;
}

std::string inflate_shard(const std::string& data, const ShardHeader& h, const ShardFormat& format,
                          const std::string& path) {
  const std::size_t expected_size = shard_header_bytes(format) + h.compressed_bytes;
  SEGNAV_CHECK(data.size() >= expected_size, path + ": truncated shard (" + std::to_string(data.size()) + " of " +
                                                 std::to_string(expected_size) + " bytes)");
  SEGNAV_CHECK(data.size() == expected_size, path + ": corrupt shard (" + std::to_string(data.size()) +
                                                 " bytes, its header says " + std::to_string(expected_size) + ")");
  std::string raw(h.raw_bytes, '\0');
  uLongf raw_size = h.raw_bytes;
  const int rc = uncompress(reinterpret_cast<Bytef*>(raw.data()), &raw_size,
                            reinterpret_cast<const Bytef*>(data.data() + shard_header_bytes(format)), h.compressed_bytes);
  SEGNAV_CHECK(rc == Z_OK && raw_size == h.raw_bytes,
               path + ": corrupt shard (zlib: " + (rc == Z_OK ? "size mismatch" : zError(rc)) + ")");
  return raw;
}

}  // namespace segnav::sim::dataset
