#include "backend/media/mask_runs.h"

#include "sims/core/check.h"

namespace segnav::backend::media {

nlohmann::json mask_to_runs(const std::vector<std::uint8_t>& mask) {
  nlohmann::json runs = nlohmann::json::array();
  bool set = false;
  std::int64_t length = 0;
  for (const auto v : mask) {
    if ((v != 0) != set) {
      runs.push_back(length);
      set = !set;
      length = 0;
    }
    ++length;
  }
  runs.push_back(length);
  return runs;
}

std::vector<std::uint8_t> mask_from_runs(const nlohmann::json& runs, std::size_t pixels) {
  SEGNAV_CHECK(runs.is_array(), "a stored mask must be an array of run lengths");
  std::vector<std::uint8_t> mask;
  mask.reserve(pixels);
  std::uint8_t value = 0;
  for (const auto& run : runs) {
    const auto n = run.get<std::int64_t>();
    SEGNAV_CHECK(n >= 0 && mask.size() + static_cast<std::size_t>(n) <= pixels,
                 "a stored mask's runs cover more than its " + std::to_string(pixels) + " pixels");
    mask.insert(mask.end(), static_cast<std::size_t>(n), value);
    value ^= 1;
  }
  SEGNAV_CHECK(mask.size() == pixels, "a stored mask's runs cover " + std::to_string(mask.size()) + " of its " +
                                          std::to_string(pixels) + " pixels");
  return mask;
}

}  // namespace segnav::backend::media
