#include "models/sac/sac_selection.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <sstream>

#include "models/core/checkpoint.h"
#include "models/core/torch_runtime.h"
#include "models/sac/sac_evaluation.h"
#include "sims/core/check.h"
#include "sims/task/intervals.h"

namespace segnav::models::sac {

namespace {

double mean_of(const nlohmann::json& m) { return m["mean"].is_null() ? -1.0 : m["mean"].get<double>(); }

}  // namespace

std::vector<std::string> list_snapshots(const std::string& folder) {
  namespace fs = std::filesystem;
  SEGNAV_CHECK(fs::is_directory(folder), "snapshot folder " + folder + ": not a folder");
  std::vector<std::pair<long long, std::string>> found;
  for (const auto& entry : fs::directory_iterator(folder)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".pt") continue;
    const auto path = entry.path().string();
    found.emplace_back(read_checkpoint_meta(path, "").updates, path);
  }
  SEGNAV_CHECK(!found.empty(), "snapshot folder " + folder +
                                   ": no .pt files (train with train.snapshot_every > 0 to keep snapshots)");
  std::sort(found.begin(), found.end());
  std::vector<std::string> out;
  for (auto& [updates, path] : found) out.push_back(std::move(path));
  return out;
}

SnapshotSelection select_snapshot(const SnapshotSelectionRequest& r,
                                  const std::function<void(const SnapshotScore&)>& on_score) {
  SEGNAV_CHECK(!r.checkpoints.empty(), "snapshot selection: no checkpoints given");
  SEGNAV_CHECK(r.episodes_per_scene >= 1, "snapshot selection: episodes per scene must be at least 1");
  const auto device = parse_device(r.device);
  SnapshotSelection selection;
  std::vector<sim::task::Episode> episodes;
  std::string episodes_task;
  for (const auto& path : r.checkpoints) {
    const auto started = std::chrono::steady_clock::now();
    const auto meta = read_checkpoint_meta(path, "");
    auto loaded = load_sac_policy(path);
    // One episode set for all: the first checkpoint's task defines it, and every other must agree.
    const auto task = loaded.config.task.to_json().dump();
    if (episodes.empty()) {
      episodes = sac_episodes(loaded.config, r.scenes, r.episodes_per_scene, r.seed, r.threads);
      episodes_task = task;
    }
    SEGNAV_CHECK(task == episodes_task, path + ": its task differs from " + r.checkpoints.front() +
                                            "'s, so the two cannot be scored on the same episodes");
    const auto result = evaluate_sac(loaded.policy, loaded.config, episodes, r.envs, r.threads, device);
    const auto scores = navigation_scores(result.outcomes, loaded.config.task.success_distance);
    SnapshotScore score;
    score.checkpoint = path;
    score.updates = meta.updates;
    score.env_steps = meta.step;
    score.success = scores.success;
    score.spl = scores.spl;
    score.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
    if (on_score) on_score(score);
    selection.scores.push_back(std::move(score));
  }
  selection.best = best_snapshot(selection.scores);
  return selection;
}

std::size_t best_snapshot(const std::vector<SnapshotScore>& scores) {
  std::size_t best = 0;
  for (std::size_t k = 1; k < scores.size(); ++k) {
    const double ds = mean_of(scores[k].spl) - mean_of(scores[best].spl),
                 dr = mean_of(scores[k].success) - mean_of(scores[best].success);
    if (ds > 0 || (ds == 0 && dr >= 0)) best = k;
  }
  return best;
}

nlohmann::json SnapshotSelection::to_json() const {
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& s : scores)
    rows.push_back({{"checkpoint", s.checkpoint}, {"updates", s.updates}, {"env_steps", s.env_steps},
                    {"success", s.success}, {"spl", s.spl}, {"seconds", s.seconds}});
  return {{"scores", rows}, {"best", scores.empty() ? nlohmann::json() : nlohmann::json(scores[best].checkpoint)}};
}

std::string SnapshotSelection::markdown() const {
  std::ostringstream md;
  md << "| updates | env steps | SR | SPL |\n|---|---|---|---|\n";
  for (std::size_t k = 0; k < scores.size(); ++k) {
    const auto& s = scores[k];
    const char* bold = k == best ? "**" : "";
    md << "| " << bold << s.updates << bold << " | " << s.env_steps << " | " << bold << sim::task::interval_cell(s.success) << bold
       << " | " << bold << sim::task::interval_cell(s.spl) << bold << " |\n";
  }
  return md.str();
}

}  // namespace segnav::models::sac
