// Reading config files: JSON with "extends" resolved, then Config::from_json (whose field tables,
// fields.h beside this file, name any unknown key, wrong type or value out of range).
#pragma once

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/core/check.h"

namespace segnav {

// A null anywhere in an overlay is an error naming its key.
inline void reject_nulls(const nlohmann::json& j, const std::string& file, const std::string& where) {
  if (j.is_null()) throw Error(file + ": " + where + " is null (remove the key to keep the base's value)");
  if (j.is_object())
    for (const auto& [k, v] : j.items()) reject_nulls(v, file, where.empty() ? k : where + "." + k);
}

// Reads a JSON config file, resolving "extends": "base.json" (a path relative to the file's
// folder): the base is read first (it may extend another), then this file's keys are laid over it,
// objects merged key by key and any other value replaced. Errors name the file, and a cycle names
// the chain.
inline nlohmann::json read_config_json(const std::string& path, std::vector<std::string> chain = {}) {
  for (const auto& seen : chain)
    SEGNAV_CHECK(std::filesystem::weakly_canonical(seen) != std::filesystem::weakly_canonical(path),
                 path + ": \"extends\" makes a cycle (" + chain.front() + " -> ... -> " + path + ")");
  std::ifstream in(path);
  SEGNAV_CHECK(in.good(), path + ": cannot read this config" +
                              (chain.empty() ? std::string() : " (extended by " + chain.back() + ")"));
  nlohmann::json json;
  try {
    json = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path + ": not valid JSON (" + e.what() + ")");
  }
  if (!json.is_object() || !json.contains("extends")) return json;
  SEGNAV_CHECK(json["extends"].is_string() && !json["extends"].get<std::string>().empty(),
               path + ".extends: a file name (a string) expected, not " + json["extends"].dump());
  const auto base_path = (std::filesystem::path(path).parent_path() / json["extends"].get<std::string>()).string();
  json.erase("extends");
  reject_nulls(json, path, "");  // merge_patch would read a null as "delete the base's key"
  chain.push_back(path);
  nlohmann::json merged = read_config_json(base_path, chain);
  merged.merge_patch(json);  // RFC 7386: objects merge, values replace
  return merged;
}

// Config::from_json of a JSON file (with "extends" resolved); every error names the file.
template <typename Config>
Config load_config_file(const std::string& path, const std::string& what) {
  nlohmann::json json;
  try {
    json = read_config_json(path);
  } catch (const Error& e) {
    throw Error(std::string(e.what()) + " [" + what + " config]");
  }
  try {
    return Config::from_json(json);
  } catch (const Error& e) {
    throw Error(path + ": " + e.what());
  }
}

}  // namespace segnav
