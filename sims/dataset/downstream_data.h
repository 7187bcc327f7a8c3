// Data for the five downstream 3D tasks of the embodiment paper (Sec. 4.1-4.2), torch-free:
// relative camera pose (image pairs, 64 motion classes), depth and surface normals (single frames),
// optical flow and scene flow (4-frame clips, the flow from frame 4 to frame 5). Rendered from the
// scene sets (train scenes for training, val scenes for evaluation), written once to shards, read
// back whole.
//
// Three dataset kinds, as the paper generates them: "pose" (pairs), "geometry" (depth and normals
// together) and "motion" (optical and scene flow together).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sims/render/camera.h"

namespace segnav::sim::render {
struct Frame;
}

namespace segnav::sim::dataset {

enum class DownstreamKind { kPose, kGeometry, kMotion };
DownstreamKind downstream_kind_from_string(const std::string& name);  // pose | geometry | motion
const char* downstream_kind_name(DownstreamKind kind);

// ---- relative camera pose labels ----
// The embodiment paper, Sec. 4.1: the second camera moves by +-0.3 m on x, y and z and turns by
// +-15 degrees of yaw, pitch and roll: 2^6 = 64 classes. A class is a 6-bit string read x, y, z,
// yaw, pitch, roll from the most significant bit; bit 1 = the positive step (the paper's Fig. 4:
// "010100" is x -0.3 m, y +0.3 m, z -0.3 m, yaw +15, pitch -15, roll -15). Translation is in the
// first camera's frame: x right, y up, z forward (along its optical axis).
inline constexpr int kPoseClasses = 64;
inline constexpr float kPoseStepM = 0.3f;       // the paper's +-0.3 m
inline constexpr float kPoseStepDeg = 15.f;     // the paper's +-15 degrees

struct RelativeMotion {
  float x = 0, y = 0, z = 0;            // metres, first camera's frame
  float yaw = 0, pitch = 0, roll = 0;   // radians, added to the first camera's angles
};
RelativeMotion pose_class_motion(int label);     // 0..63; throws on anything else
int pose_motion_class(const RelativeMotion& m);  // the class whose signs match m (zero is negative)
std::string pose_class_bits(int label);          // "010100"
// The second camera of a pair.
render::CameraPose apply_motion(const render::CameraPose& first, const RelativeMotion& motion);

// ---- generation ----
struct DownstreamRequest {
  DownstreamKind kind = DownstreamKind::kGeometry;
  std::string scenes = "train";      // train | val | test, optionally :N
  int count = 4096;                  // samples (pairs, frames or clips)
  int width = 64, height = 64;       // the SAC encoder's 64 x 64 RGB by default
  float hfov_deg = 79.f;             // PointGoal's camera (TaskConfig::pointgoal)
  float camera_height = 0.88f;
  // Depth is clipped to [0, depth_max_m] and divided by it. The paper clips at 0.5 m (Sec. 4.1);
  // from a camera 0.88 m up in our apartments almost no pixel is nearer than that, so the literal
  // value gives a constant map. The same operation over a range our scenes fill is the default.
  float depth_max_m = 5.f;
  // Motion clips: the camera moves at a constant velocity for 5 frames (so frames 1-4 tell the
  // motion from 4 to 5): a speed in [0, clip_speed_m] per frame in a random horizontal direction
  // and a turn in [-clip_turn_deg, clip_turn_deg] per frame.
  float clip_speed_m = 0.15f;
  float clip_turn_deg = 6.f;
  std::uint64_t seed = 0;            // the same seed gives the same bytes at any thread count
  int threads = 2;                   // scenes rendered side by side; 0 = all cores
  int samples_per_shard = 512;
  void validate() const;             // throws segnav::Error naming the bad field
};

// One sample. Images are H*W*3 uint8 RGB, row-major, top row first; maps are per pixel.
struct DownstreamSample {
  std::string scene_id;
  std::vector<std::vector<std::uint8_t>> frames;  // pose: 2, geometry: 1, motion: the 4 input frames
  std::vector<render::CameraPose> poses;  // the cameras: pose 2, geometry 1, motion 5 (frames 1-5)
  int pose_label = -1;                  // pose: 0..63
  std::vector<float> depth;             // geometry: H*W, clipped and normalised to [0, 1]
  std::vector<float> normal;            // geometry: 3*H*W (per pixel x, y, z), camera frame (x right,
                                        // y up, z towards the camera), unit
  std::vector<float> optical_flow;      // motion: 2*H*W, frame 4 -> 5 in NDC ((du, dv) * 2 / (W, H)), clipped to [-1, 1]
  std::vector<float> scene_flow;        // motion: 3*H*W, metres, a point's camera-frame position in
                                        // frame 5 minus in frame 4, clipped to [-1, 1]
  std::vector<std::uint8_t> valid;      // geometry, motion: H*W, 1 where the target is defined (a hit;
                                        // for flow, a hit that lies in front of frame 5's camera)
};

// The targets of a sample from renders, as the generator computes them. Geometry: depth, normal
// and valid from a frame rendered with depth and normals at `pose`. Motion: optical_flow,
// scene_flow and valid from frame 4's depth (metres, 0 = no hit) and the poses of frames 4 and 5.
void set_geometry_targets(const render::Frame& frame, const render::CameraPose& pose, float depth_max_m,
                          DownstreamSample& sample);
void set_motion_targets(const render::CameraSpec& spec, const render::CameraPose& frame4,
                        const std::vector<float>& depth4, const render::CameraPose& frame5,
                        DownstreamSample& sample);

// Writes out_dir/index.json and out_dir/shard_NNNNN.bin (replacing a dataset already there);
// samples are spread evenly over the scenes. progress(done, total) after every scene.
void write_downstream_dataset(const DownstreamRequest& request, const std::string& out_dir,
                              const std::function<void(int done, int total)>& progress = {});

// A dataset held in memory whole.
class DownstreamDataset {
 public:
  // Throws segnav::Error naming the file on a missing index, a wrong format or version, a
  // truncated or corrupt shard, or samples whose size or count disagrees with the index.
  static DownstreamDataset open(const std::string& dir);
  DownstreamKind kind() const { return kind_; }
  int size() const { return static_cast<int>(samples_.size()); }
  int width() const { return width_; }
  int height() const { return height_; }
  float depth_max_m() const { return depth_max_m_; }
  const DownstreamSample& sample(int i) const { return samples_.at(static_cast<std::size_t>(i)); }
  const std::string& scenes() const { return scenes_; }

 private:
  DownstreamKind kind_ = DownstreamKind::kGeometry;
  int width_ = 0, height_ = 0;
  float depth_max_m_ = 0;
  std::string scenes_;
  std::vector<DownstreamSample> samples_;
};

}  // namespace segnav::sim::dataset
