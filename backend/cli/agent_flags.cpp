#include "backend/cli/agent_flags.h"

#include <CLI/CLI.hpp>

#include "sims/core/text.h"

namespace segnav::backend::cli {

std::string AgentFlags::flag(const std::string& key) {
  if (key == "checkpoint") return "--ckpt";
  std::string out = "--" + key;
  for (auto& c : out)
    if (c == '_') c = '-';
  return out;
}

void AgentFlags::add_to(CLI::App& command) {
  const auto& registry = models::agents::builtin_agents();
  for (const auto& entry : registry.all())
    for (const auto& field : entry.options.schema()) {
      const std::string key = field["name"];
      if (flags_.count(key)) continue;
      Flag f;
      f.type = field["type"];
      std::string help = joined(registry.agents_with(key), ", ") + ": " + field["description"].get<std::string>();
      if (field.contains("choices")) help += " (" + joined(field["choices"].get<std::vector<std::string>>(), " | ") + ")";
      f.option = command.add_option(flag(key), *f.value, help);
      f.option->default_str(field["default"].is_string() ? field["default"].get<std::string>() : field["default"].dump());
      flags_.emplace(key, std::move(f));
    }
}

nlohmann::json AgentFlags::given() const {
  nlohmann::json out = nlohmann::json::object();
  for (const auto& [key, f] : flags_) {
    if (f.option->count() == 0) continue;
    const std::string& text = *f.value;
    const auto bad = [&](const char* what) {
      return Error(flag(key) + ": '" + text + "' is not " + what);
    };
    try {
      std::size_t used = 0;
      if (f.type == "integer") {
        const long long v = std::stoll(text, &used);
        if (used != text.size()) throw bad("an integer");
        out[key] = v;
      } else if (f.type == "number") {
        const double v = std::stod(text, &used);
        if (used != text.size()) throw bad("a number");
        out[key] = v;
      } else if (f.type == "boolean") {
        if (text != "true" && text != "false") throw bad("true or false");
        out[key] = text == "true";
      } else {
        out[key] = text;
      }
    } catch (const std::logic_error&) {  // std::stoll / std::stod
      throw bad(f.type == "integer" ? "an integer" : "a number");
    }
  }
  return out;
}

}  // namespace segnav::backend::cli
