// The "experiment" job kind: `segnav experiment <name>` as a job. It re-runs SegDT's Tables 1-3
// from the shipped checkpoints (segdt) or measures the premises in houses and apartments (world),
// and reports them as one "experiment" metric, the tables as data (ours with 95 % intervals
// beside the paper's numbers, the checkpoints behind each row), which the dashboard's experiment
// page renders.
#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "models/core/torch_runtime.h"
#include "models/segdt/segdt_experiment.h"
#include "models/world/world_experiment.h"

namespace segnav::backend::jobs {
namespace {

// Runs an experiment with the job's log as its progress (a stop request ends it), then reports its
// result: the JSON (with its tables) as the one "experiment" metric, the Markdown in the log.
template <typename Experiment>
int report_experiment(JobContext& job, int threads, const std::string& what, const Experiment& run) {
  models::configure_torch(threads);
  job.log("experiment " + job.config()["name"].get<std::string>() + " on " + what);
  const auto result = run([&](const std::string& line) {
    job.log(line);
    if (job.stop_requested()) throw Error("stopped");
  });
  job.metric("experiment", 0, result.json);
  job.log(result.markdown);
  return 0;
}

// `segnav experiment world`: the premises in houses and apartments, from the shipped checkpoints.
int run_world(JobContext& job) {
  const auto& c = job.config();
  models::world::WorldExperimentRequest r;
  r.episodes = c["episodes"].get<int>();
  r.envs = c["envs"].get<int>();
  r.threads = c["threads"].get<int>();
  r.houses.segmenter = server_path(c["house_segmenter"], "house_segmenter");
  r.houses.goalreacher = server_path(c["house_goalreacher"], "house_goalreacher");
  r.apartments.segmenter = server_path(c["segmenter"], "segmenter");
  r.apartments.goalreacher = server_path(c["goalreacher"], "goalreacher");
  r.houses.prior_scenes = c["house_prior_scenes"].get<std::string>();
  r.apartments.prior_scenes = c["prior_scenes"].get<std::string>();
  r.objectgoal_config = server_path(r.objectgoal_config, "objectgoal_config");
  r.objectnav_config = server_path(r.objectnav_config, "objectnav_config");
  return report_experiment(job, r.threads, std::to_string(r.episodes) + " generated episodes per split",
                           [&](const auto& progress) { return models::world::run_world_experiment(r, progress); });
}

// `segnav experiment segdt`: SegDT's Tables 1-3.
int run_segdt(JobContext& job) {
  const auto& c = job.config();
  models::segdt::SegDTExperimentRequest r;
  r.episodes = c["episodes"].get<int>();
  r.balanced = c["balanced"].get<bool>();
  r.envs = c["envs"].get<int>();
  r.threads = c["threads"].get<int>();
  const std::string file = c["episodes_file"].get<std::string>();
  if (!file.empty()) r.episodes_file = data_episodes_file(job, file);
  r.segdt = server_path(c["segdt"], "segdt");
  r.goalreacher = server_path(c["goalreacher"], "goalreacher");
  r.segmenter = server_path(c["segmenter"], "segmenter");
  r.stop_confidence = c["stop_confidence"].get<float>();
  return report_experiment(job, r.threads,
                           r.episodes_file.empty() ? std::to_string(r.episodes) + " generated val episodes" : r.episodes_file,
                           [&](const auto& progress) { return models::segdt::run_segdt_experiment(r, progress); });
}

int run_experiment(JobContext& job) {
  return job.config()["name"].get<std::string>() == "world" ? run_world(job) : run_segdt(job);
}

}  // namespace

void register_experiment_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "experiment";
  kind.description =
      "Re-run a method's paper tables in this world (segnav experiment NAME): SegDT's Tables 1-3 from the shipped "
      "checkpoints, ours with 95 % intervals beside the paper's numbers.";
  kind.fields = {
      {"name", "enum", "segdt", "segdt: SegDT's tables; world: the premises in houses and apartments", {}, {}, {"segdt", "world"}},
      {"episodes", "integer", 200, "segdt: ObjectGoal episodes generated on the val scenes (when no episodes_file); world: episodes per split", 1, 100000, {}},
      {"episodes_file", "string", "", "episode file under DATA/episodes (empty: generate)", {}, {}, {}},
      {"balanced", "boolean", true, "generated episodes: equal numbers per goal category (the paper's splits)", {}, {}, {}},
      {"segdt", "string", "models/checkpoints/segdt.pt", "the SegDT checkpoint of Tables 1 and 2", {}, {}, {}},
      {"goalreacher", "string", "models/checkpoints/goalreacher.pt", "GoalReacher (RNN) checkpoint (world: the apartments')", {}, {}, {}},
      {"segmenter", "string", "models/checkpoints/segmenter.pt", "single-frame segmenter checkpoint (world: the apartments')", {}, {}, {}},
      {"house_segmenter", "string", "models/checkpoints/segmenter_house.pt", "world: the house segmenter", {}, {}, {}},
      {"house_goalreacher", "string", "models/checkpoints/goalreacher_house.pt", "world: the house GoalReacher", {}, {}, {}},
      {"house_prior_scenes", "string", "train-house:50", "world: houses the layout oracles' prior is counted over", {}, {}, {}},
      {"prior_scenes", "string", "train:50", "world: apartments the layout oracles' prior is counted over", {}, {}, {}},
      {"stop_confidence", "number", 0.0,
       "the RNN and SegDT stop only when stop's probability is at least this (0: the most likely action)", 0, 1, {}},
      {"envs", "integer", 8, "environments run side by side", 1, 64, {}},
      {"threads", "integer", 2, "worker and torch threads", 1, 64, {}},
  };
  kind.run = run_experiment;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
