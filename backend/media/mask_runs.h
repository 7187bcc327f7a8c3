// A binary mask as run lengths, for storing a predicted goal mask with each replayed step: the
// lengths of alternating runs of 0 and non-0 pixels in row-major order, starting with a run of 0
// (which may be empty). A 128x128 goal mask takes a few dozen numbers instead of 16 KB.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <vector>

namespace segnav::backend::media {

nlohmann::json mask_to_runs(const std::vector<std::uint8_t>& mask);
// The mask of `pixels` pixels (1 = set); throws segnav::Error when the runs do not add up to it.
std::vector<std::uint8_t> mask_from_runs(const nlohmann::json& runs, std::size_t pixels);

}  // namespace segnav::backend::media
