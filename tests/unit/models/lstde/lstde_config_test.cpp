// The L-sTDE config: the settings' masking rates, JSON in and out and its errors, and the settings
// and seeds the shipped setting I and II files were trained with.
#include "models/lstde/lstde_config.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "models/lstde/lstde_agent.h"
#include "models/lstde/lstde_net.h"
#include "sims/core/check.h"
#include "tests/unit/models/lstde/lstde_test_support.h"

namespace segnav::models::lstde {
namespace {

using test::shipped_config;

TEST(Lstde, ConfigSettingsAndErrors) {
  LstdeConfig c;
  EXPECT_EQ(c.training_mask_probability(), 0.5f);
  c.setting = Setting::kI;
  EXPECT_EQ(c.training_mask_probability(), 0.f);
  c.setting = Setting::kII;
  EXPECT_EQ(c.training_mask_probability(), 1.f);
  auto json = c.to_json();
  EXPECT_EQ(json["setting"], "II");
  EXPECT_EQ(LstdeConfig::from_json(json).setting, Setting::kII);
  json["setting"] = "IV";
  EXPECT_THROW(LstdeConfig::from_json(json), Error);
  auto bad = c.to_json();
  bad["mask_probability"] = 1.5;
  EXPECT_THROW(LstdeConfig::from_json(bad), Error);
  auto unknown = c.to_json();
  unknown["model"]["layers"] = 3;
  EXPECT_THROW(LstdeConfig::from_json(unknown), Error);
  EXPECT_EQ(LstdeConfig{}.task.kind, sim::task::TaskKind::kObjectNav);
  EXPECT_FALSE(LstdeConfig{}.task.rgb);
  EXPECT_THROW(navigate_from_name("fact"), Error);
  EXPECT_THROW(intervention_from_name("ones"), Error);
  auto lift = c.to_json();
  lift["teacher_cue_min_lift"] = 1.0;
  EXPECT_THROW(LstdeConfig::from_json(lift), Error);
  EXPECT_THROW(LstdeConfig{}.teacher_cues(), Error) << "no prior counts yet";
}

// Table 1's settings I and II have three training seeds each: the fact models were trained
// unmasked, the counterfactual models pi-bar with S and G always masked, each with its own seed.
TEST(Lstde, TheSettingIAndIIFilesAreThreeSeedsOfTheirSetting) {
  const std::vector<std::pair<std::string, Setting>> files = {
      {"lstde_setting_i", Setting::kI}, {"lstde_setting_ii", Setting::kII}};
  for (const auto& [stem, setting] : files) {
    for (int seed : {0, 1, 2}) {
      const std::string file = stem + (seed == 0 ? "" : "_seed" + std::to_string(seed)) + ".pt";
      const auto c = shipped_config(file);
      EXPECT_EQ(c.setting, setting) << file;
      EXPECT_EQ(c.train.seed, static_cast<std::uint64_t>(seed)) << file;
      EXPECT_EQ(c.training_mask_probability(), setting == Setting::kI ? 0.f : 1.f) << file;
    }
  }
}

}  // namespace
}  // namespace segnav::models::lstde
