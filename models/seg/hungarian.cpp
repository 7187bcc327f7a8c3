#include "models/seg/hungarian.h"

#include <cmath>
#include <limits>

#include "sims/core/check.h"

namespace segnav::models::seg {

std::vector<int> min_cost_assignment(const std::vector<double>& cost, int rows, int cols) {
  SEGNAV_CHECK(rows >= 0 && rows <= cols, "assignment needs rows <= cols (" + std::to_string(rows) + " rows, " +
                                              std::to_string(cols) + " columns)");
  SEGNAV_CHECK(cost.size() == static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols),
               "assignment cost matrix has the wrong size");
  for (double c : cost) SEGNAV_CHECK(std::isfinite(c), "assignment cost matrix has a non-finite entry");
  if (rows == 0) return {};
  const double inf = std::numeric_limits<double>::infinity();
  // 1-based rows/columns; column 0 is the virtual start of each augmenting path.
  std::vector<double> u(static_cast<std::size_t>(rows) + 1, 0), v(static_cast<std::size_t>(cols) + 1, 0);
  std::vector<int> row_of(static_cast<std::size_t>(cols) + 1, 0), way(static_cast<std::size_t>(cols) + 1, 0);
  auto at = [&](int r, int c) { return cost[static_cast<std::size_t>(r - 1) * cols + static_cast<std::size_t>(c - 1)]; };
  for (int r = 1; r <= rows; ++r) {
    row_of[0] = r;
    int col = 0;
    std::vector<double> slack(static_cast<std::size_t>(cols) + 1, inf);
    std::vector<char> used(static_cast<std::size_t>(cols) + 1, 0);
    do {
      used[static_cast<std::size_t>(col)] = 1;
      const int r0 = row_of[static_cast<std::size_t>(col)];
      double delta = inf;
      int next = 0;
      for (int c = 1; c <= cols; ++c) {
        const auto k = static_cast<std::size_t>(c);
        if (used[k]) continue;
        const double reduced = at(r0, c) - u[static_cast<std::size_t>(r0)] - v[k];
        if (reduced < slack[k]) {
          slack[k] = reduced;
          way[k] = col;
        }
        if (slack[k] < delta) {
          delta = slack[k];
          next = c;
        }
      }
      for (int c = 0; c <= cols; ++c) {
        const auto k = static_cast<std::size_t>(c);
        if (used[k]) {
          u[static_cast<std::size_t>(row_of[k])] += delta;
          v[k] -= delta;
        } else {
          slack[k] -= delta;
        }
      }
      col = next;
    } while (row_of[static_cast<std::size_t>(col)] != 0);
    do {  // flip the augmenting path
      const int prev = way[static_cast<std::size_t>(col)];
      row_of[static_cast<std::size_t>(col)] = row_of[static_cast<std::size_t>(prev)];
      col = prev;
    } while (col != 0);
  }
  std::vector<int> assignment(static_cast<std::size_t>(rows), -1);
  for (int c = 1; c <= cols; ++c)
    if (row_of[static_cast<std::size_t>(c)] > 0) assignment[static_cast<std::size_t>(row_of[static_cast<std::size_t>(c)] - 1)] = c - 1;
  return assignment;
}

}  // namespace segnav::models::seg
