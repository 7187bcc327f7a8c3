#include "backend/media/stored_episode.h"

#include <filesystem>

#include "sims/core/check.h"

namespace segnav::backend::media {

StoredEpisode load_stored_episode(const store::Store& store, std::int64_t job_id, const std::string& scene_id,
                                  const std::string& episode_id) {
  const auto job = store.job(job_id);
  SEGNAV_CHECK(job.has_value(), "job " + std::to_string(job_id) + " is not in the store");
  const auto kept = store.trajectories(job_id);
  std::string some, scenes;  // a few kept episodes, for the message; the scenes this id was kept in
  int matches = 0;
  for (const auto& t : kept) {
    if (t["episode_id"] == episode_id) {
      scenes += (scenes.empty() ? "" : ", ") + t["scene_id"].get<std::string>();
      matches += scene_id.empty() || t["scene_id"] == scene_id;
    }
    if (some.size() < 120) some += (some.empty() ? "" : ", ") + t["episode_id"].get<std::string>() + " (" + t["scene_id"].get<std::string>() + ")";
  }
  SEGNAV_CHECK(matches > 0, "job " + std::to_string(job_id) + " keeps no trajectory of episode " + episode_id +
                                (scene_id.empty() ? "" : " in scene " + scene_id) + "; it keeps " +
                                std::to_string(kept.size()) + " episodes" + (some.empty() ? "" : ": " + some + (kept.size() > 3 ? ", ..." : "")));
  SEGNAV_CHECK(!scene_id.empty() || matches == 1,
               "episode " + episode_id + " of job " + std::to_string(job_id) + " was kept in several scenes (" + scenes +
                   "); say which with the scene");
  return {*job, *store.trajectory(job_id, scene_id, episode_id)};
}

StoredEpisode load_stored_episode(const std::string& data_dir, std::int64_t job_id, const std::string& scene_id,
                                  const std::string& episode_id) {
  const auto db = std::filesystem::path(data_dir) / "segnav.db";
  SEGNAV_CHECK(std::filesystem::exists(db), "no job store in " + data_dir + " (" + db.string() + " is missing)");
  store::Store store(db.string(), true);
  return load_stored_episode(store, job_id, scene_id, episode_id);
}

std::string job_video_dir(const std::string& data_dir, std::int64_t job_id) {
  return (std::filesystem::path(data_dir) / "videos" / std::to_string(job_id)).string();
}

std::string episode_video_name(const std::string& scene_id, const std::string& episode_id, const std::string& extension) {
  std::string name = "episode_" + episode_id + "_" + std::filesystem::path(scene_id).filename().string();
  for (auto& c : name)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_' && c != '.') c = '_';
  return name + "." + extension;
}

}  // namespace segnav::backend::media
