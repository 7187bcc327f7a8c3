// `segnav experiment embodiment --part downstream`: the embodiment paper's Table 3 in our world.
// Each of the five tasks is trained with the same schedule twice, its encoder starting from the SAC
// PointGoal checkpoint ("pretrained") and from scratch, over `seeds` seeds; the final network of
// every run is measured once on the val scenes' dataset (no selection). The table gives mean and
// standard deviation over the seeds beside the paper's numbers, and the total wall time.
//
// Datasets are generated under data_dir when missing (or when their index disagrees with the
// request); every finished run is kept as runs_dir/<task>_<init>[_frozen]_seed<k>.json, and a run whose
// file holds the same config is not trained again (an interrupted experiment continues).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/core/result_tables.h"
#include "models/downstream/downstream_config.h"

namespace segnav::models::downstream {

struct DownstreamDataSizes {
  // Scaled to this machine from the paper's 40,960 / 20,480 pose pairs, 40k / 20k depth and normal
  // frames and 12k / 4k clips (Table 1).
  int pose_train = 4096, pose_val = 1024;
  int geometry_train = 4096, geometry_val = 1024;
  int motion_train = 1024, motion_val = 256;
  int width = 64, height = 64;
  std::uint64_t seed = 0;
};

struct DownstreamExperimentRequest {
  DownstreamConfig schedule;  // everything but task, init, seed and the data folders
  std::vector<std::string> tasks = {"pose", "depth", "normal", "optical_flow", "scene_flow"};
  std::vector<std::string> inits = {"scratch", "pretrained"};
  int seeds = 3;
  DownstreamDataSizes data;
  std::string data_dir = "data/downstream";
  std::string runs_dir = "out/experiments/downstream";
  int threads = 2;
  std::string device = "cpu";
};

struct DownstreamExperimentResult {
  nlohmann::json json;
  std::string markdown;
  std::vector<ResultTable> tables;  // the Markdown's tables as data
};

// The dataset folder for a kind and split ("<data_dir>/<kind>_<split>"), generated when missing
// or different from the request.
std::string ensure_downstream_dataset(const DownstreamExperimentRequest& request, sim::dataset::DownstreamKind kind,
                                      const std::string& split, const std::function<void(const std::string&)>& log);

DownstreamExperimentResult run_downstream_experiment(const DownstreamExperimentRequest& request,
                                                     const std::function<void(const std::string&)>& log);
// The section "experiment embodiment downstream" of a results page (docs/results/embodiment.md),
// or "... downstream frozen" for a run whose encoder stays fixed.
void write_downstream_into_readme(const std::string& path, const std::string& markdown, bool frozen);

}  // namespace segnav::models::downstream
