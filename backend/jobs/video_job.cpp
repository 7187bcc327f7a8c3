// The "render-video" job kind: a stored episode's video (media/episode_video.h), rendered in a
// short child job so the server stays responsive. It reads the episode from the job store,
// reports "progress" metrics (frames written of frames in all) and ends with one "video" metric
// naming the file, which GET /api/jobs/{id}/videos/{file} serves.
#include <filesystem>

#include "backend/jobs/job_context.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/job_request.h"
#include "backend/media/episode_video.h"
#include "backend/media/stored_episode.h"

namespace segnav::backend::jobs {
namespace {

struct RenderVideoRequest {
  long long job = 1;
  std::string episode, scene, layout, format = "mp4";
  double fps = 10.0;
  int width = 0;
};

const FieldTable<RenderVideoRequest>& video_table() {
  using R = RenderVideoRequest;
  static const std::string layout_help = [] {
    std::string panels;
    for (const auto& p : media::video_panels()) panels += (panels.empty() ? "" : ", ") + p;
    return "panels side by side, comma-separated, of " + panels +
           " (empty: rgb, goal_mask, map and the stored predicted and baseline masks)";
  }();
  static const auto t = FieldTable<R>()
      .add("job", &R::job, "the job whose episode it is", {1, 1e15})
      .add("episode", &R::episode, "the episode id")
      .add("scene", &R::scene, "the episode's scene (needed only when the id was kept in several)")
      .add("layout", &R::layout, layout_help.c_str())
      .choice("format", &R::format, {"mp4", "gif", "webp", "avi"},
              "file format: mp4 (H.264), gif or webp (animated, for slides), avi (Motion JPEG)")
      .add("fps", &R::fps, "frames (steps) per second", {0.5, 60})
      .add("width", &R::width, "width of the whole video, pixels (0: 256 per panel)", {0, 4096});
  return t;
}

int run_render_video(JobContext& job) {
  const auto r = read_job_request(video_table(), job.config(), job.data_dir());
  const auto stored = media::load_stored_episode(job.data_dir(), r.job, r.scene, r.episode);
  media::EpisodeVideoOptions options;
  if (!r.layout.empty()) options.layout = media::parse_video_layout(r.layout);
  options.fps = r.fps;
  options.width = r.width;
  const std::string scene = stored.trajectory.value("scene_id", std::string());
  const std::string& episode = r.episode;
  const auto source = r.job;
  const std::string name = media::episode_video_name(scene, episode, r.format);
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
  kind.fields = job_fields(video_table());
  field_named(kind.fields, "layout").check = [](const nlohmann::json& v) {
    if (!v.get<std::string>().empty()) media::parse_video_layout(v.get<std::string>());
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
