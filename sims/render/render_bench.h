// The renderer benchmark behind `segnav bench render`: F frames along a path through the scene,
// the full RGB + depth + semantic output against the raw Embree ray cast of the same rays.
#pragma once

#include <nlohmann/json.hpp>
#include <vector>

#include "sims/render/renderer.h"

namespace segnav::sim::render {

struct RenderBenchConfig {
  CameraSpec camera;
  int frames = 2000;
  int threads = 2;
  int repeats = 3;       // full and raw runs alternate; the best of each is reported
  int batch = 8;         // frames per render_batch call in the batched measurement
  float camera_height = 0.88f;
  // Also time each output set on its own (depth; + semantic; + instance; + RGB; RGB alone): where
  // the full frame's time goes beyond the raw ray cast.
  bool stages = false;
};

// Poses along a loop through the room centres (or the scene's bounds when it has no rooms), at
// camera height, looking along the direction of travel and sweeping the yaw.
std::vector<CameraPose> bench_path(const Scene& scene, int frames, float camera_height);

// Frames/s full and raw, and what the scene costs: the renderer's build time (Embree's BVH and
// the shading tables), its texels, and this process's resident memory (now, and its peak).
nlohmann::json run_render_bench(const Scene& scene, const RenderBenchConfig& config);

// This process's resident memory in MiB (VmRSS), and its peak so far (VmHWM).
double resident_mb();
double peak_resident_mb();

// The scene with every triangle textured: one 256x256 procedural image (a checker of noisy
// tiles), planar texture coordinates along each triangle's dominant axis, 1 m per period. What
// `bench render --textured` measures the texture sampling cost on, against the same scene flat.
Scene with_bench_texture(Scene scene);

// What a benchmark ran on, so that a number that slips can be explained: the CPU model, its
// logical CPUs, its vector extensions, and whether Embree traces 16-ray packets natively (its
// AVX-512 path) or splits them (AVX2 and below).
nlohmann::json machine_info();

}  // namespace segnav::sim::render
