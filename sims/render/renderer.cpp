#include "sims/render/renderer.h"

#include <embree3/rtcore.h>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "sims/core/check.h"
#include "sims/render/lighting.h"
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
  if (config_.scene_lights && !scene.lights.empty())
    lights_ = std::make_unique<detail::LightTable>(detail::LightTable::build(scene));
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
    // Lit by the scene's lights, the table holds albedo and light_packet shades each hit.
    const float shade = lights_ ? 1.f
        : config_.ambient + (1.f - config_.ambient) * std::fabs(normal.dot(config_.light_direction));
    const Eigen::Vector3f vertex_color =
        (scene.colors[tri[0]] + scene.colors[tri[1]] + scene.colors[tri[2]]) / 3.f;
    t.color[i] = pack(shade * vertex_color.cwiseProduct(inst.material.color), inst.category);
    t.color2[i] = pack(shade * vertex_color.cwiseProduct(inst.material.color2),
                       static_cast<std::uint32_t>(inst.material.pattern));
    if (scene.texture_of(i) >= 0) t.color2[i] |= detail::kTexturedBit;
    t.instance[i] = scene.triangle_instance[i];
    t.inv_scale[i] = inst.material.pattern_scale > 0 ? 1.f / inst.material.pattern_scale : 0.f;
    for (int k = 0; k < 3; ++k) t.normal[3 * i + k] = normal[k];
  }
  std::vector<Bounds> bounds(scene.instances.size(), Bounds{Eigen::Vector3f::Constant(1e30f), Eigen::Vector3f::Constant(-1e30f)});
  std::vector<char> has_triangles(scene.instances.size(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto k = static_cast<std::size_t>(scene.triangle_instance[i]);
    has_triangles[k] = 1;
    for (auto v : scene.triangles[i]) {
      bounds[k].min = bounds[k].min.cwiseMin(scene.positions[v]);
      bounds[k].max = bounds[k].max.cwiseMax(scene.positions[v]);
    }
  }
  for (std::size_t k = 0; k < bounds.size(); ++k)
    if (has_triangles[k]) instance_bounds_.push_back({scene.instances[k].category, bounds[k]});
  if (!scene.textures.empty()) {
    t.texture.assign(n + 1, -1);
    t.uv.assign(6 * (n + 1), 0.f);
    t.texel_density.assign(n + 1, 0.f);
    for (std::size_t i = 0; i < n; ++i) {
      t.texture[i] = scene.texture_of(i);
      if (t.texture[i] < 0) continue;
      float corners[3][3];
      for (int k = 0; k < 3; ++k) {
        const auto v = scene.triangles[i][static_cast<std::size_t>(k)];
        const Eigen::Vector2f& uv = scene.uvs[v];
        t.uv[6 * i + 2 * k] = uv.x();
        t.uv[6 * i + 2 * k + 1] = uv.y();
        for (int c = 0; c < 3; ++c) corners[k][c] = scene.positions[v][c];
      }
      const Texture& tex = scene.textures[static_cast<std::size_t>(t.texture[i])];
      t.texel_density[i] = detail::texel_density(corners[0], corners[1], corners[2], &t.uv[6 * i], tex.width, tex.height);
    }
    for (const Texture& tex : scene.textures) {
      detail::ShadeTexture st;
      st.width = tex.width;
      st.height = tex.height;
      st.texels.resize(static_cast<std::size_t>(tex.width) * static_cast<std::size_t>(tex.height));
      for (std::size_t p = 0; p < st.texels.size(); ++p)
        st.texels[p] = tex.rgb[3 * p] | static_cast<std::uint32_t>(tex.rgb[3 * p + 1]) << 8 |
                       static_cast<std::uint32_t>(tex.rgb[3 * p + 2]) << 16;
      t.textures.push_back(std::move(st));
    }
    detail::build_mips(t);
    t.textures.clear();  // level 0 is in the mip pool now
    t.textures.shrink_to_fit();
  }
  t.color[n] = static_cast<std::uint32_t>(category::kVoid) << 24;
  t.color2[n] = 0;
  t.instance[n] = -1;
  t.inv_scale[n] = 0.f;
}

Renderer::~Renderer() = default;

namespace {

// Traces one strip of primary rays packet by packet and hands each traced packet, with the
// pixel of its top-left lane, to on_packet(packet, valid, bx, by). keep(packet, valid) may clear
// lanes of a packet before it is traced; a packet it returns false for is not traced at all.
constexpr auto kTraceAll = [](const RTCRayHit16&, int*) { return true; };

template <class OnPacket, class Keep = std::remove_cv_t<decltype(kTraceAll)>>
void trace_strip(RTCScene scene, const CameraSpec& spec, const CameraPose& pose, int strip, OnPacket&& on_packet,
                 const Keep& keep = kTraceAll) {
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
      if (!keep(packet, valid)) continue;
      rtcIntersect16(valid, scene, &context, &packet);
      on_packet(packet, valid, bx, by);
    }
}

#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)
// Row r of a 4x4 packet is 128-bit lane r of the 16-lane vector.
template <int R>
void store_row(float* dst, __m512 v) { _mm_storeu_ps(dst, _mm512_extractf32x4_ps(v, R)); }
template <int R>
void store_row(std::int32_t* dst, __m512i v) { _mm_storeu_si128(reinterpret_cast<__m128i*>(dst), _mm512_extracti32x4_epi32(v, R)); }

void write_packet_rows(Frame& frame, std::size_t pixel, std::size_t stride, const PacketShading& lanes, bool depth,
                       bool instance, bool category, bool rgb) {
  if (depth) {
    const __m512 t = _mm512_load_ps(lanes.t);
    float* d = &frame.depth[pixel];
    store_row<0>(d, t), store_row<1>(d + stride, t), store_row<2>(d + 2 * stride, t), store_row<3>(d + 3 * stride, t);
  }
  if (instance) {
    const __m512i v = _mm512_load_si512(lanes.instance);
    std::int32_t* d = &frame.instance[pixel];
    store_row<0>(d, v), store_row<1>(d + stride, v), store_row<2>(d + 2 * stride, v), store_row<3>(d + 3 * stride, v);
  }
  if (category) {  // the top byte of each packed colour; row r is bytes 4r..4r+3
    const __m128i bytes = _mm512_cvtepi32_epi8(_mm512_srli_epi32(_mm512_load_si512(lanes.color), 24));
    std::uint8_t* d = &frame.category[pixel];
    const std::uint32_t r0 = static_cast<std::uint32_t>(_mm_extract_epi32(bytes, 0)),
                        r1 = static_cast<std::uint32_t>(_mm_extract_epi32(bytes, 1)),
                        r2 = static_cast<std::uint32_t>(_mm_extract_epi32(bytes, 2)),
                        r3 = static_cast<std::uint32_t>(_mm_extract_epi32(bytes, 3));
    std::memcpy(d, &r0, 4), std::memcpy(d + stride, &r1, 4), std::memcpy(d + 2 * stride, &r2, 4),
        std::memcpy(d + 3 * stride, &r3, 4);
  }
  if (rgb) {  // RGBX words to RGB bytes: each 128-bit lane keeps its low 12 bytes
    const __m512i drop_x = _mm512_broadcast_i32x4(_mm_setr_epi8(0, 1, 2, 4, 5, 6, 8, 9, 10, 12, 13, 14, -1, -1, -1, -1));
    const __m512i packed = _mm512_shuffle_epi8(_mm512_load_si512(lanes.rgbx), drop_x);
    std::uint8_t* d = &frame.rgb[3 * pixel];
    const std::size_t row = 3 * stride;
    constexpr __mmask16 k12 = 0x0FFF;
    _mm_mask_storeu_epi8(d, k12, _mm512_extracti32x4_epi32(packed, 0));
    _mm_mask_storeu_epi8(d + row, k12, _mm512_extracti32x4_epi32(packed, 1));
    _mm_mask_storeu_epi8(d + 2 * row, k12, _mm512_extracti32x4_epi32(packed, 2));
    _mm_mask_storeu_epi8(d + 3 * row, k12, _mm512_extracti32x4_epi32(packed, 3));
  }
}
#endif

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
  args.pixel_angle = 2.f * ImagePlane(spec).tan_x / static_cast<float>(spec.width);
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
    if (lights_ && want_rgb) detail::light_packet(*lights_, table, static_cast<RTCScene>(caster_.embree_scene()), packet, lanes);
#if defined(__AVX512F__) && defined(__AVX512BW__) && defined(__AVX512VL__)
    // A whole packet without normals: each output's four rows straight from vector registers
    // (the scalar rows below cost a fifth of a frame at 128×128).
    if (rows == kPacketSide && columns == kPacketSide && !want_normal) {
      write_packet_rows(frame, static_cast<std::size_t>(by) * spec.width + bx, spec.width, lanes, want_depth,
                        want_instance, want_category, want_rgb);
      return;
    }
#endif
    // Writes, one packet row (4 pixels) at a time.
    for (int r = 0; r < rows; ++r) {
      const std::size_t pixel = static_cast<std::size_t>(by + r) * spec.width + bx;
      const int l0 = 4 * r;
      if (want_depth) std::copy_n(&t[l0], columns, &frame.depth[pixel]);
      if (want_instance) std::copy_n(&instance[l0], columns, &frame.instance[pixel]);
      if (want_category)
        for (int c = 0; c < columns; ++c) frame.category[pixel + c] = static_cast<std::uint8_t>(color[l0 + c] >> 24);
      if (want_rgb)
        for (int c = 0; c < columns; ++c) std::memcpy(&frame.rgb[3 * (pixel + c)], &lanes.rgbx[l0 + c], 3);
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

std::size_t Renderer::texture_bytes() const { return shades_->mips.pool.size() * sizeof(std::uint32_t); }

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

std::int64_t Renderer::count_category(const CameraSpec& spec, const CameraPose& pose, CategoryId category) {
  spec.validate();
  // The category's boxes, grown by a millimetre so that rounding in the slab test below never
  // turns away a ray that Embree would find on a face of the box.
  std::vector<Bounds> boxes;
  for (const auto& [c, b] : instance_bounds_)
    if (c == category) boxes.push_back({b.min.array() - 1e-3f, b.max.array() + 1e-3f});
  if (boxes.empty()) return 0;
  const RTCScene scene = static_cast<RTCScene>(caster_.embree_scene());
  const ShadeTable& table = *shades_;
  std::vector<std::int64_t> per_thread(static_cast<std::size_t>(pool_.size()), 0);
  // Clears the lanes whose rays pass through none of the boxes; no lane left: nothing to trace.
  auto towards_boxes = [&](const RTCRayHit16& packet, int* valid) {
    bool any = false;
    for (int lane = 0; lane < 16; ++lane) {
      if (!valid[lane]) continue;
      const float o[3] = {packet.ray.org_x[lane], packet.ray.org_y[lane], packet.ray.org_z[lane]};
      const float d[3] = {packet.ray.dir_x[lane], packet.ray.dir_y[lane], packet.ray.dir_z[lane]};
      bool through = false;
      for (const auto& b : boxes) {
        float lo = spec.near_m, hi = spec.far_m;
        for (int k = 0; k < 3 && lo <= hi; ++k) {
          const float inv = 1.f / d[k];  // ±inf along an axis the ray does not move on
          float t0 = (b.min[k] - o[k]) * inv, t1 = (b.max[k] - o[k]) * inv;
          if (t0 > t1) std::swap(t0, t1);
          lo = std::fmax(lo, t0);  // fmax/fmin ignore a NaN (0 × inf): no constraint
          hi = std::fmin(hi, t1);
        }
        if (lo <= hi) {
          through = true;
          break;
        }
      }
      if (!through) valid[lane] = 0;
      any = any || through;
    }
    return any;
  };
  pool_.parallel_for(strip_count(spec), [&](int strip, int thread) {
    std::int64_t count = 0;
    trace_strip(scene, spec, pose, strip,
                [&](const RTCRayHit16& packet, const int* valid, int, int) {
                  for (int lane = 0; lane < 16; ++lane)
                    if (valid[lane] && packet.hit.geomID[lane] != RTC_INVALID_GEOMETRY_ID &&
                        (table.color[packet.hit.primID[lane]] >> 24) == category)
                      ++count;
                },
                towards_boxes);
    per_thread[static_cast<std::size_t>(thread)] += count;
  });
  std::int64_t total = 0;
  for (auto c : per_thread) total += c;
  return total;
}

}  // namespace segnav::sim::render
