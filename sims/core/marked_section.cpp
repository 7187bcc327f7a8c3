#include "sims/core/marked_section.h"

#include <filesystem>
#include <fstream>
#include <iterator>

#include "sims/core/atomic_file.h"
#include "sims/core/check.h"

namespace segnav {

void replace_marked_section(const std::string& path, const std::string& name, const std::string& text) {
  const std::string begin_marker = "<!-- segnav " + name + ": begin -->", end_marker = "<!-- segnav " + name + ": end -->";
  std::ifstream in(path);
  SEGNAV_CHECK(in.good(), path + ": cannot read");
  std::string content((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const auto begin = content.find(begin_marker), end = content.find(end_marker);
  SEGNAV_CHECK(begin != std::string::npos && end != std::string::npos && begin < end,
               path + ": needs the lines '" + begin_marker + "' and '" + end_marker + "' around the generated text");
  content = content.substr(0, begin + begin_marker.size()) + "\n" + text + content.substr(end);
  write_file_atomically(path, content);
}

}  // namespace segnav
