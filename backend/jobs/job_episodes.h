// What the job kinds share: the task from a job config's task/width/height fields, the episodes
// from an episode file under DATA/episodes or generated over a scene set, and server-side paths.
#pragma once

#include <nlohmann/json.hpp>

#include "backend/jobs/job_kind.h"
#include "sims/core/fields.h"
#include "sims/env/scene_library.h"
#include "sims/task/episode.h"
#include "sims/task/task_config.h"

namespace segnav::backend::jobs {

class JobContext;

sim::task::TaskConfig job_task_config(const nlohmann::json& config);
// episodes_file (a file name under DATA/episodes) or, when empty, `episodes` generated over
// `scenes` with `seed` and `threads`; logs what it does and stops when the job is stopped.
sim::task::EpisodeDataset job_episodes(JobContext& job, const sim::task::TaskConfig& task);
// The path of an episode file named by a job config's field `field` (a file name under
// DATA/episodes, `data_dir` being DATA; '/' and '..' are refused).
std::string data_episodes_file(const std::string& data_dir, const std::string& file,
                               const std::string& field = "episodes_file");
// Scene files of a job: ids relative to DATA/scenes (or absolute), loaded with the job's up/front.
sim::env::SceneSearch job_scene_search(const JobContext& job);
sim::env::SceneSearch job_scene_search(const nlohmann::json& config, const std::string& data_dir);
// The fields job_episodes reads besides task, seed and threads: where the episodes come from.
struct EpisodeSource {
  std::string scenes = "val";
  int episodes = 20;
  std::string episodes_file, up, front;
};
// Adds the episode source's fields to a kind's table, over the request's member `source`.
template <class R>
FieldTable<R>& add_episode_source(FieldTable<R>& t, EpisodeSource R::*source) {
  using E = EpisodeSource;
  return t
      .add("scenes", source, &E::scenes,
           "scenes of generated episodes: a set (train | val | test, their -atypical and -house variants, optionally "
           ":N), or a scene file, folder or list under DATA/scenes")
      .add("episodes", source, &E::episodes, "episodes generated over the scene set (when no episodes_file)", {1, 100000})
      .add("episodes_file", source, &E::episodes_file,
           "episode file under DATA/episodes (Habitat json.gz); empty: generate")
      .add("up", source, &E::up, "up axis of scene files (y | z | -z ...; empty: from their Habitat configs, else y)")
      .add("front", source, &E::front, "front axis of scene files (empty: +y for z up, else -z)");
}
// The episode source's checks a table cannot state, on a kind's fields: a scene set or a path
// under DATA/scenes that exists, axes that parse.
void check_episode_source_fields(std::vector<FieldSpec>& fields);
// A path on the server (checkpoint, config file) from a string field; '..' is refused. A relative
// path that does not exist from the server's folder but names a shipped file from the source
// tree's root (models/checkpoints/segdt.pt, models/configs/...) is that file.
std::string server_path(const nlohmann::json& value, const char* field);

}  // namespace segnav::backend::jobs
