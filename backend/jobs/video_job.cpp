// The "render-video" job kind: a stored episode's video (media/episode_video.h), rendered in a
// short child job so the server stays responsive. It reads the episode from the job store,
// reports "progress" metrics (frames written of frames in all) and ends with one "video" metric
// naming the file, which GET /api/jobs/{id}/videos/{file} serves.
#include <filesystem>

#include "backend/jobs/builtin_kinds.h"
#include "backend/jobs/job_context.h"
#include "backend/media/episode_video.h"
#include "backend/media/stored_episode.h"

namespace segnav::backend::jobs {
namespace {

int run_render_video(JobContext& job) {
  const auto& c = job.config();
  const auto source = c["job"].get<std::int64_t>();
  const auto stored = media::load_stored_episode(job.data_dir(), source, c["scene"].get<std::string>(),
                                                 c["episode"].get<std::string>());
  media::EpisodeVideoOptions options;
  const std::string layout = c["layout"].get<std::string>();
  if (!layout.empty()) options.layout = media::parse_video_layout(layout);
  options.fps = c["fps"].get<double>();
  options.width = c["width"].get<int>();
  const std::string scene = stored.trajectory.value("scene_id", std::string());
  const std::string episode = c["episode"].get<std::string>();
  const std::string name = media::episode_video_name(scene, episode, c["format"].get<std::string>());
  const auto path = std::filesystem::path(media::job_video_dir(job.data_dir(), job.job_id())) / name;
  job.log("rendering episode " + episode + " (" + scene + ") of job " + std::to_string(source) + " into " + name);
  media::ReplayRenderer renderer(job.data_dir());
  const int frames = media::write_episode_video(renderer, stored.job.config, stored.trajectory, path.string(), options,
                                                [&](int done, int total) {
                                                  if (job.stop_requested()) throw Error("stopped");
                                                  job.metric("progress", done, {{"frames", done}, {"total", total}});
                                                });
  job.metric("video", frames,
             {{"file", name}, {"frames", frames}, {"job", source}, {"scene_id", scene}, {"episode_id", episode},
              {"url", "/api/jobs/" + std::to_string(job.job_id()) + "/videos/" + name}});
  job.log("wrote " + name + ": " + std::to_string(frames) + " frames");
  return 0;
}

}  // namespace

void register_video_job(JobKindRegistry& registry) {
  JobKind kind;
  kind.name = "render-video";
  kind.description =
      "Write a stored episode's video (segnav replay): its steps rendered again from the stored poses, the chosen panels "
      "side by side over a caption with the step, action and outcome.";
  std::string panels;
  for (const auto& p : media::video_panels()) panels += (panels.empty() ? "" : ", ") + p;
  kind.fields = {
      {"job", "integer", 1, "the job whose episode it is", 1, 1e15, {}},
      {"episode", "string", "", "the episode id", {}, {}, {}},
      {"scene", "string", "", "the episode's scene (needed only when the id was kept in several)", {}, {}, {}},
      {"layout", "string", "", "panels side by side, comma-separated, of " + panels +
                                   " (empty: rgb, goal_mask, map and the stored predicted and baseline masks)",
       {}, {}, {}, [](const nlohmann::json& v) {
         if (!v.get<std::string>().empty()) media::parse_video_layout(v.get<std::string>());
       }},
      {"format", "enum", "mp4", "file format: mp4 (H.264), gif or webp (animated, for slides), avi (Motion JPEG)", {}, {},
       {"mp4", "gif", "webp", "avi"}},
      {"fps", "number", 10.0, "frames (steps) per second", 0.5, 60, {}},
      {"width", "integer", 0, "width of the whole video, pixels (0: 256 per panel)", 0, 4096, {}},
  };
  // The episode must be kept by its job: refused at submit, naming what the job keeps.
  kind.complete = [](nlohmann::json& config, const std::string& data_dir) {
    if (config["episode"].get<std::string>().empty())
      throw ConfigError("config.episode", "config.episode: give the id of an episode the job keeps");
    try {
      media::load_stored_episode(data_dir, config["job"].get<std::int64_t>(), config["scene"].get<std::string>(),
                                 config["episode"].get<std::string>());
    } catch (const Error& e) {
      throw ConfigError("config.episode", std::string("config.episode: ") + e.what());
    }
  };
  kind.run = run_render_video;
  registry.add(std::move(kind));
}

}  // namespace segnav::backend::jobs
