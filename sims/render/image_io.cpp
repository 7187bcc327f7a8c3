#include "sims/render/image_io.h"

#include <algorithm>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "sims/core/check.h"

namespace segnav::sim::render {

cv::Mat rgb_image(const Frame& f) {
  cv::Mat out(f.height, f.width, CV_8UC3);
  for (int i = 0; i < f.width * f.height; ++i) {
    auto* p = out.ptr<std::uint8_t>() + 3 * i;
    p[0] = f.rgb[3 * i + 2];
    p[1] = f.rgb[3 * i + 1];
    p[2] = f.rgb[3 * i];
  }
  return out;
}

cv::Mat depth_mm_image(const Frame& f) {
  cv::Mat out(f.height, f.width, CV_16UC1);
  for (int i = 0; i < f.width * f.height; ++i)
    out.ptr<std::uint16_t>()[i] =
        static_cast<std::uint16_t>(std::clamp(f.depth[i] * 1000.f + 0.5f, 0.f, 65535.f));
  return out;
}

cv::Mat semantic_image(const Frame& f) {
  cv::Mat out(f.height, f.width, CV_8UC3);
  for (int i = 0; i < f.width * f.height; ++i) {
    const auto& c = category_info(f.category[i]).color;
    auto* p = out.ptr<std::uint8_t>() + 3 * i;
    p[0] = c[2];
    p[1] = c[1];
    p[2] = c[0];
  }
  return out;
}

cv::Mat instance_image(const Frame& f) {
  cv::Mat out(f.height, f.width, CV_16UC1);
  for (int i = 0; i < f.width * f.height; ++i)
    out.ptr<std::uint16_t>()[i] = static_cast<std::uint16_t>(std::clamp(f.instance[i] + 1, 0, 65535));
  return out;
}

cv::Mat normal_image(const Frame& f) {
  cv::Mat out(f.height, f.width, CV_8UC3);
  for (int i = 0; i < f.width * f.height; ++i) {
    auto* p = out.ptr<std::uint8_t>() + 3 * i;
    for (int k = 0; k < 3; ++k)
      p[2 - k] = static_cast<std::uint8_t>(std::clamp((f.normal[3 * i + k] + 1.f) * 127.5f, 0.f, 255.f));
  }
  return out;
}

std::vector<std::string> write_frame_images(const Frame& frame, const std::string& directory) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  SEGNAV_CHECK(!ec, directory + ": cannot create the output folder: " + ec.message());
  std::vector<std::string> written;
  auto write = [&](const std::string& name, const cv::Mat& image) {
    const std::string path = (std::filesystem::path(directory) / name).string();
    SEGNAV_CHECK(cv::imwrite(path, image), path + ": cannot write the image");
    written.push_back(path);
  };
  if (!frame.rgb.empty()) write("rgb.png", rgb_image(frame));
  if (!frame.depth.empty()) write("depth.png", depth_mm_image(frame));
  if (!frame.category.empty()) write("semantic.png", semantic_image(frame));
  if (!frame.instance.empty()) write("instance.png", instance_image(frame));
  if (!frame.normal.empty()) write("normals.png", normal_image(frame));
  return written;
}

}  // namespace segnav::sim::render
