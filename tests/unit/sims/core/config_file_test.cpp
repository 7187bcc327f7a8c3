// Config files that extend a base: keys laid over the base's, objects merged, chains followed,
// and every way it can go wrong named; the shipped stage configs read as the same configs.
#include "sims/core/config_file.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <tuple>

#include "models/lstde/lstde_config.h"
#include "models/policy/goalreacher_config.h"
#include "models/segdt/segdt_config.h"

namespace segnav {
namespace {

namespace fs = std::filesystem;

class ConfigExtends : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("segnav_config_" + std::to_string(::getpid()));
    fs::create_directories(dir_ / "sub");
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    const auto path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  std::string error_of(const std::string& path) {
    try {
      read_config_json(path);
    } catch (const Error& e) {
      return e.what();
    }
    return "";
  }
  fs::path dir_;
};

TEST_F(ConfigExtends, KeysAreLaidOverTheBaseAndObjectsMergeKeyByKey) {
  write("base.json", R"({"lr": 0.1, "steps": 10, "model": {"width": 32, "layers": 2}, "tags": [1, 2]})");
  write("sub/middle.json", R"({"extends": "../base.json", "steps": 20, "model": {"layers": 3}})");
  const auto leaf = write("sub/leaf.json", R"({"extends": "middle.json", "tags": [3]})");
  const auto j = read_config_json(leaf);
  EXPECT_EQ(j, nlohmann::json::parse(R"({"lr": 0.1, "steps": 20, "model": {"width": 32, "layers": 3}, "tags": [3]})"));
  EXPECT_FALSE(j.contains("extends"));
}

TEST_F(ConfigExtends, ACycleAMissingBaseABadNameAndANullAreNamed) {
  write("a.json", R"({"extends": "b.json"})");
  const auto b = write("b.json", R"({"extends": "a.json", "x": 1})");
  EXPECT_NE(error_of(b).find("makes a cycle"), std::string::npos) << error_of(b);
  const auto orphan = write("orphan.json", R"({"extends": "nowhere.json"})");
  const auto missing = error_of(orphan);
  EXPECT_NE(missing.find("nowhere.json: cannot read this config (extended by " + orphan + ")"), std::string::npos) << missing;
  const auto numeric = write("numeric.json", R"({"extends": 3})");
  EXPECT_NE(error_of(numeric).find("numeric.json.extends: a file name"), std::string::npos) << error_of(numeric);
  write("base.json", R"({"model": {"width": 32}})");
  const auto nulled = write("nulled.json", R"({"extends": "base.json", "model": {"width": null}})");
  EXPECT_NE(error_of(nulled).find("model.width is null"), std::string::npos) << error_of(nulled);
}

TEST(ShippedConfigs, StageConfigsThatExtendTheBaseReadAsTheirFullForm) {
  // goalreacher_ppo.json extends goalreacher.json with stage 3's schedule (models/checkpoints/
  // goalreacher.md): 1,262,592 DAgger steps at bc_lr 3e-4, then 700k PPO steps at lr 1e-4.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto base = models::policy::GoalReacherConfig::load(dir + "goalreacher.json").to_json();
  const auto ppo = models::policy::GoalReacherConfig::load(dir + "goalreacher_ppo.json").to_json();
  EXPECT_EQ(ppo["model"], base["model"]);
  EXPECT_EQ(ppo["task"], base["task"]);
  EXPECT_EQ(ppo["train"]["dagger_steps"], 1262592);
  EXPECT_EQ(ppo["train"]["ppo_steps"], 700000);
  EXPECT_FLOAT_EQ(ppo["train"]["bc_lr"].get<float>(), 3e-4f);
  EXPECT_FLOAT_EQ(ppo["train"]["ppo"]["lr"].get<float>(), 1e-4f);
  EXPECT_EQ(ppo["train"]["ppo"]["clip"], base["train"]["ppo"]["clip"]) << "the rest of the PPO block is the base's";
  EXPECT_EQ(ppo["train"]["envs"], base["train"]["envs"]);
}

// A seed's config (models/configs/FILE) differs from seed 0's only in its seed.
void only_the_seed(const std::string& file, int seed, const nlohmann::json& of_seed0) {
  auto c = models::lstde::LstdeConfig::load(std::string(SEGNAV_SOURCE_DIR) + "/models/configs/" + file).to_json();
  EXPECT_EQ(c["train"]["seed"], seed) << file;
  c["train"]["seed"] = 0;
  EXPECT_EQ(c, of_seed0) << file << " differs only in its seed";
}

TEST(ShippedConfigs, LstdeSeedConfigsAreTheReferenceScheduleWithAnotherSeed) {
  // lstde_ppo_seedN.json -> lstde_ppo.json -> lstde.json (models/checkpoints/lstde.md): the same
  // network and DAgger schedule, then 1.2M PPO steps at lr 1e-4; only the seed differs.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto base = models::lstde::LstdeConfig::load(dir + "lstde.json").to_json();
  const auto ppo = models::lstde::LstdeConfig::load(dir + "lstde_ppo.json").to_json();
  EXPECT_EQ(ppo["model"], base["model"]);
  EXPECT_EQ(ppo["train"]["dagger_steps"], base["train"]["dagger_steps"]);
  EXPECT_EQ(ppo["train"]["ppo_steps"], 1200000);
  EXPECT_FLOAT_EQ(ppo["train"]["ppo"]["lr"].get<float>(), 1e-4f);
  EXPECT_EQ(ppo["train"]["seed"], 0);
  for (int seed : {1, 2}) {
    only_the_seed("lstde_ppo_seed" + std::to_string(seed) + ".json", seed, ppo);
    // lstde_dagger_seedN.json: the DAgger phase alone (setting II's pi-bar for seeds 1, 2;
    // models/checkpoints/lstde_setting_ii_seedN.md).
    only_the_seed("lstde_dagger_seed" + std::to_string(seed) + ".json", seed, base);
  }
}

TEST(ShippedConfigs, TheLstdeHouseConfigsTrainInHousesWithTheExperiencePath) {
  // lstde_house.json -> lstde.json: train-house, the frontier explorer as teacher, the experience
  // path and w over objects; one budget for every setting and seed (_seed1.json, _seed2.json).
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto house = models::lstde::LstdeConfig::load(dir + "lstde_house.json");
  EXPECT_TRUE(house.model.experience_path);
  EXPECT_TRUE(house.model.layout_objects_only);
  EXPECT_EQ(house.train.scenes, "train-house");
  EXPECT_EQ(house.prior_scenes, "train-house:50");
  EXPECT_EQ(house.train.teacher, "frontier_explorer");
  EXPECT_TRUE(house.task.view_points_see_goal);
  EXPECT_EQ(house.train.dagger_steps + house.train.ppo_steps, 800000);
  only_the_seed("lstde_house_seed1.json", 1, house.to_json());
  only_the_seed("lstde_house_seed2.json", 2, house.to_json());
}

TEST(ShippedConfigs, TheLstdeLayoutInputConfigsAreTheLayoutTaughtScheduleWithWAsAnInput) {
  // lstde_layout_input.json -> lstde_layout_teacher.json -> lstde_ppo.json: the layout-guided
  // teacher's schedule; only the network's layout input is new (the retired variants' history in
  // docs/results/lstde.md). lstde_layout_input_seed1.json, _seed2.json: the same with seeds 1, 2.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto teacher = models::lstde::LstdeConfig::load(dir + "lstde_layout_teacher.json").to_json();
  auto input = models::lstde::LstdeConfig::load(dir + "lstde_layout_input.json").to_json();
  EXPECT_EQ(teacher["model"]["layout_input"], false);
  EXPECT_EQ(input["model"]["layout_input"], true);
  EXPECT_EQ(input["train"]["teacher"], "layout_explorer");
  only_the_seed("lstde_layout_input_seed1.json", 1, input);
  only_the_seed("lstde_layout_input_seed2.json", 2, input);

  // lstde_layout_input_long.json: the same run with 2.4M more PPO steps (the shipped long files
  // continued the two runs above with --resume).
  auto long_run = models::lstde::LstdeConfig::load(dir + "lstde_layout_input_long.json").to_json();
  EXPECT_EQ(long_run["train"]["ppo_steps"], 3600000);
  EXPECT_EQ(input["train"]["ppo_steps"], 1200000);
  only_the_seed("lstde_layout_input_long_seed1.json", 1, long_run);
  only_the_seed("lstde_layout_input_long_seed2.json", 2, long_run);
  // lstde_layout_free.json: the long run continued for 1.2M more PPO steps with a quarter of the
  // episodes run without the layout; lstde_layout_free_dagger.json: the same 1.2M steps, the first
  // half DAgger at PPO's rate, and _seed1.json its seed 1.
  auto layout_free = models::lstde::LstdeConfig::load(dir + "lstde_layout_free.json").to_json();
  auto dagger = models::lstde::LstdeConfig::load(dir + "lstde_layout_free_dagger.json").to_json();
  EXPECT_EQ(dagger["train"]["dagger_steps"], 5400000);
  EXPECT_EQ(dagger["train"]["ppo_steps"], 600000);
  EXPECT_FLOAT_EQ(dagger["train"]["bc_lr"].get<float>(), dagger["train"]["ppo"]["lr"].get<float>());
  only_the_seed("lstde_layout_free_dagger_seed1.json", 1, dagger);
  dagger["train"]["dagger_steps"] = layout_free["train"]["dagger_steps"];
  dagger["train"]["ppo_steps"] = layout_free["train"]["ppo_steps"];
  dagger["train"]["bc_lr"] = layout_free["train"]["bc_lr"];
  EXPECT_EQ(dagger, layout_free) << "the DAgger config differs only in its phases and cloning rate";
  EXPECT_EQ(layout_free["layout_mask_probability"], 0.25);
  EXPECT_EQ(layout_free["train"]["ppo_steps"], 4800000);
  EXPECT_EQ(long_run["layout_mask_probability"], 0.0);
  layout_free["layout_mask_probability"] = 0.0;
  layout_free["train"]["ppo_steps"] = long_run["train"]["ppo_steps"];
  EXPECT_EQ(layout_free, long_run) << "the layout-free config differs only in its layout masking and PPO steps";
  long_run["train"]["ppo_steps"] = input["train"]["ppo_steps"];
  EXPECT_EQ(long_run, input) << "the long config differs only in its PPO steps";

  input["model"]["layout_input"] = false;
  EXPECT_EQ(input, teacher);
}

TEST(ShippedConfigs, TheSegdtSampledConfigsContinueTheOfflineScheduleOnSampledTrajectories) {
  // segdt_sampled.json, _2 and _3 (models/checkpoints/segdt.md): the offline phase resumed from
  // segdt_offline.pt at step 1,800 on trajectories the GoalReacher sampled, to step 4,200, then on
  // a second such set to step 6,600 and on a third to step 10,200.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto offline = models::segdt::SegDTConfig::load(dir + "segdt.json").to_json();
  for (const auto& [file, dataset, steps] : {std::tuple{"segdt_sampled.json", "goalreacher_sampled", 4200},
                                             std::tuple{"segdt_sampled_2.json", "goalreacher_sampled_2", 6600},
                                             std::tuple{"segdt_sampled_3.json", "goalreacher_sampled_3", 10200}}) {
    auto sampled = models::segdt::SegDTConfig::load(dir + file).to_json();
    EXPECT_EQ(sampled["train"]["dataset"], std::string("data/trajectories/") + dataset) << file;
    EXPECT_EQ(sampled["train"]["steps"], steps) << file;
    for (const char* key : {"dataset", "steps"}) sampled["train"][key] = offline["train"][key];
    EXPECT_EQ(sampled, offline) << file << ": the rest is the offline phase's";
  }
}

TEST(ShippedConfigs, TheSegdtDaggerConfigIsTheOnlinePhaseWithSegdtDrivingAndNoSurrogate) {
  // segdt_online_dagger.json (models/checkpoints/segdt.md): the online phase continued from its
  // end (segdt_online.pt) with SegDT driving every environment, learning by distillation alone.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto online = models::segdt::SegDTConfig::load(dir + "segdt_online.json").to_json();
  auto dagger = models::segdt::SegDTConfig::load(dir + "segdt_online_dagger.json").to_json();
  EXPECT_EQ(dagger["online"]["init"], "models/checkpoints/segdt_online.pt");
  EXPECT_FLOAT_EQ(dagger["online"]["segdt_acts"].get<float>(), 1.f);
  EXPECT_FLOAT_EQ(dagger["online"]["ppo_weight"].get<float>(), 0.f);
  EXPECT_EQ(dagger["online"]["updates"], 80);
  for (const char* key : {"init", "segdt_acts", "ppo_weight", "updates"}) dagger["online"][key] = online["online"][key];
  EXPECT_EQ(dagger, online) << "the rest is the online phase's";
}

TEST(ShippedConfigs, TheSegdtOnlineSampledConfigIsTheOnlinePhaseFromTheShippedSegdt) {
  // segdt_online_sampled.json (models/checkpoints/segdt.md): the online phase as run before, but
  // starting from the longer offline phase (segdt.pt) instead of the 1,800-step clone.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto online = models::segdt::SegDTConfig::load(dir + "segdt_online.json").to_json();
  auto sampled = models::segdt::SegDTConfig::load(dir + "segdt_online_sampled.json").to_json();
  EXPECT_EQ(sampled["online"]["init"], "models/checkpoints/segdt.pt");
  sampled["online"]["init"] = online["online"]["init"];
  EXPECT_EQ(sampled, online) << "the rest is the online phase's";
}

TEST(ShippedConfigs, TheHouseOnlineConfigIsThePapersOnlinePhase) {
  // segdt_house_online.json (models/checkpoints/segdt_house.md): SegDT §4.2.2 in houses. The
  // house RNN acts on every step (SegDT never drives), PPO with GAE (gamma 0.99, tau 0.95), 5
  // epochs, a rate of 1e-5 for both models (the RNN Adam, SegDT AdamW); loss and model are the
  // house offline phase's.
  const std::string dir = std::string(SEGNAV_SOURCE_DIR) + "/models/configs/";
  const auto offline = models::segdt::SegDTConfig::load(dir + "segdt_house.json").to_json();
  const auto online = models::segdt::SegDTConfig::load(dir + "segdt_house_online.json").to_json();
  const auto& o = online["online"];
  EXPECT_EQ(o["init"], "models/checkpoints/segdt_house_offline.pt");
  EXPECT_EQ(o["teacher"], "models/checkpoints/goalreacher_house.pt");
  EXPECT_EQ(o["scenes"], "train-house");
  EXPECT_FLOAT_EQ(o["segdt_acts"].get<float>(), 0.f);
  EXPECT_EQ(o["epochs"], 5);
  EXPECT_FLOAT_EQ(o["lr"].get<float>(), 1e-5f);
  EXPECT_FLOAT_EQ(o["rnn_lr"].get<float>(), 1e-5f);
  EXPECT_FLOAT_EQ(o["gamma"].get<float>(), 0.99f);
  EXPECT_FLOAT_EQ(o["tau"].get<float>(), 0.95f);
  for (const char* section : {"model", "loss", "train"}) EXPECT_EQ(online[section], offline[section]) << section;
  // The DAgger variant: the same phase with SegDT driving every environment, by distillation
  // alone, for 10 updates.
  auto dagger = models::segdt::SegDTConfig::load(dir + "segdt_house_online_dagger.json").to_json();
  EXPECT_FLOAT_EQ(dagger["online"]["segdt_acts"].get<float>(), 1.f);
  EXPECT_FLOAT_EQ(dagger["online"]["ppo_weight"].get<float>(), 0.f);
  EXPECT_EQ(dagger["online"]["updates"], 10);
  for (const char* key : {"segdt_acts", "ppo_weight", "updates"}) dagger["online"][key] = o[key];
  EXPECT_EQ(dagger, online) << "the rest is the house online phase's";
}

}  // namespace
}  // namespace segnav
