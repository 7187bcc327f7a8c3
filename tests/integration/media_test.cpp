// What leaves the dashboard for papers and talks, against a real `segnav serve` and its store:
// episode videos (the eval's record_videos, `segnav replay`, the render-video job), chart images
// (`segnav plot`, GET /api/plot) and their errors.
#include <webp/demux.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "backend/media/episode_video.h"
#include "backend/media/gif_encoder.h"
#include "tests/support/service_client.h"

namespace {

using namespace segnav::test::service;
using namespace std::chrono_literals;
using segnav::test::run;
using segnav::test::segnav_binary;

// Every frame of a video file, decoded by OpenCV's FFmpeg backend (mp4, avi, gif).
std::vector<cv::Mat> decode(const fs::path& file) {
  cv::VideoCapture capture(file.string(), cv::CAP_FFMPEG);
  std::vector<cv::Mat> frames;
  for (cv::Mat f; capture.read(f);) frames.push_back(f.clone());
  return frames;
}

int webp_frames(const fs::path& file) {
  const std::string bytes = read_text(file);
  WebPData data{reinterpret_cast<const std::uint8_t*>(bytes.data()), bytes.size()};
  WebPAnimDecoderOptions options;
  WebPAnimDecoderOptionsInit(&options);
  WebPAnimDecoder* decoder = WebPAnimDecoderNew(&data, &options);
  if (!decoder) return -1;
  WebPAnimInfo info;
  WebPAnimDecoderGetInfo(decoder, &info);
  WebPAnimDecoderDelete(decoder);
  return static_cast<int>(info.frame_count);
}

double psnr(const cv::Mat& a, const cv::Mat& b) { return cv::PSNR(a, b); }

class MediaTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::is_regular_file(segnav_binary())) << "no segnav binary at " << segnav_binary();
    data_ = dir_.path / "data";
  }
  // Runs an eval of `episodes` follower episodes that keeps their trajectories; returns its id.
  std::int64_t stored_eval(int port, int episodes, json more = json::object()) {
    json config = eval_config({{"episodes", episodes}, {"envs", 1}});
    config.update(more);
    const auto id = id_of(create_job(port, config));
    EXPECT_EQ(wait_for_state_while_progressing(port, id, "succeeded")["state"], "succeeded");
    return id;
  }
  static json kept(int port, std::int64_t id) {
    return get(port, "/api/jobs/" + std::to_string(id) + "/trajectories").body_json()["trajectories"];
  }
  static json trajectory(int port, std::int64_t id, const std::string& episode, const std::string& scene) {
    return get(port, "/api/jobs/" + std::to_string(id) + "/trajectory?episode=" + episode + "&scene=" + scene).body_json();
  }
  std::string segnav(const std::string& args, int& status) {
    return run(segnav_binary() + " " + args, status, true);
  }
  TempDir dir_;
  fs::path data_;
};

TEST_F(MediaTest, AnEvalsRecordedVideoHasAFramePerStepAndMatchesAFreshRender) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto id = stored_eval(port, 3, {{"record_videos", 1}});
  const auto made = metrics(port, id, "?kind=video");
  ASSERT_EQ(made.size(), 1u) << "record_videos 1 keeps the first finished episode's video";
  const auto& v = made[0]["values"];
  const auto listed = get(port, "/api/jobs/" + std::to_string(id) + "/videos").body_json()["videos"];
  ASSERT_EQ(listed.size(), 1u) << listed.dump();
  EXPECT_EQ(listed[0]["name"], v["file"]);

  // Served as a download, byte for byte the file in DATA/videos/<id>/.
  const fs::path file = data_ / "videos" / std::to_string(id) / v["file"].get<std::string>();
  const auto served = get(port, v["url"].get<std::string>());
  ASSERT_EQ(served.status, 200) << describe(served);
  EXPECT_EQ(served.body, read_text(file));
  EXPECT_EQ(served.content_type, "video/mp4");

  // As many frames as the episode has stored steps, and the first is the first step rendered again.
  const auto stored = trajectory(port, id, v["episode_id"], v["scene_id"]);
  const auto frames = decode(file);
  ASSERT_EQ(frames.size(), stored["poses"].size());
  EXPECT_EQ(v["frames"].get<std::size_t>(), frames.size());
  segnav::backend::media::ReplayRenderer renderer(data_.string());
  segnav::backend::media::EpisodeVideo fresh(renderer, get_job(port, id)["config"], stored, {});
  ASSERT_EQ(frames[0].size(), fresh.frame(0).size());
  // H.264 at OpenCV's default rate keeps the picture to well above 30 dB on these frames.
  EXPECT_GT(psnr(frames[0], fresh.frame(0)), 30.0);
  const int last = static_cast<int>(frames.size()) - 1;
  EXPECT_GT(psnr(frames[last], fresh.frame(last)), 30.0);
  // ... and the comparison tells steps apart: the first frame is further from the last step's render.
  if (last > 0) EXPECT_LT(psnr(frames[0], fresh.frame(last)), psnr(frames[0], fresh.frame(0)) - 3);
  EXPECT_NE(fresh.caption(last).find(stored["success"].get<bool>() ? "success" : "failed"), std::string::npos);
  EXPECT_NE(fresh.caption(last).find("SPL"), std::string::npos) << fresh.caption(last);
}

TEST_F(MediaTest, ReplayWritesEachFormatAndRefusesWhatItCannot) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto id = stored_eval(port, 2);
  const auto episodes = kept(port, id);
  ASSERT_EQ(episodes.size(), 2u);
  const std::string episode = episodes[0]["episode_id"], scene = episodes[0]["scene_id"];
  const auto steps = episodes[0]["steps"].get<std::size_t>();
  const std::string base = "replay --data " + data_.string() + " --job " + std::to_string(id) + " --episode " + episode;
  int status = 0;

  const auto mp4 = dir_.path / "ep.mp4";
  auto out = segnav(base + " --layout rgb,depth,map --width 600 --out " + mp4.string(), status);
  ASSERT_EQ(WEXITSTATUS(status), 0) << out;
  const auto frames = decode(mp4);
  ASSERT_EQ(frames.size(), steps);
  EXPECT_EQ(frames[0].cols, 600);  // three panels of 200 pixels

  // The GIF is lossless over its palette: every decoded pixel is the palette colour the encoder chose.
  const auto gif = dir_.path / "ep.gif";
  out = segnav(base + " --out " + gif.string(), status);
  ASSERT_EQ(WEXITSTATUS(status), 0) << out;
  const auto gif_frames = decode(gif);
  ASSERT_EQ(gif_frames.size(), steps);
  segnav::backend::media::ReplayRenderer renderer(data_.string());
  segnav::backend::media::EpisodeVideo fresh(renderer, get_job(port, id)["config"], trajectory(port, id, episode, scene), {});
  const cv::Mat first = fresh.frame(0);
  const auto indices = segnav::backend::media::GifEncoder::quantise(first);
  cv::Mat expected(first.size(), CV_8UC3);
  for (int k = 0; k < first.rows * first.cols; ++k)
    expected.at<cv::Vec3b>(k / first.cols, k % first.cols) = segnav::backend::media::GifEncoder::palette_colour(indices[static_cast<std::size_t>(k)]);
  ASSERT_EQ(gif_frames[0].size(), expected.size());
  EXPECT_EQ(cv::norm(gif_frames[0], expected, cv::NORM_INF), 0.0);

  const auto webp = dir_.path / "ep.webp";
  out = segnav(base + " --out " + webp.string(), status);
  ASSERT_EQ(WEXITSTATUS(status), 0) << out;
  EXPECT_EQ(webp_frames(webp), static_cast<int>(steps));

  // What it cannot write or show is refused, naming what it can.
  out = segnav(base + " --codec ZZZZ --out " + (dir_.path / "x.mp4").string(), status);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(out.find("codec 'ZZZZ'"), std::string::npos) << out;
  EXPECT_NE(out.find("it writes mp4 (H.264, avc1)"), std::string::npos) << out;
  out = segnav(base + " --out " + (dir_.path / "x.mkv").string(), status);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(out.find("no writer for '.mkv' files"), std::string::npos) << out;
  out = segnav(base + " --layout rgb,predicted_mask --out " + (dir_.path / "x.mp4").string(), status);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(out.find("stored no SegDT's predicted masks"), std::string::npos) << out;
  out = segnav(base + " --layout rgb,flow --out " + (dir_.path / "x.mp4").string(), status);
  EXPECT_NE(out.find("unknown video panel 'flow'"), std::string::npos) << out;
  out = segnav("replay --data " + data_.string() + " --job " + std::to_string(id) + " --episode nope --out " +
                   (dir_.path / "x.mp4").string(), status);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(out.find("keeps no trajectory of episode nope; it keeps 2 episodes"), std::string::npos) << out;
  EXPECT_FALSE(fs::exists(dir_.path / "x.mp4"));
}

TEST_F(MediaTest, TheRenderVideoJobReportsProgressAndServesItsFile) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto id = stored_eval(port, 1);
  const auto episodes = kept(port, id);
  ASSERT_EQ(episodes.size(), 1u);
  const std::string episode = episodes[0]["episode_id"];
  const auto r = post(port, "/api/jobs",
                      {{"kind", "render-video"}, {"config", {{"job", id}, {"episode", episode}, {"format", "gif"}, {"dds", false}}}});
  ASSERT_EQ(r.status, 201) << describe(r);
  const auto video_job = id_of(r.body_json());
  ASSERT_EQ(wait_for_state(port, video_job, "succeeded", 60s)["state"], "succeeded") << server.output();
  const auto progress = metrics(port, video_job, "?kind=progress");
  ASSERT_EQ(progress.size(), episodes[0]["steps"].get<std::size_t>());
  EXPECT_EQ(progress.back()["values"]["frames"], progress.back()["values"]["total"]);
  const auto made = metrics(port, video_job, "?kind=video");
  ASSERT_EQ(made.size(), 1u);
  const auto file = get(port, made[0]["values"]["url"].get<std::string>());
  ASSERT_EQ(file.status, 200) << describe(file);
  EXPECT_EQ(file.content_type, "image/gif");
  EXPECT_EQ(file.body.substr(0, 6), "GIF89a");
  EXPECT_NE(file.content_disposition.find("attachment"), std::string::npos);

  // An episode the job does not keep, or a panel that does not exist, is refused at submit.
  const auto missing = post(port, "/api/jobs", {{"kind", "render-video"}, {"config", {{"job", id}, {"episode", "nope"}}}});
  expect_error(missing, 400, "config.episode");
  EXPECT_NE(missing.body.find("keeps no trajectory of episode nope"), std::string::npos) << missing.body;
  expect_error(post(port, "/api/jobs", {{"kind", "render-video"}, {"config", {{"job", id}, {"episode", episode}, {"layout", "rgb,x"}}}}),
               400, "config.layout");
  expect_error(get(port, "/api/jobs/" + std::to_string(video_job) + "/videos/..%2Fsegnav.db"), 404);
  expect_error(get(port, "/api/jobs/" + std::to_string(video_job) + "/videos/none.mp4"), 404);
}

TEST_F(MediaTest, PlotDrawsTheStoredCurvesAsPngAndSvg) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto a = stored_eval(port, 4), b = stored_eval(port, 4, {{"agent", "random"}});
  int status = 0;
  const auto png = dir_.path / "curve.png";
  auto out = segnav("plot --data " + data_.string() + " --job " + std::to_string(a) + " --job " + std::to_string(b) +
                        " --kind episode --metric spl --width 500 --height 300 --out " + png.string(),
                    status);
  ASSERT_EQ(WEXITSTATUS(status), 0) << out;
  const cv::Mat image = cv::imread(png.string());
  ASSERT_EQ(image.cols, 500);
  ASSERT_EQ(image.rows, 300);
  // The plot area (below the title and legend, right of the y labels) holds coloured line pixels.
  const cv::Mat area = image(cv::Rect(80, 90, 400, 160));
  cv::Mat hsv;
  cv::cvtColor(area, hsv, cv::COLOR_BGR2HSV);
  cv::Mat coloured;
  cv::inRange(hsv, cv::Scalar(0, 80, 60), cv::Scalar(180, 255, 255), coloured);
  EXPECT_GT(cv::countNonZero(coloured), 50);

  const auto svg = get(port, "/api/plot?job=" + std::to_string(a) + "&metric=spl,soft_spl&kind=episode&format=svg");
  ASSERT_EQ(svg.status, 200) << describe(svg);
  EXPECT_EQ(svg.content_type, "image/svg+xml");
  EXPECT_NE(svg.body.find("<svg"), std::string::npos);
  const auto served_png = get(port, "/api/plot?job=" + std::to_string(a) + "&metric=spl&kind=episode");
  ASSERT_EQ(served_png.status, 200) << describe(served_png);
  EXPECT_EQ(served_png.body.substr(1, 3), "PNG");

  out = segnav("plot --data " + data_.string() + " --job " + std::to_string(a) + " --kind episode --metric nope --out " +
                   (dir_.path / "x.png").string(), status);
  EXPECT_EQ(WEXITSTATUS(status), 2);
  EXPECT_NE(out.find("holds nope; they report"), std::string::npos) << out;
  EXPECT_NE(out.find("spl"), std::string::npos) << out;
  expect_error(get(port, "/api/plot?job=" + std::to_string(a) + "&metric=spl&kind=episode&format=bmp"), 400, "format");
  expect_error(get(port, "/api/plot?metric=spl"), 400, "job");
}

}  // namespace
