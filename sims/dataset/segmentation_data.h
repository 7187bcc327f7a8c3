// Data for training and evaluating semantic segmenters over the mpcat40 categories, torch-free:
// rendered RGB + semantic frames from the scene sets (written once to shards, read back whole),
// the SegDT evaluation frames (the observations of shortest-path-follower trajectories). The
// metrics are in sims/task/confusion_matrix.h, the colour-only floor in colour_classifier.h.
// Shards and the index are segmentation_shards.cpp; generation is segmentation_generation.cpp.
//
// It reads scenes and episodes through sims/env and writes only under the folder it is given.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/task/confusion_matrix.h"
#include "sims/task/episode.h"
#include "sims/task/task_config.h"

namespace segnav::sim::dataset {

// One rendered view. Semantic ids are mpcat40 0..40; pixels that hit nothing, and unlabeled
// surfaces (mpcat40 41), are void (0), which no metric counts.
struct SegFrame {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;       // H*W*3, row-major, top row first
  std::vector<std::uint8_t> semantic;  // H*W, mpcat40 ids
  int goal_category = -1;              // the episode's goal for trajectory frames, else -1
  std::string scene_id;
};

// Frames spread evenly over the scenes of a scene set; each scene is loaded once. A frame is seen
// either from a random navigable pose of the scene's largest island with a random yaw, or along
// the shortest-path follower's trajectory of a sampled ObjectGoal episode (one frame per follower
// action, the observation it acted on). The camera is the ObjectGoal task's (79° hfov, 0.88 m up,
// pitch 0) at the requested resolution.
struct SegDatasetRequest {
  std::string scenes = "train";     // train | val | test, optionally :N
  int count = 20000;                // frames in all
  int width = 64, height = 64;
  std::uint64_t seed = 0;           // the same seed gives the same bytes at any thread count
  int threads = 2;                  // scenes rendered side by side; 0 = all cores
  float trajectory_fraction = 0.5f; // of the frames, taken along follower trajectories
  int frames_per_shard = 2048;
};

// Writes out_dir/index.json and out_dir/shard_NNNNN.bin (the folder is created if missing; a
// dataset already there is replaced). Frames are stored scene by scene, each scene's trajectory
// frames first; a scene that cannot host an episode contributes random-pose frames only.
// progress(frames done, total) is called after every scene. The index is written last: a folder
// without one is incomplete.
void write_segmentation_dataset(const SegDatasetRequest& request, const std::string& out_dir,
                                const std::function<void(int done, int total)>& progress = {});

// A dataset held in memory whole (20k frames at 64x64 take about 330 MB).
class SegmentationDataset {
 public:
  // Reads a folder written by write_segmentation_dataset. Throws segnav::Error naming the file
  // on a missing index, a wrong format or version, a truncated or corrupt shard, or frames whose
  // size or count disagrees with the index.
  static SegmentationDataset open(const std::string& dir);
  // Frames already in memory (all of one size), e.g. spf_trajectory_frames' or a test's.
  static SegmentationDataset from_frames(std::vector<SegFrame> frames);

  int size() const { return static_cast<int>(frames_.size()); }
  int width() const { return width_; }
  int height() const { return height_; }
  const SegFrame& frame(int i) const { return frames_.at(static_cast<std::size_t>(i)); }
  // Pixels per semantic id 0..40 over all frames (class weights, sanity checks).
  const std::array<long long, 41>& category_pixels() const { return category_pixels_; }

 private:
  int width_ = 0, height_ = 0;
  std::vector<SegFrame> frames_;
  std::array<long long, 41> category_pixels_{};
};

// The SegDT evaluation protocol ("SPF trajectories"): every episode replayed by the
// shortest-path follower, keeping the observation of every step the follower acted on. An
// episode of S steps (its EpisodeOutcome::steps, the final stop included) gives S frames: the
// start view and the view after each step but the last. With max_frames_per_episode > 0 a longer
// episode keeps that many, evenly spaced and the start view first. Frames come in episode order,
// then step order, and do not depend on `threads`. The task renders RGB whatever its rgb flag.
std::vector<SegFrame> spf_trajectory_frames(const task::TaskConfig& task, const std::vector<task::Episode>& episodes,
                                            const std::string& scene_dir, int threads,
                                            int max_frames_per_episode = 0);

}  // namespace segnav::sim::dataset
