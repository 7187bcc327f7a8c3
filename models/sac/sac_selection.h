// Choosing a SAC checkpoint on val: every snapshot a learner kept (train.snapshot_every) runs the
// same PointGoal episodes deterministically, and the one with the highest SPL is the pick (ties:
// the higher SR, then the later snapshot). SAC's returns are not monotone in the updates (a
// policy can be good at 8k updates and poor at 10k), so the last checkpoint is not the best one;
// the selection curve says by how much. Selection reads val only: test stays for the one final
// evaluation of the pick.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "models/sac/sac_evaluation.h"

namespace segnav::models::sac {

struct SnapshotSelectionRequest : SacEvaluationPlan {
  // Snapshots are chosen on the selection split (seeds no result reports), 16 scenes x 5.
  SnapshotSelectionRequest() {
    scenes = "val-select:16";
    episodes_per_scene = 5;
  }
  std::vector<std::string> checkpoints;  // learner checkpoints or exported policies
};

struct SnapshotScore {
  std::string checkpoint;
  long long updates = 0, env_steps = 0;
  nlohmann::json success, spl;  // mean with the 95 % cluster-bootstrap interval over scenes
  double seconds = 0;
};

struct SnapshotSelection {
  std::vector<SnapshotScore> scores;  // in the order given
  std::size_t best = 0;
  nlohmann::json to_json() const;
  std::string markdown() const;  // the selection curve, the pick in bold
};

// The checkpoints `folder` holds (*.pt), ordered by their update count; an error when none.
std::vector<std::string> list_snapshots(const std::string& folder);

SnapshotSelection select_snapshot(const SnapshotSelectionRequest& request,
                                  const std::function<void(const SnapshotScore&)>& on_score = {});

// The pick among scores: the highest mean SPL, then the highest SR; on a full tie the later
// snapshot (more training). A score without a mean counts below any that has one.
std::size_t best_snapshot(const std::vector<SnapshotScore>& scores);

}  // namespace segnav::models::sac
