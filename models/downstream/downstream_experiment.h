// `segnav experiment embodiment --part downstream`: the embodiment paper's Table 3 in our world.
// Each of the five tasks is trained with the same schedule twice, its encoder starting from the SAC
// PointGoal checkpoint ("pretrained") and from scratch, over `seeds` seeds; the final network of
// every run is measured once on the val scenes' dataset (no selection), and with `test` once more
// on the test scenes' dataset. Each cell is the mean over seeds with its 95 % interval (Student's
// t); pretrained − scratch is paired by seed. A task where both initialisations end within 5 % of
// the floor (one prediction for every sample) is "not learned", neither a win nor a loss.
//
// Datasets are generated under data_dir when missing (or when their index disagrees with the
// request). Every finished run is kept as runs_dir/<task>_<init>[_frozen]_seed<k>.json (the run
// records, committed under docs/results/runs/); a run is not trained again when its record's key
// matches: the config without its data folders (and, but for the flows, without the flows'
// fields), the encoder file's content hash, and the train and val datasets' generator parameters
// (their index without the shard list); with `test`, the record's test metric must also be on
// test data of the same parameters.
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
  int seeds = 5;
  DownstreamDataSizes data;  // the test split's sizes are val's
  // Also measure every run's final network on the test scenes' data (the test table). Nothing is
  // chosen from it; a kept run without a test measurement is trained again.
  bool test = false;
  // The scenes whose data the val table is measured on: "val", or a selection split
  // ("val-select", "val-house-select") when a choice is made (a schedule, a data size, a fusion);
  // nothing measured there is reported, and it cannot go with `test`.
  std::string measure_on = "val";
  std::string data_dir = "data/downstream";
  std::string runs_dir = "docs/results/runs/embodiment_downstream";
  int threads = 2;
  std::string device = "cpu";
};

struct DownstreamExperimentResult {
  nlohmann::json json;
  std::string markdown;
  std::vector<ResultTable> tables;  // the Markdown's tables as data
};

// The dataset folder for a kind and split (train | val | test | a selection split:
// "<data_dir>/<kind>_<split>"), generated when missing or different from the request.
std::string ensure_downstream_dataset(const DownstreamExperimentRequest& request, sim::dataset::DownstreamKind kind,
                                      const std::string& split, const std::function<void(const std::string&)>& log);

DownstreamExperimentResult run_downstream_experiment(const DownstreamExperimentRequest& request,
                                                     const std::function<void(const std::string&)>& log);
// The section "experiment embodiment downstream" of a results page (docs/results/embodiment.md),
// or "... downstream frozen" for a run whose encoder stays fixed.
void write_downstream_into_readme(const std::string& path, const std::string& markdown, bool frozen);

}  // namespace segnav::models::downstream
