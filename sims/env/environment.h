// One navigation environment: a scene, a task, an agent. It samples (or replays) episodes, applies
// actions with the task's motion model, renders the observation, and scores the episode with the
// task's reward and metrics. When an episode ends, step() records its outcome and starts the next
// episode, so the returned observation is always the current one (auto-reset).
//
// Not thread-safe; the vectorised environment runs one per thread at a time.
#pragma once

#include <array>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <vector>

#include "sims/nav/follower.h"
#include "sims/nav/path_finder.h"
#include "sims/render/renderer.h"
#include "sims/task/episode.h"
#include "sims/task/metrics.h"
#include "sims/task/task_config.h"

namespace segnav::sim::env {

// A scene with what every environment on it needs: navigation and a one-thread renderer
// (parallelism comes from running environments side by side).
struct SceneAssets {
  std::string scene_id;
  Scene scene;
  std::unique_ptr<nav::PathFinder> path_finder;
  std::unique_ptr<render::Renderer> renderer;

  SceneAssets(std::string id, Scene s, const task::TaskConfig& config);

  // Instances of a category (with triangles), the centre of an instance's bounding box, the free
  // cells within view_radius of an instance (with task.view_points_see_goal, only those with no
  // wall between them and the object, from which the camera sees the object's centre unhidden;
  // cached: episode sampling asks at every reset), and the
  // multi-source field to all of a category's surfaces (cached).
  std::vector<int> instances_of(CategoryId category) const;
  const Eigen::Vector3f& instance_center(int instance) const { return instance_centers_[static_cast<std::size_t>(instance)]; }
  const std::vector<nav::ViewCell>& view_cells(int instance, float view_radius);
  std::shared_ptr<const nav::DistanceField> category_field(CategoryId category, float view_radius);
  // Goal categories with at least one instance reachable in the largest island (cached).
  const std::vector<CategoryId>& goal_categories_present(float view_radius);

 private:
  std::vector<int> instance_triangles_;
  std::vector<Eigen::Vector3f> instance_centers_;
  // task.view_points_see_goal: footprints (x0, z0, x1, z1) of the walls' boxes, which a view
  // cell's line to its object must not cross, and the camera height a view cell must see the
  // object's centre from.
  bool view_points_see_goal_ = false;
  float eye_height_ = 0.f;
  std::vector<Eigen::Vector4f> wall_footprints_;
  std::map<std::pair<int, float>, std::vector<nav::ViewCell>> view_cells_;
  std::map<std::pair<int, float>, std::shared_ptr<const nav::DistanceField>> category_fields_;
  std::map<float, std::vector<CategoryId>> goal_categories_;
};

struct StepResult {
  float reward = 0;
  bool done = false;  // the step ended an episode (the observation is already the next one's)
  std::optional<task::EpisodeOutcome> outcome;  // set when done
};

class Environment {
 public:
  // `episodes` empty: sample episodes from the scene forever. Otherwise replay them in order and
  // become idle after the last one. Every frame renders depth and categories (the task reads
  // them), RGB where the task says so, and `extra_outputs` (render::Output bits) for sensors.
  Environment(std::shared_ptr<SceneAssets> assets, const task::TaskConfig& config, std::uint64_t seed,
              std::vector<task::Episode> episodes = {}, std::uint32_t extra_outputs = 0);

  const task::TaskConfig& config() const { return config_; }
  SceneAssets& assets() { return *assets_; }
  const SceneAssets& assets() const { return *assets_; }

  // Starts the next episode (sampled or replayed). Returns false when no episode is left.
  bool reset();
  void reset(const task::Episode& episode);

  StepResult step(nav::Action action);
  StepResult step_continuous(float linear_mps, float angular_dps);  // PointGoal, continuous

  bool idle() const { return idle_; }

  // The current observation (sensors.h turns it into named sensor readings).
  const render::Frame& frame() const { return frame_; }        // rgb, depth, category, ...
  // Wall-clock seconds (Unix time) when the current observation's render began: where a live
  // view's latency starts.
  double frame_time() const { return frame_time_; }
  const std::vector<std::uint8_t>& goal_mask() const { return goal_mask_; }  // 1 = goal category
  int goal_category() const;  // mpcat40 id, -1 for PointGoal
  // Agent position relative to the episode start, in the start frame (forward, left), and the
  // heading change since the start (radians): Habitat's GPS+compass.
  std::array<float, 3> gps_compass() const;
  // The goal in the agent frame: (distance, angle) polar coordinates, angle positive to the left.
  std::array<float, 2> point_goal() const;
  int previous_action() const { return previous_action_; }
  // The last step's velocity: linear m/s along the heading (signed; what the agent moved, so 0
  // against a wall) and angular rad/s (positive to the left). Zero at an episode start and under
  // discrete actions.
  std::array<float, 2> velocity() const { return velocity_; }
  // The shortest path ahead: task.waypoints points task.waypoint_spacing_m apart along it from the
  // agent, as (forward, left) metres in the agent frame, flattened; past the goal the goal repeats
  // (all zeros when the goal is unreachable). Privileged: it reads the map.
  std::vector<float> waypoints() const;

  // Privileged state, for oracles, maps and metrics.
  const task::Episode& episode() const { return episode_; }
  const nav::AgentPose& pose() const { return pose_; }
  float pitch() const { return pitch_; }
  render::CameraPose camera_pose() const;
  float distance_to_goal() const;
  // What is left to walk before a stop succeeds: for the object tasks the geodesic distance less the
  // success radius (0 inside it), as Habitat measures ObjectNav to the goal's view points; it is
  // what the progress reward and SPL's shortest path count. PointGoal: the distance itself.
  float distance_to_success_region(float distance) const;
  const std::vector<Eigen::Vector3f>& path_taken() const { return path_; }
  int steps() const { return steps_; }
  int collisions() const { return collisions_; }
  float goal_fraction() const;  // fraction of the current frame showing the goal category
  nav::Action oracle_action();  // the shortest-path follower's action from here
  // The same, except that where it would stop while the task needs the goal in view
  // (goal_visible_at_stop) and the goal is not, it walks on to within 0.6 m of it, turns to face
  // the nearest goal instance and looks down once if facing it is not enough ("spf-view").
  nav::Action viewing_oracle_action();
  // The exploring oracle (L-sTDE's teacher on ObjectNav): until the goal has been in view this
  // episode it explores by what the camera shows, forward while the way ahead is clear, else
  // turning to the more open side until it is; then it follows the shortest path to the goal.
  // Its labels can be learned from the agent's own view; the follower's, which head for a goal
  // nobody has seen yet, cannot. `stop_distance` in (0, success distance): it walks on inside the
  // success region and stops once that close to the goal (or where no step gets closer), so that a
  // learner which stops a little before its teacher still stops inside; otherwise it stops as soon
  // as stopping succeeds.
  nav::Action exploring_oracle_action(float stop_distance = -1.f);
  const nav::DistanceField& goal_field() const { return *goal_field_; }

 private:
  std::optional<task::Episode> sample_episode();
  void begin(const task::Episode& episode);
  void observe();
  StepResult finish_step(bool stopped, bool collided, float moved);

  std::shared_ptr<SceneAssets> assets_;
  task::TaskConfig config_;
  std::mt19937_64 rng_;
  std::vector<task::Episode> episodes_;
  std::size_t next_episode_ = 0;
  bool idle_ = false;
  std::uint32_t outputs_;
  nav::GreedyFollower follower_;

  task::Episode episode_;
  CategoryId goal_category_ = category::kVoid;
  std::shared_ptr<const nav::DistanceField> goal_field_;
  nav::AgentPose pose_, start_pose_;
  float pitch_ = 0;
  float start_distance_ = 0, last_distance_ = 0, path_length_ = 0;
  int steps_ = 0, collisions_ = 0, previous_action_ = -1;
  std::array<float, 2> velocity_{0, 0};
  std::vector<Eigen::Vector3f> path_;
  // The exploring oracle's episode state: the goal seen, the way it is turning (kStop: none).
  bool goal_seen_ = false;
  nav::Action explore_turn_ = nav::Action::kStop;
  render::Frame frame_;
  double frame_time_ = 0;
  std::vector<std::uint8_t> goal_mask_;
};

// Episodes for one scene under a task (the generator behind `segnav episodes generate`): every
// one satisfies the task's constraints (distance, reachability, visibility at start).
std::vector<task::Episode> generate_episodes(SceneAssets& assets, const task::TaskConfig& config,
                                             int count, std::uint64_t seed);

// True when `episode` can run on this scene (a navigable start, a goal category the scene holds,
// a reachable goal) and, with `sampling_rules`, satisfies the task's constraints on sampled
// episodes (start distance range, stored geodesic distance, goal in view at the start); otherwise
// *why says which.
bool check_episode(SceneAssets& assets, const task::TaskConfig& config, const task::Episode& episode,
                   std::string* why = nullptr, bool sampling_rules = true);

// The share of the first frame of an object episode that its goal category covers (0 for PointGoal).
float goal_fraction_at_start(SceneAssets& assets, const task::TaskConfig& config, const task::Episode& episode);

}  // namespace segnav::sim::env
