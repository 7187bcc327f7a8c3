#include "sims/render/render_bench.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <set>
#include <sstream>
#include <thread>

namespace segnav::sim::render {
namespace {

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace

std::vector<CameraPose> bench_path(const Scene& scene, int frames, float camera_height) {
  std::vector<Eigen::Vector2f> waypoints;
  for (const auto& room : scene.rooms) waypoints.push_back((room.min_xz + room.max_xz) / 2.f);
  if (waypoints.size() < 2) {
    const Bounds b = scene.bounds();
    const Eigen::Vector2f lo(b.min.x(), b.min.z()), hi(b.max.x(), b.max.z());
    const Eigen::Vector2f c = (lo + hi) / 2.f, r = (hi - lo) / 4.f;
    waypoints = {c + Eigen::Vector2f(-r.x(), -r.y()), c + Eigen::Vector2f(r.x(), -r.y()),
                 c + Eigen::Vector2f(r.x(), r.y()), c + Eigen::Vector2f(-r.x(), r.y())};
  }
  const float floor_y = scene.rooms.empty() ? scene.bounds().min.y() : 0.f;
  std::vector<CameraPose> poses;
  poses.reserve(static_cast<std::size_t>(frames));
  const int legs = static_cast<int>(waypoints.size());
  for (int i = 0; i < frames; ++i) {
    const float s = static_cast<float>(i) / static_cast<float>(std::max(1, frames)) * legs;
    const int leg = static_cast<int>(s) % legs;
    const float u = s - std::floor(s);
    const Eigen::Vector2f a = waypoints[leg], b = waypoints[(leg + 1) % legs];
    const Eigen::Vector2f p = a + u * (b - a), d = b - a;
    CameraPose pose;
    pose.position = Eigen::Vector3f(p.x(), floor_y + camera_height, p.y());
    // Heading of travel (yaw 0 looks along -Z) plus a sweep so every frame sees something new.
    pose.yaw = std::atan2(-d.x(), -d.y()) + 0.6f * std::sin(0.05f * static_cast<float>(i));
    pose.pitch = 0.2f * std::sin(0.031f * static_cast<float>(i));
    poses.push_back(pose);
  }
  return poses;
}

namespace {

// A line of /proc/self/status ("VmRSS:   12345 kB") in MiB; 0 where there is none.
double status_mb(const char* key) {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind(key, 0) == 0) return std::atof(line.c_str() + std::strlen(key)) / 1024.0;
  return 0;
}

}  // namespace

Scene with_bench_texture(Scene scene) {
  Texture tex;
  tex.source = "bench checker";
  tex.width = tex.height = 256;
  tex.rgb.resize(3 * 256 * 256);
  std::uint32_t h = 12345;
  for (int y = 0; y < 256; ++y)
    for (int x = 0; x < 256; ++x) {
      h = h * 1664525u + 1013904223u;
      const int tile = ((x / 32) + (y / 32)) & 1;
      for (int c = 0; c < 3; ++c)
        tex.rgb[3 * (static_cast<std::size_t>(y) * 256 + static_cast<std::size_t>(x)) + static_cast<std::size_t>(c)] =
            static_cast<std::uint8_t>((tile ? 200 : 120) + static_cast<int>((h >> (8 * c)) & 31u) - 16);
    }
  scene.textures.assign(1, tex);
  // Vertices are not shared across faces of different orientation in generated scenes, so one
  // planar projection per vertex (from the first triangle that uses it) is exact for them.
  scene.uvs.assign(scene.positions.size(), Eigen::Vector2f::Zero());
  std::vector<char> done(scene.positions.size(), 0);
  for (const auto& t : scene.triangles) {
    const Eigen::Vector3f n = (scene.positions[t[1]] - scene.positions[t[0]]).cross(scene.positions[t[2]] - scene.positions[t[0]]);
    int axis = 0;
    for (int k = 1; k < 3; ++k)
      if (std::fabs(n[k]) > std::fabs(n[axis])) axis = k;
    for (auto v : t) {
      if (done[v]) continue;
      done[v] = 1;
      const Eigen::Vector3f& p = scene.positions[v];
      scene.uvs[v] = axis == 0 ? Eigen::Vector2f(p.z(), p.y()) : axis == 1 ? Eigen::Vector2f(p.x(), p.z()) : Eigen::Vector2f(p.x(), p.y());
    }
  }
  scene.triangle_texture.assign(scene.triangles.size(), 0);
  return scene;
}

nlohmann::json run_render_bench(const Scene& scene, const RenderBenchConfig& config) {
  RendererConfig renderer_config;
  renderer_config.threads = config.threads;
  const double resident_before = resident_mb();
  const auto build_start = std::chrono::steady_clock::now();
  Renderer renderer(scene, renderer_config);
  const double build_s = seconds_since(build_start);
  const auto poses = bench_path(scene, config.frames, config.camera_height);
  const auto outputs = kOutputRgbDepthSemantic;

  Frame frame;
  std::vector<Frame> batch_frames(static_cast<std::size_t>(std::max(1, config.batch)));
  renderer.render(config.camera, poses.front(), outputs, frame);  // warm caches and the pool

  double best_full = 1e30, best_raw = 1e30, best_batched = 1e30;
  std::int64_t hits = 0;
  for (int r = 0; r < config.repeats; ++r) {
    auto start = std::chrono::steady_clock::now();
    for (const auto& pose : poses) renderer.render(config.camera, pose, outputs, frame);
    best_full = std::min(best_full, seconds_since(start));

    start = std::chrono::steady_clock::now();
    hits = 0;
    for (const auto& pose : poses) hits += renderer.cast_primary_rays(config.camera, pose);
    best_raw = std::min(best_raw, seconds_since(start));

    start = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < poses.size(); i += batch_frames.size()) {
      const std::size_t n = std::min(batch_frames.size(), poses.size() - i);
      renderer.render_batch(config.camera, std::span<const CameraPose>(poses).subspan(i, n),
                            outputs, std::span<Frame>(batch_frames).first(n));
    }
    best_batched = std::min(best_batched, seconds_since(start));
  }
  const double rays = static_cast<double>(config.camera.width) * config.camera.height * poses.size();
  const double fps_full = poses.size() / best_full, fps_raw = poses.size() / best_raw;
  nlohmann::json stages = nlohmann::json::array();
  if (config.stages) {
    const std::pair<const char*, std::uint32_t> sets[] = {
        {"depth", kOutputDepth},
        {"depth+semantic", kOutputDepth | kOutputCategory},
        {"depth+semantic+instance", kOutputDepth | kOutputCategory | kOutputInstance},
        {"rgb+depth+semantic+instance", kOutputRgbDepthSemantic},
        {"rgb", kOutputRgb}};
    for (const auto& [name, set] : sets) {
      double best = 1e30;
      for (int r = 0; r < config.repeats; ++r) {
        const auto start = std::chrono::steady_clock::now();
        for (const auto& pose : poses) renderer.render(config.camera, pose, set, frame);
        best = std::min(best, seconds_since(start));
      }
      const double fps = poses.size() / best;
      stages.push_back({{"outputs", name}, {"fps", fps}, {"ratio_to_raw", fps / fps_raw},
                        {"ms_per_frame_over_raw", 1e3 * (1 / fps - 1 / fps_raw)}});
    }
  }
  return {
      {"stages", stages},
      {"outputs", "rgb+depth+semantic+instance"},
      {"width", config.camera.width},
      {"height", config.camera.height},
      {"threads", renderer.threads()},
      {"frames", poses.size()},
      {"triangles", scene.triangle_count()},
      {"fps", fps_full},
      {"fps_batched", poses.size() / best_batched},
      {"batch", batch_frames.size()},
      {"raw_fps", fps_raw},
      {"raw_rays_per_s", rays / best_raw},
      {"ratio_full_to_raw", fps_full / fps_raw},
      {"hit_fraction", static_cast<double>(hits) / rays},
      {"build_s", build_s},
      {"texture_mb", static_cast<double>(renderer.texture_bytes()) / (1 << 20)},
      {"renderer_mb", resident_mb() - resident_before},
      {"resident_mb", resident_mb()},
      {"peak_resident_mb", peak_resident_mb()},
  };
}

double resident_mb() { return status_mb("VmRSS:"); }
double peak_resident_mb() { return status_mb("VmHWM:"); }

nlohmann::json machine_info() {
  std::string model = "unknown";
  std::set<std::string> flags;
  std::ifstream cpuinfo("/proc/cpuinfo");
  for (std::string line; std::getline(cpuinfo, line);) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = line.substr(0, line.find_last_not_of(" \t", colon - 1) + 1);
    const std::string value = colon + 2 <= line.size() ? line.substr(colon + 2) : "";
    if (key == "model name" && model == "unknown") model = value;
    if (key == "flags" && flags.empty()) {
      std::istringstream words(value);
      for (std::string w; words >> w;) flags.insert(w);
    }
  }
  nlohmann::json extensions = nlohmann::json::object();
  for (const char* f : {"sse4_2", "avx", "avx2", "fma", "avx512f", "avx512bw", "avx512vl"}) extensions[f] = flags.count(f) > 0;
  nlohmann::json embree = {{"version", RTC_VERSION_STRING}};
  if (RTCDevice device = rtcNewDevice("threads=1")) {
    embree["native_ray16"] = rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED) != 0;
    embree["native_ray8"] = rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED) != 0;
    rtcReleaseDevice(device);
  }
  return {{"cpu", model},
          {"logical_cpus", std::thread::hardware_concurrency()},
          {"extensions", extensions},
          {"embree", embree}};
}

}  // namespace segnav::sim::render
