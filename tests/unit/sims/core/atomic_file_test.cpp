// The one atomic file writer: a new file in a new folder, a replacement, a write interrupted
// before its rename (the old file stays whole, no temporary is left), and an unwritable target.
#include "sims/core/atomic_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "sims/core/check.h"

namespace segnav {
namespace {

namespace fs = std::filesystem;

std::string read(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

int files_in(const fs::path& dir) {
  int n = 0;
  for (const auto& e : fs::directory_iterator(dir)) n += e.is_regular_file();
  return n;
}

TEST(AtomicFile, WritesReplacesAndSurvivesAnInterruptedWrite) {
  const auto dir = fs::temp_directory_path() / ("segnav_atomic_file_test_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const auto path = dir / "nested" / "file.bin";
  write_file_atomically(path.string(), std::string("first\0bytes", 11));
  EXPECT_EQ(read(path), std::string("first\0bytes", 11));
  write_file_atomically(path.string(), "second");
  EXPECT_EQ(read(path), "second");
  EXPECT_THROW(write_file_atomically(path.string(), std::string(1 << 16, 'x'), [] { throw Error("simulated crash"); }),
               Error);
  EXPECT_EQ(read(path), "second") << "the interrupted write left the old file whole";
  EXPECT_EQ(files_in(path.parent_path()), 1) << "no temporary file is left behind";
  write_file_atomically(path.string(), "");
  EXPECT_EQ(read(path), "");
  try {
    write_file_atomically("/proc/segnav_no_such_dir/file", "x");
    ADD_FAILURE() << "wrote under /proc";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("segnav_no_such_dir"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace segnav
