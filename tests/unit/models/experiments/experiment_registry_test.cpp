// The experiment registry: every experiment's options are a table with help and file kinds, a bad
// option is an error naming it as the caller shows it, and each plan names its outputs and the
// checkpoints it evaluates on test-split scenes (for their test ledgers). No experiment runs here;
// each one's run has its own test.
#include "models/experiments/experiment.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "tests/support/error_of.h"

namespace segnav::models::experiments {
namespace {

using test::error_of;

std::string as_flag(const std::string& key) { return "--" + key; }

ExperimentPlan plan(const std::string& name, const nlohmann::json& options) {
  return builtin_experiments().get(name).plan(options, as_flag);
}

TEST(ExperimentRegistry, EveryExperimentHasItsPageAndDescribedOptions) {
  const auto& registry = builtin_experiments();
  EXPECT_EQ(registry.names(), (std::vector<std::string>{"segdt", "lstde", "embodiment", "world"}));
  for (const auto& e : registry.all()) {
    EXPECT_FALSE(e.summary.empty()) << e.name;
    EXPECT_TRUE(std::filesystem::is_regular_file(std::filesystem::path(SEGNAV_SOURCE_DIR) / e.page)) << e.name << ": " << e.page;
    ASSERT_FALSE(e.options.empty()) << e.name;
    bool threads = false;
    for (const auto& o : e.options) {
      EXPECT_FALSE(o.value("description", "").empty()) << e.name << "." << o["name"];
      const std::string path = o.value("path", "");
      EXPECT_TRUE(path.empty() || path == "server" || path == "episodes" || path == "data") << e.name << "." << o["name"];
      threads = threads || o["name"] == "threads";
    }
    EXPECT_TRUE(threads) << e.name << " takes threads";
  }
  EXPECT_NE(error_of([&] { registry.get("tables"); }).find("unknown experiment 'tables': use segdt, lstde, embodiment, world"),
            std::string::npos);
}

TEST(ExperimentRegistry, ABadOptionNamesItAsTheCallerShowsIt) {
  EXPECT_NE(error_of([] { plan("segdt", {{"episodes", 0}}); }).find("--episodes must be in [1, 100000], got 0"),
            std::string::npos);
  EXPECT_NE(error_of([] { plan("lstde", {{"world", "castles"}}); }).find("--world: 'castles' is none of apartments, houses"),
            std::string::npos);
  EXPECT_NE(error_of([] { plan("lstde", {{"epsilons", {1, "x"}}}); }).find("--epsilons[1] must be a number"),
            std::string::npos);
  EXPECT_NE(error_of([] { plan("world", {{"count", 2}}); }).find("--count: unknown key"), std::string::npos)
      << "options are keys, not flags";
  EXPECT_NE(error_of([] { plan("embodiment", {{"part", "tables"}}); }).find("--part: 'tables' is none of navigation, downstream"),
            std::string::npos);
}

TEST(ExperimentRegistry, EachPlanNamesItsOutputs) {
  EXPECT_EQ(plan("segdt", nlohmann::json::object()).output_name, "segdt");
  EXPECT_EQ(plan("segdt", {{"stop_confidence", 0.5}}).output_name, "segdt_stop_confidence");
  EXPECT_EQ(plan("lstde", nlohmann::json::object()).output_name, "lstde");
  EXPECT_EQ(plan("lstde", {{"world", "houses"}}).output_name, "lstde_houses");
  EXPECT_EQ(plan("embodiment", nlohmann::json::object()).output_name, "embodiment_navigation");
  EXPECT_EQ(plan("embodiment", {{"part", "downstream"}}).output_name, "embodiment_downstream");
  EXPECT_EQ(plan("embodiment", {{"part", "downstream"}, {"freeze_encoder", true}}).output_name,
            "embodiment_downstream_frozen");
  EXPECT_EQ(plan("world", nlohmann::json::object()).output_name, "world");
  EXPECT_EQ(plan("world", {{"threads", 1}}).threads, 1);
  EXPECT_EQ(plan("segdt", {{"episodes", 12}}).describe, "12 generated val episodes");
}

TEST(ExperimentRegistry, APlanOnTestScenesNamesTheCheckpointsItEvaluates) {
  EXPECT_TRUE(plan("embodiment", {{"scenes", "val:16"}}).test_checkpoints.empty());
  EXPECT_EQ(plan("embodiment", {{"scenes", "test:2"}}).test_checkpoints,
            (std::vector<std::string>{"models/checkpoints/sac_pointgoal_drq.pt"}))
      << "the reference policy by default";
  EXPECT_EQ(plan("embodiment", {{"scenes", "test:2"}, {"checkpoint", "mine.pt"}}).test_checkpoints,
            (std::vector<std::string>{"mine.pt"}));
  EXPECT_TRUE(plan("embodiment", {{"part", "downstream"}, {"scenes", "test:2"}}).test_checkpoints.empty())
      << "Table 3 measures on its val datasets";
  EXPECT_TRUE(plan("lstde", {{"setting_iii", {"a.pt"}}}).test_checkpoints.empty()) << "generated episodes are on val";
}

}  // namespace
}  // namespace segnav::models::experiments
