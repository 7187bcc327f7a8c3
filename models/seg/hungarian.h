// Minimum-cost assignment (the Hungarian method with potentials, O(rows^2 * cols)): every row gets
// a distinct column. Mask2Former matches ground-truth masks (rows) to queries (columns) with it.
// Torch-free.
#pragma once

#include <vector>

namespace segnav::models::seg {

// cost: rows x cols, row-major, rows <= cols, finite. Returns the column of each row.
// Throws segnav::Error for rows > cols, a size mismatch or a non-finite cost.
std::vector<int> min_cost_assignment(const std::vector<double>& cost, int rows, int cols);

}  // namespace segnav::models::seg
