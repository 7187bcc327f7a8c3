// `segnav experiment segdt`: SegDT's Tables 1-3 re-run in this world from shipped checkpoints on
// one ObjectGoal episode set (200 val episodes by default). Table 1: random, the follower, the RNN
// (GoalReacher) and SegDT on ground-truth and on predicted goal masks, and the online phase's
// start and end on predicted masks. Table 2: goal mIoU of the single-frame segmenter and of SegDT
// along the follower's trajectories and along each run's successful ones (per-episode IoU,
// averaged over episodes, as the paper), with the SegDT policy on ground-truth, single-frame and
// its own masks. Table 3: offline-only SegDT cloned from the follower vs from the RNN. Every rate
// carries a 95 % interval (bootstrap over scenes), and the differences the tables are read for
// (SegDT vs the RNN on predicted masks, online vs offline SegDT, SegDT vs single-frame mIoU) are
// paired per episode with their own intervals.
// Torch-free interface.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "models/core/result_tables.h"

namespace segnav::models::segdt {

struct SegDTExperimentRequest {
  // "apartments": the val scenes and ObjectGoal task. "houses": the val-house scenes, the houses'
  // ObjectGoal task (view points that see their object, house_task_config) and, for every
  // checkpoint left at its apartment default, its house counterpart (with_world_defaults).
  std::string world = "apartments";
  std::string house_task_config = "models/configs/task_objectgoal_house.json";
  std::string episodes_file;  // empty: generate `episodes` ObjectGoal episodes on the world's val scenes (seed 0)
  int episodes = 200;
  bool balanced = true;  // generated episodes: equal numbers per goal category, as the paper's splits
  std::string segdt = "models/checkpoints/segdt.pt";  // the shipped SegDT (Tables 1 and 2)
  // The online phase's start and end, each a Table 1 row, and what the online phase adds
  // (either absent: neither row).
  std::string segdt_offline = "models/checkpoints/segdt_offline.pt";
  std::string segdt_online = "models/checkpoints/segdt_online.pt";
  // Table 3 compares two offline clones trained alike (same config, same number of steps): from
  // the follower and from the RNN. Either may be absent (its row says so).
  std::string segdt_spf = "models/checkpoints/segdt_spf.pt";
  std::string segdt_rnn_table3 = "models/checkpoints/segdt_600.pt";
  std::string goalreacher = "models/checkpoints/goalreacher.pt";
  std::string segmenter = "models/checkpoints/segmenter.pt";
  // The learned agents' (RNN and SegDT) stop rule: 0 takes the most likely action; above 0 they
  // stop only when stop's probability is at least this (policy::pick_actions).
  float stop_confidence = 0.f;
  int envs = 8;
  int threads = 2;
  std::string device = "cpu";
};

// The request with its world's defaults: in houses each checkpoint still at its apartment default
// becomes the house file (segdt_house*.pt, goalreacher_house.pt, segmenter_house.pt). The shipped
// house SegDT is the two-phase model, so the online phase's end is segdt_house.pt itself and its
// row repeats that run. Throws segnav::Error for an unknown world.
SegDTExperimentRequest with_world_defaults(SegDTExperimentRequest request);
bool is_house_world(const SegDTExperimentRequest& request);

struct SegDTExperimentResult {
  nlohmann::json json;   // every row with its numbers, intervals and the inputs
  std::string markdown;  // the three tables
  std::vector<ResultTable> tables;  // the Markdown's tables as data
};

SegDTExperimentResult run_segdt_experiment(const SegDTExperimentRequest& request,
                                           const std::function<void(const std::string&)>& progress = {});

// Replaces the text between "<!-- segnav experiment segdt: begin -->" and its "end" marker in the
// file at `path` with `markdown` (the section "experiment segdt --stop-confidence" for a run with
// a stop rule, "experiment segdt --world houses" for the houses); throws segnav::Error naming the
// file when a marker is missing.
void write_into_readme(const std::string& path, const std::string& markdown, bool with_stop_rule = false,
                       bool houses = false);

}  // namespace segnav::models::segdt
