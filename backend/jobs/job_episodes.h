// What the job kinds share: the task from a job config's task/width/height fields, the episodes
// from an episode file under DATA/episodes or generated over a scene set, and server-side paths.
#pragma once

#include <nlohmann/json.hpp>

#include "backend/jobs/job_kind.h"
#include "sims/env/scene_library.h"
#include "sims/task/episode.h"
#include "sims/task/task_config.h"

namespace segnav::backend::jobs {

class JobContext;

sim::task::TaskConfig job_task_config(const nlohmann::json& config);
// episodes_file (a file name under DATA/episodes) or, when empty, `episodes` generated over
// `scenes` with `seed` and `threads`; logs what it does and stops when the job is stopped.
sim::task::EpisodeDataset job_episodes(JobContext& job, const sim::task::TaskConfig& task);
// The path of an episode file named by a job config (a file name under DATA/episodes; '/' and
// '..' are refused).
std::string data_episodes_file(const JobContext& job, const std::string& file);
// Scene files of a job: ids relative to DATA/scenes (or absolute), loaded with the job's up/front.
sim::env::SceneSearch job_scene_search(const JobContext& job);
sim::env::SceneSearch job_scene_search(const nlohmann::json& config, const std::string& data_dir);
// Inserts the fields job_episodes reads besides seed and threads (scenes, episodes,
// episodes_file) after the "task" field, or at the end.
void add_episode_source_fields(std::vector<FieldSpec>& fields);
// A path on the server (checkpoint, config file) from a string field; '..' is refused. A relative
// path that does not exist from the server's folder but names a shipped file from the source
// tree's root (models/checkpoints/segdt.pt, models/configs/...) is that file.
std::string server_path(const nlohmann::json& value, const char* field);

}  // namespace segnav::backend::jobs
