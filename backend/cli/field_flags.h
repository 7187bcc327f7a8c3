// Command-line flags made from FieldTable schemas (sims/core/fields.h): option "stop_confidence" is
// --stop-confidence (or the flag the table marks), its help the table's. A boolean's flag takes no
// value and sets the opposite of its default; a list's takes several values. The values given come
// back as JSON typed by the schema, for the same table to read, so a command-line flag, a job
// field and a config key are one declaration. TableFlags does both ends for one table: the flags
// of its fields (all, or the ones a command names) and, after parsing, the struct they give.
#pragma once

#include <algorithm>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/core/fields.h"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace segnav::backend::cli {

class FieldFlags {
 public:
  // One flag per value field of `schema`; a key already added is skipped.
  void add_all(CLI::App& command, const nlohmann::json& schema);
  // One flag for the schema field `field`, with `help` (default: its description).
  void add(CLI::App& command, const nlohmann::json& field, const std::string& help = "");
  // The fields given on the command line, typed by their schema (a value of the wrong type is a
  // segnav::Error naming the flag).
  nlohmann::json given() const;
  // Whether the flag of field `key` was given.
  bool given(const std::string& key) const;
  // The flag of field `key` as added ("--" + key when it was not).
  std::string flag_for(const std::string& key) const;
  // The flag of a schema field: its "flag", else "--" + the name with '_' as '-'.
  static std::string flag_of(const nlohmann::json& field);

 private:
  struct Flag {
    nlohmann::json field;
    std::shared_ptr<std::string> value = std::make_shared<std::string>();
    std::shared_ptr<std::vector<std::string>> values = std::make_shared<std::vector<std::string>>();
    std::shared_ptr<bool> set = std::make_shared<bool>(false);
    CLI::Option* option = nullptr;
  };
  std::map<std::string, Flag> flags_;
};

// The flags of a FieldTable's value fields on one command: every field, or those `keys` names (in
// the table's order), each with the table's help unless `help` gives the command's own. read()
// returns `defaults` with the flags given read in through the table (ranges checked, errors naming
// the flag).
template <class R>
class TableFlags {
 public:
  TableFlags(CLI::App& command, const FieldTable<R>& table, R defaults, const std::vector<std::string>& keys = {},
             const std::map<std::string, std::string>& help = {})
      : table_(table), defaults_(std::move(defaults)) {
    for (const auto& field : table.schema(defaults_)) {
      const std::string name = field["name"];
      if (field["type"] == "object" || (!keys.empty() && std::find(keys.begin(), keys.end(), name) == keys.end())) continue;
      const auto own = help.find(name);
      flags_.add(command, field, own == help.end() ? std::string() : own->second);
    }
  }
  R read() const { return read_onto(defaults_); }
  // The flags given read onto `r` (a config loaded from a file, say).
  R read_onto(R r) const {
    const auto given = flags_.given();
    for (const auto& [key, value] : given.items()) table_.read_one(key, value, r, flags_.flag_for(key));
    return r;
  }
  bool given(const std::string& key) const { return flags_.given(key); }

 private:
  const FieldTable<R>& table_;
  R defaults_;
  FieldFlags flags_;
};

}  // namespace segnav::backend::cli
