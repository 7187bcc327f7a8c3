#include "sims/render/renderer.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

#include "sims/core/check.h"

namespace segnav::sim::render {
namespace {

constexpr int kTile = 16;       // tile side in pixels: one work item of the thread pool
constexpr int kPacketSide = 4;  // a 16-ray packet covers 4x4 pixels

struct TileGrid {
  int columns, rows;
  TileGrid(const CameraSpec& spec)
      : columns((spec.width + kTile - 1) / kTile), rows((spec.height + kTile - 1) / kTile) {}
  int count() const { return columns * rows; }
};

// Fills a 16-ray packet for the 4x4 pixel block at (x0, y0); lanes outside the image are invalid.
void fill_packet(const CameraSpec& spec, const CameraBasis& basis, const ImagePlane& plane,
                 int x0, int y0, RTCRayHit16& packet, int valid[16]) {
  for (int lane = 0; lane < 16; ++lane) {
    const int px = x0 + (lane & 3), py = y0 + (lane >> 2);
    valid[lane] = (px < spec.width && py < spec.height) ? -1 : 0;
    const float x = plane.x_of(spec, static_cast<float>(px));
    const float y = plane.y_of(spec, static_cast<float>(py));
    packet.ray.org_x[lane] = basis.origin.x();
    packet.ray.org_y[lane] = basis.origin.y();
    packet.ray.org_z[lane] = basis.origin.z();
    packet.ray.dir_x[lane] = basis.forward.x() + x * basis.right.x() + y * basis.up.x();
    packet.ray.dir_y[lane] = basis.forward.y() + x * basis.right.y() + y * basis.up.y();
    packet.ray.dir_z[lane] = basis.forward.z() + x * basis.right.z() + y * basis.up.z();
    packet.ray.tnear[lane] = spec.near_m;
    packet.ray.tfar[lane] = spec.far_m;
    packet.ray.mask[lane] = 0xFFFFFFFFu;
    packet.ray.flags[lane] = 0;
    packet.hit.geomID[lane] = RTC_INVALID_GEOMETRY_ID;
  }
}

// A cheap integer hash for the wood/grain pattern.
inline std::uint32_t hash3(int x, int y, int z) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u ^
                    static_cast<std::uint32_t>(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  return h ^ (h >> 15);
}

}  // namespace

// Everything the shader needs about a triangle, packed so a hit costs one cache line at most.
// The light is fixed and the surface flat, so Lambert shading is folded in here once.
struct Renderer::TriangleShade {
  std::uint8_t r, g, b, category;     // vertex colour x material colour x shading
  std::uint8_t r2, g2, b2, pattern;   // the same with the material's second colour
  std::int32_t instance;
  float inv_scale;                    // 1 / pattern period
  float nx, ny, nz;                   // unit geometric normal (winding direction)
};

void Frame::allocate(int w, int h, std::uint32_t outputs) {
  width = w;
  height = h;
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  rgb.resize(outputs & kOutputRgb ? 3 * n : 0);
  depth.resize(outputs & kOutputDepth ? n : 0);
  category.resize(outputs & kOutputCategory ? n : 0);
  instance.resize(outputs & kOutputInstance ? n : 0);
  normal.resize(outputs & kOutputNormal ? 3 * n : 0);
}

Renderer::Renderer(const Scene& scene, const RendererConfig& config)
    : scene_(scene), config_(config), caster_(scene), pool_(config.threads) {
  config_.light_direction.normalize();
  shades_.resize(scene.triangles.size() + 1);
  shades_.back() = {0, 0, 0, category::kVoid, 0, 0, 0, 0, -1, 0.f, 0.f, 0.f, 0.f};
  auto to_byte = [](float v) {
    return static_cast<std::uint8_t>(std::clamp(v, 0.f, 1.f) * 255.f + 0.5f);
  };
  for (std::size_t t = 0; t < scene.triangles.size(); ++t) {
    const auto& tri = scene.triangles[t];
    const Instance& inst = scene.instances[static_cast<std::size_t>(scene.triangle_instance[t])];
    const Eigen::Vector3f& p0 = scene.positions[tri[0]];
    Eigen::Vector3f normal = (scene.positions[tri[1]] - p0).cross(scene.positions[tri[2]] - p0);
    if (normal.squaredNorm() > 0) normal.normalize();
    // Two-sided: |n . l|, so a surface seen from behind is lit like its front.
    const float shade =
        config_.ambient + (1.f - config_.ambient) * std::fabs(normal.dot(config_.light_direction));
    const Eigen::Vector3f vertex_color =
        (scene.colors[tri[0]] + scene.colors[tri[1]] + scene.colors[tri[2]]) / 3.f;
    const Eigen::Vector3f c1 = shade * vertex_color.cwiseProduct(inst.material.color);
    const Eigen::Vector3f c2 = shade * vertex_color.cwiseProduct(inst.material.color2);
    shades_[t] = {to_byte(c1.x()), to_byte(c1.y()), to_byte(c1.z()), inst.category,
                  to_byte(c2.x()), to_byte(c2.y()), to_byte(c2.z()),
                  static_cast<std::uint8_t>(inst.material.pattern), scene.triangle_instance[t],
                  inst.material.pattern_scale > 0 ? 1.f / inst.material.pattern_scale : 0.f,
                  normal.x(), normal.y(), normal.z()};
  }
}

Renderer::~Renderer() = default;

void Renderer::render_tile(const CameraSpec& spec, const CameraPose& pose, std::uint32_t outputs,
                           Frame& frame, int tile_index) const {
  const TileGrid grid(spec);
  const int tx = (tile_index % grid.columns) * kTile, ty = (tile_index / grid.columns) * kTile;
  const CameraBasis basis(pose);
  const ImagePlane plane(spec);
  auto* scene = static_cast<RTCScene>(caster_.embree_scene());
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  const bool want_rgb = outputs & kOutputRgb, want_depth = outputs & kOutputDepth,
             want_category = outputs & kOutputCategory, want_instance = outputs & kOutputInstance,
             want_normal = outputs & kOutputNormal;
  const auto miss = static_cast<std::uint32_t>(shades_.size() - 1);  // the "nothing hit" entry

  alignas(64) RTCRayHit16 packet;
  alignas(64) int valid[16];
  for (int by = ty; by < std::min(ty + kTile, spec.height); by += kPacketSide) {
    for (int bx = tx; bx < std::min(tx + kTile, spec.width); bx += kPacketSide) {
      fill_packet(spec, basis, plane, bx, by, packet, valid);
      rtcIntersect16(valid, scene, &context, &packet);
      for (int lane = 0; lane < 16; ++lane) {
        if (!valid[lane]) continue;
        const std::size_t pixel =
            static_cast<std::size_t>(by + (lane >> 2)) * spec.width + bx + (lane & 3);
        // Branch-free hit/miss: a miss reads the sentinel shade (void, -1, black) and depth 0.
        const bool hit = packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID;
        const TriangleShade& s = shades_[hit ? packet.hit.primID[lane] : miss];
        const float t = hit ? packet.ray.tfar[lane] : 0.f;
        if (want_depth) frame.depth[pixel] = t;
        if (want_category) frame.category[pixel] = s.category;
        if (want_instance) frame.instance[pixel] = s.instance;
        if (want_normal) {
          const float dx = packet.ray.dir_x[lane], dy = packet.ray.dir_y[lane], dz = packet.ray.dir_z[lane];
          const float facing = (s.nx * dx + s.ny * dy + s.nz * dz) > 0 ? -1.f : 1.f;
          frame.normal[3 * pixel] = facing * s.nx;
          frame.normal[3 * pixel + 1] = facing * s.ny;
          frame.normal[3 * pixel + 2] = facing * s.nz;
        }
        if (!want_rgb) continue;
        std::uint8_t* out = &frame.rgb[3 * pixel];
        float mix = 0.f;
        if (s.pattern != 0) {
          const float hx = (packet.ray.org_x[lane] + t * packet.ray.dir_x[lane]) * s.inv_scale;
          const float hy = (packet.ray.org_y[lane] + t * packet.ray.dir_y[lane]) * s.inv_scale;
          const float hz = (packet.ray.org_z[lane] + t * packet.ray.dir_z[lane]) * s.inv_scale;
          const int ix = static_cast<int>(std::floor(hx)), iy = static_cast<int>(std::floor(hy)),
                    iz = static_cast<int>(std::floor(hz));
          switch (static_cast<Pattern>(s.pattern)) {
            case Pattern::kChecker: mix = static_cast<float>((ix + iy + iz) & 1); break;
            case Pattern::kStripes: mix = static_cast<float>(static_cast<int>(std::floor(hx + hy + hz)) & 1); break;
            case Pattern::kGrain:
              mix = static_cast<float>(hash3(ix * 4 + static_cast<int>(hy * 4.f), iy, iz) & 255u) * (1.f / 255.f);
              break;
            case Pattern::kPlain: break;
          }
        }
        out[0] = static_cast<std::uint8_t>(s.r + mix * (s.r2 - s.r));
        out[1] = static_cast<std::uint8_t>(s.g + mix * (s.g2 - s.g));
        out[2] = static_cast<std::uint8_t>(s.b + mix * (s.b2 - s.b));
      }
    }
  }
}

void Renderer::render(const CameraSpec& spec, const CameraPose& pose, std::uint32_t outputs,
                      Frame& frame) {
  render_batch(spec, std::span<const CameraPose>(&pose, 1), outputs, std::span<Frame>(&frame, 1));
}

void Renderer::render_batch(const CameraSpec& spec, std::span<const CameraPose> poses,
                            std::uint32_t outputs, std::span<Frame> frames) {
  SEGNAV_ASSERT(poses.size() == frames.size());
  spec.validate();
  for (auto& f : frames) f.allocate(spec.width, spec.height, outputs);
  const int tiles = TileGrid(spec).count();
  pool_.parallel_for(tiles * static_cast<int>(poses.size()), [&](int item, int) {
    const auto f = static_cast<std::size_t>(item / tiles);
    render_tile(spec, poses[f], outputs, frames[f], item % tiles);
  });
}

std::int64_t Renderer::cast_primary_rays(const CameraSpec& spec, const CameraPose& pose) {
  spec.validate();
  const TileGrid grid(spec);
  std::vector<std::int64_t> hits_per_thread(static_cast<std::size_t>(pool_.size()), 0);
  pool_.parallel_for(grid.count(), [&](int tile_index, int thread) {
    const int tx = (tile_index % grid.columns) * kTile, ty = (tile_index / grid.columns) * kTile;
    const CameraBasis basis(pose);
    const ImagePlane plane(spec);
    auto* scene = static_cast<RTCScene>(caster_.embree_scene());
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    alignas(64) RTCRayHit16 packet;
    alignas(64) int valid[16];
    std::int64_t hits = 0;
    for (int by = ty; by < std::min(ty + kTile, spec.height); by += kPacketSide)
      for (int bx = tx; bx < std::min(tx + kTile, spec.width); bx += kPacketSide) {
        fill_packet(spec, basis, plane, bx, by, packet, valid);
        rtcIntersect16(valid, scene, &context, &packet);
        for (int lane = 0; lane < 16; ++lane)
          hits += (valid[lane] != 0) & (packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID);
      }
    hits_per_thread[static_cast<std::size_t>(thread)] += hits;
  });
  std::int64_t total = 0;
  for (auto h : hits_per_thread) total += h;
  return total;
}

}  // namespace segnav::sim::render
