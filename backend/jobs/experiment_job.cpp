// The "experiment" job kind: `segnav experiment <name>` as a job. It re-runs a method's paper
// tables in this world (SegDT's Tables 1-3 from the shipped checkpoints), or measures the premises
// in houses and apartments (world), and reports them
// as one "experiment" metric, the tables as data (ours with 95 % intervals beside the paper's
// numbers, the checkpoints behind each row), which the dashboard's experiment page renders.
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "models/core/torch_runtime.h"
#include "models/segdt/segdt_experiment.h"
#include "models/world/world_experiment.h"

namespace segnav::backend::jobs {
namespace {

// A task config of the world experiment: as given when it exists from the server's folder, else
// the shipped one of that name (models/configs, beside the reference checkpoints).
std::string shipped_config(const std::string& path) {
  namespace fs = std::filesystem;
  if (fs::exists(path)) return path;
  const auto shipped = fs::path(SEGNAV_REFERENCE_CHECKPOINTS).parent_path() / "configs" / fs::path(path).filename();
  return fs::exists(shipped) ? shipped.string() : path;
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
  r.objectgoal_config = shipped_config(r.objectgoal_config);
  r.objectnav_config = shipped_config(r.objectnav_config);
  models::configure_torch(r.threads);
  job.log("experiment world on " + std::to_string(r.episodes) + " generated episodes per split");
  const auto result = models::world::run_world_experiment(r, [&](const std::string& line) {
    job.log(line);
    if (job.stop_requested()) throw Error("stopped");
  });
  job.metric("experiment", 0, result.json);
  job.log(result.markdown);
  return 0;
}

int run_experiment(JobContext& job) {
  const auto& c = job.config();
  if (c["name"].get<std::string>() == "world") return run_world(job);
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
  models::configure_torch(r.threads);
  job.log("experiment " + c["name"].get<std::string>() + " on " +
          (r.episodes_file.empty() ? std::to_string(r.episodes) + " generated val episodes" : r.episodes_file));
  const auto result = models::segdt::run_segdt_experiment(r, [&](const std::string& line) {
    job.log(line);
    if (job.stop_requested()) throw Error("stopped");
  });
  job.metric("experiment", 0, result.json);
  job.log(result.markdown);
  return 0;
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
