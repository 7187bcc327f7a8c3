// SegDT (the segmentation decision transformer): RGB, depth, the goal category and the previous
// action; it segments the goal for itself (MaskSource::kOwn), or reads the ground-truth goal mask
// ("SegDT+GT") or the single-frame segmenter's masks in its place.
#include "models/agents/agent_registry.h"
#include "models/agents/stop_options.h"
#include "models/segdt/segdt_agent.h"

namespace segnav::models::agents {

void register_segdt_agent(AgentRegistry& registry) {
  auto e = learned_agent("segdt",
                         "a SegDT checkpoint: segments the goal and acts from one transformer over the episode so far",
                         "segdt");
  e.options = AgentOptions::of(stop_options_table());
  e.privileged = [](const nlohmann::json&, const AgentInputs& inputs) { return goal_mask_privilege(inputs); };
  e.make = [](const nlohmann::json& options, const AgentInputs& inputs, sim::task::TaskConfig& task) {
    task.rgb = true;  // SegDT reads RGB
    const bool own = inputs.masks == MaskSource::kOwn;
    auto made = std::make_unique<segdt::SegDTAgent>(inputs.checkpoint, inputs.device, own ? "predicted" : "ground_truth",
                                                    inputs.sample, 1, read_options(stop_options_table(), options).stop_confidence);
    BuiltAgent b;
    b.segdt = made.get();
    b.agent = std::move(made);
    b.description = "SegDT " + inputs.checkpoint + " on " +
                    (own ? "its own predicted" : inputs.masks == MaskSource::kTruth ? "ground-truth" : "the segmenter's") +
                    " goal masks";
    return b;
  };
  registry.add(std::move(e));
}

}  // namespace segnav::models::agents
