// `segnav experiment world`: the premises both papers' methods rest on, measured in houses
// (val-house, val-house-atypical) and, for contrast, in apartments (val, val-atypical), from
// shipped checkpoints, each number with a 95 % interval (bootstrap over scenes):
//   1. the world stays solvable: the shortest-path follower on ObjectGoal and ObjectNav;
//   2. perception is hard: the single-frame segmenter's goal mIoU along the follower's trajectories
//      (and the colour-only floor its checkpoint carries);
//   3. perception costs navigation: the GoalReacher RNN on ground-truth against predicted goal masks,
//      paired per episode (SegDT's premise);
//   4. layout is informative, and misleads where objects are misplaced: the layout-guided exploring
//      oracles against the layout-free ones on ObjectNav, paired, and the layout-guided oracle on
//      misplaced goals against itself on typical scenes (L-sTDE's premise).
// Torch-free interface.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "models/core/result_tables.h"

namespace segnav::models::world {

// One world's scene sets and the checkpoints trained in it.
struct WorldSpec {
  std::string name;          // "houses", "apartments"
  std::string val;           // typical scenes: ObjectGoal and ObjectNav episodes
  std::string atypical;      // scenes with misplaced objects (misplaced-goal ObjectNav episodes)
  std::string segmenter;     // single-frame segmenter trained on this world's frames
  std::string goalreacher;   // GoalReacher trained in this world with ground-truth masks
  std::string prior_scenes;  // the layout oracles' prior is counted over these training scenes
};

struct WorldExperimentRequest {
  WorldSpec houses{"houses", "val-house", "val-house-atypical", "models/checkpoints/segmenter_house.pt",
                   "models/checkpoints/goalreacher_house.pt", "train-house:50"};
  WorldSpec apartments{"apartments", "val", "val-atypical", "models/checkpoints/segmenter.pt",
                       "models/checkpoints/goalreacher.pt", "train:50"};
  bool with_apartments = true;  // the contrast column
  // One task definition per task for both worlds: an object's view points must see it
  // (docs/results/houses.md, "Episodes").
  std::string objectgoal_config = "models/configs/task_objectgoal_house.json";
  std::string objectnav_config = "models/configs/task_objectnav_house.json";
  int episodes = 200;  // per split, generated with seed 0 (ObjectGoal balanced over goal categories)
  int envs = 8;
  int threads = 2;
  std::string device = "cpu";
};

struct WorldExperimentResult {
  nlohmann::json json;   // every run's metrics (per episode) and the premises' numbers
  std::string markdown;  // the premises table and the runs behind it
  std::vector<ResultTable> tables;  // the Markdown's tables as data
};

// Throws segnav::Error naming a missing checkpoint, config or scene set before anything runs.
WorldExperimentResult run_world_experiment(const WorldExperimentRequest& request,
                                           const std::function<void(const std::string&)>& progress = {});

// Replaces the page's "experiment world" section (sims/core/marked_section.h) with `markdown`.
void write_world_into_page(const std::string& path, const std::string& markdown);

}  // namespace segnav::models::world
