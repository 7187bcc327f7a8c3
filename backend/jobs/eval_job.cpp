// The "eval" job kind: an agent (shortest-path follower, random, or a GoalReacher checkpoint on
// ground-truth or predicted goal masks) on an episode set, streaming one environment live and
// reporting every episode's metrics. With a segmenter checkpoint the stream carries its goal mask
// (baseline_mask) next to the ground truth, with the per-frame IoU.
#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/frame_composer.h"
#include "backend/jobs/job_context.h"
#include "backend/jobs/job_episodes.h"
#include "models/core/torch_runtime.h"
#include "models/rl/trainer.h"
#include "models/seg/predicted_mask_agent.h"
#include "sims/env/evaluation.h"

namespace segnav::backend::jobs {
namespace {

using Clock = std::chrono::steady_clock;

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
  const auto task = job_task_config(c);
  const auto dataset = job_episodes(job, task);

  sim::env::EvaluationConfig ec;
  ec.task = task;
  ec.envs = c["envs"].get<int>();
  ec.threads = c["threads"].get<int>();
  ec.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
  const std::string agent_name = c["agent"].get<std::string>();
  std::shared_ptr<models::seg::Segmenter> segmenter;
  const std::string segmenter_file = server_path(c["segmenter"], "segmenter");
  const bool predicted_masks = c["goal_masks"].get<std::string>() == "predicted";
  SEGNAV_CHECK(!predicted_masks || !segmenter_file.empty(), "goal_masks 'predicted' needs a segmenter checkpoint");
  if (agent_name == "goalreacher" || !segmenter_file.empty()) models::configure_torch(ec.threads);
  if (!segmenter_file.empty()) {
    segmenter = models::seg::Segmenter::load(segmenter_file);
    job.log("segmenter " + segmenter_file + " (" + std::to_string(segmenter->config().model.resolution) + " px)");
  }
  std::unique_ptr<sim::env::Agent> agent;
  if (agent_name == "goalreacher") {
    const std::string checkpoint = server_path(c["checkpoint"], "checkpoint");
    agent = models::rl::load_goalreacher_agent(checkpoint, "cpu");
    job.log("GoalReacher " + checkpoint + " on " + (predicted_masks ? "predicted" : "ground-truth") + " goal masks");
  } else {
    agent = sim::env::make_baseline_agent(agent_name, ec.seed + 1);
  }
  models::seg::PredictedMaskAgent* predicted_agent = nullptr;
  if (predicted_masks) {
    auto wrapped = std::make_unique<models::seg::PredictedMaskAgent>(std::move(agent), segmenter);
    predicted_agent = wrapped.get();
    agent = std::move(wrapped);
  }
  double streamed_iou = 0;
  long long streamed_iou_frames = 0;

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
    if (predicted_agent) values["goal_mask_iou"] = predicted_agent->mean_goal_iou();
    else if (streamed_iou_frames > 0) values["goal_mask_iou"] = streamed_iou / static_cast<double>(streamed_iou_frames);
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
        nlohmann::json step = {{"env", i}, {"distance", env.distance_to_goal()}, {"goal_fraction", env.goal_fraction()}};
        if (segmenter && !env.frame().rgb.empty()) {
          const auto& f = env.frame();
          const auto map = segmenter->predict(f.rgb.data(), 1, f.height, f.width);
          const auto mask = models::seg::category_mask(map.data(), map.size(), env.goal_category());
          const double iou = models::seg::mask_iou(mask.data(), env.goal_mask().data(), mask.size());
          composer.stream(job, env, &mask, iou);
          if (iou >= 0) {
            step["goal_iou"] = iou;
            streamed_iou += iou;
            ++streamed_iou_frames;
          }
        } else {
          composer.stream(job, env);
        }
        job.metric("step", env_steps, step);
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
  kind.description =
      "Evaluate an agent (follower, random, GoalReacher) on ObjectGoal / ObjectNav / PointGoal episodes, streaming one "
      "environment live; with a segmenter, its goal mask and IoU stream next to the ground truth.";
  kind.fields = {
      {"agent", "enum", "spf", "agent: shortest-path follower (oracle), random, or a GoalReacher checkpoint", {}, {},
       {"spf", "random", "goalreacher"}},
      {"checkpoint", "string", "models/checkpoints/goalreacher.pt", "GoalReacher checkpoint on the server (agent goalreacher)",
       {}, {}, {}},
      {"segmenter", "string", "", "segmenter checkpoint on the server: streams its goal mask (baseline) and IoU", {}, {}, {}},
      {"goal_masks", "enum", "ground_truth", "goal masks the agent sees: ground truth, or the segmenter's prediction", {}, {},
       {"ground_truth", "predicted"}},
      {"task", "enum", "objectgoal", "task", {}, {}, {"objectgoal", "objectnav", "pointgoal"}},
      {"width", "integer", 128, "observation width, pixels", 16, 512, {}},
      {"height", "integer", 128, "observation height, pixels", 16, 512, {}},
      {"envs", "integer", 4, "environments (scenes) run side by side", 1, 64, {}},
      {"threads", "integer", 2, "worker threads", 1, 64, {}},
      {"stream_fps", "number", 10.0, "live frames per second (0: no frames)", 0, 60, {}},
      {"steps_per_s", "number", 30.0, "pace of the environment steps for watching (0: as fast as possible)", 0, 100000, {}},
      {"seed", "integer", 0, "seed of episode generation and the agent", 0, 1000000000, {}},
  };
  add_episode_source_fields(kind.fields);
  kind.run = run_eval;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
