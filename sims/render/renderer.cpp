#include "sims/render/renderer.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "sims/core/check.h"
#include "sims/render/packet_shading.h"

namespace segnav::sim::render {

using detail::PacketShading;
using detail::ShadeTable;

namespace {

// A work item of the thread pool is a strip of full image rows, so that two threads never write
// the same cache line of an output buffer (narrow square tiles shared lines and thrashed).
constexpr int kStripRows = 8;
constexpr int kPacketSide = 4;  // a 16-ray packet covers 4x4 pixels

int strip_count(const CameraSpec& spec) { return (spec.height + kStripRows - 1) / kStripRows; }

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

}  // namespace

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
    : scene_(scene), config_(config), caster_(scene), shades_(std::make_unique<detail::ShadeTable>()),
      pool_(config.threads) {
  config_.light_direction.normalize();
  auto to_byte = [](float v) {
    return static_cast<std::uint32_t>(std::clamp(v, 0.f, 1.f) * 255.f + 0.5f);
  };
  auto pack = [&](const Eigen::Vector3f& c, std::uint32_t top) {
    return to_byte(c.x()) | to_byte(c.y()) << 8 | to_byte(c.z()) << 16 | top << 24;
  };
  ShadeTable& t = *shades_;
  const std::size_t n = scene.triangles.size();
  t.color.resize(n + 1);
  t.color2.resize(n + 1);
  t.instance.resize(n + 1);
  t.inv_scale.resize(n + 1);
  t.normal.resize(3 * (n + 1));
  for (std::size_t i = 0; i < n; ++i) {
    const auto& tri = scene.triangles[i];
    const Instance& inst = scene.instances[static_cast<std::size_t>(scene.triangle_instance[i])];
    const Eigen::Vector3f& p0 = scene.positions[tri[0]];
    Eigen::Vector3f normal = (scene.positions[tri[1]] - p0).cross(scene.positions[tri[2]] - p0);
    if (normal.squaredNorm() > 0) normal.normalize();
    // Two-sided: |n . l|, so a surface seen from behind is lit like its front.
    const float shade =
        config_.ambient + (1.f - config_.ambient) * std::fabs(normal.dot(config_.light_direction));
    const Eigen::Vector3f vertex_color =
        (scene.colors[tri[0]] + scene.colors[tri[1]] + scene.colors[tri[2]]) / 3.f;
    t.color[i] = pack(shade * vertex_color.cwiseProduct(inst.material.color), inst.category);
    t.color2[i] = pack(shade * vertex_color.cwiseProduct(inst.material.color2),
                       static_cast<std::uint32_t>(inst.material.pattern));
    t.instance[i] = scene.triangle_instance[i];
    t.inv_scale[i] = inst.material.pattern_scale > 0 ? 1.f / inst.material.pattern_scale : 0.f;
    for (int k = 0; k < 3; ++k) t.normal[3 * i + k] = normal[k];
  }
  t.color[n] = static_cast<std::uint32_t>(category::kVoid) << 24;
  t.color2[n] = 0;
  t.instance[n] = -1;
  t.inv_scale[n] = 0.f;
}

Renderer::~Renderer() = default;

namespace {

// Traces one strip of primary rays packet by packet and hands each traced packet, with the
// pixel of its top-left lane, to on_packet(packet, valid, bx, by).
template <class OnPacket>
void trace_strip(RTCScene scene, const CameraSpec& spec, const CameraPose& pose, int strip, OnPacket&& on_packet) {
  const int ty = strip * kStripRows;
  const CameraBasis basis(pose);
  const ImagePlane plane(spec);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 packet;
  alignas(64) int valid[16];
  for (int by = ty; by < std::min(ty + kStripRows, spec.height); by += kPacketSide)
    for (int bx = 0; bx < spec.width; bx += kPacketSide) {
      fill_packet(spec, basis, plane, bx, by, packet, valid);
      rtcIntersect16(valid, scene, &context, &packet);
      on_packet(packet, valid, bx, by);
    }
}

}  // namespace

void Renderer::render_strip(const CameraSpec& spec, const CameraPose& pose, std::uint32_t outputs,
                           Frame& frame, int strip) const {
  const bool want_rgb = outputs & kOutputRgb, want_depth = outputs & kOutputDepth,
             want_category = outputs & kOutputCategory, want_instance = outputs & kOutputInstance,
             want_normal = outputs & kOutputNormal;
  const ShadeTable& table = *shades_;
  detail::ShadeArgs args;
  args.miss = static_cast<std::uint32_t>(table.instance.size() - 1);
  args.ox = pose.position.x(), args.oy = pose.position.y(), args.oz = pose.position.z();
  args.want_instance = want_instance;
  args.want_rgb = want_rgb;
  alignas(64) PacketShading lanes;
  const std::uint32_t* prim = lanes.prim;
  const std::uint32_t* color = lanes.color;
  const std::int32_t* instance = lanes.instance;
  const float* t = lanes.t;
  trace_strip(static_cast<RTCScene>(caster_.embree_scene()), spec, pose, strip,
              [&](const RTCRayHit16& packet, const int*, int bx, int by) {
    const int rows = std::min(kPacketSide, spec.height - by);
    const int columns = std::min(kPacketSide, spec.width - bx);
    detail::shade_packet(table, packet, args, lanes);
    // Writes, one packet row (4 pixels) at a time.
    for (int r = 0; r < rows; ++r) {
      const std::size_t pixel = static_cast<std::size_t>(by + r) * spec.width + bx;
      const int l0 = 4 * r;
      if (want_depth) std::copy_n(&t[l0], columns, &frame.depth[pixel]);
      if (want_instance) std::copy_n(&instance[l0], columns, &frame.instance[pixel]);
      const std::uint32_t* rgbx = &lanes.rgbx[l0];
      if (want_category) {
        if (columns == kPacketSide) {  // four category bytes in one store
          const std::uint32_t packed = (color[l0] >> 24) | (color[l0 + 1] >> 24) << 8 | (color[l0 + 2] >> 24) << 16 |
                                       (color[l0 + 3] >> 24) << 24;
          std::memcpy(&frame.category[pixel], &packed, 4);
        } else {
          for (int c = 0; c < columns; ++c) frame.category[pixel + c] = static_cast<std::uint8_t>(color[l0 + c] >> 24);
        }
      }
      if (want_rgb) {
        if (columns == kPacketSide) {  // four RGBX words to twelve RGB bytes in three stores
          const std::uint32_t packed[3] = {(rgbx[0] & 0xFFFFFFu) | rgbx[1] << 24,
                                           (rgbx[1] >> 8 & 0xFFFFu) | rgbx[2] << 16,
                                           (rgbx[2] >> 16 & 0xFFu) | rgbx[3] << 8};
          std::memcpy(&frame.rgb[3 * pixel], packed, 12);
        } else {
          for (int c = 0; c < columns; ++c) std::memcpy(&frame.rgb[3 * (pixel + c)], &rgbx[c], 3);
        }
      }
      if (want_normal)
        for (int c = 0; c < columns; ++c) {
          const int l = l0 + c;
          const float* n = &table.normal[3 * static_cast<std::size_t>(prim[l])];
          const float facing =
              (n[0] * packet.ray.dir_x[l] + n[1] * packet.ray.dir_y[l] + n[2] * packet.ray.dir_z[l]) > 0 ? -1.f : 1.f;
          for (int k = 0; k < 3; ++k) frame.normal[3 * (pixel + c) + k] = facing * n[k];
        }
    }
  });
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
  const int tiles = strip_count(spec);
  pool_.parallel_for(tiles * static_cast<int>(poses.size()), [&](int item, int) {
    const auto f = static_cast<std::size_t>(item / tiles);
    render_strip(spec, poses[f], outputs, frames[f], item % tiles);
  });
}

std::int64_t Renderer::cast_primary_rays(const CameraSpec& spec, const CameraPose& pose) {
  spec.validate();
  std::vector<std::int64_t> hits_per_thread(static_cast<std::size_t>(pool_.size()), 0);
  pool_.parallel_for(strip_count(spec), [&](int strip, int thread) {
    std::int64_t hits = 0;
    trace_strip(static_cast<RTCScene>(caster_.embree_scene()), spec, pose, strip,
                [&](const RTCRayHit16& packet, const int* valid, int, int) {
                  for (int lane = 0; lane < 16; ++lane)
                    hits += (valid[lane] != 0) & (packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID);
                });
    hits_per_thread[static_cast<std::size_t>(thread)] += hits;
  });
  std::int64_t total = 0;
  for (auto h : hits_per_thread) total += h;
  return total;
}

}  // namespace segnav::sim::render
