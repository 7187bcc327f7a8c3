// The agent registry: every agent segnav can evaluate, in one table (habitat-sim registers its
// sensors the same way). An entry gives a name, what the agent is, its options as a FieldTable
// (from which the eval job's fields and `segnav eval`'s flags are made), the checkpoint it needs,
// the inputs a deployed agent would not have (privileged: the simulator for oracles, ground-truth
// masks or detections for learned agents fed them), and a factory. `segnav eval` and the eval job
// build agents only through it.
//
// Adding an agent: a file models/agents/<name>_entry.cpp with its options struct, its table and an entry
// (register_*), its declaration and call in agent_registry.cpp, and its test.
#pragma once

#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/core/fields.h"
#include "sims/env/agents.h"
#include "sims/env/evaluation.h"
#include "sims/task/task_config.h"

namespace segnav::models {
namespace seg {
class PredictedMaskAgent;
}
namespace segdt {
class SegDTAgent;
}
namespace lstde {
class LstdeAgent;
}
}  // namespace segnav::models

namespace segnav::models::agents {

// Where the goal masks an agent acts on come from.
enum class MaskSource {
  kTruth,      // the ground truth (a privileged input for a learned agent)
  kSegmenter,  // the single-frame segmenter's predictions on RGB (AgentInputs::segmenter)
  kOwn,        // the agent's own predictions (SegDT segments for itself)
};

// What every agent is built from, besides its own options.
struct AgentInputs {
  std::string checkpoint;  // a learned agent's file (required or optional, see AgentEntry::checkpoint)
  std::string segmenter;   // segmenter checkpoint, for MaskSource::kSegmenter or an agent's detections
  MaskSource masks = MaskSource::kTruth;
  std::string device = "cpu";
  int threads = 1;
  std::uint64_t seed = 1;  // a random agent's and L-sTDE's random intervention's stream
  bool sample = false;     // learned agents sample their actions instead of taking the most likely
  // L-sTDE runs a-bar every step, so that its action distribution can be shown beside a's.
  bool watch_counterfactual = false;
};

// An agent as built, with what the callers report of it.
struct BuiltAgent {
  std::unique_ptr<sim::env::Agent> agent;
  // Inputs a deployed agent would not have ("simulator", "gt-goal-mask", "gt-detections",
  // "waypoints"): shown in the label and in every result row.
  std::vector<std::string> privileged;
  std::string label;        // the name with its privileged inputs: "goalreacher[gt-goal-mask]"
  std::string description;  // one line for logs
  // Typed views of the agent or the wrappers inside it (null when not that kind).
  segdt::SegDTAgent* segdt = nullptr;
  lstde::LstdeAgent* lstde = nullptr;
  seg::PredictedMaskAgent* predicted = nullptr;  // the segmenter that replaces the agent's goal masks
};

// An agent's options: the schema of its FieldTable with its defaults, and a reader that checks a
// JSON object against it. Errors name an option through `shown` (a flag, a config field).
using OptionName = std::function<std::string(const std::string& key)>;
class AgentOptions {
 public:
  AgentOptions() = default;
  template <class S>
  static AgentOptions of(const FieldTable<S>& table, S defaults = {}) {
    AgentOptions o;
    o.schema_ = table.schema(defaults);
    o.names_ = table.names();
    o.read_ = [table, defaults](const nlohmann::json& given, const OptionName& shown) {
      S s = defaults;
      for (const auto& [key, value] : given.items()) table.read_one(key, value, s, shown(key));
      return table.write(s);
    };
    return o;
  }
  // The form schema: name, type, default, description, min, max, choices per option.
  const nlohmann::json& schema() const { return schema_; }
  const std::vector<std::string>& names() const { return names_; }
  bool has(const std::string& key) const;
  // Every option's value: `given`'s where it has one, else the default.
  nlohmann::json read(const nlohmann::json& given, const OptionName& shown) const;

 private:
  nlohmann::json schema_ = nlohmann::json::array();
  std::vector<std::string> names_;
  std::function<nlohmann::json(const nlohmann::json&, const OptionName&)> read_;
};

// Reads an options struct back from the complete JSON AgentOptions::read gave.
template <class S>
S read_options(const FieldTable<S>& table, const nlohmann::json& options) {
  S s;
  table.read(options, s, "");
  return s;
}

enum class CheckpointUse { kNone, kOptional, kRequired };

struct AgentEntry {
  std::string name;
  std::string summary;  // one line: what the agent is
  CheckpointUse checkpoint = CheckpointUse::kNone;
  std::string checkpoint_model;  // the model a checkpoint holds ("goalreacher", "segdt", "lstde", "sac")
  // The checkpoint's camera is the one the agent must see (resolution-bound networks).
  bool camera_from_checkpoint = false;
  // The agent reads a segmenter itself (L-sTDE's detections); otherwise MaskSource::kSegmenter
  // wraps it in a seg::PredictedMaskAgent.
  bool reads_segmenter = false;
  AgentOptions options;
  // Cross-option and input checks, before anything is loaded (throws segnav::Error naming the
  // option through `shown`).
  std::function<void(const nlohmann::json& options, const AgentInputs& inputs, const OptionName& shown)> check = {};
  // The inputs a deployed agent would not have, for these options and inputs.
  std::function<std::vector<std::string>(const nlohmann::json& options, const AgentInputs& inputs)> privileged;
  // Checkpoints evaluated besides AgentInputs::checkpoint (L-sTDE setting II's counterfactual).
  std::function<std::vector<std::string>(const nlohmann::json& options)> more_checkpoints = {};
  // Builds the agent; may turn on sensors the task must render (task.rgb).
  std::function<BuiltAgent(const nlohmann::json& options, const AgentInputs& inputs, sim::task::TaskConfig& task)> make = {};
  // An agent with continuous control runs its own loop instead (make stays empty): the result as
  // EvaluationResult::to_json gives it, plus what the agent adds.
  std::function<nlohmann::json(const nlohmann::json& options, const AgentInputs& inputs,
                               const std::vector<sim::task::Episode>& episodes, int envs)>
      evaluate_continuous = {};

  bool learned() const { return checkpoint == CheckpointUse::kRequired; }
};

class AgentRegistry {
 public:
  void add(AgentEntry entry);
  // Throws segnav::Error naming the unknown agent and listing the known ones.
  const AgentEntry& get(const std::string& name) const;
  const AgentEntry* find(const std::string& name) const;
  const std::vector<AgentEntry>& all() const { return entries_; }
  std::vector<std::string> names() const;
  // The agents that take option `key`, in registration order.
  std::vector<std::string> agents_with(const std::string& key) const;

 private:
  std::vector<AgentEntry> entries_;
};

// Every agent segnav ships (builtin_agents.cpp).
const AgentRegistry& builtin_agents();

// An entry for a learned agent: its name, what it is, and the model its checkpoint must hold.
AgentEntry learned_agent(std::string name, std::string summary, std::string checkpoint_model);
// A goal-mask reader's privileged input: "gt-goal-mask" when its masks are the truth.
std::vector<std::string> goal_mask_privilege(const AgentInputs& inputs);

// The agent's label: its name with its privileged inputs in brackets.
std::string agent_label(const std::string& name, const std::vector<std::string>& privileged);

// Checks `options` and `inputs` for agent `name` before anything is loaded: unknown agents and
// options, values against the agent's table, the checkpoint it needs, the entry's checks. Returns
// every option's value (the defaults filled in).
nlohmann::json check_agent(const std::string& name, const nlohmann::json& options, const AgentInputs& inputs,
                           const OptionName& shown);

// Builds `name` with `options` (checked against its table; missing ones take their defaults):
// the entry's checks, its factory, then the segmenter's masks in place of the truth when asked.
// `shown` names options in errors. Torch's threads are the caller's (configure_torch).
BuiltAgent build_agent(const std::string& name, const nlohmann::json& options, const AgentInputs& inputs,
                       sim::task::TaskConfig& task, const OptionName& shown);

// The checkpoints an evaluation of `name` evaluates (the test ledger's files): its checkpoint and
// the entry's more_checkpoints; none for agents without a checkpoint.
std::vector<std::string> evaluated_checkpoints(const std::string& name, const nlohmann::json& options,
                                               const AgentInputs& inputs);

}  // namespace segnav::models::agents
