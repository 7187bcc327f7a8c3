#include "sims/env/sensor_noise.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <vector>

#include "sims/core/check.h"
#include "sims/env/environment.h"
#include "sims/env/scene_library.h"
#include "sims/task/task_config.h"

namespace segnav::sim::env {
namespace {

constexpr std::size_t kPixels = 256 * 256;
constexpr double kLevel = 1.0 / 255;

struct Moments {
  double mean = 0, variance = 0;
};

template <class T>
Moments moments(const std::vector<T>& v, double scale, double minus) {
  Moments m;
  for (const T x : v) m.mean += x * scale - minus;
  m.mean /= static_cast<double>(v.size());
  for (const T x : v) m.variance += std::pow(x * scale - minus - m.mean, 2);
  m.variance /= static_cast<double>(v.size() - 1);
  return m;
}

template <class T>
bool same_bits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

template <class T>
std::size_t count_different(const std::vector<T>& a, const std::vector<T>& b) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
  return n;
}

std::vector<float> depth_ramp() {
  std::vector<float> d(kPixels);
  for (std::size_t i = 0; i < d.size(); ++i) d[i] = i % 7 == 0 ? 0.f : 0.05f + 9.9f * static_cast<float>(i) / kPixels;
  return d;
}

TEST(SensorNoise, OffChangesNothing) {
  const SensorNoiseConfig off;
  EXPECT_FALSE(off.enabled());
  std::vector<std::uint8_t> rgb(3 * kPixels);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb[i] = static_cast<std::uint8_t>(i * 37);
  auto depth = depth_ramp();
  const auto rgb0 = rgb;
  const auto depth0 = depth;
  apply_rgb_noise(rgb, off, 1);
  apply_depth_noise(depth, off, 1);
  EXPECT_TRUE(same_bits(rgb, rgb0));
  EXPECT_TRUE(same_bits(depth, depth0));
  // Depth settings leave RGB alone and the other way round.
  apply_rgb_noise(rgb, {.depth_noise_multiplier = 1, .depth_quantization_m = 0.1f}, 1);
  apply_depth_noise(depth, {.rgb_gaussian_sigma = 0.1f, .rgb_poisson_photons = 50}, 1);
  EXPECT_TRUE(same_bits(rgb, rgb0));
  EXPECT_TRUE(same_bits(depth, depth0));
  EXPECT_TRUE((SensorNoiseConfig{.depth_quantization_m = 0.01f}).enabled());
}

// Sample sizes: n = 196608 values, so the mean's standard error is sigma / 443 and a variance's
// relative standard error sqrt(2 / n) = 0.32%; the tolerances are about five of those. Rounding to
// 8-bit levels adds a level^2 / 12 of variance.
TEST(SensorNoise, RgbGaussianHasZeroMeanAndTheConfiguredSigma) {
  const double sigma = 0.05;
  std::vector<std::uint8_t> rgb(3 * kPixels, 128);
  apply_rgb_noise(rgb, {.rgb_gaussian_sigma = static_cast<float>(sigma)}, 7);
  const auto m = moments(rgb, kLevel, 128 * kLevel);
  EXPECT_NEAR(m.mean, 0, 5 * sigma / std::sqrt(rgb.size()));
  EXPECT_NEAR(std::sqrt(m.variance), std::sqrt(sigma * sigma + kLevel * kLevel / 12), 0.01 * sigma);
}

TEST(SensorNoise, RgbPoissonVarianceIsIntensityOverPhotons) {
  const double x = 128 * kLevel;
  for (const float photons : {20.f, 1000.f}) {  // inversion, and the normal approximation
    std::vector<std::uint8_t> rgb(3 * kPixels, 128);
    apply_rgb_noise(rgb, {.rgb_poisson_photons = photons}, 3);
    const auto m = moments(rgb, kLevel, 0);
    const double variance = x / photons;
    EXPECT_NEAR(m.mean, x, 5 * std::sqrt(variance / rgb.size())) << photons;
    EXPECT_NEAR(m.variance, variance + kLevel * kLevel / 12, 0.02 * variance) << photons;
  }
  // No light, no photons: black stays black under shot noise.
  std::vector<std::uint8_t> black(1000, 0);
  apply_rgb_noise(black, {.rgb_poisson_photons = 20}, 3);
  EXPECT_EQ(black, std::vector<std::uint8_t>(1000, 0));
}

TEST(SensorNoise, DepthErrorGrowsAsTheRedwoodModelSays) {
  const double multiplier = 2;
  for (const float d : {1.f, 4.f}) {
    std::vector<float> depth(kPixels, d);
    apply_depth_noise(depth, {.depth_noise_multiplier = static_cast<float>(multiplier)}, 5);
    // Redwood: disparity 35.130 / d with 0.027778 px error, so sigma(d) ≈ 0.027778 d^2 / 35.130.
    const double sigma = multiplier * 0.027778 * d * d / 35.130;
    const auto m = moments(depth, 1, d);
    EXPECT_NEAR(m.mean, 0, 6 * sigma / std::sqrt(depth.size())) << d;
    EXPECT_NEAR(std::sqrt(m.variance), sigma, 0.02 * sigma) << d;
  }
}

TEST(SensorNoise, QuantisationGivesMultiplesOfTheStepAndMissingDepthStaysMissing) {
  const float step = 0.05f;
  for (const float multiplier : {0.f, 3.f}) {
    const auto clean = depth_ramp();
    auto depth = clean;
    apply_depth_noise(depth, {.depth_noise_multiplier = multiplier, .depth_quantization_m = step}, 9);
    for (std::size_t i = 0; i < depth.size(); ++i) {
      if (clean[i] == 0) {
        ASSERT_EQ(depth[i], 0.f) << i;
        continue;
      }
      ASSERT_GT(depth[i], 0.f) << i;
      const double k = depth[i] / step;
      ASSERT_NEAR(k, std::round(k), 1e-4) << i << ": " << depth[i];
      if (multiplier == 0) {
        ASSERT_LE(std::fabs(depth[i] - clean[i]), step / 2 + 1e-5) << i;
      }
    }
  }
  // Without quantisation the noise alone keeps zeros too.
  const auto clean = depth_ramp();
  auto depth = clean;
  apply_depth_noise(depth, {.depth_noise_multiplier = 5}, 9);
  for (std::size_t i = 0; i < depth.size(); ++i) ASSERT_EQ(depth[i] == 0, clean[i] == 0) << i;
}

TEST(SensorNoise, TheSameSeedGivesTheSameBitsAndAnotherSeedOtherNoise) {
  const SensorNoiseConfig config{.rgb_gaussian_sigma = 0.05f, .rgb_poisson_photons = 200, .depth_noise_multiplier = 1};
  auto noisy = [&](std::uint64_t seed) {
    std::vector<std::uint8_t> rgb(3 * kPixels, 100);
    auto depth = depth_ramp();
    apply_rgb_noise(rgb, config, seed);
    apply_depth_noise(depth, config, seed);
    return std::make_pair(rgb, depth);
  };
  const auto a = noisy(42), b = noisy(42), c = noisy(43);
  EXPECT_TRUE(same_bits(a.first, b.first));
  EXPECT_TRUE(same_bits(a.second, b.second));
  EXPECT_GT(count_different(a.first, c.first), a.first.size() / 2);
  EXPECT_GT(count_different(a.second, c.second), a.second.size() / 2);
  EXPECT_NE(mix_seed(1, 2), mix_seed(1, 3));
  EXPECT_NE(mix_seed(1, 2), mix_seed(2, 1));
}

// The draws are a fixed function of (seed, index): these values are what every machine gives.
TEST(SensorNoise, AKnownSeedGivesKnownNoise) {
  std::vector<std::uint8_t> rgb(8, 128);
  apply_rgb_noise(rgb, {.rgb_gaussian_sigma = 0.1f}, 2024);
  EXPECT_EQ(rgb, (std::vector<std::uint8_t>{96, 118, 94, 150, 115, 152, 111, 48}));
  std::vector<float> depth(4, 2.f);
  apply_depth_noise(depth, {.depth_noise_multiplier = 1}, 2024);
  EXPECT_EQ(depth, (std::vector<float>{0x1.fef968p+0f, 0x1.ff2d56p+0f, 0x1.00101ep+1f, 0x1.ffc67ep+0f}));
}

std::string task_error(const nlohmann::json& j) {
  try {
    task::TaskConfig::from_json(j);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(SensorNoiseConfig, TaskFieldsAreOffByDefaultRoundTripAndRefuseNegatives) {
  const auto defaults = task::TaskConfig::objectgoal();
  EXPECT_EQ(defaults.rgb_noise_sigma, 0.f);
  EXPECT_EQ(defaults.rgb_noise_photons, 0.f);
  EXPECT_EQ(defaults.depth_noise_multiplier, 0.f);
  EXPECT_EQ(defaults.depth_quantization_m, 0.f);
  const nlohmann::json noisy = {{"rgb_noise_sigma", 0.05},
                                {"rgb_noise_photons", 300},
                                {"depth_noise_multiplier", 1.5},
                                {"depth_quantization_m", 0.01}};
  const auto c = task::TaskConfig::from_json(noisy);
  EXPECT_FLOAT_EQ(c.rgb_noise_sigma, 0.05f);
  EXPECT_FLOAT_EQ(c.rgb_noise_photons, 300.f);
  EXPECT_FLOAT_EQ(c.depth_noise_multiplier, 1.5f);
  EXPECT_FLOAT_EQ(c.depth_quantization_m, 0.01f);
  EXPECT_EQ(task::TaskConfig::from_json(c.to_json()).to_json(), c.to_json());
  const auto schema = task::TaskConfig::schema();
  for (const auto& [name, value] : noisy.items()) {
    bool listed = false;
    for (const auto& f : schema)
      if (f["name"] == name) {
        listed = true;
        EXPECT_EQ(f["default"], 0.0) << name;
        EXPECT_EQ(f["min"], 0.0) << name;
      }
    EXPECT_TRUE(listed) << name;
    const std::string error = task_error({{name, -0.1}});
    EXPECT_NE(error.find("task." + name), std::string::npos) << error;
  }
  // A config built in code is checked too.
  auto built = defaults;
  built.depth_quantization_m = -1;
  try {
    built.validate();
    ADD_FAILURE() << "a negative depth_quantization_m was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("depth_quantization_m"), std::string::npos) << e.what();
  }
}

TEST(SensorNoiseEnvironment, NoiseReachesRgbAndDepthNotTheGoalMaskAndReplaysExactly) {
  const auto clean_config = task::TaskConfig::objectgoal();
  auto noisy_config = clean_config;
  noisy_config.rgb_noise_sigma = 0.05f;
  noisy_config.depth_noise_multiplier = 2;
  auto assets = std::make_shared<SceneAssets>("apt_100003", load_scene_by_id("apt_100003"), clean_config);
  Environment clean(assets, clean_config, 11), noisy(assets, noisy_config, 11);
  ASSERT_EQ(clean.episode().episode_id, noisy.episode().episode_id);
  ASSERT_EQ(clean.episode().start_position, noisy.episode().start_position);
  ASSERT_GT(clean.goal_fraction(), 0.f);

  const render::Frame clean_first = clean.frame(), first = noisy.frame();
  const auto first_mask = noisy.goal_mask();
  EXPECT_GT(count_different(clean_first.rgb, first.rgb), first.rgb.size() / 2);
  EXPECT_GT(count_different(clean_first.depth, first.depth), first.depth.size() / 2);
  EXPECT_EQ(clean_first.category, first.category);
  EXPECT_EQ(clean.goal_mask(), first_mask);
  for (std::size_t i = 0; i < first.depth.size(); ++i) ASSERT_EQ(first.depth[i] == 0, clean_first.depth[i] == 0) << i;

  // Back to the same view two steps later: the same clean frame, fresh noise.
  for (auto* env : {&clean, &noisy}) {
    env->step(nav::Action::kLookUp);
    env->step(nav::Action::kLookDown);
  }
  ASSERT_EQ(noisy.pitch(), 0.f);
  ASSERT_TRUE(same_bits(clean.frame().rgb, clean_first.rgb));
  EXPECT_EQ(noisy.goal_mask(), first_mask);
  EXPECT_FALSE(same_bits(noisy.frame().rgb, first.rgb));

  // The episode again, here and in an environment with another seed: the same noisy frame.
  const auto episode = noisy.episode();
  noisy.reset(episode);
  EXPECT_TRUE(same_bits(noisy.frame().rgb, first.rgb));
  EXPECT_TRUE(same_bits(noisy.frame().depth, first.depth));
  Environment replay(assets, noisy_config, 99, {episode});
  EXPECT_TRUE(same_bits(replay.frame().rgb, first.rgb));
  EXPECT_TRUE(same_bits(replay.frame().depth, first.depth));
  EXPECT_EQ(replay.goal_mask(), first_mask);
}

}  // namespace
}  // namespace segnav::sim::env
