#include "sims/scene/io/sidecars.h"

#include <charconv>
#include <fstream>
#include <nlohmann/json.hpp>

#include "sims/core/check.h"
#include "sims/scene/io/naming.h"

namespace segnav::sim::scene_io {

std::unordered_map<std::string, CategoryId> read_sidecar(const std::string& file) {
  std::unordered_map<std::string, CategoryId> map;
  if (file.empty()) return map;
  std::ifstream in(file);
  SEGNAV_CHECK(in.good(), file +
                              ": cannot read the categories file; check the path given with "
                              "--categories");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::exception& e) {
    throw Error(file + ": not valid JSON (" + e.what() +
                "); expected an object {\"node, mesh or material name\": \"category\"}");
  }
  SEGNAV_CHECK(json.is_object(), file +
                                     ": expected a JSON object {\"node, mesh or material "
                                     "name\": \"category\"}, got a " +
                                     json.type_name());
  for (const auto& [key, value] : json.items()) {
    SEGNAV_CHECK(value.is_string(), file + ": the value of key \"" + key +
                                        "\" must be a category name string, got a " +
                                        value.type_name());
    const auto id = category_from_name(value.get<std::string>());
    SEGNAV_CHECK(id.has_value(), file + ": key \"" + key + "\" maps to \"" +
                                     value.get<std::string>() +
                                     "\", which is not an mpcat40 category or known alias; use "
                                     "a name of the table such as \"chair\" or \"tv_monitor\"");
    map[lower(key)] = *id;
  }
  return map;
}

std::unordered_map<std::uint32_t, SemanticObject> read_semantic_table(
    const std::string& file, std::vector<std::uint32_t>& order) {
  std::ifstream in(file);
  SEGNAV_CHECK(in.good(), file + ": cannot read the HM3D semantic table");
  std::unordered_map<std::uint32_t, SemanticObject> table;
  std::string line;
  int line_number = 0;
  const auto bad = [&](const std::string& what) {
    return Error(file + ":" + std::to_string(line_number) + ": " + what +
                 "; expected id,HEXCOLOUR,\"category name\",region (e.g. 1,A2C8F0,\"couch\",3)");
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line_number == 1 || line.find_first_not_of(" \t") == std::string::npos) continue;
    const auto c1 = line.find(',');
    const auto c2 = c1 == std::string::npos ? c1 : line.find(',', c1 + 1);
    if (c2 == std::string::npos) throw bad("too few fields");
    const auto id = parse_int(std::string_view(line).substr(0, c1));
    if (!id) throw bad("the id '" + line.substr(0, c1) + "' is not an integer");
    const std::string hex = line.substr(c1 + 1, c2 - c1 - 1);
    std::uint32_t rgb = 0;
    const auto res = std::from_chars(hex.data(), hex.data() + hex.size(), rgb, 16);
    if (hex.size() != 6 || res.ec != std::errc() || res.ptr != hex.data() + hex.size())
      throw bad("the colour '" + hex + "' is not 6 hex digits");
    std::string name;
    std::size_t rest = c2 + 1;
    if (rest < line.size() && line[rest] == '"') {
      const auto close = line.find('"', rest + 1);
      if (close == std::string::npos) throw bad("unterminated quoted category name");
      name = line.substr(rest + 1, close - rest - 1);
      rest = close + 1;
      if (rest < line.size() && line[rest] != ',') throw bad("text after the quoted name");
    } else {
      const auto comma = line.find(',', rest);
      name = line.substr(rest, comma == std::string::npos ? comma : comma - rest);
      rest = comma;
    }
    if (rest == std::string::npos || rest >= line.size()) throw bad("missing the region field");
    SEGNAV_CHECK(!table.count(rgb), file + ":" + std::to_string(line_number) + ": colour " + hex +
                                        " is listed twice; each object needs its own colour");
    table[rgb] = SemanticObject{*id, name, line.substr(rest + 1)};
    order.push_back(rgb);
  }
  return table;
}

}  // namespace segnav::sim::scene_io
