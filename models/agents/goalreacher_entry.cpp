// GoalReacher (SkillFusion's goal-reaching skill): depth and the goal mask, the goal category and
// the previous action into a GRU. It reads the ground-truth goal mask unless the segmenter's
// masks replace it (MaskSource::kSegmenter, SegDT Table 1's "RNN with predicted segmentation").
#include "models/agents/agent_registry.h"
#include "models/agents/stop_options.h"
#include "models/rl/trainer.h"

namespace segnav::models::agents {

void register_goalreacher_agent(AgentRegistry& registry) {
  auto e = learned_agent("goalreacher",
                         "a GoalReacher checkpoint: depth and the goal mask into a GRU (SkillFusion's goal-reaching skill)",
                         "goalreacher");
  e.camera_from_checkpoint = true;
  e.options = AgentOptions::of(stop_options_table());
  e.check = [](const nlohmann::json&, const AgentInputs& inputs, const OptionName&) {
    SEGNAV_CHECK(inputs.masks != MaskSource::kOwn,
                 "agent goalreacher does not segment for itself: its goal masks are the truth or a segmenter's");
  };
  e.privileged = [](const nlohmann::json&, const AgentInputs& inputs) { return goal_mask_privilege(inputs); };
  e.make = [](const nlohmann::json& options, const AgentInputs& inputs, sim::task::TaskConfig&) {
    BuiltAgent b;
    b.agent = rl::load_goalreacher_agent(inputs.checkpoint, inputs.device, inputs.sample,
                                         read_options(stop_options_table(), options).stop_confidence);
    b.description = "GoalReacher " + inputs.checkpoint + " on " +
                    (inputs.masks == MaskSource::kTruth ? "ground-truth" : "the segmenter's") + " goal masks";
    return b;
  };
  registry.add(std::move(e));
}

}  // namespace segnav::models::agents
