#include "backend/cli/agent_flags.h"

#include "sims/core/text.h"

namespace segnav::backend::cli {

std::string AgentFlags::flag(const std::string& key) {
  if (key == "checkpoint") return "--ckpt";
  return FieldFlags::flag_of({{"name", key}});
}

void AgentFlags::add_to(CLI::App& command) {
  const auto& registry = models::agents::builtin_agents();
  for (const auto& entry : registry.all())
    for (const auto& field : entry.options.schema())
      flags_.add(command, field,
                 joined(registry.agents_with(field["name"]), ", ") + ": " + field["description"].get<std::string>());
}

}  // namespace segnav::backend::cli
