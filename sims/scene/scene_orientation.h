// Which way is up in a scene file. segnav's world is Y up with the agent's default view along -Z
// (Habitat's convention); scans and Habitat stages are often Z up. A file's orientation is given
// as its up and front axes (Habitat's stage "up"/"front"), and loading rotates the file so that
// up becomes +Y and front becomes -Z.
//
// Where the axes come from, first match wins:
//   1. --up / --front (LoadOptions::up, ::front): "y", "-z", "x", ... or "x,y,z" components;
//   2. a Habitat stage config: LoadOptions::stage_config, else "<stem>.stage_config.json" beside
//      the scene file (stem: the file name up to its first '.');
//   3. the stage defaults ("stages" -> "default_attributes") of a "*.scene_dataset_config.json"
//      in the scene's folder or up to three folders above;
//   4. Y up, front -Z.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>

#include "sims/scene/scene.h"

namespace segnav::sim {

struct Orientation {
  Eigen::Vector3f up{0, 1, 0};
  Eigen::Vector3f front{0, 0, -1};
  std::string source = "default";  // "--up", a config file's path, or "default"

  bool is_identity() const;
  std::string describe() const;  // "up +Z, front +Y (from FILE)"
};

// "y", "-z", "+x" or "0,0,1". Throws segnav::Error naming `what` (e.g. "--up") otherwise.
Eigen::Vector3f parse_axis(const std::string& text, const std::string& what);

// The orientation of the scene file at `path` (see above). `up`/`front` are option texts (empty:
// not given); a front given without up pairs with the default up. Throws segnav::Error naming
// the file when a config is unreadable or its axes are not perpendicular unit axes.
Orientation scene_orientation(const std::string& path, const std::string& up, const std::string& front,
                              const std::string& stage_config);

// Rotates the scene's positions so that `o.up` becomes +Y and `o.front` -Z (nothing when identity).
void apply_orientation(Scene& scene, const Orientation& o);

// Is there a floor under the current Y-up frame? The floor is the largest flat plane of a room
// (a wall's plane is smaller than the floor of any room deeper than it is tall), so `warning` is
// set when the largest plane of the scene does not face along Y, naming the axis that would fit:
// a scene loaded with the wrong up axis.
struct FloorCheck {
  double up_area_m2 = 0;                  // the largest plane facing +-Y
  Eigen::Vector3d axis_area_m2{0, 0, 0};  // the largest plane facing along each world axis
  std::optional<std::string> warning;
};
FloorCheck check_floor(const Scene& scene);

}  // namespace segnav::sim
