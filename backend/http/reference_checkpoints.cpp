#include "backend/http/reference_checkpoints.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <vector>

#include "models/core/checkpoint.h"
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
    camera = camera_of(models::checkpoint_task(path));
  } catch (const std::exception&) {
    camera = nullptr;
  }
  cache[path] = {written, camera};
  return camera;
}

std::map<std::string, nlohmann::json> read_checkpoint_manifest(const std::string& folder) {
  namespace fs = std::filesystem;
  const auto path = fs::path(folder) / "manifest.json";
  std::map<std::string, nlohmann::json> entries;
  if (!fs::exists(path)) return entries;
  std::ifstream in(path);
  nlohmann::json doc;
  try {
    doc = nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw Error(path.string() + ": not valid JSON (" + e.what() + ")");
  }
  SEGNAV_CHECK(doc.is_object() && doc.contains("files") && doc["files"].is_array(),
               path.string() + ": a \"files\" list expected");
  for (const auto& e : doc["files"]) {
    SEGNAV_CHECK(e.is_object() && e.value("file", "") != "", path.string() + ": an entry without \"file\": " + e.dump());
    const auto file = e["file"].get<std::string>();
    const auto role = e.value("role", "");
    SEGNAV_CHECK(role == "reference" || role == "table-row" || role == "seed",
                 path.string() + ": " + file + ": role must be reference, table-row or seed, not '" + role + "'");
    SEGNAV_CHECK(entries.emplace(file, e).second, path.string() + ": " + file + " is listed twice");
  }
  return entries;
}

nlohmann::json read_reference_checkpoints(const std::string& folder) {
  namespace fs = std::filesystem;
  auto rows = nlohmann::json::array();
  std::error_code ec;
  if (folder.empty() || !fs::is_directory(folder, ec)) return rows;
  std::map<std::string, nlohmann::json> manifest;
  try {
    manifest = read_checkpoint_manifest(folder);
  } catch (const Error& e) {
    std::cerr << "reference checkpoints: ignoring the manifest: " << e.what() << std::endl;
  }
  std::vector<fs::path> files;
  for (const auto& entry : fs::directory_iterator(folder, ec))
    if (entry.is_regular_file() && entry.path().extension() == ".pt") files.push_back(entry.path());
  std::sort(files.begin(), files.end());
  for (const auto& file : files) {
    const std::string path = fs::absolute(file).lexically_normal().string();
    try {
      const auto meta = models::read_checkpoint_meta(path, "");
      auto metrics = meta.metrics;
      if (metrics.is_object()) metrics.erase("colour_classifier");  // a lookup table, not a metric
      const auto written = fs::last_write_time(file);
      const auto seconds =
          std::chrono::duration<double>(std::chrono::file_clock::to_sys(written).time_since_epoch()).count();
      nlohmann::json row = {{"id", nullptr}, {"job_id", nullptr}, {"kind", meta.model}, {"path", path},
                            {"step", meta.step}, {"metrics", metrics}, {"created_at", seconds},
                            {"camera", camera_of(meta.config.is_object() ? meta.config.value("task", nlohmann::json()) : nlohmann::json())},
                            {"role", "unlisted"}, {"method", nullptr}, {"card", nullptr}};
      const auto listed = manifest.find(file.filename().string());
      if (listed != manifest.end()) {
        row["role"] = listed->second["role"];
        row["method"] = listed->second.value("method", nlohmann::json());
        if (listed->second.value("card", "") != "")
          row["card"] = (fs::absolute(file).parent_path() / listed->second["card"].get<std::string>()).lexically_normal().string();
      }
      rows.push_back(std::move(row));
    } catch (const Error& e) {
      std::cerr << "reference checkpoints: skipping " << path << ": " << e.what() << std::endl;
    }
  }
  // Reference files first, then table rows, seeds and files the manifest does not name; by name within each.
  auto rank = [](const nlohmann::json& row) {
    const auto role = row["role"].get<std::string>();
    return role == "reference" ? 0 : role == "table-row" ? 1 : role == "seed" ? 2 : 3;
  };
  std::stable_sort(rows.begin(), rows.end(), [&](const nlohmann::json& a, const nlohmann::json& b) { return rank(a) < rank(b); });
  return rows;
}

}  // namespace segnav::backend::http
