// Segmentation frames generated from the scene sets (random poses and follower trajectories), the
// SPF-trajectory evaluation frames, and writing a dataset to shards.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <random>
#include "sims/core/check.h"
#include "sims/dataset/shard_file.h"
#include "sims/env/agents.h"
#include "sims/env/environment.h"
#include "sims/env/evaluation.h"
#include "sims/env/scene_library.h"
#include "sims/scene/categories.h"
#include "sims/dataset/scene_waves.h"
#include "sims/dataset/segmentation_shards.h"

namespace segnav::sim::dataset {

using detail::kLabelCount;

namespace {

CategoryId stored_label(CategoryId c) { return c < kLabelCount ? c : category::kVoid; }

float uniform(std::mt19937_64& rng, float lo, float hi) {
  // From the raw bits: identical on every standard library.
  return lo + (hi - lo) * static_cast<float>(rng() >> 40) / static_cast<float>(1ull << 24);
}

SegFrame to_seg_frame(const render::Frame& frame, int goal_category, const std::string& scene_id) {
  SEGNAV_ASSERT(frame.rgb.size() == 3 * frame.category.size());
  SegFrame out{frame.width, frame.height, frame.rgb, frame.category, goal_category, scene_id};
  for (auto& c : out.semantic) c = stored_label(c);
  return out;
}

// ---- generation ----

struct ScenePlan {
  std::string scene_id;
  std::uint64_t seed = 0;
  int frames = 0;
  int trajectory_frames = 0;
};

void validate(const SegDatasetRequest& r) {
  SEGNAV_CHECK(r.count >= 1, "segmentation dataset: count must be at least 1");
  SEGNAV_CHECK(r.width >= 1 && r.height >= 1 && r.width <= 4096 && r.height <= 4096,
               "segmentation dataset: width and height must be 1..4096");
  SEGNAV_CHECK(r.trajectory_fraction >= 0.f && r.trajectory_fraction <= 1.f,
               "segmentation dataset: trajectory_fraction must be in [0, 1]");
  SEGNAV_CHECK(r.frames_per_shard >= 1, "segmentation dataset: frames_per_shard must be at least 1");
  SEGNAV_CHECK(r.threads >= 0, "segmentation dataset: threads must be 0 (all cores) or more");
}

task::TaskConfig dataset_task(const SegDatasetRequest& r) {
  auto task = task::TaskConfig::objectgoal();
  task.camera.width = r.width;
  task.camera.height = r.height;
  task.rgb = true;
  task.validate();
  return task;
}

// Frames spread evenly over the scenes. Trajectory frames are spread by the running total
// (frame g is a trajectory frame when floor((g+1) f) > floor(g f)), so the dataset holds
// floor(count * f) of them whatever the per-scene rounding.
std::vector<ScenePlan> plan_scenes(const SegDatasetRequest& r) {
  const auto ids = env::scene_ids(env::scene_set(r.scenes));
  const int used = std::min<int>(static_cast<int>(ids.size()), r.count);
  auto trajectory_before = [&](long long g) {
    return static_cast<long long>(std::floor(static_cast<double>(g) * static_cast<double>(r.trajectory_fraction)));
  };
  std::vector<ScenePlan> plans;
  long long begin = 0;
  for (int k = 0; k < used; ++k) {
    const int n = r.count / used + (k < r.count % used ? 1 : 0);
    ScenePlan p;
    p.scene_id = ids[static_cast<std::size_t>(k)];
    p.seed = r.seed * 1000003 + static_cast<std::uint64_t>(k);
    p.frames = n;
    p.trajectory_frames = static_cast<int>(trajectory_before(begin + n) - trajectory_before(begin));
    plans.push_back(std::move(p));
    begin += n;
  }
  return plans;
}

// Up to `count` frames along follower trajectories of episodes sampled in the scene; fewer
// (possibly none) when the scene cannot host an episode.
void append_trajectory_frames(const std::shared_ptr<env::SceneAssets>& assets, const task::TaskConfig& task,
                              int count, std::uint64_t seed, std::vector<SegFrame>& out) {
  if (count == 0 || assets->goal_categories_present(task.success_distance).empty()) return;
  std::optional<env::Environment> env;
  try {
    env.emplace(assets, task, seed);  // samples the first episode
    for (int taken = 0; taken < count; ++taken) {
      out.push_back(to_seg_frame(env->frame(), env->goal_category(), assets->scene_id));
      if (taken + 1 < count) env->step(env->oracle_action());  // auto-resets into a new episode
    }
  } catch (const Error&) {
    // Sampling failed: the remaining frames come from random poses.
  }
}

void append_random_frames(env::SceneAssets& assets, const task::TaskConfig& task, int count, std::mt19937_64& rng,
                          std::vector<SegFrame>& out) {
  const auto& grid = assets.path_finder->grid();
  render::Frame frame;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3f position = grid.random_navigable_point(rng, grid.largest_island());
    const float yaw = uniform(rng, -static_cast<float>(M_PI), static_cast<float>(M_PI));
    const render::CameraPose pose{position + Eigen::Vector3f(0, task.camera_height, 0), yaw, 0.f};
    assets.renderer->render(task.camera, pose, render::kOutputRgb | render::kOutputCategory, frame);
    out.push_back(to_seg_frame(frame, -1, assets.scene_id));
  }
}

std::vector<SegFrame> scene_frames(const ScenePlan& plan, const task::TaskConfig& task) {
  try {
    auto assets = std::make_shared<env::SceneAssets>(plan.scene_id, env::load_scene_by_id(plan.scene_id), task);
    std::mt19937_64 rng(plan.seed);
    std::vector<SegFrame> frames;
    frames.reserve(static_cast<std::size_t>(plan.frames));
    append_trajectory_frames(assets, task, plan.trajectory_frames, rng(), frames);
    append_random_frames(*assets, task, plan.frames - static_cast<int>(frames.size()), rng, frames);
    return frames;
  } catch (const Error& e) {
    throw Error(plan.scene_id + ": " + e.what());
  }
}

// ---- SPF trajectories ----

// The shortest-path follower, keeping a copy of each busy environment's observation before it
// acts. evaluate() groups episodes by scene, in input order, and every scene runs in one
// environment, so the k-th episode to start in a scene is that scene's k-th input episode.
class RecordingFollower : public env::Agent {
 public:
  RecordingFollower(const std::vector<task::Episode>& episodes, std::vector<std::vector<SegFrame>>& frames)
      : frames_(frames) {
    for (std::size_t i = 0; i < episodes.size(); ++i) by_scene_[episodes[i].scene_id].episodes.push_back(i);
  }
  std::string name() const override { return follower_.name(); }

  std::vector<nav::Action> drive(env::SimulatorAccess& sim) override {
    for (int i = 0; i < sim.size(); ++i)
      if (!sim.env(i).idle()) record(sim.env(i));
    return follower_.drive(sim);
  }

 private:
  struct SceneProgress {
    std::vector<std::size_t> episodes;  // input indices, in order
    std::size_t started = 0;
  };

  void record(const env::Environment& e) {
    auto& scene = by_scene_.at(e.episode().scene_id);
    if (e.steps() == 0) ++scene.started;
    SEGNAV_ASSERT(scene.started >= 1 && scene.started <= scene.episodes.size());
    frames_[scene.episodes[scene.started - 1]].push_back(
        to_seg_frame(e.frame(), e.goal_category(), e.episode().scene_id));
  }

  env::ShortestPathAgent follower_;
  std::vector<std::vector<SegFrame>>& frames_;
  std::map<std::string, SceneProgress> by_scene_;
};

// `keep` frames evenly spaced over the episode, the first one included.
void subsample(std::vector<SegFrame>& frames, int keep) {
  if (keep <= 0 || static_cast<int>(frames.size()) <= keep) return;
  std::vector<SegFrame> kept;
  const std::size_t n = frames.size();
  for (int k = 0; k < keep; ++k) kept.push_back(std::move(frames[static_cast<std::size_t>(k) * n / static_cast<std::size_t>(keep)]));
  frames = std::move(kept);
}

}  // namespace

void write_segmentation_dataset(const SegDatasetRequest& request, const std::string& out_dir,
                                const std::function<void(int, int)>& progress) {
  validate(request);
  const auto task = dataset_task(request);
  const auto plans = plan_scenes(request);
  detail::ShardWriter writer(out_dir, request.width, request.height, request.frames_per_shard);
  detail::generate_in_waves(
      plans, request.threads, request.count, [&](const ScenePlan& plan) { return scene_frames(plan, task); },
      [&](SegFrame&& frame) { writer.add(std::move(frame)); }, progress);
  writer.finish(request.scenes, task.camera.hfov_deg);
}

std::vector<SegFrame> spf_trajectory_frames(const task::TaskConfig& task, const std::vector<task::Episode>& episodes,
                                            const std::string& scene_dir, int threads, int max_frames_per_episode) {
  env::EvaluationConfig config;
  config.task = task;
  config.task.rgb = true;
  config.scenes.scene_dir = scene_dir;
  config.threads = threads;
  std::vector<std::vector<SegFrame>> per_episode(episodes.size());
  RecordingFollower agent(episodes, per_episode);
  env::evaluate(config, episodes, agent);
  std::vector<SegFrame> out;
  for (auto& frames : per_episode) {
    subsample(frames, max_frames_per_episode);
    std::move(frames.begin(), frames.end(), std::back_inserter(out));
  }
  return out;
}

}  // namespace segnav::sim::dataset
