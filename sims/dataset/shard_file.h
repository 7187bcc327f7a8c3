// The file framing every segnav dataset shard shares, torch-free: an 8-byte magic naming the
// format, a version, a few format-specific u32 fields (frame sizes, counts), then one zlib stream
// of the payload, all little-endian. Readers get errors that name the file and say whether it is
// truncated, corrupt, foreign or from another version; writers replace files atomically.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav::sim::dataset {

struct ShardFormat {
  const char* magic;         // exactly 8 characters
  std::uint32_t version;     // the only version this build reads
  int fields;                // u32 fields after the version
  const char* description;   // for errors: "segnav segmentation shard"
};

struct ShardHeader {
  std::uint32_t version = 0;
  std::vector<std::uint32_t> fields;
  std::uint64_t raw_bytes = 0, compressed_bytes = 0;
};

// Header bytes of a format: magic, version, fields, raw and compressed sizes.
std::size_t shard_header_bytes(const ShardFormat& format);

// The whole file: header + payload compressed at zlib `level`.
std::string encode_shard(const ShardFormat& format, const std::vector<std::uint32_t>& fields,
                         const std::string& payload, int level, const std::string& path);

// Checks the length, magic and version; throws segnav::Error naming `path` otherwise.
ShardHeader read_shard_header(const std::string& data, const ShardFormat& format, const std::string& path);

// The payload of a file whose header was read: checks the file length against the header
// (truncated / corrupt) and inflates it to exactly raw_bytes.
std::string inflate_shard(const std::string& data, const ShardHeader& header, const ShardFormat& format,
                          const std::string& path);

// Whole-file reads (writes: segnav::write_file_atomically).
std::string read_whole_file(const std::string& path, const std::string& what);

// "shard_00012.bin"
std::string shard_file_name(int index);

// Removes shard_<first>.bin, shard_<first + 1>.bin, ... up to the first one missing: shards left
// in the folder by an earlier, larger dataset.
void remove_shards_from(const std::string& dir, int first);

// Every dataset folder is described by index.json, written last (a folder without one is
// incomplete).
inline constexpr const char* kIndexFile = "index.json";

// dir/index.json parsed, with its "format" and "version" checked; a missing index names
// `how_to_make` (the command that writes one).
nlohmann::json read_dataset_index(const std::string& dir, const std::string& format, int version,
                                  const std::string& how_to_make);

// A field of an index object; missing or of the wrong type is an error naming `path`.
template <class T>
T index_field(const nlohmann::json& j, const char* key, const std::string& path) {
  SEGNAV_CHECK(j.is_object() && j.contains(key), path + ": missing field '" + key + "'");
  try {
    return j.at(key).get<T>();
  } catch (const nlohmann::json::exception&) {
    throw Error(path + ": field '" + key + "' has the wrong type (" + j.at(key).dump() + ")");
  }
}

// Little-endian appends and reads for payloads.
void put_u32(std::string& out, std::uint32_t v);
void put_u64(std::string& out, std::uint64_t v);
void put_f32(std::string& out, float v);
std::uint64_t get_le(const std::string& in, std::size_t at, int bytes);
float get_f32(const std::string& in, std::size_t at);

}  // namespace segnav::sim::dataset
