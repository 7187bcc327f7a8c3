#include "sims/core/file_hash.h"

#include <cstdint>
#include <cstdio>
#include <fstream>
#include <vector>

#include "sims/core/check.h"

namespace segnav {

std::string file_content_hash(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  SEGNAV_CHECK(in, path + ": cannot read it to hash its content");
  std::uint64_t hash = 14695981039346656037ull;  // FNV-1a 64 offset basis
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    const auto n = in.gcount();
    for (std::streamsize i = 0; i < n; ++i) {
      hash ^= static_cast<unsigned char>(buffer[static_cast<std::size_t>(i)]);
      hash *= 1099511628211ull;  // FNV-1a 64 prime
    }
  }
  char hex[17];
  std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(hash));
  return hex;
}

}  // namespace segnav
