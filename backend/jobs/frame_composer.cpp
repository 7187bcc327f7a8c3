#include "backend/jobs/frame_composer.h"

#include <map>
#include <opencv2/imgcodecs.hpp>
#include <tuple>
#include <opencv2/imgproc.hpp>

#include "backend/jobs/job_context.h"
#include "sims/render/image_io.h"

namespace segnav::backend::jobs {

cv::Mat FrameComposer::mask_overlay(const std::uint8_t* rgb, const std::uint8_t* mask, int width, int height,
                                    const cv::Scalar& tint_bgr) {
  cv::Mat bgr(height, width, CV_8UC3);
  for (int i = 0; i < width * height; ++i) {
    auto* p = bgr.data + 3 * i;
    const auto* q = rgb + 3 * i;
    for (int c = 0; c < 3; ++c) {
      const int v = q[2 - c];  // RGB in, BGR out
      p[c] = static_cast<unsigned char>(mask && mask[i] ? v / 3 + static_cast<int>(tint_bgr[c]) * 2 / 3 : v);
    }
  }
  return bgr;
}

ComposedFrame FrameComposer::encode(const std::string& stream, const cv::Mat& bgr) const {
  ComposedFrame f{stream, bgr.cols, bgr.rows, {}};
  cv::imencode(".jpg", bgr, f.jpeg, {cv::IMWRITE_JPEG_QUALITY, quality_});
  return f;
}

std::vector<ComposedFrame> FrameComposer::compose(sim::env::Environment& env) {
  std::vector<ComposedFrame> out;
  const auto& frame = env.frame();
  cv::Mat rgb = frame.rgb.empty() ? cv::Mat(frame.height, frame.width, CV_8UC3, cv::Scalar(0, 0, 0))
                                  : sim::render::rgb_image(frame);
  out.push_back(encode("rgb", rgb));

  cv::Mat depth8(frame.height, frame.width, CV_8UC1);
  const float far = env.config().camera.far_m;
  for (int i = 0; i < frame.width * frame.height; ++i)
    depth8.data[i] = static_cast<unsigned char>(std::clamp(frame.depth[i] / far, 0.f, 1.f) * 255.f);
  cv::Mat depth_color;
  cv::applyColorMap(depth8, depth_color, cv::COLORMAP_TURBO);
  out.push_back(encode("depth", depth_color));

  out.push_back(encode("goal_mask", frame.rgb.empty() ? rgb
                                                     : mask_overlay(frame.rgb.data(), env.goal_mask().data(),
                                                                    frame.width, frame.height, kGroundTruthTint)));

  auto& map = maps_[&env.assets()];
  if (!map) map = std::make_unique<sim::nav::TopDownMap>(env.assets().scene, env.assets().path_finder->grid());
  sim::nav::MapOverlay o;
  const auto& episode = env.episode();
  o.start = episode.start_position;
  for (const auto& g : episode.goals) o.goals.push_back(g.position);
  o.path_taken = env.path_taken();
  o.agent_position = env.pose().position;
  o.agent_yaw = env.pose().yaw;
  map->draw_into(o, scratch_);
  out.push_back(encode("map", scratch_));
  return out;
}

void FrameComposer::stream(JobContext& job, sim::env::Environment& env, StreamedMask predicted, StreamedMask baseline) {
  const nlohmann::json header = {{"step", env.steps()}, {"episode", env.episode().episode_id},
                                 {"scene", env.episode().scene_id}, {"goal", env.episode().object_category},
                                 {"t", env.frame_time()}};
  auto frames = compose(env);
  const auto& frame = env.frame();
  std::map<std::string, double> ious;
  for (const auto& [name, m, tint] : {std::tuple{"predicted_mask", predicted, kPredictedTint},
                                      std::tuple{"baseline_mask", baseline, kBaselineTint}}) {
    if (!m.mask || frame.rgb.empty()) continue;
    frames.push_back(encode(name, mask_overlay(frame.rgb.data(), m.mask->data(), frame.width, frame.height, tint)));
    ious[name] = m.iou;
  }
  for (auto& f : frames) {
    auto h = header;
    h["width"] = f.width;
    h["height"] = f.height;
    if (const auto it = ious.find(f.stream); it != ious.end() && it->second >= 0) h["iou"] = it->second;
    job.frame(f.stream, h, f.jpeg);
  }
}

}  // namespace segnav::backend::jobs
