#include "sims/env/environment.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <bit>
#include <limits>
#include <chrono>
#include <cmath>

#include "sims/core/check.h"
#include "sims/env/sensor_noise.h"
#include "sims/scene/procgen.h"

namespace segnav::sim::env {
namespace {

// The exploring oracle walks on while the nearest surface ahead is further than this, and the view
// ahead is at least this share as open as the more open side.
constexpr float kExploreClearance = 1.0f;
constexpr double kExploreAheadShare = 0.8;

constexpr float kMaxPitch = static_cast<float>(M_PI) / 3;  // two 30° look steps either way
constexpr int kMaxSampleTries = 2000;
constexpr std::size_t kMaxViewPointsPerGoal = 32;  // keeps episode files small

float uniform(std::mt19937_64& rng, float lo, float hi) {
  // From the raw bits: identical on every standard library.
  return lo + (hi - lo) * static_cast<float>(rng() >> 40) / static_cast<float>(1ull << 24);
}

SensorNoiseConfig sensor_noise(const task::TaskConfig& c) {
  return {.rgb_gaussian_sigma = c.rgb_noise_sigma,
          .rgb_poisson_photons = c.rgb_noise_photons,
          .depth_noise_multiplier = c.depth_noise_multiplier,
          .depth_quantization_m = c.depth_quantization_m};
}

// The noise of a frame follows from the episode (scene, id and start: sampled episodes of two
// environments may share an id) and the step, so a replayed episode sees the noise it saw before,
// whatever the environment's seed. FNV-1a, since std::hash differs between standard libraries.
std::uint64_t episode_noise_seed(const task::Episode& e) {
  std::uint64_t h = 0xCBF29CE484222325ull;
  auto add = [&h](std::uint8_t byte) { h = (h ^ byte) * 0x100000001B3ull; };
  for (const std::string* s : {&e.scene_id, &e.episode_id}) {
    for (char ch : *s) add(static_cast<std::uint8_t>(ch));
    add(0);
  }
  for (int k = 0; k < 3; ++k) h = mix_seed(h, std::bit_cast<std::uint32_t>(e.start_position[k]));
  for (int k = 0; k < 4; ++k) h = mix_seed(h, std::bit_cast<std::uint32_t>(e.start_rotation[k]));
  return h;
}

float wrap_angle(float a) { return std::remainder(a, 2.f * static_cast<float>(M_PI)); }

Eigen::Vector3f left_direction(float yaw) { return nav::forward_direction(yaw + static_cast<float>(M_PI) / 2); }

render::CameraPose camera_pose_at(const task::TaskConfig& config, const nav::AgentPose& pose, float pitch) {
  return {pose.position + Eigen::Vector3f(0, config.camera_height, 0), pose.yaw, pitch};
}

// Fraction of the frame whose category is `category` (only rays towards the category's
// instances are traced).
float visible_fraction(SceneAssets& assets, const render::CameraSpec& camera, const render::CameraPose& pose,
                       CategoryId category) {
  const auto n = assets.renderer->count_category(camera, pose, category);
  return static_cast<float>(n) / static_cast<float>(camera.width * camera.height);
}

// visible_fraction(...) >= min_goal_pixels, decided cheaply for the many candidate starts that do
// not see the goal at all: a half-resolution render (a quarter of the rays) rejects a start whose
// goal covers under an eighth of the threshold there; any other start is decided by the full
// render alone. The margin is wide enough that the pre-test changes no decision in practice: the
// generated val and test sets and 2,990 train episodes are byte-identical with and without it (at
// a quarter of the threshold, one of the train episodes changed: a television seen edge-on).
bool goal_visible(SceneAssets& assets, const task::TaskConfig& config, const nav::AgentPose& pose, float pitch,
                  CategoryId category) {
  const auto camera_pose = camera_pose_at(config, pose, pitch);
  render::CameraSpec coarse = config.camera;
  coarse.width = std::max(1, coarse.width / 2);
  coarse.height = std::max(1, coarse.height / 2);
  if (visible_fraction(assets, coarse, camera_pose, category) < config.min_goal_pixels / 8) return false;
  return visible_fraction(assets, config.camera, camera_pose, category) >= config.min_goal_pixels;
}

// Start distances are drawn evenly over [min, max] (in kDistanceBins bins) rather than evenly
// over floor area, which in small apartments would make most episodes a metre or two long.
constexpr int kDistanceBins = 4;

struct DistanceBin {
  float lo, hi;
  int misses = 0, total_misses = 0;
  DistanceBin(const task::TaskConfig& config, std::mt19937_64& rng) { pick(config, rng); }
  void pick(const task::TaskConfig& config, std::mt19937_64& rng) {
    const float width = (config.max_start_distance - config.min_start_distance) / kDistanceBins;
    const auto bin = static_cast<float>(rng() % kDistanceBins);
    lo = config.min_start_distance + bin * width;
    hi = lo + width;
    misses = 0;
  }
  // True when d is in the bin; after many misses the bin is redrawn (it may be empty here).
  // Late in a hard scene any distance within the task's range is taken.
  bool accept(float d, const task::TaskConfig& config, std::mt19937_64& rng) {
    if (d >= lo && d <= hi) return true;
    if (++total_misses > kMaxSampleTries / 2)
      return d >= config.min_start_distance && d <= config.max_start_distance;
    if (++misses > kMaxSampleTries / 8) pick(config, rng);
    return false;
  }
};

std::optional<task::Episode> sample(SceneAssets& assets, const task::TaskConfig& config, std::mt19937_64& rng) {
  const auto& finder = *assets.path_finder;
  const auto& grid = finder.grid();
  const int island = grid.largest_island();
  task::Episode ep;
  ep.scene_id = assets.scene_id;
  DistanceBin bin(config, rng);
  if (config.kind == task::TaskKind::kPointGoal) {
    for (int attempt = 0; attempt < kMaxSampleTries; ++attempt) {
      const Eigen::Vector3f start = grid.random_navigable_point(rng, island);
      const Eigen::Vector3f goal = grid.random_navigable_point(rng, island);
      const float d = finder.geodesic_distance(start, goal);
      if (!bin.accept(d, config, rng)) continue;
      ep.start_position = start;
      ep.start_rotation = task::rotation_from_yaw(uniform(rng, -M_PI, M_PI));
      ep.geodesic_distance = d;
      ep.euclidean_distance = (goal - start).norm();
      task::Goal g;
      g.position = goal;
      g.radius = config.success_distance;
      ep.goals.push_back(g);
      return ep;
    }
    return std::nullopt;
  }
  const auto& categories = assets.goal_categories_present(config.success_distance);
  if (categories.empty()) return std::nullopt;
  for (int attempt = 0; attempt < kMaxSampleTries; ++attempt) {
    const CategoryId category = categories[rng() % categories.size()];
    const auto field = assets.category_field(category, config.success_distance);
    const Eigen::Vector3f start = grid.random_navigable_point(rng, island);
    const float d = finder.distance(*field, start);
    if (!bin.accept(d, config, rng)) continue;
    const auto instances = assets.instances_of(category);
    std::vector<Eigen::Vector3f> centers;
    for (int i : instances) centers.push_back(assets.instance_center(i));
    float yaw = uniform(rng, -M_PI, M_PI);
    if (config.goal_visible_at_start) {
      // Aim roughly at the nearest goal object, then check the first frame really shows it.
      std::size_t nearest = 0;
      for (std::size_t k = 1; k < centers.size(); ++k)
        if ((centers[k] - start).squaredNorm() < (centers[nearest] - start).squaredNorm()) nearest = k;
      const Eigen::Vector3f to = centers[nearest] - start;
      const float toward = std::atan2(-to.x(), -to.z());
      const float spread = 0.35f * config.camera.hfov_deg * static_cast<float>(M_PI) / 180.f;
      bool seen = false;
      for (int look = 0; look < 3 && !seen; ++look) {
        yaw = wrap_angle(toward + uniform(rng, -spread, spread));
        seen = goal_visible(assets, config, {start, yaw}, 0.f, category);
      }
      if (!seen) continue;
    }
    ep.start_position = start;
    ep.start_rotation = task::rotation_from_yaw(yaw);
    ep.object_category = std::string(category_info(category).name);
    ep.geodesic_distance = d;
    float euclid = 1e30f;
    for (std::size_t k = 0; k < instances.size(); ++k) {
      task::Goal g;
      g.position = centers[k];
      g.object_category = ep.object_category;
      g.object_id = instances[k];
      g.object_name = assets.scene.instances[static_cast<std::size_t>(instances[k])].name;
      const auto& cells = assets.view_cells(instances[k], config.success_distance);
      const std::size_t stride = std::max<std::size_t>(1, cells.size() / kMaxViewPointsPerGoal);
      for (std::size_t c = 0; c < cells.size(); c += stride) g.view_points.push_back(grid.cell_to_world(cells[c].cell));
      euclid = std::min(euclid, (centers[k] - start).norm());
      ep.goals.push_back(std::move(g));
    }
    ep.euclidean_distance = euclid;
    return ep;
  }
  return std::nullopt;
}

}  // namespace

SceneAssets::SceneAssets(std::string id, Scene s, const task::TaskConfig& config)
    : scene_id(std::move(id)), scene(std::move(s)), view_points_see_goal_(config.view_points_see_goal),
      eye_height_(config.camera_height) {
  path_finder = std::make_unique<nav::PathFinder>(scene, config.agent);
  if (view_points_see_goal_)
    for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
      if (scene.instances[static_cast<std::size_t>(scene.triangle_instance[t])].category != category::kWall) continue;
      const auto& tri = scene.triangles[t];
      const Eigen::Vector3f& a = scene.positions[tri[0]];
      const Eigen::Vector3f n = (scene.positions[tri[1]] - a).cross(scene.positions[tri[2]] - a);
      if (std::abs(n.y()) < 0.9f * n.norm()) continue;  // a box's top and bottom give its footprint
      Eigen::Vector2f lo(a.x(), a.z()), hi = lo;
      for (auto v : tri) {
        lo = lo.cwiseMin(Eigen::Vector2f(scene.positions[v].x(), scene.positions[v].z()));
        hi = hi.cwiseMax(Eigen::Vector2f(scene.positions[v].x(), scene.positions[v].z()));
      }
      wall_footprints_.emplace_back(lo.x(), lo.y(), hi.x(), hi.y());
    }
  render::RendererConfig rc;
  rc.threads = 1;
  renderer = std::make_unique<render::Renderer>(scene, rc);
  // Per-instance facts episode sampling asks for at every reset, computed once.
  instance_triangles_ = scene.triangles_per_instance();
  std::vector<Eigen::Vector3f> lo(scene.instances.size(), Eigen::Vector3f::Constant(1e30f)),
      hi(scene.instances.size(), Eigen::Vector3f::Constant(-1e30f));
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto i = static_cast<std::size_t>(scene.triangle_instance[t]);
    for (auto v : scene.triangles[t]) {
      lo[i] = lo[i].cwiseMin(scene.positions[v]);
      hi[i] = hi[i].cwiseMax(scene.positions[v]);
    }
  }
  instance_centers_.resize(scene.instances.size());
  for (std::size_t i = 0; i < instance_centers_.size(); ++i) instance_centers_[i] = (lo[i] + hi[i]) / 2;
}

std::vector<int> SceneAssets::instances_of(CategoryId category) const {
  std::vector<int> out;
  for (std::size_t i = 0; i < scene.instances.size(); ++i)
    if (scene.instances[i].category == category && instance_triangles_[i] > 0) out.push_back(static_cast<int>(i));
  return out;
}

const std::vector<nav::ViewCell>& SceneAssets::view_cells(int instance, float view_radius) {
  const auto key = std::make_pair(instance, view_radius);
  auto it = view_cells_.find(key);
  if (it != view_cells_.end()) return it->second;
  std::vector<nav::ViewCell> cells = path_finder->object_view_cells(instance, view_radius);
  if (view_points_see_goal_) {
    // Slab test of the segment from the cell centre to its nearest footprint point against every
    // wall box (shrunk by a millimetre, so that touching is not crossing).
    const auto& grid = path_finder->grid();
    auto crosses = [&](const Eigen::Vector2f& p, const Eigen::Vector2f& q) {
      const Eigen::Vector2f d = q - p;
      for (const auto& w : wall_footprints_) {
        float t0 = 0.f, t1 = 1.f;
        for (int k = 0; k < 2 && t0 <= t1; ++k) {
          const float lo = w[k] + 1e-3f, hi = w[k + 2] - 1e-3f;
          if (std::abs(d[k]) < 1e-9f) {
            if (p[k] < lo || p[k] > hi) t1 = -1.f;
            continue;
          }
          float a = (lo - p[k]) / d[k], b = (hi - p[k]) / d[k];
          if (a > b) std::swap(a, b);
          t0 = std::max(t0, a);
          t1 = std::min(t1, b);
        }
        if (t0 <= t1) return true;
      }
      return false;
    };
    // The first thing a ray from the camera at the cell to the object's centre meets must be the
    // object: furniture in front of it hides it as a wall does.
    const Eigen::Vector3f centre = instance_center(instance);
    const float floor_y = path_finder->grid().agent().floor_height;
    auto hidden = [&](const Eigen::Vector2f& xz) {
      const Eigen::Vector3f eye(xz.x(), floor_y + eye_height_, xz.y());
      const render::RayHit hit = renderer->ray_caster().intersect(eye, centre - eye, 0.f, 1.f);
      return hit.hit() && hit.instance != instance;
    };
    std::erase_if(cells, [&](const nav::ViewCell& c) {
      const Eigen::Vector2f xz = grid.cell_center_xz(c.cell);
      return crosses(xz, c.nearest) || hidden(xz);
    });
  }
  return view_cells_.emplace(key, std::move(cells)).first->second;
}

std::shared_ptr<const nav::DistanceField> SceneAssets::category_field(CategoryId category, float view_radius) {
  const auto key = std::make_pair(static_cast<int>(category), view_radius);
  auto it = category_fields_.find(key);
  if (it != category_fields_.end()) return it->second;
  std::vector<nav::ViewCell> cells;
  for (int instance : instances_of(category)) {
    const auto& more = view_cells(instance, view_radius);
    cells.insert(cells.end(), more.begin(), more.end());
  }
  auto field = std::make_shared<const nav::DistanceField>(nav::object_goal_field(path_finder->grid(), cells));
  category_fields_.emplace(key, field);
  return field;
}

const std::vector<CategoryId>& SceneAssets::goal_categories_present(float view_radius) {
  const auto cached = goal_categories_.find(view_radius);
  if (cached != goal_categories_.end()) return cached->second;
  std::vector<CategoryId> out;
  const auto& grid = path_finder->grid();
  for (CategoryId c : kGoalCategories) {
    if (instances_of(c).empty()) continue;
    const auto field = category_field(c, view_radius);
    // Reachable from the largest island?
    const auto& cells = grid.cells_by_island();
    const int begin = grid.island_offsets()[0], end = grid.island_offsets()[1];
    bool reachable = false;
    for (int k = begin; k < end && !reachable; k += 7) reachable = field->reachable(cells[static_cast<std::size_t>(k)]);
    if (reachable) out.push_back(c);
  }
  return goal_categories_.emplace(view_radius, std::move(out)).first->second;
}

Environment::Environment(std::shared_ptr<SceneAssets> assets, const task::TaskConfig& config,
                         std::uint64_t seed, std::vector<task::Episode> episodes, std::uint32_t extra_outputs)
    : assets_(std::move(assets)),
      config_(config),
      rng_(seed),
      episodes_(std::move(episodes)),
      outputs_(render::kOutputDepth | render::kOutputCategory | (config.rgb ? render::kOutputRgb : 0u) | extra_outputs),
      follower_(*assets_->path_finder, config.actions) {
  config_.validate();
  reset();
}

bool Environment::reset() {
  if (!episodes_.empty()) {
    if (next_episode_ >= episodes_.size()) {
      idle_ = true;
      return false;
    }
    begin(episodes_[next_episode_++]);
    return true;
  }
  // Sampling is random: a scene with few valid starts can miss once after many successes, which
  // must not end a long training run. Only a scene that misses every round is an error.
  constexpr int kSampleRounds = 4;
  auto ep = sample_episode();
  for (int round = 1; round < kSampleRounds && !ep; ++round) ep = sample_episode();
  SEGNAV_CHECK(ep.has_value(), assets_->scene_id + ": cannot sample a " + task_kind_name(config_.kind) +
                                   " episode (no goal object reachable within " +
                                   std::to_string(config_.max_start_distance) + " m?)");
  ep->episode_id = std::to_string(next_episode_++);
  begin(*ep);
  return true;
}

void Environment::reset(const task::Episode& episode) {
  idle_ = false;
  begin(episode);
}

std::optional<task::Episode> Environment::sample_episode() { return sample(*assets_, config_, rng_); }

void Environment::begin(const task::Episode& episode) {
  episode_ = episode;
  const auto& finder = *assets_->path_finder;
  if (config_.kind == task::TaskKind::kPointGoal) {
    SEGNAV_CHECK(!episode.goals.empty(), "episode " + episode.episode_id + " has no goal");
    goal_category_ = category::kVoid;
    goal_field_ = finder.goal_field(episode.goals.front().position);
  } else {
    const auto category = category_from_name(episode.object_category);
    SEGNAV_CHECK(category.has_value(), "episode " + episode.episode_id + ": unknown goal category '" +
                                           episode.object_category + "'");
    goal_category_ = *category;
    goal_field_ = assets_->category_field(goal_category_, config_.success_distance);
  }
  pose_ = {episode.start_position, task::yaw_from_rotation(episode.start_rotation)};
  start_pose_ = pose_;
  pitch_ = 0;
  steps_ = collisions_ = 0;
  previous_action_ = -1;
  velocity_ = {0, 0};
  path_length_ = 0;
  path_.assign(1, pose_.position);
  start_distance_ = last_distance_ = distance_to_goal();
  follower_.reset();
  goal_seen_ = false;
  explore_turn_ = nav::Action::kStop;
  observe();
}

render::CameraPose Environment::camera_pose() const { return camera_pose_at(config_, pose_, pitch_); }

float Environment::distance_to_goal() const { return assets_->path_finder->distance(*goal_field_, pose_.position); }

float Environment::distance_to_success_region(float distance) const {
  if (config_.kind == task::TaskKind::kPointGoal) return distance;
  return task::distance_to_success_region(distance, config_.success_distance);
}

int Environment::goal_category() const {
  return config_.kind == task::TaskKind::kPointGoal ? -1 : static_cast<int>(goal_category_);
}

void Environment::observe() {
  frame_time_ = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  assets_->renderer->render(config_.camera, camera_pose(), outputs_, frame_);
  // Only what the camera measures gets noise; categories, and so the goal mask, stay ground truth.
  if (const auto noise = sensor_noise(config_); noise.enabled()) {
    const std::uint64_t seed = mix_seed(episode_noise_seed(episode_), static_cast<std::uint64_t>(steps_));
    apply_rgb_noise(frame_.rgb, noise, seed);
    apply_depth_noise(frame_.depth, noise, seed);
  }
  goal_mask_.resize(frame_.category.size());
  const CategoryId goal = config_.kind == task::TaskKind::kPointGoal ? 255 : goal_category_;
  for (std::size_t i = 0; i < goal_mask_.size(); ++i) goal_mask_[i] = frame_.category[i] == goal;
  goal_seen_ = goal_seen_ || goal_fraction() >= config_.min_goal_pixels;
}

nav::Action Environment::exploring_oracle_action(float stop_distance) {
  if (goal_seen_ || frame_.depth.empty()) {
    if (stop_distance <= 0 || stop_distance >= config_.success_distance) return oracle_action();
    return follower_.next_action(pose_.position, pose_.yaw, *goal_field_, stop_distance);
  }
  // Over the rows from a quarter to four fifths of the image (the floor there is further than the
  // clearance): the nearest surface in a band of columns, and a band's mean free depth (0 = nothing
  // in range counts as the far plane).
  const int W = frame_.width, H = frame_.height, y0 = H / 4, y1 = 4 * H / 5;
  const float far = config_.camera.far_m;
  auto depth_at = [&](int x, int y) {
    const float d = frame_.depth[static_cast<std::size_t>(y * W + x)];
    return d > 0 ? d : far;
  };
  auto nearest = [&](int x0, int x1) {
    float m = far;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) m = std::min(m, depth_at(x, y));
    return m;
  };
  auto open = [&](int x0, int x1) {
    double sum = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) sum += depth_at(x, y);
    return sum / std::max(1, (y1 - y0) * (x1 - x0));
  };
  // Head for the most open third of the view: walk while it is ahead and the way is clear,
  // otherwise keep turning towards the more open side until it is.
  const double left = open(0, W / 3), centre = open(W / 3, 2 * W / 3), right = open(2 * W / 3, W);
  if (nearest(3 * W / 8, 5 * W / 8) > kExploreClearance && centre >= kExploreAheadShare * std::max(left, right)) {
    explore_turn_ = nav::Action::kStop;
    return nav::Action::kForward;
  }
  if (explore_turn_ == nav::Action::kStop) explore_turn_ = left >= right ? nav::Action::kTurnLeft : nav::Action::kTurnRight;
  return explore_turn_;
}

float Environment::goal_fraction() const {
  if (goal_mask_.empty()) return 0.f;
  return static_cast<float>(std::count(goal_mask_.begin(), goal_mask_.end(), 1)) / static_cast<float>(goal_mask_.size());
}

std::array<float, 3> Environment::gps_compass() const {
  const Eigen::Vector3f d = pose_.position - start_pose_.position;
  return {d.dot(nav::forward_direction(start_pose_.yaw)), d.dot(left_direction(start_pose_.yaw)),
          wrap_angle(pose_.yaw - start_pose_.yaw)};
}

std::array<float, 2> Environment::point_goal() const {
  if (episode_.goals.empty()) return {0, 0};
  const Eigen::Vector3f v = episode_.goals.front().position - pose_.position;
  const float forward = v.dot(nav::forward_direction(pose_.yaw)), left = v.dot(left_direction(pose_.yaw));
  return {std::hypot(forward, left), std::atan2(left, forward)};
}

nav::Action Environment::oracle_action() {
  return follower_.next_action(pose_.position, pose_.yaw, *goal_field_, config_.success_distance);
}

nav::Action Environment::viewing_oracle_action() {
  const nav::Action action = oracle_action();
  if (action != nav::Action::kStop || !config_.goal_visible_at_stop || config_.kind == task::TaskKind::kPointGoal ||
      goal_fraction() >= config_.min_goal_pixels)
    return action;
  // The success region reaches a little way back from the view points along the path: walk on
  // to within kCloser of the object first, then face it.
  constexpr float kCloser = 0.6f;
  if (distance_to_goal() > kCloser) {
    const nav::Action closer = follower_.next_action(pose_.position, pose_.yaw, *goal_field_, kCloser);
    if (closer != nav::Action::kStop) return closer;
  }
  int nearest = -1;
  float best = std::numeric_limits<float>::infinity();
  for (int i : assets_->instances_of(goal_category_)) {
    const Eigen::Vector3f d = assets_->instance_center(i) - pose_.position;
    const float d2 = d.x() * d.x() + d.z() * d.z();
    if (d2 < best) best = d2, nearest = i;
  }
  if (nearest < 0) return action;
  const Eigen::Vector3f d = assets_->instance_center(nearest) - pose_.position;
  // Yaw 0 looks along -Z and positive yaw turns left (nav::forward_direction).
  const float off = wrap_angle(std::atan2(-d.x(), -d.z()) - pose_.yaw);
  const float half_turn = 0.5f * config_.actions.turn_deg * static_cast<float>(M_PI) / 180.f;
  if (std::abs(off) > half_turn) return off > 0 ? nav::Action::kTurnLeft : nav::Action::kTurnRight;
  if (pitch_ > -1e-3f && assets_->instance_center(nearest).y() < config_.camera_height) return nav::Action::kLookDown;
  return action;
}

StepResult Environment::step(nav::Action action) {
  SEGNAV_CHECK(!config_.continuous, "this task uses continuous actions: call step_continuous");
  if (idle_) return {0.f, true, std::nullopt};
  previous_action_ = static_cast<int>(action);
  const float look = config_.actions.look_deg * static_cast<float>(M_PI) / 180.f;
  bool collided = false;
  const Eigen::Vector3f before = pose_.position;
  switch (action) {
    case nav::Action::kLookUp: pitch_ = std::min(kMaxPitch, pitch_ + look); break;
    case nav::Action::kLookDown: pitch_ = std::max(-kMaxPitch, pitch_ - look); break;
    default: pose_ = nav::apply_action(*assets_->path_finder, pose_, action, config_.actions, &collided);
  }
  const Eigen::Vector3f delta = pose_.position - before;
  return finish_step(action == nav::Action::kStop, collided, std::hypot(delta.x(), delta.z()));
}

StepResult Environment::step_continuous(float linear_mps, float angular_dps) {
  SEGNAV_CHECK(config_.continuous, "this task uses discrete actions: call step");
  if (idle_) return {0.f, true, std::nullopt};
  const float v = std::clamp(linear_mps, -config_.max_linear_mps, config_.max_linear_mps);
  const float w = std::clamp(angular_dps, -config_.max_angular_dps, config_.max_angular_dps);
  pose_.yaw = wrap_angle(pose_.yaw + w * config_.time_step_s * static_cast<float>(M_PI) / 180.f);
  bool collided = false;
  const Eigen::Vector3f before = pose_.position;
  const Eigen::Vector3f target = before + v * config_.time_step_s * nav::forward_direction(pose_.yaw);
  pose_.position = assets_->path_finder->try_step(before, target, true, &collided);
  const Eigen::Vector3f delta = pose_.position - before;
  const float moved = std::hypot(delta.x(), delta.z());
  velocity_ = {std::copysign(moved, v) / config_.time_step_s, w * static_cast<float>(M_PI) / 180.f};
  return finish_step(false, collided, moved);
}

std::vector<float> Environment::waypoints() const {
  const int n = config_.waypoints;
  std::vector<float> out(2 * static_cast<std::size_t>(n), 0.f);
  const auto path = assets_->path_finder->path_along(*goal_field_, pose_.position);
  if (!path.found()) return out;
  const Eigen::Vector3f forward = nav::forward_direction(pose_.yaw), left = left_direction(pose_.yaw);
  // Walk the polyline (start, corners, goal) in steps of the spacing.
  std::size_t segment = 0;
  Eigen::Vector3f at = path.points.front();
  for (int k = 0; k < n; ++k) {
    float left_to_walk = config_.waypoint_spacing_m;
    while (segment + 1 < path.points.size()) {
      const Eigen::Vector3f to = path.points[segment + 1];
      const float d = std::hypot(to.x() - at.x(), to.z() - at.z());
      if (d >= left_to_walk) {
        at += (to - at) * (left_to_walk / d);
        break;
      }
      left_to_walk -= d;
      at = to;
      ++segment;
    }
    const Eigen::Vector3f v = at - pose_.position;
    out[2 * static_cast<std::size_t>(k)] = v.dot(forward);
    out[2 * static_cast<std::size_t>(k) + 1] = v.dot(left);
  }
  return out;
}

StepResult Environment::finish_step(bool stopped, bool collided, float moved) {
  ++steps_;
  collisions_ += collided;
  path_length_ += moved;
  if (moved > 0) path_.push_back(pose_.position);
  const float d = distance_to_goal();
  const bool reached = config_.kind == task::TaskKind::kPointGoal && config_.continuous && d <= config_.success_distance;
  const bool ends = stopped || reached || steps_ >= config_.max_steps;
  // The last frame of an episode is seen by nobody, since reset() renders the next episode's first
  // frame over it, unless success needs the goal in view or no episode follows: one render saved
  // per episode.
  const bool replaying_last = !episodes_.empty() && next_episode_ >= episodes_.size();
  if (!ends || (stopped && config_.goal_visible_at_stop) || replaying_last) observe();
  StepResult result;
  const float left = distance_to_success_region(d), left_before = distance_to_success_region(last_distance_);
  const float progress = std::isfinite(left) && std::isfinite(left_before) ? left_before - left : 0.f;
  last_distance_ = d;
  result.reward = progress + config_.slack_reward;
  if (config_.kind == task::TaskKind::kPointGoal) result.reward -= collided ? config_.collision_penalty : 0.f;

  bool success = reached;
  if (stopped)
    success = d <= config_.success_distance &&
              (!config_.goal_visible_at_stop || goal_fraction() >= config_.min_goal_pixels);
  if (!ends) return result;

  task::EpisodeOutcome o;
  o.episode_id = episode_.episode_id;
  o.scene_id = episode_.scene_id;
  o.goal_category = episode_.object_category;
  if (config_.kind != task::TaskKind::kPointGoal)
    o.goal_placement = goal_placement_name(goal_placement(assets_->scene, goal_category_));
  o.success = success;
  o.start_distance = start_distance_;
  o.unreachable = !std::isfinite(start_distance_);
  if (config_.kind != task::TaskKind::kPointGoal) o.shortest_path_length = distance_to_success_region(start_distance_);
  o.final_distance = d;
  o.path_length = path_length_;
  o.steps = steps_;
  o.collisions = collisions_;
  const auto metrics = task::compute_metrics(o, config_.success_distance);
  result.reward += config_.spl_reward * metrics.spl;
  if (success && config_.kind == task::TaskKind::kPointGoal) result.reward += config_.success_reward;
  result.done = true;
  result.outcome = o;
  reset();
  return result;
}

std::vector<task::Episode> generate_episodes(SceneAssets& assets, const task::TaskConfig& config, int count,
                                             std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::vector<task::Episode> out;
  for (int i = 0; i < count; ++i) {
    auto ep = sample(assets, config, rng);
    if (!ep) break;  // the scene cannot host this task
    ep->episode_id = assets.scene_id + ":" + std::to_string(i);
    out.push_back(std::move(*ep));
  }
  return out;
}

bool check_episode(SceneAssets& assets, const task::TaskConfig& config, const task::Episode& episode,
                   std::string* why, bool sampling_rules) {
  auto fail = [&](const std::string& reason) {
    if (why) *why = reason;
    return false;
  };
  const auto& finder = *assets.path_finder;
  if (!finder.is_navigable(episode.start_position)) return fail("start is not navigable");
  if (episode.goals.empty()) return fail("no goals");
  float d;
  std::optional<CategoryId> category;
  if (config.kind == task::TaskKind::kPointGoal) {
    d = finder.geodesic_distance(episode.start_position, episode.goals.front().position);
  } else {
    category = category_from_name(episode.object_category);
    if (!category) return fail("goal category '" + episode.object_category + "' is not an mpcat40 category");
    if (assets.instances_of(*category).empty()) return fail("the scene holds no " + episode.object_category);
    d = finder.distance(*assets.category_field(*category, config.success_distance), episode.start_position);
  }
  if (!std::isfinite(d)) return fail("the goal cannot be reached from the start");
  if (!sampling_rules) return true;
  if (d > config.max_start_distance + 1e-3f) return fail("start " + std::to_string(d) + " m from the goal");
  if (d < config.min_start_distance - 1e-3f) return fail("start too close: " + std::to_string(d) + " m");
  if (std::fabs(d - episode.geodesic_distance) > 1e-3f) return fail("stored geodesic distance differs");
  if (category && config.goal_visible_at_start) {
    const nav::AgentPose pose{episode.start_position, task::yaw_from_rotation(episode.start_rotation)};
    if (visible_fraction(assets, config.camera, camera_pose_at(config, pose, 0.f), *category) < config.min_goal_pixels)
      return fail("goal not visible at the start");
  }
  return true;
}

float goal_fraction_at_start(SceneAssets& assets, const task::TaskConfig& config, const task::Episode& episode) {
  const auto category = category_from_name(episode.object_category);
  if (config.kind == task::TaskKind::kPointGoal || !category) return 0.f;
  const nav::AgentPose pose{episode.start_position, task::yaw_from_rotation(episode.start_rotation)};
  return visible_fraction(assets, config.camera, camera_pose_at(config, pose, 0.f), *category);
}

}  // namespace segnav::sim::env
