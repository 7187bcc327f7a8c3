// The Embree renderer: one primary ray per pixel, traced in 16-ray packets (4x4 pixels). Each
// ray yields, as requested: RGB (Lambert shading with a fixed light plus ambient, or the scene's
// own lights with shadows when it has some, over per-vertex colour x material pattern x texture), depth in metres along the
// optical axis, category id, instance id and the world-frame unit surface normal.
// Work is split into strips of full rows spread over a thread pool.
//
// Headless by nature: no display, no GPU, no EGL. Optical and scene flow are derived from the
// depth of two frames (flow.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include "sims/core/thread_pool.h"
#include "sims/render/camera.h"
#include "sims/render/ray_caster.h"
#include "sims/scene/scene.h"

namespace segnav::sim::render {

enum Output : std::uint32_t {
  kOutputRgb = 1u << 0,
  kOutputDepth = 1u << 1,
  kOutputCategory = 1u << 2,
  kOutputInstance = 1u << 3,
  kOutputNormal = 1u << 4,
  kOutputRgbDepthSemantic = kOutputRgb | kOutputDepth | kOutputCategory | kOutputInstance,
  kOutputAll = kOutputRgbDepthSemantic | kOutputNormal,
};

// One rendered frame; buffers that were not requested stay empty. Row-major, top row first.
struct Frame {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;        // 3 per pixel
  std::vector<float> depth;             // metres along the optical axis; 0 = nothing in range
  std::vector<std::uint8_t> category;   // mpcat40 id; 0 (void) = nothing hit
  std::vector<std::int32_t> instance;   // index into Scene::instances; -1 = nothing hit
  std::vector<float> normal;            // 3 per pixel, world frame, unit; 0 = nothing hit
  void allocate(int w, int h, std::uint32_t outputs);
};

struct RendererConfig {
  int threads = 2;                       // total threads rendering one frame (caller included)
  Eigen::Vector3f light_direction{0.35f, 1.f, 0.25f};  // towards the light; normalised on use
  float ambient = 0.4f;
  // A scene with lights (houses) is shaded by them, with shadows (lighting.h), unless this is
  // off; a scene without lights always gets the fixed directional light above.
  bool scene_lights = true;
};

namespace detail {
struct ShadeTable;  // per-triangle shading data, packet_shading.h
struct LightTable;  // the scene's lights by room, lighting.h
}

class Renderer {
 public:
  Renderer(const Scene& scene, const RendererConfig& config = {});
  ~Renderer();

  const Scene& scene() const { return scene_; }
  const RayCaster& ray_caster() const { return caster_; }
  bool lit_by_scene() const { return lights_ != nullptr; }
  int threads() const { return pool_.size(); }
  // Bytes of texels the renderer holds: every level of every texture (level 0 and its mips).
  std::size_t texture_bytes() const;

  void render(const CameraSpec& spec, const CameraPose& pose, std::uint32_t outputs, Frame& frame);

  // Renders several poses at once, with the strips of all frames in one parallel loop (better
  // use of the threads at small resolutions).
  void render_batch(const CameraSpec& spec, std::span<const CameraPose> poses,
                    std::uint32_t outputs, std::span<Frame> frames);

  // The same primary rays as render(), intersected and nothing else (no shading, no writes):
  // the raw Embree throughput the benchmark compares against. Returns the number of hits.
  std::int64_t cast_primary_rays(const CameraSpec& spec, const CameraPose& pose);

  // The number of pixels of `category` in the frame render() would give at `pose`: the same count
  // as its category output, for a fraction of the rays when the category is small in view, since
  // only rays that pass through the bounding box of one of the category's instances are traced
  // (a ray that passes through none cannot end on the category).
  std::int64_t count_category(const CameraSpec& spec, const CameraPose& pose, CategoryId category);

 private:
  void render_strip(const CameraSpec& spec, const CameraPose& pose, std::uint32_t outputs,
                   Frame& frame, int strip) const;

  const Scene& scene_;
  RendererConfig config_;
  RayCaster caster_;
  std::unique_ptr<detail::ShadeTable> shades_;
  std::unique_ptr<detail::LightTable> lights_;  // null: the fixed directional light
  ThreadPool pool_;
  std::vector<std::pair<CategoryId, Bounds>> instance_bounds_;  // of every instance with triangles
};

}  // namespace segnav::sim::render
