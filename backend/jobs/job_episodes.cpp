#include "backend/jobs/job_episodes.h"

#include <algorithm>
#include <filesystem>

#include "backend/jobs/job_context.h"
#include "sims/core/check.h"
#include "sims/env/evaluation.h"
#include "sims/env/scene_library.h"
#include "sims/scene/scene_orientation.h"

namespace segnav::backend::jobs {

sim::task::TaskConfig job_task_config(const nlohmann::json& c) {
  auto task = sim::task::TaskConfig::for_kind(sim::task::task_kind_from_name(c["task"].get<std::string>()));
  task.camera.width = c["width"].get<int>();
  task.camera.height = c["height"].get<int>();
  task.validate();
  return task;
}

std::string data_episodes_file(const std::string& data_dir, const std::string& file, const std::string& field) {
  SEGNAV_CHECK(file.find("..") == std::string::npos && file.find('/') == std::string::npos,
               field + " must be a file name under DATA/episodes, got '" + file + "'");
  return (std::filesystem::path(data_dir) / "episodes" / file).string();
}

sim::env::SceneSearch job_scene_search(const nlohmann::json& config, const std::string& data_dir) {
  sim::env::SceneSearch search;
  search.scene_dir = (std::filesystem::path(data_dir) / "scenes").string();
  search.load.up = config.value("up", std::string());
  search.load.front = config.value("front", std::string());
  return search;
}

sim::env::SceneSearch job_scene_search(const JobContext& job) { return job_scene_search(job.config(), job.data_dir()); }

sim::task::EpisodeDataset job_episodes(JobContext& job, const sim::task::TaskConfig& task) {
  const auto& c = job.config();
  sim::task::EpisodeDataset dataset;
  const std::string file = c["episodes_file"].get<std::string>();
  if (!file.empty()) {
    dataset = sim::task::read_episodes(data_episodes_file(job.data_dir(), file));
  } else {
    job.log("generating " + std::to_string(c["episodes"].get<int>()) + " " + sim::task::task_kind_name(task.kind) +
            " episodes over scene set " + c["scenes"].get<std::string>());
    std::vector<std::string> skipped;
    sim::env::DatasetRequest request;
    request.scenes = c["scenes"].get<std::string>();
    request.count = c["episodes"].get<int>();
    request.seed = static_cast<std::uint64_t>(c["seed"].get<int>());
    request.threads = c["threads"].get<int>();
    request.search = job_scene_search(job);
    dataset = sim::env::generate_dataset(
        task, request,
        [&](int done, int total) {
          job.log("generated episodes for " + std::to_string(done) + "/" + std::to_string(total) + " scenes");
          if (job.stop_requested()) throw Error("stopped while generating episodes");
        },
        &skipped);
    for (const auto& s : skipped) job.log("skipped scene " + s);
  }
  job.log(std::to_string(dataset.episodes.size()) + " episodes");
  return dataset;
}

void check_episode_source_fields(std::vector<FieldSpec>& fields) {
  auto& scenes = field_named(fields, "scenes");
  scenes.check = [](const nlohmann::json& v) {
    const auto spec = v.get<std::string>();
    if (sim::env::is_scene_set(spec)) sim::env::scene_set(spec);
    SEGNAV_CHECK(!spec.empty(), "unknown scene set '': use train, val or test (optionally :N), or a scene file, "
                                "folder or list under DATA/scenes");
    SEGNAV_CHECK(spec.find("..") == std::string::npos, "a scene path under DATA/scenes must not contain '..'");
  };
  scenes.check_in_data = [](const nlohmann::json& v, const std::string& data_dir) {
    const auto spec = v.get<std::string>();
    if (sim::env::is_scene_set(spec)) return;
    std::error_code ec;
    SEGNAV_CHECK(std::filesystem::exists(std::filesystem::path(data_dir) / "scenes" / spec, ec),
                 "unknown scene set '" + spec + "': not train, val or test (optionally :N), and DATA/scenes/" + spec +
                     " does not exist");
  };
  for (const char* axis : {"up", "front"})
    field_named(fields, axis).check = [axis](const nlohmann::json& v) {
      if (!v.get<std::string>().empty()) sim::parse_axis(v.get<std::string>(), axis);
    };
}

std::string server_path(const nlohmann::json& value, const char* field) {
  namespace fs = std::filesystem;
  const auto path = value.get<std::string>();
  SEGNAV_CHECK(path.find("..") == std::string::npos, std::string(field) + " must not contain '..'");
  if (path.empty() || fs::path(path).is_absolute() || fs::exists(path)) return path;
  // A shipped file named from the source tree's root (models/checkpoints/..., models/configs/...).
  const auto shipped = fs::path(SEGNAV_REFERENCE_CHECKPOINTS).parent_path().parent_path() / path;
  return fs::exists(shipped) ? shipped.string() : path;
}

}  // namespace segnav::backend::jobs
