// `segnav experiment segdt`: SegDT's Tables 1-3 from the shipped checkpoints (segdt_experiment.h).
#include <filesystem>

#include "models/core/test_ledger.h"
#include "models/experiments/experiment.h"
#include "models/segdt/segdt_experiment.h"
#include "sims/task/episode.h"

namespace segnav::models::experiments {
namespace {

using Request = segdt::SegDTExperimentRequest;

const FieldTable<Request>& segdt_table() {
  static const auto t = FieldTable<Request>()
      .choice("world", &Request::world, {"apartments", "houses"},
              "houses: val-house, the houses' ObjectGoal task and, for every checkpoint left at its default, the "
              "house file")
      .add("house_task_config", &Request::house_task_config, "the houses' ObjectGoal task config").path("server")
      .add("episodes_file", &Request::episodes_file, "episode file (empty: generate `episodes` on the val scenes)")
      .flag("--episodes").path("episodes")
      .add("episodes", &Request::episodes, "ObjectGoal episodes generated on the val scenes when no file is given",
           {1, 100000})
      .flag("--count")
      .add("balanced", &Request::balanced,
           "generated episodes: equal numbers per goal category, as the paper's splits (off: as the scenes' goals fall)")
      .flag("--unbalanced")
      .add("segdt", &Request::segdt, "the SegDT checkpoint of Tables 1 and 2").path("server")
      .add("segdt_offline", &Request::segdt_offline,
           "SegDT at the online phase's start, the offline phase only (a Table 1 row; absent: no online rows)")
      .path("server")
      .add("segdt_online", &Request::segdt_online, "SegDT at the online phase's end (a Table 1 row; absent: no online rows)")
      .path("server")
      .add("segdt_spf", &Request::segdt_spf, "SegDT cloned from the follower (Table 3)").path("server")
      .add("segdt_rnn_table3", &Request::segdt_rnn_table3,
           "SegDT cloned from the RNN with the follower clone's schedule (Table 3)")
      .path("server")
      .add("goalreacher", &Request::goalreacher, "GoalReacher (RNN) checkpoint").path("server")
      .add("segmenter", &Request::segmenter, "single-frame segmenter checkpoint").path("server")
      .add("stop_confidence", &Request::stop_confidence,
           "the RNN and SegDT stop only when stop's probability is at least this (0: the most likely action); the "
           "tables go to segdt_stop_confidence.md/.json and their own section of the results page",
           {0, 1})
      .add("envs", &Request::envs, "environments run side by side", {1, 64})
      .add("threads", &Request::threads, "worker and torch threads", {1, 64})
      .add("device", &Request::device, "cpu | cuda[:N]");
  return t;
}

ExperimentPlan plan_segdt(const nlohmann::json& options, const OptionName& shown) {
  const auto r = segdt::with_world_defaults(read_request(segdt_table(), options, shown));
  ExperimentPlan plan;
  const bool stop_rule = r.stop_confidence > 0.f, houses = segdt::is_house_world(r);
  plan.output_name = std::string(houses ? "segdt_house" : "segdt") + (stop_rule ? "_stop_confidence" : "");
  plan.describe = r.episodes_file.empty()
                      ? std::to_string(r.episodes) + " generated " + (houses ? "val-house" : "val") + " episodes"
                      : r.episodes_file;
  plan.threads = r.threads;
  const bool on_test = !r.episodes_file.empty() && read_option_file("episodes_file", shown, [&] {
    return touches_test_split(sim::task::read_episodes(r.episodes_file).episodes);
  });
  if (on_test)
    for (const auto* file : {&r.segdt, &r.segdt_offline, &r.segdt_online, &r.segdt_spf, &r.segdt_rnn_table3, &r.goalreacher})
      if (std::filesystem::is_regular_file(*file)) plan.test_checkpoints.push_back(*file);
  plan.run = [r](const Progress& progress) {
    auto result = segdt::run_segdt_experiment(r, progress);
    return output_of(std::move(result.json), std::move(result.markdown), std::move(result.tables));
  };
  plan.write_page = [stop_rule, houses](const std::string& page, const std::string& markdown) {
    segdt::write_into_readme(page, markdown, stop_rule, houses);
  };
  return plan;
}

}  // namespace

void register_segdt_experiment(ExperimentRegistry& registry) {
  registry.add({"segdt",
                "SegDT Tables 1-3 from the shipped checkpoints (200 val episodes; --world houses: val-house)",
                "docs/results/segdt.md",
                segdt_table().schema(Request{}),
                plan_segdt});
}

}  // namespace segnav::models::experiments
