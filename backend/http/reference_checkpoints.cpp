#include "backend/http/reference_checkpoints.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <map>
#include <mutex>
#include <vector>

#include "models/rl/checkpoint.h"
#include "sims/core/check.h"

namespace segnav::backend::http {

namespace {
nlohmann::json camera_of(const nlohmann::json& task) {
  if (!task.is_object()) return nullptr;
  nlohmann::json camera = nlohmann::json::object();
  for (const char* key : {"width", "height", "hfov_deg", "camera_height"})
    if (task.contains(key)) camera[key] = task[key];
  return camera.empty() ? nlohmann::json() : camera;
}
}  // namespace

nlohmann::json checkpoint_camera(const std::string& path) {
  // GET /api/checkpoints asks for every registered file each time: read a file once per version.
  static std::mutex mutex;
  static std::map<std::string, std::pair<std::filesystem::file_time_type, nlohmann::json>> cache;
  std::error_code ec;
  const auto written = std::filesystem::last_write_time(path, ec);
  if (ec) return nullptr;
  std::lock_guard<std::mutex> lock(mutex);
  const auto it = cache.find(path);
  if (it != cache.end() && it->second.first == written) return it->second.second;
  nlohmann::json camera;
  try {
    camera = camera_of(models::rl::checkpoint_task(path));
  } catch (const std::exception&) {
    camera = nullptr;
  }
  cache[path] = {written, camera};
  return camera;
}

nlohmann::json read_reference_checkpoints(const std::string& folder) {
  namespace fs = std::filesystem;
  auto rows = nlohmann::json::array();
  std::error_code ec;
  if (folder.empty() || !fs::is_directory(folder, ec)) return rows;
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.is_regular_file() && entry.path().extension() == ".pt") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (const auto& file : files) {
    const std::string path = fs::absolute(file).lexically_normal().string();
    try {
      const auto meta = models::rl::read_checkpoint_meta(path, "");
      auto metrics = meta.metrics;
      if (metrics.is_object()) metrics.erase("colour_classifier");  // a lookup table, not a metric
      const auto written = fs::last_write_time(file);
      const auto seconds =
          std::chrono::duration<double>(std::chrono::file_clock::to_sys(written).time_since_epoch()).count();
      rows.push_back({{"id", nullptr}, {"job_id", nullptr}, {"kind", meta.model}, {"path", path},
                      {"step", meta.step}, {"metrics", metrics}, {"created_at", seconds},
                      {"camera", camera_of(meta.config.is_object() ? meta.config.value("task", nlohmann::json()) : nlohmann::json())}});
    } catch (const Error& e) {
      std::cerr << "reference checkpoints: skipping " << path << ": " << e.what() << std::endl;
    }
  }
  return rows;
}

}  // namespace segnav::backend::http
