// Downstream 3D-task samples generated from the scene sets: pose pairs, depth + normal frames and
// motion clips with their flow; kind names and the pose label codec.
#include "sims/dataset/downstream_data.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>

#include "sims/core/check.h"
#include "sims/dataset/downstream_shards.h"
#include "sims/dataset/scene_waves.h"
#include "sims/env/environment.h"
#include "sims/env/scene_library.h"
#include "sims/render/flow.h"
#include "sims/render/renderer.h"

namespace segnav::sim::dataset {

namespace {

constexpr float kPi = static_cast<float>(M_PI);
constexpr float kDegToRad = kPi / 180.f;
// Tries for one sample before a scene is declared unable to host the kind.
constexpr int kMaxAttempts = 1000;
// A pose pair's second camera must be this far clear of the geometry the first one sees it through.
constexpr float kPoseClearanceM = 0.1f;

float uniform(std::mt19937_64& rng, float lo, float hi) {
  // From the raw bits: identical on every standard library.
  return lo + (hi - lo) * static_cast<float>(rng() >> 40) / static_cast<float>(1ull << 24);
}

float clip(float v) { return std::clamp(v, -1.f, 1.f); }

struct ScenePlan {
  std::string scene_id;
  std::uint64_t seed = 0;
  int samples = 0;
};

// Samples spread evenly over the scenes, in scene order.
std::vector<ScenePlan> plan_scenes(const DownstreamRequest& r) {
  const auto ids = env::scene_ids(env::scene_set(r.scenes));
  const int used = std::min<int>(static_cast<int>(ids.size()), r.count);
  std::vector<ScenePlan> plans;
  for (int k = 0; k < used; ++k)
    plans.push_back({ids[static_cast<std::size_t>(k)], r.seed * 1000003 + static_cast<std::uint64_t>(k),
                     r.count / used + (k < r.count % used ? 1 : 0)});
  return plans;
}

// Makes the samples of one scene.
class SceneSampler {
 public:
  SceneSampler(const DownstreamRequest& r, env::SceneAssets& assets, std::uint64_t seed)
      : r_(r), assets_(assets), grid_(assets.path_finder->grid()), rng_(seed),
        spec_{r.width, r.height, r.hfov_deg, 0.01f, 10.f} {}

  DownstreamSample next() {
    DownstreamSample s;
    s.scene_id = assets_.scene_id;
    switch (r_.kind) {
      case DownstreamKind::kPose: pose(s); break;
      case DownstreamKind::kGeometry: geometry(s); break;
      case DownstreamKind::kMotion: motion(s); break;
    }
    return s;
  }

 private:
  Eigen::Vector3f random_camera_position() {
    return grid_.random_navigable_point(rng_, grid_.largest_island()) + Eigen::Vector3f(0, r_.camera_height, 0);
  }
  float random_yaw() { return uniform(rng_, -kPi, kPi); }

  // Nothing between a and b (nor within `margin` past b).
  bool clear(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float margin) const {
    const Eigen::Vector3f d = b - a;
    const float length = d.norm();
    if (length <= 0.f) return true;
    return !assets_.renderer->ray_caster().occluded(a, d / length, 0.f, length + margin);
  }

  [[noreturn]] void fail(const char* what) const {
    throw Error(std::string("no ") + what + " free of geometry after " + std::to_string(kMaxAttempts) + " tries");
  }

  std::vector<std::uint8_t> rgb(const render::CameraPose& pose) {
    assets_.renderer->render(spec_, pose, render::kOutputRgb, frame_);
    return frame_.rgb;
  }

  void pose(DownstreamSample& s) {
    for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
      const render::CameraPose first{random_camera_position(), random_yaw(), 0.f};
      const int label = static_cast<int>(rng_() % kPoseClasses);
      const render::CameraPose second = apply_motion(first, pose_class_motion(label));
      if (!clear(first.position, second.position, kPoseClearanceM)) continue;
      s.pose_label = label;
      s.frames = {rgb(first), rgb(second)};
      s.poses = {first, second};
      return;
    }
    fail("pose pair");
  }

  void geometry(DownstreamSample& s) {
    const render::CameraPose pose{random_camera_position(), random_yaw(), 0.f};
    assets_.renderer->render(spec_, pose, render::kOutputRgb | render::kOutputDepth | render::kOutputNormal, frame_);
    s.frames = {frame_.rgb};
    s.poses = {pose};
    set_geometry_targets(frame_, pose, r_.depth_max_m, s);
  }

  // Five poses at a constant velocity, every camera over navigable floor and the path clear.
  std::array<render::CameraPose, 5> clip_poses() {
    for (int attempt = 0; attempt < kMaxAttempts; ++attempt) {
      const Eigen::Vector3f start = random_camera_position();
      const float yaw = random_yaw();
      const float heading = uniform(rng_, -kPi, kPi);
      const float speed = uniform(rng_, 0.f, r_.clip_speed_m);
      const float turn = uniform(rng_, -r_.clip_turn_deg, r_.clip_turn_deg) * kDegToRad;
      const Eigen::Vector3f velocity(speed * std::cos(heading), 0.f, speed * std::sin(heading));
      std::array<render::CameraPose, 5> poses;
      bool ok = true;
      for (int k = 0; k < 5 && ok; ++k) {
        poses[static_cast<std::size_t>(k)] = {start + static_cast<float>(k) * velocity, yaw + static_cast<float>(k) * turn, 0.f};
        ok = grid_.is_navigable(poses[static_cast<std::size_t>(k)].position - Eigen::Vector3f(0, r_.camera_height, 0));
      }
      // The cameras lie on one line: one ray covers every step.
      if (ok && clear(poses[0].position, poses[4].position, 0.f)) return poses;
    }
    fail("motion clip");
  }

  void motion(DownstreamSample& s) {
    const auto poses = clip_poses();
    for (int k = 0; k < 3; ++k) s.frames.push_back(rgb(poses[static_cast<std::size_t>(k)]));
    assets_.renderer->render(spec_, poses[3], render::kOutputRgb | render::kOutputDepth, frame_);
    s.frames.push_back(frame_.rgb);
    s.poses.assign(poses.begin(), poses.end());
    set_motion_targets(spec_, poses[3], frame_.depth, poses[4], s);
  }

  const DownstreamRequest& r_;
  env::SceneAssets& assets_;
  const nav::NavGrid& grid_;
  std::mt19937_64 rng_;
  render::CameraSpec spec_;
  render::Frame frame_;
};

std::vector<DownstreamSample> scene_samples(const ScenePlan& plan, const DownstreamRequest& r) {
  try {
    env::SceneAssets assets(plan.scene_id, env::load_scene_by_id(plan.scene_id), task::TaskConfig::pointgoal());
    SceneSampler sampler(r, assets, plan.seed);
    std::vector<DownstreamSample> samples;
    samples.reserve(static_cast<std::size_t>(plan.samples));
    for (int i = 0; i < plan.samples; ++i) samples.push_back(sampler.next());
    return samples;
  } catch (const Error& e) {
    throw Error(plan.scene_id + ": " + e.what());
  }
}

}  // namespace

DownstreamKind downstream_kind_from_string(const std::string& name) {
  if (name == "pose") return DownstreamKind::kPose;
  if (name == "geometry") return DownstreamKind::kGeometry;
  if (name == "motion") return DownstreamKind::kMotion;
  throw Error("unknown downstream dataset kind '" + name + "' (pose | geometry | motion)");
}

const char* downstream_kind_name(DownstreamKind kind) {
  switch (kind) {
    case DownstreamKind::kPose: return "pose";
    case DownstreamKind::kGeometry: return "geometry";
    case DownstreamKind::kMotion: return "motion";
  }
  return "?";
}

// ---- pose labels ----

RelativeMotion pose_class_motion(int label) {
  SEGNAV_CHECK(label >= 0 && label < kPoseClasses,
               "pose label must be in 0..63, got " + std::to_string(label));
  auto step = [&](int bit, float size) { return (label >> (5 - bit)) & 1 ? size : -size; };
  const float turn = kPoseStepDeg * kDegToRad;
  return {step(0, kPoseStepM), step(1, kPoseStepM), step(2, kPoseStepM), step(3, turn), step(4, turn), step(5, turn)};
}

int pose_motion_class(const RelativeMotion& m) {
  int label = 0;
  for (float v : {m.x, m.y, m.z, m.yaw, m.pitch, m.roll}) label = 2 * label + (v > 0.f ? 1 : 0);
  return label;
}

std::string pose_class_bits(int label) {
  SEGNAV_CHECK(label >= 0 && label < kPoseClasses,
               "pose label must be in 0..63, got " + std::to_string(label));
  std::string bits(6, '0');
  for (int b = 0; b < 6; ++b)
    if ((label >> (5 - b)) & 1) bits[static_cast<std::size_t>(b)] = '1';
  return bits;
}

render::CameraPose apply_motion(const render::CameraPose& first, const RelativeMotion& m) {
  const render::CameraBasis basis(first);
  render::CameraPose second = first;
  second.position = first.position + m.x * basis.right + m.y * basis.up + m.z * basis.forward;
  second.yaw += m.yaw;
  second.pitch += m.pitch;
  second.roll += m.roll;
  return second;
}

// ---- targets ----

void set_geometry_targets(const render::Frame& frame, const render::CameraPose& pose, float depth_max_m,
                          DownstreamSample& s) {
  const render::CameraBasis basis(pose);
  const std::size_t n = frame.depth.size();
  SEGNAV_CHECK(frame.normal.size() == 3 * n, "geometry targets need a frame rendered with depth and normals");
  s.depth.assign(n, 0.f);
  s.normal.assign(3 * n, 0.f);
  s.valid.assign(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const float d = frame.depth[i];
    if (d <= 0.f) continue;  // nothing in range
    s.valid[i] = 1;
    s.depth[i] = std::min(d, depth_max_m) / depth_max_m;
    const Eigen::Vector3f w(frame.normal[3 * i], frame.normal[3 * i + 1], frame.normal[3 * i + 2]);
    // Camera frame: x right, y up, z towards the camera.
    const Eigen::Vector3f c = Eigen::Vector3f(w.dot(basis.right), w.dot(basis.up), -w.dot(basis.forward)).normalized();
    for (int k = 0; k < 3; ++k) s.normal[3 * i + k] = clip(c[k]);
  }
}

void set_motion_targets(const render::CameraSpec& spec, const render::CameraPose& frame4,
                        const std::vector<float>& depth4, const render::CameraPose& frame5, DownstreamSample& s) {
  const auto flow = render::compute_flow(spec, frame4, depth4, frame5);
  const std::size_t n = flow.valid.size();
  s.optical_flow.resize(2 * n);
  s.scene_flow.resize(3 * n);
  // Pixels to NDC, whose [-1, 1] spans the image (the paper's unit, Sec. 4.1).
  const float sx = 2.f / static_cast<float>(spec.width), sy = 2.f / static_cast<float>(spec.height);
  for (std::size_t i = 0; i < n; ++i) {
    s.optical_flow[2 * i] = clip(flow.optical[2 * i] * sx);
    s.optical_flow[2 * i + 1] = clip(flow.optical[2 * i + 1] * sy);
  }
  for (std::size_t i = 0; i < 3 * n; ++i) s.scene_flow[i] = clip(flow.scene[i]);  // metres, clipped to +-1 m
  s.valid = flow.valid;
}

// ---- generation ----

void DownstreamRequest::validate() const {
  auto check = [](bool ok, const std::string& message) { SEGNAV_CHECK(ok, "downstream dataset: " + message); };
  check(kind == DownstreamKind::kPose || kind == DownstreamKind::kGeometry || kind == DownstreamKind::kMotion,
        "kind must be pose, geometry or motion");
  check(!scenes.empty(), "scenes must name a scene set (train | val | test, optionally :N)");
  check(count >= 1, "count must be at least 1, got " + std::to_string(count));
  check(width >= 1 && width <= 4096 && height >= 1 && height <= 4096,
        "width and height must be 1..4096, got " + std::to_string(width) + "x" + std::to_string(height));
  check(hfov_deg > 0.f && hfov_deg < 180.f, "hfov_deg must be in (0, 180), got " + std::to_string(hfov_deg));
  check(camera_height > 0.f && camera_height < 5.f,
        "camera_height must be in (0, 5) metres, got " + std::to_string(camera_height));
  check(depth_max_m > 0.f && depth_max_m <= 10.f,
        "depth_max_m must be in (0, 10] metres (the camera's far plane), got " + std::to_string(depth_max_m));
  check(clip_speed_m >= 0.f && clip_speed_m <= 1.f,
        "clip_speed_m must be in [0, 1] metres per frame, got " + std::to_string(clip_speed_m));
  check(clip_turn_deg >= 0.f && clip_turn_deg <= 90.f,
        "clip_turn_deg must be in [0, 90] degrees per frame, got " + std::to_string(clip_turn_deg));
  check(threads >= 0, "threads must be 0 (all cores) or more, got " + std::to_string(threads));
  check(samples_per_shard >= 1, "samples_per_shard must be at least 1, got " + std::to_string(samples_per_shard));
}

void write_downstream_dataset(const DownstreamRequest& request, const std::string& out_dir,
                              const std::function<void(int, int)>& progress) {
  request.validate();
  const auto plans = plan_scenes(request);
  detail::DownstreamShardWriter writer(request, out_dir);
  detail::generate_in_waves(
      plans, request.threads, request.count, [&](const ScenePlan& plan) { return scene_samples(plan, request); },
      [&](DownstreamSample&& sample) { writer.add(std::move(sample)); }, progress);
  writer.finish();
}

}  // namespace segnav::sim::dataset
