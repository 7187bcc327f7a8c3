#include "backend/cli/field_flags.h"

#include <CLI/CLI.hpp>

#include "sims/core/check.h"
#include "sims/core/text.h"

namespace segnav::backend::cli {
namespace {

// One command-line word as a JSON value of `type`; `shown` names the flag in errors.
nlohmann::json typed(const std::string& text, const std::string& type, const std::string& shown) {
  const auto bad = [&](const char* what) { return Error(shown + ": '" + text + "' is not " + what); };
  try {
    std::size_t used = 0;
    if (type == "integer") {
      const long long v = std::stoll(text, &used);
      if (used != text.size()) throw bad("an integer");
      return v;
    }
    if (type == "number") {
      const double v = std::stod(text, &used);
      if (used != text.size()) throw bad("a number");
      return v;
    }
    if (type == "boolean") {
      if (text != "true" && text != "false") throw bad("true or false");
      return text == "true";
    }
    return text;
  } catch (const std::logic_error&) {  // std::stoll / std::stod
    throw bad(type == "integer" ? "an integer" : "a number");
  }
}

std::string shown_default(const nlohmann::json& value) {
  if (value.is_string()) return value.get<std::string>();
  if (!value.is_array()) return value.dump();
  std::vector<std::string> items;
  for (const auto& v : value) items.push_back(v.is_string() ? v.get<std::string>() : v.dump());
  return joined(items, " ");
}

}  // namespace

std::string FieldFlags::flag_of(const nlohmann::json& field) {
  if (field.contains("flag")) return field["flag"];
  std::string out = "--" + field["name"].get<std::string>();
  for (auto& c : out)
    if (c == '_') c = '-';
  return out;
}

void FieldFlags::add_all(CLI::App& command, const nlohmann::json& schema) {
  for (const auto& field : schema)
    if (field["type"] != "object") add(command, field);
}

void FieldFlags::add(CLI::App& command, const nlohmann::json& field, const std::string& help) {
  const std::string key = field["name"];
  if (flags_.count(key)) return;
  Flag f;
  f.field = field;
  std::string text = help.empty() ? field.value("description", "") : help;
  if (field.contains("choices")) text += " (" + joined(field["choices"].get<std::vector<std::string>>(), " | ") + ")";
  const std::string type = field["type"];
  if (field.contains("min") || field.contains("max")) {
    // An integer's bounds as integers: [1, 256], not [1.0, 256.0].
    const bool integral = type == "integer" || (type == "list" && field.value("items", "") == "integer");
    const auto bound = [&](const char* key, const char* none) {
      if (!field.contains(key)) return std::string(none);
      return integral ? std::to_string(field[key].get<long long>()) : field[key].dump();
    };
    text += " [" + bound("min", "-inf") + ", " + bound("max", "inf") + "]";
  }
  const auto type_name = [](const std::string& t) {
    return t == "integer" ? "INT" : t == "number" ? "NUMBER" : t == "boolean" ? "BOOL" : t == "enum" ? "CHOICE" : "TEXT";
  };
  if (type == "boolean") {
    f.option = command.add_flag(flag_of(field), *f.set,
                                text + (field["default"].get<bool>() ? " (on unless this flag is given)" : ""));
  } else if (type == "list") {
    f.option = command.add_option(flag_of(field), *f.values, text);
    f.option->type_name(std::string(type_name(field["items"])) + " ...");
    f.option->default_str(shown_default(field["default"]));
  } else {
    f.option = command.add_option(flag_of(field), *f.value, text);
    f.option->type_name(type_name(type));
    f.option->default_str(shown_default(field["default"]));
  }
  flags_.emplace(key, std::move(f));
}

bool FieldFlags::given(const std::string& key) const {
  const auto it = flags_.find(key);
  return it != flags_.end() && it->second.option->count() > 0;
}

std::string FieldFlags::flag_for(const std::string& key) const {
  const auto it = flags_.find(key);
  return it == flags_.end() ? "--" + key : flag_of(it->second.field);
}

nlohmann::json FieldFlags::given() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [key, f] : flags_) {
    if (f.option->count() == 0) continue;
    const std::string type = f.field["type"], shown = flag_of(f.field);
    if (type == "boolean") {
      out[key] = !f.field["default"].get<bool>();
    } else if (type == "list") {
      nlohmann::json items = nlohmann::json::array();
      for (const auto& v : *f.values) items.push_back(typed(v, f.field["items"], shown));
      out[key] = std::move(items);
    } else {
      out[key] = typed(*f.value, type == "enum" ? "string" : type, shown);
    }
  }
  return out;
}

}  // namespace segnav::backend::cli
