#include "sims/render/image_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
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

namespace {

// HSV (hue in [0, 1), saturation and value in [0, 1]) to 8-bit BGR.
void hsv_to_bgr(float h, float s, float v, std::uint8_t* bgr) {
  const float sector = h * 6.f;
  const int i = static_cast<int>(std::floor(sector)) % 6;
  const float f = sector - std::floor(sector);
  const float p = v * (1 - s), q = v * (1 - s * f), t = v * (1 - s * (1 - f));
  float r = v, g = t, b = p;
  switch (i) {
    case 1: r = q; g = v; b = p; break;
    case 2: r = p; g = v; b = t; break;
    case 3: r = p; g = q; b = v; break;
    case 4: r = t; g = p; b = v; break;
    case 5: r = v; g = p; b = q; break;
    default: break;
  }
  bgr[0] = static_cast<std::uint8_t>(std::lround(255 * b));
  bgr[1] = static_cast<std::uint8_t>(std::lround(255 * g));
  bgr[2] = static_cast<std::uint8_t>(std::lround(255 * r));
}

void write_binary(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  SEGNAV_CHECK(out.good(), path + ": cannot write the file");
}

template <class T>
void append(std::string& out, T v) {
  out.append(reinterpret_cast<const char*>(&v), sizeof v);  // little-endian on every supported host
}

}  // namespace

cv::Mat optical_flow_image(const FlowField& flow, float max_pixels) {
  const int n = flow.width * flow.height;
  float top = max_pixels;
  if (top <= 0.f)
    for (int i = 0; i < n; ++i)
      if (flow.valid[i]) top = std::max(top, std::hypot(flow.optical[2 * i], flow.optical[2 * i + 1]));
  cv::Mat out(flow.height, flow.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int i = 0; i < n; ++i) {
    if (!flow.valid[i]) continue;
    const float u = flow.optical[2 * i], v = flow.optical[2 * i + 1];
    const float hue = (std::atan2(-v, -u) / static_cast<float>(M_PI) + 1.f) / 2.f;  // direction
    const float saturation = top > 0.f ? std::min(1.f, std::hypot(u, v) / top) : 0.f;
    hsv_to_bgr(std::min(hue, 0.999999f), saturation, 1.f, out.ptr<std::uint8_t>() + 3 * i);
  }
  return out;
}

cv::Mat scene_flow_image(const FlowField& flow, float range_m) {
  SEGNAV_CHECK(range_m > 0.f, "scene flow image: the range must be positive");
  cv::Mat out(flow.height, flow.width, CV_8UC3, cv::Scalar(0, 0, 0));
  for (int i = 0; i < flow.width * flow.height; ++i) {
    if (!flow.valid[i]) continue;
    auto* p = out.ptr<std::uint8_t>() + 3 * i;
    for (int k = 0; k < 3; ++k) {
      const float unit = std::clamp((flow.scene[3 * i + k] / range_m + 1.f) / 2.f, 0.f, 1.f);
      p[2 - k] = static_cast<std::uint8_t>(std::lround(255 * unit));  // x red, y green, z blue
    }
  }
  return out;
}

std::vector<std::string> write_flow_images(const FlowField& flow, const std::string& directory) {
  std::error_code ec;
  std::filesystem::create_directories(directory, ec);
  SEGNAV_CHECK(!ec, directory + ": cannot create the output folder: " + ec.message());
  const auto at = [&](const char* name) { return (std::filesystem::path(directory) / name).string(); };
  std::vector<std::string> written;
  // Middlebury .flo: "PIEH" as a float (202021.25), width, height, then u, v per pixel, row-major.
  std::string flo;
  append(flo, 202021.25f);
  append(flo, static_cast<std::int32_t>(flow.width));
  append(flo, static_cast<std::int32_t>(flow.height));
  for (float v : flow.optical) append(flo, v);
  write_binary(at("flow.flo"), flo);
  written.push_back(at("flow.flo"));
  // PFM: "PF", the size, a negative scale for little-endian, then rows from the bottom up.
  std::string pfm = "PF\n" + std::to_string(flow.width) + " " + std::to_string(flow.height) + "\n-1.0\n";
  for (int y = flow.height - 1; y >= 0; --y)
    for (int x = 0; x < 3 * flow.width; ++x) append(pfm, flow.scene[static_cast<std::size_t>(y) * 3 * flow.width + x]);
  write_binary(at("scene_flow.pfm"), pfm);
  written.push_back(at("scene_flow.pfm"));
  for (const auto& [name, image] : {std::pair{"flow.png", optical_flow_image(flow)}, std::pair{"scene_flow.png", scene_flow_image(flow)}}) {
    SEGNAV_CHECK(cv::imwrite(at(name), image), at(name) + ": cannot write the image");
    written.push_back(at(name));
  }
  return written;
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
