// Sensor noise, as Habitat's noise models add it to its RGB and depth sensors: plain data in, plain
// data out, every draw a function of (seed, element index), so a seed gives the same noise on every
// run and every thread order. Off by default; the task config turns it on (TaskConfig's
// rgb_noise_sigma, rgb_noise_photons, depth_noise_multiplier, depth_quantization_m).
#pragma once

#include <cstdint>
#include <span>

namespace segnav::sim::env {

struct SensorNoiseConfig {
  // Additive Gaussian noise on RGB, standard deviation in units of [0, 1] intensity (Habitat's
  // GaussianNoiseModel with its sigma times intensity_constant; Habitat's defaults give 0.2).
  float rgb_gaussian_sigma = 0;
  // Shot noise: photons at full intensity; a value x in [0, 1] becomes Poisson(x * photons) /
  // photons, so its variance is x / photons (Habitat's PoissonNoiseModel picks photons from the
  // image's number of distinct values). 0 = off.
  float rgb_poisson_photons = 0;
  // Scales the Redwood depth error (sensor_noise.cpp): sigma(d) ≈ multiplier * 7.9e-4 * d^2 metres.
  float depth_noise_multiplier = 0;
  // Depth is rounded to multiples of this many metres (after the noise). 0 = off.
  float depth_quantization_m = 0;

  bool enabled() const {
    return rgb_gaussian_sigma > 0 || rgb_poisson_photons > 0 || depth_noise_multiplier > 0 || depth_quantization_m > 0;
  }
};

// `rgb`: 8-bit values (any channel layout; every value draws its own noise). Shot noise first (it
// comes from the signal), then the Gaussian read noise; the result is clamped to [0, 1] and
// rounded to the nearest level.
void apply_rgb_noise(std::span<std::uint8_t> rgb, const SensorNoiseConfig& config, std::uint64_t seed);
// `depth`: metres, 0 = nothing in range, which stays 0.
void apply_depth_noise(std::span<float> depth, const SensorNoiseConfig& config, std::uint64_t seed);

// A seed for one frame from a seed and a value (an episode's hash, a step): splitmix64 mixing.
std::uint64_t mix_seed(std::uint64_t seed, std::uint64_t value);

}  // namespace segnav::sim::env
