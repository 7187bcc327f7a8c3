// The "eval" job kind: a baseline agent (shortest-path follower or random) on an episode set,
// streaming one environment live and reporting every episode's metrics.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "sims/env/evaluation.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

sim::task::TaskConfig task_config(const nlohmann::json& c) {
  auto task = sim::task::TaskConfig::for_kind(sim::task::task_kind_from_name(c["task"].get<std::string>()));
  task.camera.width = c["width"].get<int>();
  task.camera.height = c["height"].get<int>();
  task.validate();
  return task;
}

// Pose every step and the throttled images of the first busy environment, on DDS.
void publish_live(JobContext& job, sim::env::VectorEnv& envs) {
  auto* t = job.telemetry();
  if (!t) return;
  for (int i = 0; i < envs.size(); ++i) {
    auto& env = envs.env(i);
    if (env.idle()) continue;
    const auto& p = env.pose();
    t->pose(p.position.x(), p.position.y(), p.position.z(), 0, std::sin(p.yaw / 2), 0, std::cos(p.yaw / 2));
    const auto& f = env.frame();
    // Both image streams run at the same throttled rate: build the mask only when RGB went out.
    if (!f.rgb.empty() && !t->image("rgb", f.height, f.width, "rgb8", f.rgb.data(), f.rgb.size())) return;
    std::vector<std::uint8_t> mask(env.goal_mask().size());
    for (std::size_t k = 0; k < mask.size(); ++k) mask[k] = env.goal_mask()[k] ? 255 : 0;
    t->image("goal_mask", f.height, f.width, "mono8", mask.data(), mask.size());
    return;
  }
}

int run_eval(JobContext& job) {
  const auto& c = job.config();
  const auto task = task_config(c);
  sim::task::EpisodeDataset dataset;
  const std::string file = c["episodes_file"].get<std::string>();
  if (!file.empty()) {
    const auto path = std::filesystem::path(job.data_dir()) / "episodes" / file;
    SEGNAV_CHECK(file.find("..") == std::string::npos && file.find('/') == std::string::npos,
                 "episodes_file must be a file name under DATA/episodes, got '" + file + "'");
    dataset = sim::task::read_episodes(path.string());
  } else {
    job.log("generating " + std::to_string(c["episodes"].get<int>()) + " " + sim::task::task_kind_name(task.kind) +
            " episodes over scene set " + c["scenes"].get<std::string>());
    std::vector<std::string> skipped;
    dataset = sim::env::generate_dataset(
        task, {c["scenes"].get<std::string>(), c["episodes"].get<int>(), static_cast<std::uint64_t>(c["seed"].get<int>()),
               c["threads"].get<int>()},
        [&](int done, int total) {
          job.log("generated episodes for " + std::to_string(done) + "/" + std::to_string(total) + " scenes");
          if (job.stop_requested()) throw Error("stopped while generating episodes");
        },
        &skipped);
    for (const auto& s : skipped) job.log("skipped scene " + s);
  }
  job.log(std::to_string(dataset.episodes.size()) + " episodes");

  sim::env::EvaluationConfig ec;
  ec.task = task;
  ec.envs = c["envs"].get<int>();
  ec.threads = c["threads"].get<int>();
  ec.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  auto agent = sim::env::make_baseline_agent(c["agent"].get<std::string>(), ec.seed + 1);

  const double stream_fps = c["stream_fps"].get<double>(), steps_per_s = c["steps_per_s"].get<double>();
  FrameComposer composer;
  const auto start = Clock::now();
  auto next_frame = start;
  long long vector_steps = 0, env_steps = 0;
  std::vector<sim::task::EpisodeOutcome> outcomes;

  sim::env::EvaluationHooks hooks;
  hooks.on_episode = [&](const sim::task::EpisodeOutcome& o) {
    outcomes.push_back(o);
    const auto m = sim::task::compute_metrics(o, task.success_distance);
    job.metric("episode", env_steps, sim::task::to_json(o, m));
    const auto summary = sim::task::summarise(outcomes, task.success_distance);
    auto values = sim::task::to_json(summary)["overall"];
    values["steps_per_s"] = env_steps / std::max(1e-6, std::chrono::duration<double>(Clock::now() - start).count());
    values["episodes_total"] = dataset.episodes.size();
    job.metric("summary", env_steps, values);
    if (auto* t = job.telemetry())
      t->episode({o.episode_id, o.scene_id, o.goal_category, o.success, m.spl, m.soft_spl, m.dts, o.steps, m.path_length,
                  o.collisions});
  };
  hooks.on_step = [&](sim::env::VectorEnv& envs) {
    ++vector_steps;
    for (int i = 0; i < envs.size(); ++i) env_steps += !envs.env(i).idle();
    publish_live(job, envs);
    const auto now = Clock::now();
    if (stream_fps > 0 && now >= next_frame) {
      next_frame = now + std::chrono::microseconds(static_cast<long long>(1e6 / stream_fps));
      for (int i = 0; i < envs.size(); ++i) {
        auto& env = envs.env(i);
        if (env.idle()) continue;
        composer.stream(job, env);
        job.metric("step", env_steps, {{"env", i}, {"distance", env.distance_to_goal()}, {"goal_fraction", env.goal_fraction()}});
        break;
      }
    }
    if (steps_per_s > 0) std::this_thread::sleep_until(start + std::chrono::microseconds(static_cast<long long>(vector_steps * 1e6 / steps_per_s)));
    return !job.stop_requested();
  };
  const auto result = sim::env::evaluate(ec, dataset.episodes, *agent, hooks);
  auto final_summary = result.to_json(task.success_distance);
  final_summary.erase("episodes");
  job.log("evaluated " + std::to_string(result.outcomes.size()) + " episodes: " + final_summary["overall"].dump());
  return 0;
}

}  // namespace

void register_eval_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "eval";
  kind.description = "Evaluate a baseline agent on ObjectGoal / ObjectNav / PointGoal episodes, streaming one environment live.";
  kind.fields = {
      {"agent", "enum", "spf", "agent: shortest-path follower (oracle) or random", {}, {}, {"spf", "random"}},
      {"task", "enum", "objectgoal", "task", {}, {}, {"objectgoal", "objectnav", "pointgoal"}},
      {"scenes", "string", "val", "scene set for generated episodes: train | val | test, optionally :N", {}, {}, {}},
      {"episodes", "integer", 20, "episodes generated over the scene set (when no episodes_file)", 1, 100000, {}},
      {"episodes_file", "string", "", "episode file under DATA/episodes (Habitat json.gz); empty: generate", {}, {}, {}},
      {"width", "integer", 128, "observation width, pixels", 16, 512, {}},
      {"height", "integer", 128, "observation height, pixels", 16, 512, {}},
      {"envs", "integer", 4, "environments (scenes) run side by side", 1, 64, {}},
      {"threads", "integer", 2, "worker threads", 1, 64, {}},
      {"stream_fps", "number", 10.0, "live frames per second (0: no frames)", 0, 60, {}},
      {"steps_per_s", "number", 30.0, "pace of the environment steps for watching (0: as fast as possible)", 0, 100000, {}},
      {"seed", "integer", 0, "seed of episode generation and the agent", 0, 1000000000, {}},
      {"dds", "boolean", true, "publish telemetry on DDS", {}, {}, {}},
      {"dds_domain", "integer", 0, "DDS domain id", 0, 232, {}},
  };
  kind.run = run_eval;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
