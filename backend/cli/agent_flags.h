// The agents' options as command-line flags, made from the agent registry's tables
// (field_flags.h): option "stde_max_weight" is --stde-max-weight, its help names the agents that
// take it.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "backend/cli/field_flags.h"
#include "models/agents/agent_registry.h"

namespace segnav::backend::cli {

class AgentFlags {
 public:
  // Adds one flag per option key of every registered agent.
  void add_to(CLI::App& command);
  // The options given on the command line, typed by their schema (a value of the wrong type is a
  // segnav::Error naming the flag).
  nlohmann::json given() const { return flags_.given(); }
  // "--stde-max-weight" for "stde_max_weight"; "--ckpt" for the checkpoint.
  static std::string flag(const std::string& key);

 private:
  FieldFlags flags_;
};

}  // namespace segnav::backend::cli
