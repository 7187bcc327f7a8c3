#include "backend/http/scene_browser.h"

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <regex>

#include "backend/http/scene_summary.h"
#include "backend/http/scene_views.h"
#include "sims/env/scene_library.h"

namespace segnav::backend::http {
namespace {

namespace fs = std::filesystem;

constexpr int kFirstIdsListed = 5;
constexpr std::size_t kFilesListed = 1000;  // a whole scene dataset under DATA/scenes is not one page's list
constexpr std::size_t kScenesKept = 2;
constexpr int kMapLongSidePx = 640;         // room names stay legible in a house's smaller rooms

std::string id_template(const sim::env::SceneSet& set) {
  return std::string(set.house ? "house_" : "apt_") + "{seed}" + (set.atypical ? "_atypical" : "");
}

std::vector<unsigned char> encode_png(const cv::Mat& image) {
  std::vector<unsigned char> png;
  cv::imencode(".png", image, png);
  return png;
}

}  // namespace

bool SceneBrowser::is_generated_id(const std::string& id) {
  static const std::regex generated(R"((apt|house)_\d{1,19}(_atypical)?)");
  return std::regex_match(id, generated);
}

nlohmann::json SceneBrowser::catalogue() const {
  nlohmann::json sets = nlohmann::json::array();
  for (const auto& set : sim::env::scene_sets()) {
    auto ids = sim::env::scene_ids(set);
    ids.resize(std::min<std::size_t>(ids.size(), kFirstIdsListed));
    sets.push_back({{"name", set.name}, {"first_seed", set.first_seed}, {"count", set.count}, {"house", set.house},
                    {"atypical", set.atypical}, {"id_template", id_template(set)}, {"first_ids", ids}});
  }
  std::vector<std::string> files;
  const std::string scene_dir = (fs::path(data_dir_) / "scenes").string();
  std::error_code ec;
  if (fs::is_directory(scene_dir, ec)) {
    try {
      files = sim::env::scene_list(scene_dir, scene_dir);
    } catch (const Error&) {
      // A folder without scene files lists none.
    }
  }
  const bool truncated = files.size() > kFilesListed;
  if (truncated) files.resize(kFilesListed);
  return {{"sets", sets}, {"files", files}, {"files_truncated", truncated}};
}

SceneBrowser::Loaded& SceneBrowser::scene_for(const std::string& id) {
  const fs::path scene_dir = fs::path(data_dir_) / "scenes";
  std::error_code ec;
  std::string key = id, load_id = id;
  // A file of a generated id's name under DATA/scenes wins, as it does for jobs (scene_library.h).
  if (!is_generated_id(id) || fs::is_regular_file(scene_dir / id, ec)) {
    SEGNAV_CHECK(!fs::path(id).is_absolute() && id.find("..") == std::string::npos,
                 "id '" + id + "': a scene file is named relative to DATA/scenes, without '..'");
    const fs::path file = scene_dir / id;
    if (!fs::is_regular_file(file, ec))
      throw SceneNotFound("no scene '" + id + "': not a generated id (apt_<seed> or house_<seed>, optionally " +
                          "_atypical) and no file DATA/scenes/" + id + " (GET /api/scenes lists both)");
    load_id = file.string();
    key = load_id + "@" + std::to_string(fs::last_write_time(file, ec).time_since_epoch().count());
  }
  for (auto it = cache_.begin(); it != cache_.end(); ++it)
    if (it->key == key) {
      cache_.splice(cache_.begin(), cache_, it);
      return cache_.front();
    }
  Loaded loaded;
  loaded.key = key;
  loaded.id = id;
  sim::env::SceneSearch search;
  search.scene_dir = scene_dir.string();
  loaded.scene = std::make_unique<sim::Scene>(sim::env::load_scene_by_id(load_id, search, &loaded.report));
  cache_.push_front(std::move(loaded));
  if (cache_.size() > kScenesKept) cache_.pop_back();
  return cache_.front();
}

const sim::nav::NavGrid* SceneBrowser::grid_for(Loaded& loaded) {
  if (!loaded.grid && loaded.grid_error.empty()) {
    try {
      loaded.grid = std::make_unique<sim::nav::NavGrid>(*loaded.scene, sim::nav::AgentSpec{});
    } catch (const Error& e) {
      loaded.grid_error = e.what();
    }
  }
  return loaded.grid.get();
}

nlohmann::json SceneBrowser::info(const std::string& id) {
  auto& loaded = scene_for(id);
  auto info = scene_info(*loaded.scene, loaded.report, id);
  info["id"] = id;
  info["views"] = http::view_count(*loaded.scene);
  return info;
}

int SceneBrowser::view_count(const std::string& id) { return http::view_count(*scene_for(id).scene); }

std::vector<unsigned char> SceneBrowser::view(const std::string& id, int index, int width, int height) {
  const auto camera = view_camera(width, height);
  auto& loaded = scene_for(id);
  if (!loaded.renderer) {
    sim::render::RendererConfig config;
    config.threads = 1;
    loaded.renderer = std::make_unique<sim::render::Renderer>(*loaded.scene, config);
  }
  if (loaded.views.empty()) {
    loaded.views = room_views(*loaded.scene, grid_for(loaded));
    for (auto& pose : loaded.views) face_most_open(*loaded.renderer, pose);
  }
  SEGNAV_CHECK(index >= 0 && static_cast<std::size_t>(index) < loaded.views.size(),
               "index " + std::to_string(index) + " is outside the scene's views 0.." +
                   std::to_string(loaded.views.size()) + " (exclusive)");
  sim::render::Frame frame;
  loaded.renderer->render(camera, loaded.views[static_cast<std::size_t>(index)], sim::render::kOutputRgb, frame);
  cv::Mat bgr;
  cv::cvtColor(cv::Mat(frame.height, frame.width, CV_8UC3, frame.rgb.data()), bgr, cv::COLOR_RGB2BGR);
  return encode_png(bgr);
}

std::vector<unsigned char> SceneBrowser::map(const std::string& id) {
  auto& loaded = scene_for(id);
  if (loaded.map_png.empty()) {
    const auto* grid = grid_for(loaded);
    SEGNAV_CHECK(grid, "scene '" + id + "' has no top-down map: " + loaded.grid_error);
    const sim::nav::TopDownMap map(*loaded.scene, *grid, map_scale(*grid, kMapLongSidePx));
    loaded.map_png = encode_png(room_map(*loaded.scene, map));
  }
  return loaded.map_png;
}

}  // namespace segnav::backend::http
