#include "sims/render/renderer.h"

#include <embree3/rtcore.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cstring>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include <cmath>

#include "sims/core/check.h"

namespace segnav::sim::render {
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

// A cheap integer hash for the wood/grain pattern.
inline std::uint32_t hash3(int x, int y, int z) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u ^
                    static_cast<std::uint32_t>(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  return h ^ (h >> 15);
}

}  // namespace

// Everything the shader needs per triangle, as parallel arrays so that the 16 lanes of a packet
// gather each field with one vector load. The light is fixed and every triangle flat, so Lambert
// shading is folded into the colours here, once. The last entry stands for "nothing hit".
namespace detail {
struct ShadeTable {
  std::vector<std::uint32_t> color;   // r | g << 8 | b << 16 | category << 24
  std::vector<std::uint32_t> color2;  // second pattern colour, pattern << 24
  std::vector<std::int32_t> instance;
  std::vector<float> inv_scale;       // 1 / pattern period
  std::vector<float> normal;          // 3 per triangle, unit, winding direction
};
}  // namespace detail
using detail::ShadeTable;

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

// What the 16 lanes of one packet resolve to, before it is written into the frame.
struct alignas(64) PacketShading {
  std::uint32_t prim[16];      // triangle, or the miss entry
  float t[16];                 // depth; 0 on a miss
  std::uint32_t color[16];     // packed colour with the category in the top byte
  std::int32_t instance[16];
  std::uint32_t rgbx[16];      // shaded colour, r | g << 8 | b << 16
};

namespace {

// The pattern mix factor in [0, 1] for a hit point already divided by the pattern period.
inline float pattern_mix(std::uint32_t pattern, float hx, float hy, float hz) {
  const int ix = static_cast<int>(std::floor(hx)), iy = static_cast<int>(std::floor(hy)),
            iz = static_cast<int>(std::floor(hz));
  switch (static_cast<Pattern>(pattern)) {
    case Pattern::kChecker: return static_cast<float>((ix + iy + iz) & 1);
    case Pattern::kStripes: return static_cast<float>(static_cast<int>(std::floor(hx + hy + hz)) & 1);
    case Pattern::kGrain:
      return static_cast<float>(hash3(ix * 4 + static_cast<int>(hy * 4.f), iy, iz) & 255u) * (1.f / 255.f);
    case Pattern::kPlain: break;
  }
  return 0.f;
}

inline std::uint32_t mix_colors(std::uint32_t a, std::uint32_t b, float mix) {
  std::uint32_t out = 0;
  for (int c = 0; c < 3; ++c) {
    const float x = static_cast<float>((a >> (8 * c)) & 255u), y = static_cast<float>((b >> (8 * c)) & 255u);
    out |= static_cast<std::uint32_t>(x + mix * (y - x)) << (8 * c);
  }
  return out;
}

// Resolves a traced packet: hit or miss, depth, the table lookups and the pattern shading. The
// AVX-512 path does all 16 lanes at once with gathers; the scalar path is the reference (the
// renderer tests pass on both, and the pattern arithmetic is the same).
void shade_packet(const ShadeTable& table, const RTCRayHit16& packet, std::uint32_t miss, float ox,
                            float oy, float oz, bool want_instance, bool want_rgb, PacketShading& out) {
#if defined(__AVX512F__)
  const __m512i geom = _mm512_load_si512(packet.hit.geomID);
  const __mmask16 hit = _mm512_cmpneq_epi32_mask(geom, _mm512_set1_epi32(static_cast<int>(RTC_INVALID_GEOMETRY_ID)));
  const __m512i prim = _mm512_mask_blend_epi32(hit, _mm512_set1_epi32(static_cast<int>(miss)),
                                               _mm512_load_si512(packet.hit.primID));
  const __m512 t = _mm512_maskz_mov_ps(hit, _mm512_load_ps(packet.ray.tfar));
  const __m512i color = _mm512_i32gather_epi32(prim, table.color.data(), 4);
  _mm512_store_si512(out.prim, prim);
  _mm512_store_ps(out.t, t);
  _mm512_store_si512(out.color, color);
  if (want_instance) _mm512_store_si512(out.instance, _mm512_i32gather_epi32(prim, table.instance.data(), 4));
  if (!want_rgb) return;
  const __m512i color2 = _mm512_i32gather_epi32(prim, table.color2.data(), 4);
  const __m512 inv = _mm512_i32gather_ps(prim, table.inv_scale.data(), 4);
  const __m512 hx = _mm512_mul_ps(_mm512_fmadd_ps(t, _mm512_load_ps(packet.ray.dir_x), _mm512_set1_ps(ox)), inv);
  const __m512 hy = _mm512_mul_ps(_mm512_fmadd_ps(t, _mm512_load_ps(packet.ray.dir_y), _mm512_set1_ps(oy)), inv);
  const __m512 hz = _mm512_mul_ps(_mm512_fmadd_ps(t, _mm512_load_ps(packet.ray.dir_z), _mm512_set1_ps(oz)), inv);
  const __m512i ix = _mm512_cvttps_epi32(_mm512_floor_ps(hx)), iy = _mm512_cvttps_epi32(_mm512_floor_ps(hy)),
                iz = _mm512_cvttps_epi32(_mm512_floor_ps(hz));
  const __m512i one = _mm512_set1_epi32(1);
  const __m512 checker = _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_add_epi32(_mm512_add_epi32(ix, iy), iz), one));
  const __m512 stripes = _mm512_cvtepi32_ps(_mm512_and_si512(
      _mm512_cvttps_epi32(_mm512_floor_ps(_mm512_add_ps(_mm512_add_ps(hx, hy), hz))), one));
  // hash3(ix * 4 + int(hy * 4), iy, iz), as in the scalar path.
  const __m512i hx4 = _mm512_add_epi32(_mm512_slli_epi32(ix, 2), _mm512_cvttps_epi32(_mm512_mul_ps(hy, _mm512_set1_ps(4.f))));
  __m512i h = _mm512_xor_si512(_mm512_xor_si512(_mm512_mullo_epi32(hx4, _mm512_set1_epi32(73856093)),
                                                _mm512_mullo_epi32(iy, _mm512_set1_epi32(19349663))),
                               _mm512_mullo_epi32(iz, _mm512_set1_epi32(83492791)));
  h = _mm512_xor_si512(h, _mm512_srli_epi32(h, 13));
  h = _mm512_mullo_epi32(h, _mm512_set1_epi32(0x5bd1e995));
  h = _mm512_xor_si512(h, _mm512_srli_epi32(h, 15));
  const __m512 grain = _mm512_mul_ps(_mm512_cvtepi32_ps(_mm512_and_si512(h, _mm512_set1_epi32(255))),
                                     _mm512_set1_ps(1.f / 255.f));
  const __m512i pattern = _mm512_srli_epi32(color2, 24);
  __m512 mix = _mm512_setzero_ps();
  mix = _mm512_mask_mov_ps(mix, _mm512_cmpeq_epi32_mask(pattern, _mm512_set1_epi32(1)), checker);
  mix = _mm512_mask_mov_ps(mix, _mm512_cmpeq_epi32_mask(pattern, _mm512_set1_epi32(2)), stripes);
  mix = _mm512_mask_mov_ps(mix, _mm512_cmpeq_epi32_mask(pattern, _mm512_set1_epi32(3)), grain);
  const __m512i byte = _mm512_set1_epi32(255);
  __m512i rgbx = _mm512_setzero_si512();
  for (int c = 0; c < 3; ++c) {
    const __m512 a = _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32(color, 8 * c), byte));
    const __m512 b = _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32(color2, 8 * c), byte));
    const __m512i v = _mm512_cvttps_epi32(_mm512_fmadd_ps(mix, _mm512_sub_ps(b, a), a));
    rgbx = _mm512_or_si512(rgbx, _mm512_slli_epi32(v, 8 * c));
  }
  _mm512_store_si512(out.rgbx, rgbx);
#else
  for (int l = 0; l < 16; ++l) {
    const bool hit = packet.hit.geomID[l] != RTC_INVALID_GEOMETRY_ID;
    const std::uint32_t prim = hit ? packet.hit.primID[l] : miss;
    out.prim[l] = prim;
    out.t[l] = hit ? packet.ray.tfar[l] : 0.f;
    out.color[l] = table.color[prim];
    if (want_instance) out.instance[l] = table.instance[prim];
    if (!want_rgb) continue;
    const std::uint32_t color2 = table.color2[prim];
    const float inv = table.inv_scale[prim], t = out.t[l];
    const float mix = pattern_mix(color2 >> 24, (ox + t * packet.ray.dir_x[l]) * inv,
                                  (oy + t * packet.ray.dir_y[l]) * inv, (oz + t * packet.ray.dir_z[l]) * inv);
    out.rgbx[l] = mix_colors(out.color[l], color2, mix);
  }
#endif
}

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
  const auto miss = static_cast<std::uint32_t>(table.instance.size() - 1);
  const float ox = pose.position.x(), oy = pose.position.y(), oz = pose.position.z();
  alignas(64) PacketShading lanes;
  const std::uint32_t* prim = lanes.prim;
  const std::uint32_t* color = lanes.color;
  const std::int32_t* instance = lanes.instance;
  const float* t = lanes.t;
  trace_strip(static_cast<RTCScene>(caster_.embree_scene()), spec, pose, strip,
              [&](const RTCRayHit16& packet, const int*, int bx, int by) {
    const int rows = std::min(kPacketSide, spec.height - by);
    const int columns = std::min(kPacketSide, spec.width - bx);
    shade_packet(table, packet, miss, ox, oy, oz, want_instance, want_rgb, lanes);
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
