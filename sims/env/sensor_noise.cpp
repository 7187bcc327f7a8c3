#include "sims/env/sensor_noise.h"

#include <algorithm>
#include <cmath>

namespace segnav::sim::env {
namespace {

// The Redwood depth model (Choi, Zhou, Koltun, "Robust Reconstruction of Indoor Scenes", CVPR 2015;
// redwood-data.org's simdepth.py, as habitat-sim's RedwoodDepthNoiseModel runs it): a PrimeSense
// sensor measures disparity kRedwoodDisparityM / d (pixels at 640x480) with Gaussian error of
// kRedwoodDisparitySigma pixels, so the depth error grows as d^2:
// sigma(d) ≈ d^2 * kRedwoodDisparitySigma / kRedwoodDisparityM ≈ 7.9e-4 d^2 m.
// What Redwood adds and this leaves out: the lateral pixel jitter (0.25 px), the measured
// per-pixel distortion table (not available here), the 1/8-pixel disparity rounding (a metric
// rounding is depth_quantization_m) and the dropout beyond 10 m (the camera's far plane does that).
constexpr double kRedwoodDisparityM = 35.130;
constexpr double kRedwoodDisparitySigma = 0.027778;

// Above this mean a Poisson draw is a rounded normal (its skew, 1/sqrt(mean), is below 0.2); below
// it, inversion, which walks at most a few dozen terms.
constexpr double kPoissonNormalAbove = 30;

// Independent streams for the two sensors, so a depth pixel and an RGB value at one index do not
// share their draws.
constexpr std::uint64_t kRgbStream = 1, kDepthStream = 2;
// Draws per element: Poisson (up to two) then Gaussian (two).
constexpr std::uint64_t kDrawsPerElement = 4;

std::uint64_t splitmix64(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Counter-based draws: the k-th uniform of element i depends on (stream seed, i, k) only. Top 24
// bits, centred in their cell, so u lies in (0, 1) and log(u) is finite.
class Draws {
 public:
  Draws(std::uint64_t seed, std::uint64_t stream) : base_(splitmix64(splitmix64(seed) + stream)) {}

  double uniform(std::size_t i, std::uint64_t k) const {
    const std::uint64_t bits = splitmix64(base_ + static_cast<std::uint64_t>(i) * kDrawsPerElement + k) >> 40;
    return (static_cast<double>(bits) + 0.5) / static_cast<double>(1ull << 24);
  }
  // Box–Muller; with 24-bit uniforms the tails end near 5.9 sigma.
  double normal(std::size_t i, std::uint64_t k) const {
    return std::sqrt(-2.0 * std::log(uniform(i, k))) * std::cos(2.0 * M_PI * uniform(i, k + 1));
  }
  double poisson(double mean, std::size_t i, std::uint64_t k) const {
    if (mean <= 0) return 0;
    if (mean > kPoissonNormalAbove) return std::max(0.0, std::floor(mean + std::sqrt(mean) * normal(i, k) + 0.5));
    const double u = uniform(i, k);
    double p = std::exp(-mean), cdf = p;
    int n = 0;
    while (u > cdf && p > 0) {
      ++n;
      p *= mean / n;
      cdf += p;
    }
    return n;
  }

 private:
  std::uint64_t base_;
};

}  // namespace

// The arithmetic is in double and rounded to the output type at the end, so a last-bit difference
// between two machines' libm (or a fused multiply-add) changes an output only where it falls on a
// rounding boundary: the output is the same bit for bit but for about one element in 10^8.

void apply_rgb_noise(std::span<std::uint8_t> rgb, const SensorNoiseConfig& config, std::uint64_t seed) {
  if (config.rgb_gaussian_sigma <= 0 && config.rgb_poisson_photons <= 0) return;
  const Draws draws(seed, kRgbStream);
  const double photons = config.rgb_poisson_photons, sigma = config.rgb_gaussian_sigma;
  for (std::size_t i = 0; i < rgb.size(); ++i) {
    double x = rgb[i] / 255.0;
    if (photons > 0) x = draws.poisson(x * photons, i, 0) / photons;
    if (sigma > 0) x += sigma * draws.normal(i, 2);
    rgb[i] = static_cast<std::uint8_t>(std::floor(std::clamp(x, 0.0, 1.0) * 255.0 + 0.5));
  }
}

void apply_depth_noise(std::span<float> depth, const SensorNoiseConfig& config, std::uint64_t seed) {
  if (config.depth_noise_multiplier <= 0 && config.depth_quantization_m <= 0) return;
  const Draws draws(seed, kDepthStream);
  const double disparity_sigma = config.depth_noise_multiplier * kRedwoodDisparitySigma;
  const double step = config.depth_quantization_m;
  for (std::size_t i = 0; i < depth.size(); ++i) {
    double d = depth[i];
    if (!(d > 0)) continue;
    if (disparity_sigma > 0) {
      const double disparity = kRedwoodDisparityM / d + disparity_sigma * draws.normal(i, 0);
      // A disparity pushed to zero or below is a reading the sensor would not return (as Redwood).
      d = disparity > 0 ? kRedwoodDisparityM / disparity : 0;
    }
    // A reading never rounds to 0, which would mean nothing in range.
    if (step > 0 && d > 0) d = step * std::max(1.0, std::floor(d / step + 0.5));
    depth[i] = static_cast<float>(d);
  }
}

std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t value) { return splitmix64(seed ^ splitmix64(value)); }

}  // namespace segnav::sim::env
