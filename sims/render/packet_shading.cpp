#include "sims/render/packet_shading.h"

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

// Bilinear texel of `tex` at (u, v) (v up from the bottom row, repeating), packed r | g << 8 | b << 16.
inline std::uint32_t sample_bilinear(const ShadeTexture& tex, float u, float v) {
  const float x = (u - std::floor(u)) * static_cast<float>(tex.width) - 0.5f;
  const float y = (1.f - (v - std::floor(v))) * static_cast<float>(tex.height) - 0.5f;
  const float fx = std::floor(x), fy = std::floor(y);
  const float ax = x - fx, ay = y - fy;
  // x lies in [-0.5, width - 0.5), so floor(x) in [-1, width - 1]: one step either way wraps it
  // (the same texels as ((i % n) + n) % n, without the divisions).
  const int ix = static_cast<int>(fx), iy = static_cast<int>(fy);
  const int x0 = ix < 0 ? tex.width - 1 : ix, x1 = ix + 1 >= tex.width ? 0 : ix + 1;
  const int y0 = iy < 0 ? tex.height - 1 : iy, y1 = iy + 1 >= tex.height ? 0 : iy + 1;
  const auto at = [&](int xx, int yy) { return tex.texels[static_cast<std::size_t>(yy) * static_cast<std::size_t>(tex.width) + static_cast<std::size_t>(xx)]; };
  const std::uint32_t c00 = at(x0, y0), c10 = at(x1, y0), c01 = at(x0, y1), c11 = at(x1, y1);
  std::uint32_t out = 0;
  for (int c = 0; c < 3; ++c) {
    const auto ch = [&](std::uint32_t p) { return static_cast<float>((p >> (8 * c)) & 255u); };
    const float top = ch(c00) + ax * (ch(c10) - ch(c00)), bottom = ch(c01) + ax * (ch(c11) - ch(c01));
    out |= static_cast<std::uint32_t>(top + ay * (bottom - top) + 0.5f) << (8 * c);
  }
  return out;
}

// `rgbx` (the shaded colour) times the texel at the lane's hit (Embree's barycentric u, v).
inline std::uint32_t textured(const ShadeTable& table, std::uint32_t prim, float bu, float bv, std::uint32_t rgbx) {
  const ShadeTexture& tex = table.textures[static_cast<std::size_t>(table.texture[prim])];
  const float* uv = &table.uv[6 * static_cast<std::size_t>(prim)];
  const float w = 1.f - bu - bv;
  const std::uint32_t texel = sample_bilinear(tex, w * uv[0] + bu * uv[2] + bv * uv[4], w * uv[1] + bu * uv[3] + bv * uv[5]);
  std::uint32_t out = 0;
  for (int c = 0; c < 3; ++c)
    out |= (((rgbx >> (8 * c)) & 255u) * ((texel >> (8 * c)) & 255u) + 127u) / 255u << (8 * c);
  return out;
}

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
    if (color2 & kTexturedBit) out.rgbx[l] = textured(table, prim, packet.hit.u[l], packet.hit.v[l], out.rgbx[l]);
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
  // Textured lanes take the texel after the pattern, one lane at a time through the scalar sampler.
  const __mmask16 textured_lanes = _mm512_test_epi32_mask(color2, _mm512_set1_epi32(static_cast<int>(kTexturedBit)));
  const auto apply_textures = [&] {
    for (int l = 0; l < 16; ++l)
      if (textured_lanes & (1u << l)) out.rgbx[l] = textured(table, out.prim[l], packet.hit.u[l], packet.hit.v[l], out.rgbx[l]);
  };
  if (_mm512_test_epi32_mask(pattern, pattern) == 0) {  // all lanes plain: the colour as it is
    _mm512_store_si512(out.rgbx, _mm512_and_si512(color, _mm512_set1_epi32(0xFFFFFF)));
    if (textured_lanes) apply_textures();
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
  if (textured_lanes) apply_textures();
#else
  shade_packet_reference(table, packet, args, out);
#endif
}

}  // namespace segnav::sim::render::detail
