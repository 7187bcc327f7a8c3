// The scenes behind the dashboard's Scenes page: the scene sets and the scene files under
// DATA/scenes, and one scene at a time by id (a generated apartment or house, or a file under
// DATA/scenes) with its figures, a few rendered views and a top-down map with its rooms named.
// The last scenes asked for stay loaded, so the page's views and map after its info only render.
// It runs on the server's thread, as the replay renderer does: a scene's first request loads or
// generates it, its first view or map builds its navigation grid.
#pragma once

#include <list>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "sims/core/check.h"
#include "sims/nav/nav_grid.h"
#include "sims/nav/top_down_map.h"
#include "sims/render/renderer.h"
#include "sims/scene/scene_io.h"

namespace segnav::backend::http {

// An id that names no scene: neither a generated id nor a file under DATA/scenes.
class SceneNotFound : public Error {
 public:
  using Error::Error;
};

// Every call taking an id throws SceneNotFound for an unknown id, and segnav::Error for an id that
// is not allowed (absolute, with '..') or a file the loader refuses (with the loader's message).
class SceneBrowser {
 public:
  explicit SceneBrowser(std::string data_dir) : data_dir_(std::move(data_dir)) {}

  // {"sets": [{name, first_seed, count, house, atypical, id_template, first_ids}, ...],
  //  "files": [path relative to DATA/scenes, ...], "files_truncated": bool}
  nlohmann::json catalogue() const;

  // The scene's figures (scene_summary.h) with "id" and "views" (how many view() offers).
  nlohmann::json info(const std::string& id);
  int view_count(const std::string& id);
  // PNG, width x height: view `index` in [0, view_count): one per room (the whole scene when it
  // has no rooms), posed by room_views and turned by face_most_open (scene_views.h).
  std::vector<unsigned char> view(const std::string& id, int index, int width, int height);
  // PNG: the top-down map with every room outlined and labelled with its name; segnav::Error when
  // the scene has no navigable floor to map.
  std::vector<unsigned char> map(const std::string& id);

  // Generated scenes never change, so their images may be cached by the browser.
  static bool is_generated_id(const std::string& id);

 private:
  struct Loaded {
    std::string key;  // the id, or the file and its modification time
    std::string id;
    sim::LoadReport report;
    std::unique_ptr<sim::Scene> scene;
    std::unique_ptr<sim::render::Renderer> renderer;  // built on the first view
    std::unique_ptr<sim::nav::NavGrid> grid;          // built on the first view or map
    std::string grid_error;                           // why there is no grid, once tried
    std::vector<sim::render::CameraPose> views;
    std::vector<unsigned char> map_png;
  };
  Loaded& scene_for(const std::string& id);
  const sim::nav::NavGrid* grid_for(Loaded& loaded);

  std::string data_dir_;
  std::list<Loaded> cache_;  // most recent first
};

}  // namespace segnav::backend::http
