// The oracles and the random baseline: the shortest-path follower (and its viewing form), the
// exploring oracle, the frontier explorer, the two layout-guided oracles with an L-sTDE
// checkpoint's layout prior, and uniform random moves. Every oracle reads the simulator.
#include "models/agents/agent_registry.h"
#include "models/core/checkpoint.h"
#include "models/lstde/lstde_training.h"
#include "sims/env/frontier_explorer.h"
#include "sims/env/scene_library.h"

namespace segnav::models::agents {
namespace {

struct NoOptions {};

struct ExplorerOptions {
  float stop_distance = -1.f;
};

const FieldTable<ExplorerOptions>& explorer_table() {
  static const auto t = FieldTable<ExplorerOptions>().add(
      "stop_distance", &ExplorerOptions::stop_distance,
      "walk on inside the success region and stop this close to the goal (metres; negative: as soon as stopping succeeds)",
      {-1, 100});
  return t;
}

struct LayoutGuidedOptions {
  float stop_distance = -1.f;
  double cue_min_lift = -1.0;
  std::string prior_scenes;
};

FieldTable<LayoutGuidedOptions> layout_guided_table(bool with_stop_distance) {
  FieldTable<LayoutGuidedOptions> t;
  if (with_stop_distance)
    t.add("stop_distance", &LayoutGuidedOptions::stop_distance,
          "walk on inside the success region and stop this close to the goal (metres; negative: as soon as stopping "
          "succeeds)",
          {-1, 100});
  t.add("cue_min_lift", &LayoutGuidedOptions::cue_min_lift,
        "a category is a cue for the goal when views of the goal show it this many times as often as views overall "
        "(negative: the checkpoint's, else 2)",
        {-1, 1000});
  t.add("prior_scenes", &LayoutGuidedOptions::prior_scenes,
        "without a checkpoint: the scene set the layout prior is counted over (empty: the L-sTDE config's, train:50; "
        "train-house:N for houses)");
  return t;
}

std::vector<std::string> reads_simulator(const nlohmann::json&, const AgentInputs&) { return {"simulator"}; }

AgentEntry plain(std::string name, std::string summary, std::function<std::unique_ptr<sim::env::Agent>(const AgentInputs&)> make,
                 bool oracle = true) {
  AgentEntry e;
  e.name = std::move(name);
  e.summary = std::move(summary);
  e.options = AgentOptions::of(FieldTable<NoOptions>());
  e.privileged = oracle ? reads_simulator : [](const nlohmann::json&, const AgentInputs&) { return std::vector<std::string>{}; };
  e.make = [make](const nlohmann::json&, const AgentInputs& inputs, sim::task::TaskConfig&) {
    BuiltAgent b;
    b.agent = make(inputs);
    return b;
  };
  return e;
}

// A layout-guided oracle: `frontier` the frontier explorer with the cues, else the exploring
// oracle with them. The cues come from an L-sTDE checkpoint's prior and threshold, or from the
// default config's (its prior counted over prior_scenes, else the training scenes).
AgentEntry layout_guided(std::string name, std::string summary, bool frontier) {
  static const auto with_stop = layout_guided_table(true), without_stop = layout_guided_table(false);
  const auto& table = frontier ? without_stop : with_stop;
  AgentEntry e;
  e.name = std::move(name);
  e.summary = std::move(summary);
  e.checkpoint = CheckpointUse::kOptional;
  e.checkpoint_model = "lstde";
  e.camera_from_checkpoint = true;
  e.options = AgentOptions::of(table);
  e.privileged = reads_simulator;
  e.check = [table](const nlohmann::json& options, const AgentInputs& inputs, const OptionName& shown) {
    const auto o = read_options(table, options);
    SEGNAV_CHECK(o.cue_min_lift < 0 || o.cue_min_lift > 1, shown("cue_min_lift") + " must be above 1 (a lift of 1 is no tie "
                                                           "at all), not " + std::to_string(o.cue_min_lift));
    SEGNAV_CHECK(o.prior_scenes.empty() || inputs.checkpoint.empty(),
                 shown("prior_scenes") + " is for a layout-guided oracle without a checkpoint (a checkpoint carries its own prior)");
    if (!o.prior_scenes.empty()) sim::env::scene_set(o.prior_scenes);  // throws naming the set
  };
  e.make = [table, frontier](const nlohmann::json& options, const AgentInputs& inputs, sim::task::TaskConfig&) {
    const auto o = read_options(table, options);
    lstde::LstdeConfig taught;
    if (!inputs.checkpoint.empty())
      taught = lstde::LstdeConfig::from_json(rl::checkpoint_config(inputs.checkpoint, "lstde", {}, false));
    taught.train.teacher = "layout_explorer";
    if (o.stop_distance >= 0) taught.train.teacher_stop_distance = o.stop_distance;
    if (o.cue_min_lift > 0) taught.teacher_cue_min_lift = o.cue_min_lift;
    if (!o.prior_scenes.empty()) taught.prior_scenes = o.prior_scenes;
    taught.validate();
    BuiltAgent b;
    if (frontier)
      b.agent = std::make_unique<sim::env::FrontierExplorerAgent>(lstde::layout_cues(taught, inputs.threads));
    else
      b.agent = lstde::make_teacher_agent(taught, inputs.threads);
    b.description = (frontier ? "layout-guided frontier explorer" : "layout-guided exploring oracle") +
                    std::string(" (cues: lift >= ") + std::to_string(taught.teacher_cue_min_lift) + ")";
    return b;
  };
  return e;
}

}  // namespace

void register_oracle_agents(AgentRegistry& registry) {
  registry.add(plain("spf", "the shortest-path follower (oracle)",
                     [](const AgentInputs&) { return std::make_unique<sim::env::ShortestPathAgent>(); }));
  registry.add(plain("spf-view", "the shortest-path follower that turns to see the goal before it stops (oracle)",
                     [](const AgentInputs&) { return std::make_unique<sim::env::ShortestPathAgent>(false, -1.f, true); }));
  AgentEntry explorer;
  explorer.name = "explorer";
  explorer.summary = "the exploring oracle: explores by its view until the goal has been in sight, then follows the shortest path";
  explorer.options = AgentOptions::of(explorer_table());
  explorer.privileged = reads_simulator;
  explorer.make = [](const nlohmann::json& options, const AgentInputs&, sim::task::TaskConfig&) {
    BuiltAgent b;
    b.agent = std::make_unique<sim::env::ShortestPathAgent>(true, read_options(explorer_table(), options).stop_distance);
    return b;
  };
  registry.add(std::move(explorer));
  registry.add(plain("frontier-explorer", "the frontier explorer: a map of what it has seen, nearest frontier first (oracle)",
                     [](const AgentInputs&) { return std::make_unique<sim::env::FrontierExplorerAgent>(); }));
  registry.add(layout_guided("layout-explorer",
                             "the exploring oracle guided by a layout prior's cues for the goal (oracle)", false));
  registry.add(layout_guided("layout-frontier-explorer",
                             "the frontier explorer guided by a layout prior's cues for the goal (oracle)", true));
  registry.add(plain("random", "uniform random moves, 2 % stops (reads nothing)",
                     [](const AgentInputs& inputs) { return std::make_unique<sim::env::RandomAgent>(inputs.seed); },
                     false));
}

}  // namespace segnav::models::agents
