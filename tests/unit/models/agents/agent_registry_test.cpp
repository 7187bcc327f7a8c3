// The agent registry: every registered learned agent lists exactly the sensors it sees and the
// privileged inputs among them, and runs an episode with them; options are checked against the
// agent's own table, naming the option; oracles are labelled as reading the simulator.
#include "models/agents/agent_registry.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "models/core/checkpoint.h"
#include "sims/env/evaluation.h"
#include "tests/support/error_of.h"

namespace segnav::models::agents {
namespace {

const std::string kCheckpoints = std::string(SEGNAV_SOURCE_DIR) + "/models/checkpoints/";

// As segnav eval shows an option: "--cue-min-lift" for "cue_min_lift".
std::string flag(const std::string& key) {
  std::string out = "--" + key;
  std::replace(out.begin(), out.end(), '_', '-');
  return out;
}

struct Seen {
  std::vector<std::string> sensors, privileged;
  std::string label;
};

// Builds `name` and runs one ObjectGoal episode with it at the checkpoint's camera.
Seen build_and_run(const std::string& name, const AgentInputs& inputs) {
  sim::env::EvaluationConfig config;
  config.task = sim::task::TaskConfig::objectgoal();
  const auto trained = checkpoint_task(inputs.checkpoint);
  if (trained.is_object()) {
    config.task.camera.width = trained.value("width", config.task.camera.width);
    config.task.camera.height = trained.value("height", config.task.camera.height);
  }
  config.task.max_steps = 8;
  config.envs = 1;
  config.threads = 1;
  auto built = build_agent(name, {}, inputs, config.task, flag);
  sim::env::DatasetRequest one;
  one.scenes = "val:1";
  one.count = 1;
  one.threads = 1;
  auto episodes = sim::env::generate_dataset(config.task, one).episodes;
  const auto result = sim::env::evaluate(config, episodes, *built.agent);
  EXPECT_EQ(result.outcomes.size(), 1u) << name;
  auto sensors = built.agent->sensors();
  std::sort(sensors.begin(), sensors.end());
  return {sensors, built.privileged, built.label};
}

std::vector<std::string> sorted(std::vector<std::string> v) {
  std::sort(v.begin(), v.end());
  return v;
}

TEST(AgentRegistry, EveryLearnedAgentListsExactlyWhatItSees) {
  std::set<std::string> covered;
  AgentInputs in;
  in.checkpoint = kCheckpoints + "goalreacher.pt";
  auto seen = build_and_run("goalreacher", in);
  EXPECT_EQ(seen.sensors, sorted({"depth", "goal_mask", "goal_category", "previous_action"}));
  EXPECT_EQ(seen.privileged, std::vector<std::string>{"gt-goal-mask"});
  EXPECT_EQ(seen.label, "goalreacher[gt-goal-mask]");
  covered.insert("goalreacher");

  // On the segmenter's masks nothing it reads is ground truth (RGB for the segmenter, the goal
  // mask and category for scoring are the wrapper's).
  in.segmenter = kCheckpoints + "segmenter.pt";
  in.masks = MaskSource::kSegmenter;
  seen = build_and_run("goalreacher", in);
  EXPECT_TRUE(seen.privileged.empty());
  EXPECT_EQ(seen.label, "goalreacher");

  AgentInputs sd;
  sd.checkpoint = kCheckpoints + "segdt.pt";
  sd.masks = MaskSource::kOwn;
  seen = build_and_run("segdt", sd);
  // The true goal mask is filled to score its predicted masks on the simulator's side; the network
  // is not handed it (it does not declare it, and drive() refuses undeclared ground truth, so the
  // episode above would have failed).
  EXPECT_EQ(seen.sensors, sorted({"rgb", "depth", "goal_mask", "goal_category", "previous_action"}));
  EXPECT_TRUE(seen.privileged.empty());
  sd.masks = MaskSource::kTruth;
  seen = build_and_run("segdt", sd);
  EXPECT_EQ(seen.sensors, sorted({"rgb", "depth", "goal_mask", "goal_category", "previous_action"}));
  EXPECT_EQ(seen.label, "segdt[gt-goal-mask]");
  covered.insert("segdt");

  AgentInputs ls;
  ls.checkpoint = kCheckpoints + "lstde_experience_iii.pt";
  seen = build_and_run("lstde", ls);
  EXPECT_EQ(seen.sensors, sorted({"depth", "semantic", "detections", "goal_category", "gps_compass", "previous_action"}));
  EXPECT_EQ(seen.label, "lstde[gt-detections]");
  covered.insert("lstde");

  // SAC acts with continuous control: what it reads comes from its checkpoint's config.
  const auto& sac = builtin_agents().get("sac");
  AgentInputs sc;
  sc.checkpoint = kCheckpoints + "sac_pointgoal_drq.pt";
  EXPECT_EQ(sac.privileged({}, sc), std::vector<std::string>{"10 waypoints"});
  covered.insert("sac");

  for (const auto& e : builtin_agents().all()) {
    if (e.learned()) {
      EXPECT_TRUE(covered.count(e.name)) << "learned agent " << e.name << " has no check of what it sees";
    }
  }
}

TEST(AgentRegistry, OraclesAreLabelledAsReadingTheSimulator) {
  for (const auto& e : builtin_agents().all()) {
    if (e.learned()) continue;
    const auto privileged = e.privileged({}, {});
    if (e.name == "random") EXPECT_TRUE(privileged.empty());
    else EXPECT_EQ(privileged, std::vector<std::string>{"simulator"}) << e.name;
  }
  EXPECT_EQ(agent_label("spf", {"simulator"}), "spf[simulator]");
}

TEST(AgentRegistry, OptionsAreTheAgentsOwnAndAreCheckedNamingTheOption) {
  auto task = sim::task::TaskConfig::objectgoal();
  auto why = test::error_of([&] { build_agent("spf", {{"epsilon", 3.0}}, {}, task, flag); });
  EXPECT_NE(why.find("--epsilon is an option of agent lstde, not of spf"), std::string::npos) << why;
  why = test::error_of([&] { build_agent("nope", {}, {}, task, flag); });
  EXPECT_NE(why.find("unknown agent 'nope'"), std::string::npos) << why;
  EXPECT_NE(why.find("layout-frontier-explorer"), std::string::npos) << "the known agents are listed: " << why;
  AgentInputs ls;
  ls.checkpoint = kCheckpoints + "lstde_experience_iii.pt";
  why = test::error_of([&] { build_agent("lstde", {{"navigate", "fact"}}, ls, task, flag); });
  EXPECT_NE(why.find("--navigate: 'fact' is none of a, abar, stde, a-nolayout"), std::string::npos) << why;
  why = test::error_of([&] { build_agent("lstde", {{"epsilon", -1.0}}, ls, task, flag); });
  EXPECT_NE(why.find("--epsilon must be in ["), std::string::npos) << why;
  why = test::error_of([&] { build_agent("lstde", {{"detections", "predicted"}}, ls, task, flag); });
  EXPECT_NE(why.find("--detections predicted needs --segmenter"), std::string::npos) << why;
  why = test::error_of([&] { build_agent("goalreacher", {}, {}, task, flag); });
  EXPECT_NE(why.find("agent goalreacher needs --checkpoint (a goalreacher checkpoint)"), std::string::npos) << why;
  why = test::error_of([&] { build_agent("layout-explorer", {{"cue_min_lift", 1.0}}, {}, task, flag); });
  EXPECT_NE(why.find("--cue-min-lift must be above 1"), std::string::npos) << why;
  // Options not given take their defaults; the table says what they are.
  const auto& lstde = builtin_agents().get("lstde");
  const auto complete = lstde.options.read(nlohmann::json::object(), flag);
  EXPECT_EQ(complete["navigate"], "a");
  EXPECT_EQ(complete["stde_form"], "paper");
  EXPECT_EQ(builtin_agents().agents_with("stop_confidence"), (std::vector<std::string>{"goalreacher", "segdt"}));
}

TEST(AgentRegistry, TheTestLedgerCoversTheCounterfactualModelToo) {
  AgentInputs ls;
  ls.checkpoint = "fact.pt";
  EXPECT_EQ(evaluated_checkpoints("lstde", {{"counterfactual", "pibar.pt"}}, ls),
            (std::vector<std::string>{"fact.pt", "pibar.pt"}));
  EXPECT_TRUE(evaluated_checkpoints("spf", {}, {}).empty());
}

}  // namespace
}  // namespace segnav::models::agents
