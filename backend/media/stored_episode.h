// A stored episode read from a data folder's job store: the job (for its task camera and scenes)
// and one of its kept trajectories, and where its videos go (DATA/videos/<job id>/).
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "backend/store/store.h"

namespace segnav::backend::media {

struct StoredEpisode {
  store::Job job;
  nlohmann::json trajectory;
};

// `scene_id` may be empty when the episode id names one kept trajectory. Throws segnav::Error
// saying what is missing: the store, the job, or the episode (with the episodes the job keeps).
StoredEpisode load_stored_episode(const std::string& data_dir, std::int64_t job_id, const std::string& scene_id,
                                  const std::string& episode_id);
StoredEpisode load_stored_episode(const store::Store& store, std::int64_t job_id, const std::string& scene_id,
                                  const std::string& episode_id);

// DATA/videos/<job id>: the folder the server serves a job's videos from.
std::string job_video_dir(const std::string& data_dir, std::int64_t job_id);
// A file name for an episode's video: "episode_<id>_<scene>.<extension>", with characters other
// than letters, digits, '-', '_' and '.' replaced by '_'.
std::string episode_video_name(const std::string& scene_id, const std::string& episode_id, const std::string& extension);

}  // namespace segnav::backend::media
