// Reading a config section from JSON into plain structs: fields are visited by name, a key the
// struct does not have is an error naming it, and so is a value of the wrong type.
#pragma once

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "sims/core/check.h"

namespace segnav::models::core {

// Reads the keys of one JSON object into fields; any key not read is an error naming it.
class Reader {
 public:
  Reader(const nlohmann::json& j, std::string where) : j_(j), where_(std::move(where)) {
    SEGNAV_CHECK(j.is_object(), where_ + ": expected an object");
  }
  template <typename T>
  void operator()(const char* key, T& field) {
    seen_.insert(key);
    if (!j_.contains(key)) return;
    try {
      field = j_.at(key).get<T>();
    } catch (const nlohmann::json::exception&) {
      throw Error(where_ + "." + key + ": wrong type (" + j_.at(key).dump() + ")");
    }
  }
  const nlohmann::json* child(const char* key) {
    seen_.insert(key);
    return j_.contains(key) ? &j_.at(key) : nullptr;
  }
  void finish() const {
    for (const auto& [key, value] : j_.items())
      SEGNAV_CHECK(seen_.count(key), where_ + "." + key + ": unknown key");
  }

 private:
  const nlohmann::json& j_;
  std::string where_;
  std::set<std::string> seen_;
};

// Config::from_json of a JSON file; every error names the file.
template <typename Config>
Config load_config_file(const std::string& path, const std::string& what) {
  std::ifstream in(path);
  SEGNAV_CHECK(in.good(), path + ": cannot read the " + what + " config");
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path + ": not valid JSON (" + e.what() + ")");
  }
  try {
    return Config::from_json(json);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

}  // namespace segnav::models::core
