// Field tables: one declaration per config gives parsing with errors that name the field, JSON out,
// range checks on values set in code, and the form schema.
#include "sims/core/fields.h"

#include <gtest/gtest.h>

#include "sims/task/task_config.h"
#include "tests/support/error_of.h"

namespace segnav {
namespace {

using test::error_of;

struct Inner {
  int layers = 2;
  float width = 0.5f;
};
struct Outer {
  int steps = 10;
  double lr = 1e-3;
  bool flip = true;
  std::string name = "base";
  std::uint64_t seed = 7;
  Inner inner;
};

const FieldTable<Outer>& outer_fields() {
  static const FieldTable<Outer> table = [] {
    FieldTable<Inner> inner;
    inner.add("layers", &Inner::layers, "layers", {1, 8}).add("width", &Inner::width, "width", {0, 1});
    FieldTable<Outer> t;
    t.add("steps", &Outer::steps, "optimiser steps", {1, 1000})
        .add("lr", &Outer::lr, "learning rate", {0, 1})
        .add("flip", &Outer::flip, "random flips")
        .add("name", &Outer::name, "a name")
        .add("seed", &Outer::seed, "seed")
        .section("inner", &Outer::inner, inner);
    return t;
  }();
  return table;
}

TEST(FieldTable, ReadsWritesAndRoundTrips) {
  Outer o;
  outer_fields().read(nlohmann::json::parse(R"({"steps": 20, "name": "x", "inner": {"layers": 3}})"), o, "config");
  EXPECT_EQ(o.steps, 20);
  EXPECT_EQ(o.name, "x");
  EXPECT_EQ(o.inner.layers, 3);
  EXPECT_FLOAT_EQ(o.inner.width, 0.5f) << "keys not given keep their defaults";
  Outer back;
  outer_fields().read(outer_fields().write(o), back, "config");
  EXPECT_EQ(outer_fields().write(back), outer_fields().write(o));
  EXPECT_EQ(outer_fields().names(), (std::vector<std::string>{"steps", "lr", "flip", "name", "seed", "inner"}));
}

TEST(FieldTable, ErrorsNameTheField) {
  auto read = [](const char* text) {
    return error_of([&] {
      Outer o;
      outer_fields().read(nlohmann::json::parse(text), o, "config");
    });
  };
  EXPECT_NE(read(R"({"stpes": 1})").find("config.stpes: unknown key (known here: steps, lr, flip, name, seed, inner)"),
            std::string::npos)
      << read(R"({"stpes": 1})");
  EXPECT_NE(read(R"({"inner": {"depth": 1}})").find("config.inner.depth: unknown key"), std::string::npos);
  EXPECT_NE(read(R"({"steps": 1.5})").find("config.steps must be an integer, got 1.5"), std::string::npos);
  EXPECT_NE(read(R"({"flip": 1})").find("config.flip must be true or false"), std::string::npos);
  EXPECT_NE(read(R"({"name": 3})").find("config.name must be a string"), std::string::npos);
  EXPECT_NE(read(R"({"seed": -1})").find("config.seed must not be negative"), std::string::npos);
  EXPECT_NE(read(R"({"steps": 0})").find("config.steps must be in [1, 1000], got 0"), std::string::npos)
      << read(R"({"steps": 0})");
  EXPECT_NE(read(R"({"inner": {"layers": 9}})").find("config.inner.layers must be in"), std::string::npos);
  EXPECT_NE(read(R"({"inner": 3})").find("config.inner: expected an object"), std::string::npos);
  EXPECT_EQ(read(R"({"steps": 1000, "inner": {"width": 1}})"), "") << "the bounds are inside";

  Outer set_in_code;
  set_in_code.inner.width = 2.f;
  EXPECT_NE(error_of([&] { outer_fields().check(set_in_code, "config"); }).find("config.inner.width must be in [0, 1]"),
            std::string::npos);
}

TEST(FieldTable, TheSchemaHasDefaultsRangesAndHelp) {
  const auto schema = outer_fields().schema(Outer{});
  ASSERT_EQ(schema.size(), 6u);
  EXPECT_EQ(schema[0], nlohmann::json::parse(R"({"name": "steps", "type": "integer", "default": 10,
                                                  "description": "optimiser steps", "min": 1.0, "max": 1000.0})"));
  EXPECT_EQ(schema[2]["type"], "boolean");
  EXPECT_FALSE(schema[2].contains("min"));
  EXPECT_EQ(schema[3]["type"], "string");
  EXPECT_EQ(schema[5]["type"], "object");
  EXPECT_EQ(schema[5]["fields"][0]["name"], "layers");

  // The task config's table: the same fields from_json reads, with the ObjectGoal defaults.
  const auto task = sim::task::TaskConfig::schema();
  auto find = [&](const std::string& name) {
    for (const auto& f : task)
      if (f["name"] == name) return f;
    return nlohmann::json();
  };
  EXPECT_EQ(find("max_steps")["default"], 64);
  EXPECT_EQ(find("max_steps")["min"], 1.0);
  EXPECT_EQ(find("width")["type"], "integer");
  EXPECT_EQ(sim::task::TaskConfig::from_json(nlohmann::json::object()).to_json().size(), task.size() + 1)
      << "every field of to_json (and the task kind) is in the schema";
}

struct Sweep {
  std::vector<double> epsilons{0.5, 1};
  std::vector<std::string> splits{"val"};
  std::string episodes_file;
  bool balanced = true;
};

const FieldTable<Sweep>& sweep_fields() {
  static const auto t = FieldTable<Sweep>()
      .add("epsilons", &Sweep::epsilons, "thresholds", {0, 10})
      .add("splits", &Sweep::splits, "splits")
      .add("episodes_file", &Sweep::episodes_file, "episode file").flag("--episodes").path("episodes")
      .add("balanced", &Sweep::balanced, "balanced").flag("--unbalanced");
  return t;
}

TEST(FieldTable, AListReadsEveryItemAndAnErrorNamesTheItem) {
  Sweep s;
  sweep_fields().read(nlohmann::json::parse(R"({"epsilons": [2, 4.5, 8], "splits": ["select", "val"]})"), s, "");
  EXPECT_EQ(s.epsilons, (std::vector<double>{2, 4.5, 8}));
  EXPECT_EQ(s.splits, (std::vector<std::string>{"select", "val"}));
  EXPECT_EQ(sweep_fields().write(s)["epsilons"], nlohmann::json::parse("[2.0, 4.5, 8.0]"));
  EXPECT_NE(error_of([&] { sweep_fields().read({{"epsilons", {1, 11}}}, s, "x"); }).find("x.epsilons[1] must be in [0, 10], got 11"),
            std::string::npos);
  EXPECT_NE(error_of([&] { sweep_fields().read({{"splits", {"val", 3}}}, s, ""); }).find("splits[1] must be a string, got 3"),
            std::string::npos);
  EXPECT_NE(error_of([&] { sweep_fields().read({{"splits", "val"}}, s, ""); }).find("splits must be a list"),
            std::string::npos);
  Sweep out_of_range;
  out_of_range.epsilons = {-1};
  EXPECT_NE(error_of([&] { sweep_fields().check(out_of_range, ""); }).find("epsilons must be in [0, 10], got -1"),
            std::string::npos) << "values set in code are checked too";
}

TEST(FieldTable, TheSchemaCarriesListItemTypesFlagsAndFileKinds) {
  const auto schema = sweep_fields().schema(Sweep{});
  EXPECT_EQ(schema[0]["type"], "list");
  EXPECT_EQ(schema[0]["items"], "number");
  EXPECT_EQ(schema[0]["default"], nlohmann::json::parse("[0.5, 1.0]"));
  EXPECT_EQ(schema[1]["items"], "string");
  EXPECT_FALSE(schema[1].contains("flag"));
  EXPECT_EQ(schema[2]["flag"], "--episodes");
  EXPECT_EQ(schema[2]["path"], "episodes");
  EXPECT_EQ(schema[3]["flag"], "--unbalanced");
  EXPECT_FALSE(schema[3].contains("path"));
}

}  // namespace
}  // namespace segnav
