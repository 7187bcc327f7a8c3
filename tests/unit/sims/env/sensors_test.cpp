// Sensors as specs: what a task offers, the batch keyed by name that a vectorised environment
// fills with exactly the sensors asked for, and the view a learned agent is handed.
#include "sims/env/sensors.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>

#include "sims/core/check.h"
#include "sims/env/agents.h"
#include "sims/env/co_detection.h"
#include "sims/env/environment.h"
#include "sims/env/vector_env.h"
#include "sims/render/renderer.h"
#include "tests/support/error_of.h"

namespace segnav::sim::env {
namespace {

using test::error_of;

const SensorSpec& spec_named(const std::vector<SensorSpec>& specs, const std::string& name) {
  for (const auto& s : specs)
    if (s.name == name) return s;
  throw Error("no spec " + name);
}

TEST(Sensors, TheTaskOffersEveryKindWithItsShapeAndType) {
  auto task = task::TaskConfig::objectgoal();
  task.camera.width = 40;
  task.camera.height = 30;
  const auto offered = offered_sensors(task);
  EXPECT_EQ(offered.size(), 13u);
  EXPECT_EQ(spec_named(offered, "velocity").shape, std::vector<int>{2});
  EXPECT_EQ(spec_named(offered, "waypoints").shape, std::vector<int>{2 * task.waypoints});
  EXPECT_TRUE(spec_named(offered, "waypoints").ground_truth) << "the map's shortest path";
  EXPECT_EQ(spec_named(offered, "detections").shape, std::vector<int>{kCategoryCount});
  EXPECT_TRUE(spec_named(offered, "detections").ground_truth) << "counted from the instance ids";
  const auto& rgb = spec_named(offered, "rgb");
  EXPECT_EQ(rgb.shape, (std::vector<int>{30, 40, 3}));
  EXPECT_EQ(rgb.type, SensorType::kUInt8);
  EXPECT_EQ(rgb.bytes(), 30u * 40u * 3u);
  EXPECT_EQ(spec_named(offered, "depth").bytes(), 30u * 40u * 4u);
  EXPECT_EQ(spec_named(offered, "instance").type, SensorType::kInt32);
  EXPECT_EQ(spec_named(offered, "gps_compass").shape, std::vector<int>{3});
  EXPECT_EQ(spec_named(offered, "point_goal").shape, std::vector<int>{2});
  EXPECT_TRUE(spec_named(offered, "semantic").ground_truth);
  EXPECT_TRUE(spec_named(offered, "instance").ground_truth);
  EXPECT_TRUE(spec_named(offered, "goal_mask").ground_truth);  // the truth's goal pixels, until a prediction replaces them
  EXPECT_TRUE(spec_named(offered, "detections").ground_truth);
  EXPECT_TRUE(spec_named(offered, "waypoints").ground_truth);
  // the task's goal and odometry, as Habitat's tasks give every agent
  EXPECT_FALSE(spec_named(offered, "point_goal").ground_truth);
  EXPECT_FALSE(spec_named(offered, "gps_compass").ground_truth);
  EXPECT_FALSE(spec_named(offered, "depth").ground_truth);
  for (const auto& s : offered) EXPECT_EQ(s.name, sensor_kind_name(s.kind));

  const auto why = error_of([&] { resolve_sensors(task, {"depth", "thermal"}); });
  EXPECT_NE(why.find("unknown sensor 'thermal'"), std::string::npos) << why;
  EXPECT_NE(why.find("goal_mask"), std::string::npos) << "lists what is offered: " << why;
  EXPECT_EQ(resolve_sensors(task, {"depth", "rgb", "depth"}).size(), 2u) << "duplicates dropped";

  task.rgb = false;
  const auto suite = default_sensors(task);
  EXPECT_EQ(std::count(suite.begin(), suite.end(), "rgb"), 0);
  EXPECT_EQ(std::count(suite.begin(), suite.end(), "depth"), 1);
}

TEST(Sensors, DetectionsCountTheInstancesInViewFromTheRenderedInstanceIds) {
  VectorEnvConfig vc;
  vc.task = task::TaskConfig::objectgoal();
  vc.task.rgb = false;
  vc.scene_ids = {"apt_3"};
  vc.sensors = {"detections"};
  vc.threads = 1;
  VectorEnv envs(vc);
  RandomAgent random(3);
  int nonzero = 0;
  for (int step = 0; step < 10; ++step) {
    const auto& obs = envs.step(random.act(envs.observations()));
    const auto& env = envs.env(0);
    const auto counts = obs.get<std::int32_t>("detections");
    const auto expected = detections_in_frame(env.frame(), env.assets().scene, kDetectionMinPixels);
    ASSERT_TRUE(std::equal(expected.begin(), expected.end(), counts.begin()));
    nonzero += std::accumulate(expected.begin(), expected.end(), 0) > 0;
  }
  EXPECT_EQ(nonzero, 10) << "every view holds something";
}

TEST(Sensors, TheVectorEnvFillsExactlyTheNamedSensorsWithTheEnvironmentsReadings) {
  VectorEnvConfig vc;
  vc.task = task::TaskConfig::objectgoal();
  vc.task.rgb = false;  // instance ids and normals are rendered because they are asked for
  vc.scene_ids = {"apt_3", "apt_4"};
  vc.sensors = {"instance", "normal", "point_goal", "previous_action"};
  vc.seed = 7;
  vc.threads = 1;
  VectorEnv envs(vc);
  const auto& batch = envs.observations();
  EXPECT_EQ(batch.names(), (std::vector<std::string>{"instance", "normal", "point_goal", "previous_action"}));
  EXPECT_FALSE(batch.has("rgb"));
  const std::size_t pixels = static_cast<std::size_t>(vc.task.camera.width) * vc.task.camera.height;
  RandomAgent random(2);
  for (int step = 0; step < 20; ++step) {
    const auto& obs = envs.step(random.act(envs.observations()));
    for (int i = 0; i < envs.size(); ++i) {
      const auto& env = envs.env(i);
      const auto& f = env.frame();
      ASSERT_EQ(f.instance.size(), pixels) << "instance ids rendered";
      EXPECT_TRUE(std::equal(f.instance.begin(), f.instance.end(), obs.get<std::int32_t>("instance").begin() + i * pixels));
      EXPECT_TRUE(std::equal(f.normal.begin(), f.normal.end(), obs.get<float>("normal").begin() + 3 * i * pixels));
      EXPECT_EQ(obs.get<float>("point_goal")[2 * i], env.point_goal()[0]);
      EXPECT_EQ(obs.get<std::int32_t>("previous_action")[i], env.previous_action());
      EXPECT_EQ(obs.episode_start[i], env.steps() == 0);
      EXPECT_EQ(obs.active[i], !env.idle());
    }
  }
  const auto missing = error_of([&] { batch.get<float>("depth"); });
  EXPECT_NE(missing.find("no sensor 'depth'"), std::string::npos) << missing;
  EXPECT_NE(missing.find("instance, normal"), std::string::npos) << "names what is there: " << missing;
  const auto wrong_type = error_of([&] { batch.get<float>("instance"); });
  EXPECT_NE(wrong_type.find("holds int32, read as float32"), std::string::npos) << wrong_type;
}

// A learned agent that reads what it names, and tries one more sensor when asked to.
class SensorProbe : public LearnedAgent {
 public:
  explicit SensorProbe(std::vector<std::string> names, std::string extra = "", std::vector<std::string> declared = {})
      : names_(std::move(names)), extra_(std::move(extra)), declared_(std::move(declared)) {}
  std::string name() const override { return "probe"; }
  std::vector<std::string> sensors() const override { return names_; }
  std::vector<std::string> privileged() const override { return declared_; }
  std::vector<nav::Action> act(const ObservationBatch& obs) override {
    seen = obs.names();
    saw_scoring = !obs.reward.empty() || !obs.done.empty() || !obs.outcome.empty();
    if (!extra_.empty()) obs.get<std::uint8_t>(extra_);
    return std::vector<nav::Action>(static_cast<std::size_t>(obs.envs), nav::Action::kForward);
  }
  std::vector<std::string> seen;
  bool saw_scoring = false;

 private:
  std::vector<std::string> names_;
  std::string extra_;
  std::vector<std::string> declared_;
};

TEST(Sensors, ALearnedAgentIsHandedOnlyTheSensorsItNames) {
  VectorEnvConfig vc;
  vc.task = task::TaskConfig::objectgoal();
  vc.scene_ids = {"apt_5"};
  vc.threads = 1;
  VectorEnv envs(vc);  // the default suite: semantic, goal mask, rgb, ...
  ASSERT_TRUE(envs.observations().has("semantic"));
  SimulatorAccess sim(envs);

  SensorProbe honest({"depth", "goal_mask"}, "", {"goal_mask"});
  EXPECT_EQ(honest.drive(sim).size(), 1u);
  EXPECT_EQ(honest.seen, (std::vector<std::string>{"depth", "goal_mask"}));
  EXPECT_FALSE(honest.saw_scoring) << "rewards, dones and outcomes are the task's, not observations";

  // Ground truth it does not declare a privileged input is refused, not handed.
  SensorProbe undeclared({"depth", "goal_mask"});
  const auto refused = error_of([&] { undeclared.drive(sim); });
  EXPECT_NE(refused.find("reads the ground-truth sensor 'goal_mask' without declaring it"), std::string::npos) << refused;
  SensorProbe depth_only({"depth", "rgb"});
  EXPECT_NO_THROW(depth_only.drive(sim));

  SensorProbe peeking({"depth", "goal_mask"}, "semantic", {"goal_mask"});
  const auto why = error_of([&] { peeking.drive(sim); });
  EXPECT_NE(why.find("no sensor 'semantic'"), std::string::npos) << "the ground truth it did not name is not there: " << why;

  SensorProbe asking({"thermal"});
  const auto missing = error_of([&] { asking.drive(sim); });
  EXPECT_NE(missing.find("agent 'probe' reads sensor 'thermal'"), std::string::npos) << missing;
}

}  // namespace
}  // namespace segnav::sim::env
