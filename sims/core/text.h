// Small text helpers shared by option and query parsing: comma-separated lists of names.
#pragma once

#include <sstream>
#include <string>
#include <vector>

namespace segnav {

// `s` without leading and trailing spaces, tabs and carriage returns.
inline std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  return s.substr(a, s.find_last_not_of(" \t\r") - a + 1);
}

// "rgb, depth,,map" -> {"rgb", "depth", "map"}: the items trimmed, empty ones dropped.
inline std::vector<std::string> split_list(const std::string& list, char separator = ',') {
  std::vector<std::string> items;
  std::stringstream in(list);
  for (std::string item; std::getline(in, item, separator);)
    if (auto t = trim(item); !t.empty()) items.push_back(std::move(t));
  return items;
}

// {"a", "b"} -> "a, b".
inline std::string joined(const std::vector<std::string>& items, const std::string& separator = ", ") {
  std::string text;
  for (const auto& item : items) text += (text.empty() ? "" : separator) + item;
  return text;
}

}  // namespace segnav
