// Job configs against their kind's schema: defaults filled, every wrong key, type, range, choice
// or value that cannot work refused with the field named; and the built-in kinds' schemas are sound.
#include "backend/jobs/job_kind.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>

#include "sims/core/fields.h"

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

TEST(JobKindSchema, FieldsFromATableKeepTypesRangesChoicesListsAndFileKinds) {
  struct Options {
    int count = 3;
    std::string mode = "a", checkpoint;
    std::vector<double> rates{0.5};
  };
  const auto table = FieldTable<Options>()
                         .add("count", &Options::count, "how many", {1, 10})
                         .choice("mode", &Options::mode, {"a", "b"}, "a mode")
                         .add("checkpoint", &Options::checkpoint, "a file").path("server")
                         .add("rates", &Options::rates, "rates", {0, 1});
  JobKind kind;
  kind.name = "from-table";
  kind.fields = fields_from_schema(table.schema(Options{}));
  ASSERT_EQ(kind.fields.size(), 4u);
  EXPECT_EQ(kind.fields[0].min, 1.0);
  EXPECT_EQ(kind.fields[1].type, "enum");
  EXPECT_EQ(kind.fields[1].choices, (std::vector<std::string>{"a", "b"}));
  EXPECT_EQ(kind.fields[2].path, "server");
  EXPECT_EQ(kind.fields[3].items, "number");
  EXPECT_EQ(validate_config(kind, {{"rates", {0.25, 1}}})["rates"], nlohmann::json::parse("[0.25, 1]"));
  const auto field_of = [&](const nlohmann::json& config) {
    try {
      validate_config(kind, config);
    } catch (const ConfigError& e) {
      return e.field;
    }
    return std::string();
  };
  EXPECT_EQ(field_of({{"rates", 0.5}}), "config.rates") << "a list, not a number";
  EXPECT_EQ(field_of({{"rates", {0.5, 2}}}), "config.rates[1]") << "every item in range";
  EXPECT_EQ(field_of({{"rates", {"x"}}}), "config.rates[0]");
  EXPECT_EQ(field_of({{"mode", "c"}}), "config.mode");
  EXPECT_EQ(field_named(kind.fields, "rates").to_json()["items"], "number");
}

// The experiment kind: one field per option of every registered experiment, shown with the
// experiments that take it; bad options are refused at submit, naming the field.
TEST(JobKindSchema, TheExperimentKindOffersEveryExperimentsOptions) {
  const auto* kind = builtin_job_kinds().find("experiment");
  ASSERT_NE(kind, nullptr);
  auto& fields = const_cast<JobKind*>(kind)->fields;
  EXPECT_EQ(field_named(fields, "name").choices, (std::vector<std::string>{"segdt", "lstde", "embodiment", "world"}));
  const auto& setting_iii = field_named(fields, "setting_iii");
  EXPECT_EQ(setting_iii.type, "list");
  EXPECT_EQ(setting_iii.items, "string");
  EXPECT_EQ(setting_iii.path, "server");
  EXPECT_EQ(setting_iii.shown_when, (std::pair<std::string, std::vector<std::string>>{"name", {"lstde"}}));
  EXPECT_EQ(field_named(fields, "episodes").shown_when.second, (std::vector<std::string>{"segdt", "lstde", "world"}));
  EXPECT_EQ(field_named(fields, "episodes_file").path, "episodes");
  EXPECT_EQ(field_named(fields, "part").choices, (std::vector<std::string>{"navigation", "downstream"}));
  EXPECT_TRUE(field_named(fields, "threads").shown_when.first.empty()) << "every experiment takes threads";
  EXPECT_EQ(field_named(fields, "again").type, "string");

  const auto tmp = std::filesystem::temp_directory_path() / ("segnav_experiment_kind_" + std::to_string(::getpid()));
  std::filesystem::create_directories(tmp);
  const auto refused = [&](const nlohmann::json& config) {
    try {
      validate_config(*kind, config, tmp.string());
    } catch (const ConfigError& e) {
      return e.field;
    }
    return std::string();
  };
  EXPECT_EQ(refused({{"name", "lstde"}, {"world", "castles"}}), "config.world");
  EXPECT_EQ(refused({{"name", "lstde"}, {"epsilons", {1, -2}}}), "config.epsilons[1]");
  EXPECT_EQ(refused({{"name", "segdt"}, {"episodes_file", "../e.json.gz"}}), "config.episodes_file");
  EXPECT_EQ(refused({{"name", "segdt"}, {"episodes_file", "none.json.gz"}}), "config.episodes_file")
      << "a missing episode file is refused before a job exists";
  EXPECT_EQ(refused({{"name", "embodiment"}, {"part", "downstream"}, {"schedule", "no/such/schedule.json"}}),
            "config.schedule");
  EXPECT_EQ(refused({{"name", "world"}, {"episodes", 2}}), "");
  std::filesystem::remove_all(tmp);
}

}  // namespace
}  // namespace segnav::backend::jobs
