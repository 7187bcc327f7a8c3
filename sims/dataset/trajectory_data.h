// Recorded navigation trajectories for behaviour cloning (SegDT's offline phase), torch-free: per
// step the observation (RGB, depth, semantics), the action taken, the teacher's action
// distribution and value, the previous action, the step index and the reward; per episode the
// scene, goal category and outcome. Written as zlib shards of whole episodes plus index.json,
// read back whole. What records them (a teacher policy in an environment) lives elsewhere.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace segnav::sim::dataset {

struct Trajectory {
  std::string scene_id, episode_id;
  int goal_category = -1;  // mpcat40 id
  int width = 0, height = 0, num_actions = 0;
  bool success = false;
  float spl = 0;
  // Per step t (steps() of them); images are row-major, top row first.
  std::vector<std::uint8_t> rgb;       // T x H x W x 3
  std::vector<float> depth;            // T x H x W metres (stored as millimetres, 0..65.535 m)
  std::vector<std::uint8_t> semantic;  // T x H x W mpcat40 ids 0..40 (unlabeled stored as 0)
  std::vector<std::int8_t> action;     // T: the action taken at t
  std::vector<std::int8_t> previous_action;  // T: -1 at t = 0
  std::vector<std::int16_t> step;      // T: the episode's step index of t
  std::vector<float> probs;            // T x num_actions: the teacher's action distribution
  std::vector<float> value;            // T: the teacher's value estimate (or the discounted return)
  std::vector<float> reward;           // T: reward received after the action at t

  int steps() const { return static_cast<int>(action.size()); }
  std::size_t pixels() const { return static_cast<std::size_t>(width) * static_cast<std::size_t>(height); }
  // Appends one step; sizes are checked against the trajectory's.
  void add_step(const std::uint8_t* rgb_hw3, const float* depth_hw, const std::uint8_t* semantic_hw, int action,
                int previous_action, int step_index, const float* action_probs, float value, float reward);
};


// Writes out_dir/shard_NNNNN.bin (episodes_per_shard episodes each) and index.json last; the
// folder is created, a dataset already there replaced. `meta` is stored in the index as is.
void write_trajectory_dataset(const std::vector<Trajectory>& trajectories, const std::string& out_dir,
                              const std::string& meta_json, int episodes_per_shard = 256);

// Reads a folder written by write_trajectory_dataset. Throws segnav::Error naming the file on a
// missing index, a foreign or truncated file, another version or counts that disagree.
struct TrajectoryDataset {
  std::vector<Trajectory> trajectories;
  std::string meta_json;
  int width = 0, height = 0, num_actions = 0;
  long long total_steps() const;
  static TrajectoryDataset open(const std::string& dir);
};

}  // namespace segnav::sim::dataset
