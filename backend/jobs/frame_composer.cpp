#include "backend/jobs/frame_composer.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <map>
#include <sstream>
#include <opencv2/imgcodecs.hpp>
#include <tuple>
#include <opencv2/imgproc.hpp>

#include "backend/jobs/job_context.h"
#include "sims/core/check.h"
#include "sims/core/text.h"
#include "sims/scene/categories.h"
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

std::vector<std::string> FrameComposer::sensor_streams_from(const std::string& list) {
  const auto offered = sim::env::offered_sensors(sim::task::TaskConfig::objectgoal());  // the same in every task
  std::string images;
  for (const auto& s : offered)
    if (s.image()) images += (images.empty() ? "" : ", ") + s.name;
  const auto names = split_list(list);
  for (const auto& name : names) {
    const auto it = std::find_if(offered.begin(), offered.end(), [&](const auto& s) { return s.name == name; });
    SEGNAV_CHECK(it != offered.end() && it->image(), "'" + name + "' is not an image sensor (image sensors: " + images + ")");
  }
  return names;
}

cv::Mat FrameComposer::visualise(const sim::env::SensorSpec& spec, const std::uint8_t* data, float far_m) {
  const int h = spec.shape[0], w = spec.shape[1];
  cv::Mat bgr(h, w, CV_8UC3);
  const auto n = static_cast<std::size_t>(h) * static_cast<std::size_t>(w);
  using K = sim::env::SensorKind;
  for (std::size_t i = 0; i < n; ++i) {
    auto* p = bgr.data + 3 * i;
    std::array<std::uint8_t, 3> rgb{};
    switch (spec.kind) {
      case K::kRgb: rgb = {data[3 * i], data[3 * i + 1], data[3 * i + 2]}; break;
      case K::kSemantic: rgb = sim::category_info(static_cast<sim::CategoryId>(data[i])).color; break;
      case K::kGoalMask: rgb = data[i] ? std::array<std::uint8_t, 3>{255, 255, 255} : rgb; break;
      case K::kInstance: {
        std::int32_t id;
        std::memcpy(&id, data + 4 * i, 4);
        // A fixed scramble of the id: neighbouring instances get unrelated colours; nothing hit is black.
        const auto x = static_cast<std::uint32_t>(id) * 2654435761u;
        if (id >= 0) rgb = {static_cast<std::uint8_t>(x >> 24), static_cast<std::uint8_t>(x >> 16), static_cast<std::uint8_t>(x >> 8)};
        break;
      }
      case K::kNormal: {
        float v[3];
        std::memcpy(v, data + 12 * i, 12);
        for (int c = 0; c < 3; ++c) rgb[static_cast<std::size_t>(c)] = static_cast<std::uint8_t>(std::clamp(v[c] * 0.5f + 0.5f, 0.f, 1.f) * 255.f);
        break;
      }
      case K::kDepth: {
        float d;
        std::memcpy(&d, data + 4 * i, 4);
        const auto g = static_cast<std::uint8_t>(std::clamp(d / far_m, 0.f, 1.f) * 255.f);
        rgb = {g, g, g};
        break;
      }
      default: break;
    }
    p[0] = rgb[2];
    p[1] = rgb[1];
    p[2] = rgb[0];
  }
  return bgr;
}

cv::Mat FrameComposer::sensor_image(const sim::env::SensorSpec& spec, const sim::env::Environment& env,
                                    std::vector<std::uint8_t>& scratch) {
  scratch.resize(spec.bytes());
  sim::env::fill_sensor(spec, env, scratch.data());
  return visualise(spec, scratch.data(), env.config().camera.far_m);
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
  const int ring = std::max(4, static_cast<int>(0.35f * map->pixels_per_metre()));
  for (const auto& p : map_marks_) cv::circle(scratch_, map->to_pixel(p), ring, cv::Scalar(0, 220, 255), 2);  // yellow
  out.push_back(encode("map", scratch_));

  for (const auto& spec : sensor_streams_) out.push_back(encode(spec.name, sensor_image(spec, env, reading_)));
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
