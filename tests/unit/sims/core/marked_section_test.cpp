// Tests of the generated sections of hand-written files (README's tables).
#include "sims/core/marked_section.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "sims/core/check.h"

namespace segnav {
namespace {

std::string read(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

void write(const std::filesystem::path& p, const std::string& text) { std::ofstream(p) << text; }

TEST(MarkedSection, ReplacesOnlyTheTextBetweenItsMarkers) {
  const auto path = std::filesystem::temp_directory_path() / "segnav_marked_section_test.md";
  write(path,
        "intro\n<!-- segnav table: begin -->\nold\nrows\n<!-- segnav table: end -->\nafter\n"
        "<!-- segnav other: begin -->\nkept\n<!-- segnav other: end -->\n");
  replace_marked_section(path.string(), "table", "| a |\n");
  EXPECT_EQ(read(path),
            "intro\n<!-- segnav table: begin -->\n| a |\n<!-- segnav table: end -->\nafter\n"
            "<!-- segnav other: begin -->\nkept\n<!-- segnav other: end -->\n");
  replace_marked_section(path.string(), "table", "| b |\n");  // again: the same place
  EXPECT_NE(read(path).find("begin -->\n| b |\n<!-- segnav table: end"), std::string::npos);
  std::filesystem::remove(path);
}

TEST(MarkedSection, AMissingMarkerIsAnErrorAndTheFileIsUntouched) {
  const auto path = std::filesystem::temp_directory_path() / "segnav_marked_section_missing.md";
  const std::string text = "intro\n<!-- segnav table: begin -->\nonly a beginning\n";
  write(path, text);
  try {
    replace_marked_section(path.string(), "table", "x");
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("<!-- segnav table: end -->"), std::string::npos) << e.what();
  }
  EXPECT_EQ(read(path), text);
  EXPECT_THROW(replace_marked_section((path.string() + ".absent"), "table", "x"), Error);
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace segnav
