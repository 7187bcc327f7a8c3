// The content fingerprint against FNV-1a 64's published values, across the read buffer's boundary,
// and a missing file.
#include "sims/core/file_hash.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "sims/core/check.h"

namespace segnav {
namespace {

namespace fs = std::filesystem;

std::string hash_of(const std::string& bytes) {
  const auto path = fs::temp_directory_path() / ("segnav_file_hash_" + std::to_string(::getpid()));
  std::ofstream(path, std::ios::binary) << bytes;
  const auto hash = file_content_hash(path.string());
  fs::remove(path);
  return hash;
}

TEST(FileHash, MatchesFnv1aAndSeesEveryByte) {
  EXPECT_EQ(hash_of(""), "cbf29ce484222325");   // FNV-1a 64 offset basis
  EXPECT_EQ(hash_of("a"), "af63dc4c8601ec8c");  // FNV-1a 64 of "a"
  // Past the 64 KiB read buffer: a change in the last byte changes the hash.
  std::string big(70000, 'x');
  const auto before = hash_of(big);
  big.back() = 'y';
  EXPECT_NE(hash_of(big), before);
  EXPECT_EQ(before.size(), 16u);
}

TEST(FileHash, AMissingFileIsNamed) {
  try {
    file_content_hash("/nonexistent/segnav.pt");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/segnav.pt"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace segnav
