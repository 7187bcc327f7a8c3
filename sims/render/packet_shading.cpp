#include "sims/render/packet_shading.h"

#include <algorithm>
#include <cmath>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "sims/scene/scene.h"

namespace segnav::sim::render::detail {
namespace {

// A cheap integer hash for the wood/grain pattern.
inline std::uint32_t hash3(int x, int y, int z) {
  std::uint32_t h = static_cast<std::uint32_t>(x) * 73856093u ^ static_cast<std::uint32_t>(y) * 19349663u ^
                    static_cast<std::uint32_t>(z) * 83492791u;
  h ^= h >> 13;
  h *= 0x5bd1e995u;
  return h ^ (h >> 15);
}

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

// Level k starts at 2^(k - 1/2) texels per pixel.
constexpr float kMipThreshold[kMaxMipLevels] = {
    0.f,          1.41421356f,  2.82842712f,  5.65685425f,   11.3137085f,  22.627417f,   45.254834f,   90.509668f,
    181.019336f,  362.038672f,  724.077344f,  1448.15469f,  2896.30938f,  5792.61875f,  11585.2375f,  23170.475f};

// The ray's footprint on the surface in level-0 texels: the pixel's angle times the distance,
// widened by the incidence (clamped at 1/4: at grazing angles a sharper level aliases a little
// rather than blurring the whole surface), times the triangle's texel density.
inline float footprint_texels(const ShadeTable& table, std::uint32_t prim, float t, float dx, float dy, float dz,
                              float pixel_angle) {
  const float* n = &table.normal[3 * static_cast<std::size_t>(prim)];
  const float length = std::sqrt(std::fma(dz, dz, std::fma(dy, dy, dx * dx)));
  const float cosine = std::fabs(std::fma(n[2], dz, std::fma(n[1], dy, n[0] * dx))) / length;
  return pixel_angle * (t * length) / std::max(cosine, 0.25f) * table.texel_density[prim];
}

// Bilinear texel of one mip level at (u, v) (v up from the bottom row, repeating), packed
// r | g << 8 | b << 16. The vector path repeats these operations lane for lane.
inline std::uint32_t sample_bilinear(const ShadeMips& mips, int entry, float u, float v) {
  const int width = mips.width[static_cast<std::size_t>(entry)], height = mips.height[static_cast<std::size_t>(entry)];
  const std::uint32_t* texels = &mips.pool[static_cast<std::size_t>(mips.offset[static_cast<std::size_t>(entry)])];
  const float x = std::fma(u - std::floor(u), static_cast<float>(width), -0.5f);
  const float y = std::fma(1.f - (v - std::floor(v)), static_cast<float>(height), -0.5f);
  const float fx = std::floor(x), fy = std::floor(y);
  const float ax = x - fx, ay = y - fy;
  // x lies in [-0.5, width - 0.5), so floor(x) in [-1, width - 1]: one step either way wraps it
  // (the same texels as ((i % n) + n) % n, without the divisions).
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const int x0 = ix < 0 ? width - 1 : ix, x1 = ix + 1 >= width ? 0 : ix + 1;
  const int y0 = iy < 0 ? height - 1 : iy, y1 = iy + 1 >= height ? 0 : iy + 1;
  const auto at = [&](int xx, int yy) { return texels[yy * width + xx]; };
  const std::uint32_t c00 = at(x0, y0), c10 = at(x1, y0), c01 = at(x0, y1), c11 = at(x1, y1);
  std::uint32_t out = 0;
  for (int c = 0; c < 3; ++c) {
    const auto ch = [&](std::uint32_t p) { return static_cast<float>((p >> (8 * c)) & 255u); };
    const float top = std::fma(ax, ch(c10) - ch(c00), ch(c00)), bottom = std::fma(ax, ch(c11) - ch(c01), ch(c01));
    out |= static_cast<std::uint32_t>(std::fma(ay, bottom - top, top) + 0.5f) << (8 * c);
  }
  return out;
}

// `rgbx` (the shaded colour) times the texel at the lane's hit (Embree's barycentric u, v), from
// the level its footprint picks.
inline std::uint32_t textured(const ShadeTable& table, std::uint32_t prim, float bu, float bv, float t, float dx, float dy,
                              float dz, float pixel_angle, std::uint32_t rgbx) {
  const int texture = table.texture[prim];
  const float* uv = &table.uv[6 * static_cast<std::size_t>(prim)];
  const float w = 1.f - bu - bv;
  const float u = std::fma(bv, uv[4], std::fma(bu, uv[2], w * uv[0]));
  const float v = std::fma(bv, uv[5], std::fma(bu, uv[3], w * uv[1]));
  const int level = mip_level(footprint_texels(table, prim, t, dx, dy, dz, pixel_angle),
                              table.mips.levels[static_cast<std::size_t>(texture)]);
  const std::uint32_t texel = sample_bilinear(table.mips, texture * kMaxMipLevels + level, u, v);
  std::uint32_t out = 0;
  for (int c = 0; c < 3; ++c)
    out |= (((rgbx >> (8 * c)) & 255u) * ((texel >> (8 * c)) & 255u) + 127u) / 255u << (8 * c);
  return out;
}

#if defined(__AVX512F__)
// textured() for the lanes in `lanes` at once: the same operations, with gathers.
void textured_lanes(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, __mmask16 lanes,
                    PacketShading& out) {
  const __m512i prim = _mm512_load_si512(out.prim);
  const __m512i zero = _mm512_setzero_si512();
  // Most packets see one triangle in all their textured lanes (a wall, a floor): its fields are
  // then broadcast rather than gathered.
  const std::uint32_t first = out.prim[__builtin_ctz(lanes)];
  const bool one_triangle = (_mm512_mask_cmpeq_epi32_mask(lanes, prim, _mm512_set1_epi32(static_cast<int>(first))) == lanes);
  // Field k of `stride` per triangle, for each lane's triangle.
  const auto per_triangle_f = [&](const float* base, int stride, int k) {
    if (one_triangle) return _mm512_set1_ps(base[static_cast<std::size_t>(stride) * first + static_cast<std::size_t>(k)]);
    const __m512i at = _mm512_add_epi32(_mm512_mullo_epi32(prim, _mm512_set1_epi32(stride)), _mm512_set1_epi32(k));
    return _mm512_mask_i32gather_ps(_mm512_setzero_ps(), lanes, at, base, 4);
  };
  const auto gather_i = [&](const std::int32_t* base, __m512i index) {
    return _mm512_mask_i32gather_epi32(zero, lanes, index, base, 4);
  };
  const __m512i texture = one_triangle ? _mm512_set1_epi32(table.texture[first]) : gather_i(table.texture.data(), prim);
  // Barycentric interpolation of the corners' uv.
  const __m512 bu = _mm512_load_ps(packet.hit.u), bv = _mm512_load_ps(packet.hit.v);
  const __m512 w = _mm512_sub_ps(_mm512_sub_ps(_mm512_set1_ps(1.f), bu), bv);
  __m512 corner[6];
  for (int k = 0; k < 6; ++k) corner[k] = per_triangle_f(table.uv.data(), 6, k);
  const __m512 u = _mm512_fmadd_ps(bv, corner[4], _mm512_fmadd_ps(bu, corner[2], _mm512_mul_ps(w, corner[0])));
  const __m512 v = _mm512_fmadd_ps(bv, corner[5], _mm512_fmadd_ps(bu, corner[3], _mm512_mul_ps(w, corner[1])));
  // The footprint and the level.
  const __m512 dx = _mm512_load_ps(packet.ray.dir_x), dy = _mm512_load_ps(packet.ray.dir_y),
               dz = _mm512_load_ps(packet.ray.dir_z);
  const __m512 n0 = per_triangle_f(table.normal.data(), 3, 0), n1 = per_triangle_f(table.normal.data(), 3, 1),
               n2 = per_triangle_f(table.normal.data(), 3, 2);
  const __m512 length = _mm512_sqrt_ps(_mm512_fmadd_ps(dz, dz, _mm512_fmadd_ps(dy, dy, _mm512_mul_ps(dx, dx))));
  const __m512 dot = _mm512_fmadd_ps(n2, dz, _mm512_fmadd_ps(n1, dy, _mm512_mul_ps(n0, dx)));
  const __m512 cosine = _mm512_div_ps(_mm512_abs_ps(dot), length);
  const __m512 t = _mm512_load_ps(out.t);
  const __m512 footprint = _mm512_mul_ps(
      _mm512_div_ps(_mm512_mul_ps(_mm512_set1_ps(args.pixel_angle), _mm512_mul_ps(t, length)),
                    _mm512_max_ps(cosine, _mm512_set1_ps(0.25f))),
      per_triangle_f(table.texel_density.data(), 1, 0));
  const __m512i levels = gather_i(table.mips.levels.data(), texture);
  __m512i level = zero;
  for (int k = 1; k < kMaxMipLevels; ++k) {
    const __mmask16 past = _mm512_mask_cmp_ps_mask(lanes, footprint, _mm512_set1_ps(kMipThreshold[k]), _CMP_GE_OQ) &
                           _mm512_cmpgt_epi32_mask(levels, _mm512_set1_epi32(k));
    if (!past) break;
    level = _mm512_mask_add_epi32(level, past, level, _mm512_set1_epi32(1));
  }
  const __m512i entry = _mm512_add_epi32(_mm512_slli_epi32(texture, 4), level);  // kMaxMipLevels = 16
  static_assert(kMaxMipLevels == 16);
  const __m512i offset = gather_i(table.mips.offset.data(), entry), width = gather_i(table.mips.width.data(), entry),
                height = gather_i(table.mips.height.data(), entry);
  const __m512 wf = _mm512_cvtepi32_ps(width), hf = _mm512_cvtepi32_ps(height);
  const __m512 x = _mm512_fmadd_ps(_mm512_sub_ps(u, _mm512_floor_ps(u)), wf, _mm512_set1_ps(-0.5f));
  const __m512 y = _mm512_fmadd_ps(_mm512_sub_ps(_mm512_set1_ps(1.f), _mm512_sub_ps(v, _mm512_floor_ps(v))), hf,
                                   _mm512_set1_ps(-0.5f));
  const __m512 fx = _mm512_floor_ps(x), fy = _mm512_floor_ps(y);
  const __m512 ax = _mm512_sub_ps(x, fx), ay = _mm512_sub_ps(y, fy);
  const __m512i ix = _mm512_cvttps_epi32(fx), iy = _mm512_cvttps_epi32(fy);
  const __m512i one = _mm512_set1_epi32(1);
  const __m512i ix1 = _mm512_add_epi32(ix, one), iy1 = _mm512_add_epi32(iy, one);
  const __m512i x0 = _mm512_mask_blend_epi32(_mm512_cmplt_epi32_mask(ix, zero), ix, _mm512_sub_epi32(width, one));
  const __m512i x1 = _mm512_mask_blend_epi32(_mm512_cmpge_epi32_mask(ix1, width), ix1, zero);
  const __m512i y0 = _mm512_mask_blend_epi32(_mm512_cmplt_epi32_mask(iy, zero), iy, _mm512_sub_epi32(height, one));
  const __m512i y1 = _mm512_mask_blend_epi32(_mm512_cmpge_epi32_mask(iy1, height), iy1, zero);
  const auto texel = [&](__m512i xx, __m512i yy) {
    const __m512i at = _mm512_add_epi32(offset, _mm512_add_epi32(_mm512_mullo_epi32(yy, width), xx));
    return _mm512_mask_i32gather_epi32(zero, lanes, at, reinterpret_cast<const int*>(table.mips.pool.data()), 4);
  };
  const __m512i c00 = texel(x0, y0), c10 = texel(x1, y0), c01 = texel(x0, y1), c11 = texel(x1, y1);
  const __m512i byte = _mm512_set1_epi32(255);
  const __m512i rgbx = _mm512_load_si512(out.rgbx);
  __m512i result = zero;
  for (int c = 0; c < 3; ++c) {
    const auto ch = [&](__m512i p) { return _mm512_cvtepi32_ps(_mm512_and_si512(_mm512_srli_epi32(p, 8 * c), byte)); };
    const __m512 a00 = ch(c00), a10 = ch(c10), a01 = ch(c01), a11 = ch(c11);
    const __m512 top = _mm512_fmadd_ps(ax, _mm512_sub_ps(a10, a00), a00);
    const __m512 bottom = _mm512_fmadd_ps(ax, _mm512_sub_ps(a11, a01), a01);
    const __m512i sampled = _mm512_cvttps_epi32(
        _mm512_add_ps(_mm512_fmadd_ps(ay, _mm512_sub_ps(bottom, top), top), _mm512_set1_ps(0.5f)));
    // (shade * texel + 127) / 255 as (m + 1 + (m >> 8)) >> 8, exact for m < 65536.
    const __m512i m = _mm512_add_epi32(
        _mm512_mullo_epi32(_mm512_and_si512(_mm512_srli_epi32(rgbx, 8 * c), byte), sampled), _mm512_set1_epi32(127));
    const __m512i q = _mm512_srli_epi32(_mm512_add_epi32(_mm512_add_epi32(m, one), _mm512_srli_epi32(m, 8)), 8);
    result = _mm512_or_si512(result, _mm512_slli_epi32(q, 8 * c));
  }
  _mm512_store_si512(out.rgbx, _mm512_mask_blend_epi32(lanes, rgbx, result));
}
#endif

}  // namespace

void shade_packet_reference(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, PacketShading& out) {
  const std::uint32_t miss = args.miss;
  const float ox = args.ox, oy = args.oy, oz = args.oz;
  const bool want_instance = args.want_instance, want_rgb = args.want_rgb;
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
    const float mix = pattern_mix((color2 >> 24) & 0x7Fu, (ox + t * packet.ray.dir_x[l]) * inv,
                                  (oy + t * packet.ray.dir_y[l]) * inv, (oz + t * packet.ray.dir_z[l]) * inv);
    out.rgbx[l] = mix_colors(out.color[l], color2, mix);
    if (color2 & kTexturedBit)
      out.rgbx[l] = textured(table, prim, packet.hit.u[l], packet.hit.v[l], t, packet.ray.dir_x[l], packet.ray.dir_y[l],
                             packet.ray.dir_z[l], args.pixel_angle, out.rgbx[l]);
  }
}

void shade_packet(const ShadeTable& table, const RTCRayHit16& packet, const ShadeArgs& args, PacketShading& out) {
#if defined(__AVX512F__)
  const std::uint32_t miss = args.miss;
  const float ox = args.ox, oy = args.oy, oz = args.oz;
  const bool want_instance = args.want_instance, want_rgb = args.want_rgb;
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
  const __m512i pattern = _mm512_and_si512(_mm512_srli_epi32(color2, 24), _mm512_set1_epi32(0x7F));
  // Textured lanes take the texel after the pattern, all at once.
  const __mmask16 textured_mask = _mm512_test_epi32_mask(color2, _mm512_set1_epi32(static_cast<int>(kTexturedBit)));
  const auto apply_textures = [&] { textured_lanes(table, packet, args, textured_mask, out); };
  if (_mm512_test_epi32_mask(pattern, pattern) == 0) {  // all lanes plain: the colour as it is
    _mm512_store_si512(out.rgbx, _mm512_and_si512(color, _mm512_set1_epi32(0xFFFFFF)));
    if (textured_mask) apply_textures();
    return;
  }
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
  if (textured_mask) apply_textures();
#else
  shade_packet_reference(table, packet, args, out);
#endif
}

int mip_level(float texels_per_pixel, int levels) {
  int level = 0;
  for (int k = 1; k < levels && texels_per_pixel >= kMipThreshold[k]; ++k) level = k;
  return level;
}

void build_mips(ShadeTable& table) {
  ShadeMips& m = table.mips;
  m = ShadeMips{};
  const std::size_t entries = table.textures.size() * kMaxMipLevels;
  m.offset.assign(entries, 0);
  m.width.assign(entries, 0);
  m.height.assign(entries, 0);
  for (std::size_t k = 0; k < table.textures.size(); ++k) {
    const ShadeTexture& base = table.textures[k];
    std::vector<std::uint32_t> level = base.texels;
    int w = base.width, h = base.height, count = 0;
    while (true) {
      const std::size_t e = k * kMaxMipLevels + static_cast<std::size_t>(count);
      m.offset[e] = static_cast<std::int32_t>(m.pool.size());
      m.width[e] = w;
      m.height[e] = h;
      m.pool.insert(m.pool.end(), level.begin(), level.end());
      ++count;
      if ((w == 1 && h == 1) || count == kMaxMipLevels) break;
      // The next level: each texel the mean of the 2x2 below it (an odd last row or column folds
      // into its neighbour's), rounded.
      const int nw = std::max(1, w / 2), nh = std::max(1, h / 2);
      std::vector<std::uint32_t> next(static_cast<std::size_t>(nw) * static_cast<std::size_t>(nh));
      for (int y = 0; y < nh; ++y)
        for (int x = 0; x < nw; ++x) {
          unsigned sum[3] = {0, 0, 0}, n = 0;
          const int y_end = y == nh - 1 ? h : 2 * y + 2, x_end = x == nw - 1 ? w : 2 * x + 2;
          for (int yy = 2 * y; yy < y_end; ++yy)
            for (int xx = 2 * x; xx < x_end; ++xx) {
              const std::uint32_t p = level[static_cast<std::size_t>(yy) * static_cast<std::size_t>(w) + static_cast<std::size_t>(xx)];
              for (int c = 0; c < 3; ++c) sum[c] += (p >> (8 * c)) & 255u;
              ++n;
            }
          std::uint32_t packed = 0;
          for (int c = 0; c < 3; ++c) packed |= ((sum[c] + n / 2) / n) << (8 * c);
          next[static_cast<std::size_t>(y) * static_cast<std::size_t>(nw) + static_cast<std::size_t>(x)] = packed;
        }
      level = std::move(next);
      w = nw;
      h = nh;
    }
    m.levels.push_back(count);
  }
}

float texel_density(const float p0[3], const float p1[3], const float p2[3], const float uv[6], int width, int height) {
  const float e1[3] = {p1[0] - p0[0], p1[1] - p0[1], p1[2] - p0[2]}, e2[3] = {p2[0] - p0[0], p2[1] - p0[1], p2[2] - p0[2]};
  const float cx = e1[1] * e2[2] - e1[2] * e2[1], cy = e1[2] * e2[0] - e1[0] * e2[2], cz = e1[0] * e2[1] - e1[1] * e2[0];
  const float world = 0.5f * std::sqrt(cx * cx + cy * cy + cz * cz);
  const float du1 = (uv[2] - uv[0]) * static_cast<float>(width), dv1 = (uv[3] - uv[1]) * static_cast<float>(height);
  const float du2 = (uv[4] - uv[0]) * static_cast<float>(width), dv2 = (uv[5] - uv[1]) * static_cast<float>(height);
  const float texels = 0.5f * std::fabs(du1 * dv2 - du2 * dv1);
  return world > 0 ? std::sqrt(texels / world) : 0.f;
}

}  // namespace segnav::sim::render::detail
