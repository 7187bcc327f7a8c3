// Command-line flags made from FieldTable schemas (sims/core/fields.h): option "stop_confidence" is
// --stop-confidence (or the flag the table marks), its help the table's. A boolean's flag takes no
// value and sets the opposite of its default; a list's takes several values. The values given come
// back as JSON typed by the schema, for the same table to read, so a command-line flag, a job
// field and a config key are one declaration.
#pragma once

#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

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

}  // namespace segnav::backend::cli
