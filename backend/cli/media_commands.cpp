// segnav replay: a stored episode's video (episode_video.h) from a data folder's job store.
// segnav plot: a chart image of jobs' metrics from the same store (plot.h).
#include <CLI/CLI.hpp>
#include <filesystem>
#include <iostream>

#include "backend/cli/commands.h"
#include "backend/media/episode_video.h"
#include "backend/media/plot.h"
#include "backend/media/stored_episode.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

void add_replay(CLI::App& app) {
  auto* cmd = app.add_subcommand("replay", "write a stored episode's video: its steps rendered again from the stored "
                                           "poses, panels side by side over a caption (mp4, avi, gif, webp)");
  struct Options {
    std::string data = "data", scene, episode, out, layout, codec;
    std::int64_t job = 0;
    media::EpisodeVideoOptions video;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--data", o->data, "the server's data folder (its segnav.db and scenes)")->capture_default_str();
  cmd->add_option("--job", o->job, "the job whose episode it is")->required();
  cmd->add_option("--episode", o->episode, "the episode id (the job page's episode table lists them)")->required();
  cmd->add_option("--scene", o->scene, "the episode's scene, where the id was kept in several");
  cmd->add_option("--out", o->out, "the video file; its extension picks the format: .mp4 (H.264, else MPEG-4), .avi "
                                   "(Motion JPEG), .gif or .webp (animated, for slides)")
      ->required();
  std::string panels;
  for (const auto& p : media::video_panels()) panels += (panels.empty() ? "" : ",") + p;
  cmd->add_option("--layout", o->layout, "panels side by side, of " + panels +
                                             " (default: rgb,goal_mask,map with the stored predicted and baseline masks)");
  cmd->add_option("--fps", o->video.fps, "frames (steps) per second")->capture_default_str();
  cmd->add_option("--width", o->video.width, "width of the whole video, pixels (default: 256 per panel)");
  cmd->add_option("--codec", o->codec, "a FourCC instead of the extension's default (avc1, mp4v, MJPG)");
  cmd->callback([o] {
    if (!o->layout.empty()) o->video.layout = media::parse_video_layout(o->layout);
    o->video.codec = o->codec;
    const auto stored = media::load_stored_episode(o->data, o->job, o->scene, o->episode);
    media::ReplayRenderer renderer(o->data);
    const int frames = media::write_episode_video(renderer, stored.job.config, stored.trajectory, o->out, o->video);
    std::cout << "wrote " << o->out << ": " << frames << " frames of episode " << o->episode << " (job " << o->job << ")\n";
  });
}

void add_plot(CLI::App& app) {
  auto* cmd = app.add_subcommand("plot", "draw jobs' metric curves from the job store as a PNG or SVG figure, as the "
                                         "dashboard's charts draw them (raw faint, smoothed solid)");
  struct Options {
    std::string data = "data", kind = "train", out, title;
    std::vector<std::int64_t> jobs;
    std::vector<std::string> metrics;
    media::PlotSpec spec;
    int max_points = 2000;
  };
  auto o = std::make_shared<Options>();
  cmd->add_option("--data", o->data, "the server's data folder (its segnav.db)")->capture_default_str();
  cmd->add_option("--job", o->jobs, "a job to draw (repeat for several: one line per job and metric)")->required();
  cmd->add_option("--metric", o->metrics, "a metric key of the jobs' metrics (repeat or comma-separate for several)")
      ->required()
      ->delimiter(',');
  cmd->add_option("--kind", o->kind, "which metrics: train, episode or step")->capture_default_str();
  cmd->add_option("--out", o->out, "the figure: .png or .svg")->required();
  cmd->add_option("--smoothing", o->spec.smoothing, "EMA weight in [0, 1), as the page's slider (0: raw only)")
      ->capture_default_str();
  cmd->add_flag("--log", o->spec.log_y, "log-scaled y axis");
  cmd->add_option("--width", o->spec.width, "width, pixels")->capture_default_str();
  cmd->add_option("--height", o->spec.height, "height, pixels")->capture_default_str();
  cmd->add_option("--title", o->title, "title (default: the metrics, kind and jobs)");
  cmd->add_option("--max-points", o->max_points, "points per job, evenly spaced, as the page downsamples")
      ->capture_default_str();
  cmd->callback([o] {
    const auto db = std::filesystem::path(o->data) / "segnav.db";
    SEGNAV_CHECK(std::filesystem::exists(db), "no job store in " + o->data + " (" + db.string() + " is missing)");
    store::Store store(db.string(), true);
    auto spec = media::plot_of_jobs(store, o->jobs, o->metrics, o->kind, o->max_points);
    spec.smoothing = o->spec.smoothing;
    spec.log_y = o->spec.log_y;
    spec.width = o->spec.width;
    spec.height = o->spec.height;
    if (!o->title.empty()) spec.title = o->title;
    media::write_plot(spec, o->out);
    std::cout << "wrote " << o->out << ": " << spec.lines.size() << " lines, " << spec.width << "x" << spec.height << "\n";
  });
}

}  // namespace

void add_media_commands(CLI::App& app) {
  add_replay(app);
  add_plot(app);
}

}  // namespace segnav::backend::cli
