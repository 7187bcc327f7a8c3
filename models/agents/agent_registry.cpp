#include "models/agents/agent_registry.h"

#include <algorithm>

#include "models/seg/predicted_mask_agent.h"
#include "sims/core/text.h"

namespace segnav::models::agents {

bool AgentOptions::has(const std::string& key) const {
  return std::find(names_.begin(), names_.end(), key) != names_.end();
}

nlohmann::json AgentOptions::read(const nlohmann::json& given, const OptionName& shown) const {
  if (!read_) return nlohmann::json::object();
  return read_(given.is_null() ? nlohmann::json::object() : given, shown);
}

void AgentRegistry::add(AgentEntry entry) {
  SEGNAV_CHECK(!find(entry.name), "agent '" + entry.name + "' is registered twice");
  SEGNAV_CHECK(static_cast<bool>(entry.make) != static_cast<bool>(entry.evaluate_continuous),
               "agent '" + entry.name + "' needs a factory or a continuous evaluation, and only one");
  SEGNAV_CHECK(static_cast<bool>(entry.privileged), "agent '" + entry.name + "' does not say what it reads");
  entries_.push_back(std::move(entry));
}

const AgentEntry* AgentRegistry::find(const std::string& name) const {
  for (const auto& e : entries_)
    if (e.name == name) return &e;
  return nullptr;
}

const AgentEntry& AgentRegistry::get(const std::string& name) const {
  if (const auto* e = find(name)) return *e;
  throw Error("unknown agent '" + name + "': use " + joined(names(), ", "));
}

std::vector<std::string> AgentRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& e : entries_) out.push_back(e.name);
  return out;
}

std::vector<std::string> AgentRegistry::agents_with(const std::string& key) const {
  std::vector<std::string> out;
  for (const auto& e : entries_)
    if (e.options.has(key)) out.push_back(e.name);
  return out;
}

// The registrations builtin_agents() makes, one per *_entry.cpp file.
void register_oracle_agents(AgentRegistry& registry);
void register_goalreacher_agent(AgentRegistry& registry);
void register_segdt_agent(AgentRegistry& registry);
void register_lstde_agent(AgentRegistry& registry);
void register_sac_agent(AgentRegistry& registry);

const AgentRegistry& builtin_agents() {
  static const AgentRegistry registry = [] {
    AgentRegistry r;
    register_oracle_agents(r);
    register_goalreacher_agent(r);
    register_segdt_agent(r);
    register_lstde_agent(r);
    register_sac_agent(r);
    return r;
  }();
  return registry;
}

AgentEntry learned_agent(std::string name, std::string summary, std::string checkpoint_model) {
  AgentEntry e;
  e.name = std::move(name);
  e.summary = std::move(summary);
  e.checkpoint = CheckpointUse::kRequired;
  e.checkpoint_model = std::move(checkpoint_model);
  return e;
}

std::vector<std::string> goal_mask_privilege(const AgentInputs& inputs) {
  if (inputs.masks == MaskSource::kTruth) return {"gt-goal-mask"};
  return {};
}

std::string agent_label(const std::string& name, const std::vector<std::string>& privileged) {
  return privileged.empty() ? name : name + "[" + joined(privileged, ", ") + "]";
}

namespace {

// Options given that the agent does not take are errors naming the agents that do.
void check_option_keys(const AgentRegistry& registry, const AgentEntry& entry, const nlohmann::json& options,
                       const OptionName& shown) {
  if (!options.is_object()) {
    SEGNAV_CHECK(options.is_null(), "the options of agent " + entry.name + " must be an object, got " + options.dump());
    return;
  }
  for (const auto& [key, value] : options.items()) {
    if (entry.options.has(key)) continue;
    const auto owners = registry.agents_with(key);
    SEGNAV_CHECK(!owners.empty(), shown(key) + " is no agent's option");
    throw Error(shown(key) + " is an option of agent " + joined(owners, " and ") + ", not of " + entry.name);
  }
}

}  // namespace

nlohmann::json check_agent(const std::string& name, const nlohmann::json& options, const AgentInputs& inputs,
                           const OptionName& shown) {
  const auto& registry = builtin_agents();
  const auto& entry = registry.get(name);
  check_option_keys(registry, entry, options, shown);
  const auto complete = entry.options.read(options, shown);
  SEGNAV_CHECK(entry.checkpoint != CheckpointUse::kRequired || !inputs.checkpoint.empty(),
               "agent " + name + " needs " + shown("checkpoint") + " (a " + entry.checkpoint_model + " checkpoint)");
  SEGNAV_CHECK(entry.checkpoint != CheckpointUse::kNone || inputs.checkpoint.empty(),
               "agent " + name + " takes no " + shown("checkpoint"));
  SEGNAV_CHECK(inputs.masks != MaskSource::kSegmenter || !inputs.segmenter.empty(),
               "agent " + name + " on the segmenter's goal masks needs a segmenter checkpoint");
  if (entry.check) entry.check(complete, inputs, shown);
  return complete;
}

BuiltAgent build_agent(const std::string& name, const nlohmann::json& options, const AgentInputs& inputs,
                       sim::task::TaskConfig& task, const OptionName& shown) {
  const auto complete = check_agent(name, options, inputs, shown);
  const auto& entry = builtin_agents().get(name);
  SEGNAV_CHECK(static_cast<bool>(entry.make), "agent " + name + " acts with continuous control: it runs its own evaluation");
  BuiltAgent built = entry.make(complete, inputs, task);
  built.privileged = entry.privileged(complete, inputs);
  if (inputs.masks == MaskSource::kSegmenter && !entry.reads_segmenter) {
    task.rgb = true;  // the segmenter reads RGB
    auto wrapped = std::make_unique<seg::PredictedMaskAgent>(std::move(built.agent),
                                                             seg::Segmenter::load(inputs.segmenter, inputs.device));
    built.predicted = wrapped.get();
    built.agent = std::move(wrapped);
  }
  built.label = agent_label(name, built.privileged);
  if (built.description.empty()) built.description = entry.summary;
  return built;
}

std::vector<std::string> evaluated_checkpoints(const std::string& name, const nlohmann::json& options,
                                               const AgentInputs& inputs) {
  const auto& entry = builtin_agents().get(name);
  if (!entry.learned()) return {};
  std::vector<std::string> files{inputs.checkpoint};
  if (entry.more_checkpoints) {
    const auto complete = entry.options.read(options, [](const std::string& k) { return k; });
    for (auto& f : entry.more_checkpoints(complete)) files.push_back(std::move(f));
  }
  return files;
}

}  // namespace segnav::models::agents
