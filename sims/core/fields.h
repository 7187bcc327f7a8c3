// Configs as data: one declarative table per config struct names each field, the member it lives
// in, its range and a help line. From the table come JSON parsing (an unknown key, a wrong type or
// a value out of range is a segnav::Error naming the field), JSON output, and the form schema the
// dashboard draws and the command-line flags are made from (the job kinds' field format: name,
// type, default, description, min, max, choices, items).
// Nested objects are sections with tables of their own.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "sims/core/check.h"

namespace segnav {

template <class S>
class FieldTable {
 public:
  struct Range {
    std::optional<double> min, max;
  };

  // A value field `name` of S (bool, an integer, a floating-point number or a string).
  template <class T>
  FieldTable& add(const char* name, T S::*member, const char* help = "", Range range = {}) {
    return add_value<T>(name, help, range, [member](S& s) -> T& { return s.*member; });
  }
  // A list field: a JSON array whose items are each a bool, a number or a string (type "list",
  // "items" the item type); `range` bounds every numeric item.
  template <class T>
  FieldTable& add(const char* name, std::vector<T> S::*member, const char* help = "", Range range = {}) {
    return add_list<T>(name, help, range, [member](S& s) -> std::vector<T>& { return s.*member; });
  }
  // A value field of a struct inside S (for configs that keep a few fields in a sub-struct).
  template <class O, class T>
  FieldTable& add(const char* name, O S::*outer, T O::*member, const char* help = "", Range range = {}) {
    return add_value<T>(name, help, range, [outer, member](S& s) -> T& { return (s.*outer).*member; });
  }
  // A string field that holds one of `choices` (type "enum": the form draws a choice); any other
  // value is an error listing them.
  FieldTable& choice(const char* name, std::string S::*member, std::vector<std::string> choices, const char* help = "") {
    add_value<std::string>(name, help, {}, [member](S& s) -> std::string& { return s.*member; });
    Entry& e = entries_.back();
    e.type = "enum";
    e.choices = choices;
    const auto read_string = e.read;
    e.read = [read_string, choices, member](S& s, const nlohmann::json& j, const std::string& where) {
      read_string(s, j, where);
      const std::string& v = s.*member;
      if (std::find(choices.begin(), choices.end(), v) != choices.end()) return;
      std::string known;
      for (const auto& c : choices) known += (known.empty() ? "" : ", ") + c;
      throw Error(where + ": '" + v + "' is none of " + known);
    };
    return *this;
  }

  // Marks the field added last. `flag`: its command-line flag, when it is not "--" + the name with
  // '_' as '-' (a boolean's flag sets the opposite of its default, e.g. "--unbalanced" for
  // balanced = true). `path`: the value names a file, and where a server job finds it ("server":
  // from the server's folder or the source tree; "episodes": under DATA/episodes; "data": under
  // DATA). Both go into the schema.
  FieldTable& flag(const char* flag) {
    SEGNAV_ASSERT(!entries_.empty());
    entries_.back().flag = flag;
    return *this;
  }
  FieldTable& path(const char* where) {
    SEGNAV_ASSERT(!entries_.empty());
    entries_.back().path = where;
    return *this;
  }

  // A section: the JSON object `name` read with `table` into the member.
  template <class O>
  FieldTable& section(const char* name, O S::*member, const FieldTable<O>& table) {
    Entry e;
    e.name = name;
    e.type = "object";
    e.read = [member, table](S& s, const nlohmann::json& j, const std::string& where) { table.read(j, s.*member, where); };
    e.write = [member, table](const S& s) { return table.write(s.*member); };
    e.schema = [member, table](const S& s) { return table.schema(s.*member); };
    e.check = [member, table](const S& s, const std::string& where) { table.check(s.*member, where); };
    entries_.push_back(std::move(e));
    return *this;
  }

  // A field read and written by hand (a sub-config with rules of its own, e.g. a task by kind).
  FieldTable& custom(const char* name, std::function<void(S&, const nlohmann::json&, const std::string&)> read,
                     std::function<nlohmann::json(const S&)> write) {
    Entry e;
    e.name = name;
    e.type = "object";
    e.read = std::move(read);
    e.write = std::move(write);
    e.schema = [](const S&) { return nlohmann::json::array(); };
    e.check = [](const S&, const std::string&) {};
    entries_.push_back(std::move(e));
    return *this;
  }

  // Reads the keys of `json` into `s`; `where` prefixes the field names in errors.
  void read(const nlohmann::json& json, S& s, const std::string& where) const {
    SEGNAV_CHECK(json.is_object(), where + ": expected an object, got " + json.dump());
    for (const auto& [key, value] : json.items()) {
      const Entry* e = find(key);
      const std::string path = where.empty() ? key : where + "." + key;
      if (!e) {
        std::string known;
        for (const auto& k : entries_) known += (known.empty() ? "" : ", ") + k.name;
        throw Error(path + ": unknown key (known here: " + known + ")");
      }
      e->read(s, value, path);
    }
  }
  // Reads one key's value, its errors naming `shown` (a command-line flag, say) instead of the key.
  void read_one(const std::string& key, const nlohmann::json& value, S& s, const std::string& shown) const {
    const Entry* e = find(key);
    SEGNAV_CHECK(e, shown + ": unknown key");
    e->read(s, value, shown);
  }
  // Checks the values already in `s` against the ranges (for configs built in code).
  void check(const S& s, const std::string& where) const {
    for (const auto& e : entries_) e.check(s, where.empty() ? e.name : where + "." + e.name);
  }
  nlohmann::json write(const S& s) const {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& e : entries_) j[e.name] = e.write(s);
    return j;
  }
  // The form schema with the values of `defaults` as the defaults; sections hold their fields.
  nlohmann::json schema(const S& defaults) const {
    nlohmann::json fields = nlohmann::json::array();
    for (const auto& e : entries_) {
      nlohmann::json f = {{"name", e.name}, {"type", e.type}};
      if (e.type == "object") {
        f["fields"] = e.schema(defaults);
      } else {
        f["default"] = e.write(defaults);
        f["description"] = e.help;
        if (e.range.min) f["min"] = *e.range.min;
        if (e.range.max) f["max"] = *e.range.max;
        if (!e.choices.empty()) f["choices"] = e.choices;
        if (!e.items.empty()) f["items"] = e.items;
        if (!e.flag.empty()) f["flag"] = e.flag;
        if (!e.path.empty()) f["path"] = e.path;
      }
      fields.push_back(std::move(f));
    }
    return fields;
  }
  std::vector<std::string> names() const {
    std::vector<std::string> out;
    for (const auto& e : entries_) out.push_back(e.name);
    return out;
  }

 private:
  struct Entry {
    std::string name, type, help;
    std::string items, flag, path;  // a list's item type; the command-line flag and file kind, when marked
    Range range;
    std::vector<std::string> choices;  // enum only
    std::function<void(S&, const nlohmann::json&, const std::string&)> read;
    std::function<nlohmann::json(const S&)> write;
    std::function<nlohmann::json(const S&)> schema;
    std::function<void(const S&, const std::string&)> check;
  };

  const Entry* find(const std::string& key) const {
    for (const auto& e : entries_)
      if (e.name == key) return &e;
    return nullptr;
  }

  template <class T>
  static const char* type_name() {
    if constexpr (std::is_same_v<T, bool>) return "boolean";
    else if constexpr (std::is_integral_v<T>) return "integer";
    else if constexpr (std::is_floating_point_v<T>) return "number";
    else return "string";
  }

  template <class T, class Get>
  FieldTable& add_value(const char* name, const char* help, Range range, Get get) {
    static_assert(std::is_same_v<T, bool> || std::is_arithmetic_v<T> || std::is_same_v<T, std::string>,
                  "a field is a bool, a number or a string");
    Entry e;
    e.name = name;
    e.type = type_name<T>();
    e.help = help;
    e.range = range;
    e.read = [get, range](S& s, const nlohmann::json& j, const std::string& where) {
      get(s) = read_item<T>(j, range, where);
    };
    e.write = [get](const S& s) { return nlohmann::json(get(const_cast<S&>(s))); };
    e.check = [get, range](const S& s, const std::string& where) {
      if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
        const T v = get(const_cast<S&>(s));
        check_range(static_cast<double>(v), range, where, nlohmann::json(v).dump());
      }
    };
    entries_.push_back(std::move(e));
    return *this;
  }

  // Reads one JSON value as T (the checks of a value field), `where` naming it in errors.
  template <class T>
  static T read_item(const nlohmann::json& j, const Range& range, const std::string& where) {
    if constexpr (std::is_same_v<T, bool>) {
      SEGNAV_CHECK(j.is_boolean(), where + " must be true or false, got " + j.dump());
    } else if constexpr (std::is_same_v<T, std::string>) {
      SEGNAV_CHECK(j.is_string(), where + " must be a string, got " + j.dump());
    } else {
      if constexpr (std::is_integral_v<T>) {
        SEGNAV_CHECK(j.is_number_integer(), where + " must be an integer, got " + j.dump());
        if constexpr (std::is_unsigned_v<T>) SEGNAV_CHECK(j.get<long long>() >= 0, where + " must not be negative");
      } else {
        SEGNAV_CHECK(j.is_number(), where + " must be a number, got " + j.dump());
      }
      check_range(j.get<double>(), range, where, j.dump());
    }
    return j.get<T>();
  }

  template <class T, class Get>
  FieldTable& add_list(const char* name, const char* help, Range range, Get get) {
    static_assert(std::is_same_v<T, bool> || std::is_arithmetic_v<T> || std::is_same_v<T, std::string>,
                  "a list holds bools, numbers or strings");
    Entry e;
    e.name = name;
    e.type = "list";
    e.items = type_name<T>();
    e.help = help;
    e.range = range;
    e.read = [get, range](S& s, const nlohmann::json& j, const std::string& where) {
      SEGNAV_CHECK(j.is_array(), where + " must be a list, got " + j.dump());
      std::vector<T> values;
      for (std::size_t k = 0; k < j.size(); ++k)
        values.push_back(read_item<T>(j[k], range, where + "[" + std::to_string(k) + "]"));
      get(s) = std::move(values);
    };
    e.write = [get](const S& s) { return nlohmann::json(get(const_cast<S&>(s))); };
    e.check = [get, range](const S& s, const std::string& where) {
      if constexpr (std::is_arithmetic_v<T> && !std::is_same_v<T, bool>) {
        for (const T v : get(const_cast<S&>(s))) check_range(static_cast<double>(v), range, where, nlohmann::json(v).dump());
      }
    };
    entries_.push_back(std::move(e));
    return *this;
  }

  static void check_range(double v, const Range& range, const std::string& where, const std::string& shown) {
    SEGNAV_CHECK((!range.min || v >= *range.min) && (!range.max || v <= *range.max),
                 where + " must be in [" + bound(range.min, "-inf") + ", " + bound(range.max, "inf") + "], got " + shown);
  }

  static std::string bound(const std::optional<double>& b, const char* none) {
    if (!b) return none;
    if (*b == std::floor(*b) && std::fabs(*b) < 1e15) return std::to_string(static_cast<long long>(*b));  // 1, not 1.0
    nlohmann::json j = *b;
    return j.dump();
  }

  std::vector<Entry> entries_;
};

}  // namespace segnav
