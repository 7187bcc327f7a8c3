// Job configs against their kind's schema: defaults filled, every wrong key, type, range, choice
// or value that cannot work refused with the field named; and the built-in kinds' schemas are sound.
#include "backend/jobs/job_kind.h"

#include <gtest/gtest.h>

#include "backend/jobs/builtin_kinds.h"

namespace segnav::backend::jobs {
namespace {

JobKind test_kind() {
  JobKind k;
  k.name = "test";
  k.fields = {
      {"count", "integer", 3, "how many", 1, 10, {}},
      {"rate", "number", 0.5, "how fast", 0, 1, {}},
      {"on", "boolean", true, "on or off", {}, {}, {}},
      {"name", "string", "x", "a name", {}, {}, {},
       [](const nlohmann::json& v) { SEGNAV_CHECK(v.get<std::string>() != "bad", "'bad' is not a name"); }},
      {"mode", "enum", "a", "a mode", {}, {}, {"a", "b"}},
  };
  return k;
}

std::string field_of(const nlohmann::json& config) {
  try {
    validate_config(test_kind(), config);
  } catch (const ConfigError& e) {
    return e.field;
  }
  return "";
}

TEST(JobKindSchema, DefaultsAreFilledAndGivenValuesKept) {
  const auto out = validate_config(test_kind(), {{"count", 5}, {"mode", "b"}});
  EXPECT_EQ(out, nlohmann::json::parse(R"({"count": 5, "rate": 0.5, "on": true, "name": "x", "mode": "b"})"));
}

TEST(JobKindSchema, EveryBadValueNamesItsField) {
  EXPECT_EQ(field_of({{"cuont", 1}}), "config.cuont");
  EXPECT_EQ(field_of({{"count", 1.5}}), "config.count");
  EXPECT_EQ(field_of({{"count", 11}}), "config.count");
  EXPECT_EQ(field_of({{"count", 0}}), "config.count");
  EXPECT_EQ(field_of({{"rate", "fast"}}), "config.rate");
  EXPECT_EQ(field_of({{"rate", 1.01}}), "config.rate");
  EXPECT_EQ(field_of({{"on", 1}}), "config.on");
  EXPECT_EQ(field_of({{"name", 3}}), "config.name");
  EXPECT_EQ(field_of({{"name", "bad"}}), "config.name") << "the field's own check";
  EXPECT_EQ(field_of({{"mode", "c"}}), "config.mode");
  EXPECT_EQ(field_of(nlohmann::json::array()), "config");
  EXPECT_EQ(field_of({{"count", 10}, {"rate", 0}, {"name", "good"}}), "") << "the bounds are inside";
  try {
    validate_config(test_kind(), {{"name", "bad"}});
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("config.name: 'bad' is not a name"), std::string::npos) << e.what();
  }
}

TEST(JobKindSchema, EveryBuiltInKindValidatesItsOwnDefaults) {
  const auto& registry = builtin_job_kinds();
  for (const char* name : {"eval", "train-goalreacher", "train-segmenter", "eval-segmenter", "train-segdt"})
    EXPECT_NE(registry.find(name), nullptr) << name;
  for (const auto& k : registry.all()) {
    const auto* kind = &k;
    const std::string& name = k.name;
    const auto defaults = validate_config(*kind, nlohmann::json::object());
    for (const auto& f : kind->fields) {
      EXPECT_TRUE(defaults.contains(f.name)) << name << "." << f.name;
      if (f.type == "enum") {
        EXPECT_FALSE(f.choices.empty()) << name << "." << f.name;
      }
    }
    EXPECT_EQ(validate_config(*kind, defaults), defaults) << name << ": its defaults are a valid config";
    EXPECT_TRUE(defaults.contains("dds_linger_s")) << "the common DDS fields are on every kind";
  }
}

}  // namespace
}  // namespace segnav::backend::jobs
