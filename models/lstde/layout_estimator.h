// L-sTDE's layout estimator (the L-sTDE paper, supplementary Alg. 1 and Eqs. 1-8): the object
// layout is one Dirichlet per category i over which categories are seen with it, theta_i ~
// Dir(alpha_i). An observation not seen before in the episode (memory Phi, keyed by a discretised
// pose) in which category i is detected updates alpha_i with the counts of the other categories
// in view, n_{-i}: the posterior is Dir(alpha_i + n_{-i}) (Eq. 8). The layout gap of i is
// KL(posterior || prior), in closed form; the episode's gap D is the sum over categories, and the
// layout expectation w_i = E[theta_i] gates the navigation model's object features. Torch-free.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <span>
#include <unordered_set>
#include <vector>

namespace segnav::models::lstde {

// The digamma function psi(x) = d/dx ln Gamma(x), x > 0 (recurrence up to 10, then the asymptotic
// series; absolute error below 1e-12).
double digamma(double x);

// KL(Dir(a) || Dir(b)) = ln Gamma(a0) - sum ln Gamma(a_j) - ln Gamma(b0) + sum ln Gamma(b_j)
//                        + sum (a_j - b_j) (psi(a_j) - psi(a0)),   a0 = sum a_j, b0 = sum b_j.
// Throws segnav::Error when the sizes differ or a parameter is not positive.
double dirichlet_kl(std::span<const double> a, std::span<const double> b);

// alpha* of the paper: row i is alpha_i over the K categories, from per-observation co-detection
// counts over training scenes (co[i][j]: observations in which i and j were both detected) plus
// `smoothing` (a Dirichlet needs every parameter positive; the paper's Eq. 1). `strength` > 0
// scales each row's counts to that total first: the prior's concentration, which sets how far one
// observation moves it and so the scale of the layout gap (0: the raw counts).
struct LayoutPrior {
  int categories = 0;
  std::vector<double> alpha;  // categories x categories, row-major
  static LayoutPrior from_co_detections(const std::vector<std::vector<double>>& co, double smoothing = 1.0,
                                        double strength = 0.0);
  // From `segnav scene stats --per-observation`'s JSON ("co_detections"); throws segnav::Error
  // naming what is missing.
  static LayoutPrior from_json(const nlohmann::json& stats, double smoothing = 1.0, double strength = 0.0);
};

// The layout-guided teacher's cues (sim::env::CueExplorer) from the same per-observation counts
// ("co_detections" with views per category on the diagonal, and "observations"): for goal g,
// category c is a cue when the views that show g show c at least `min_lift` times as often as
// views do overall, P(c | g) / P(c) >= min_lift; its weight is that lift. Rows of categories seen
// in no view are empty of cues. Throws segnav::Error naming what is missing.
std::vector<std::vector<float>> layout_cues(const nlohmann::json& stats, double min_lift);

struct LayoutUpdate {
  bool new_observation = false;     // the observation was not in the episode memory
  double gap = 0;                   // D_Delta = sum_i D_Delta,i
  std::vector<double> gap_per_category;
  std::vector<double> expectation;  // w: row i = E[theta_i] under the (posterior) Dirichlet
};

class LayoutEstimator {
 public:
  explicit LayoutEstimator(LayoutPrior prior);

  // A new episode: alpha <- alpha*, Phi <- {} (Alg. 2, lines 2-3).
  void reset();

  // Alg. 1 for one observation: `observation` is its key (pose_key), `detections` the instances
  // of each category in view (n^t, size K). The observation joins the memory afterwards (Alg. 2,
  // line 9). Throws segnav::Error when the counts' size is not K or a count is negative.
  LayoutUpdate observe(std::uint64_t observation, std::span<const int> detections);

  const std::vector<double>& alpha() const { return alpha_; }
  int categories() const { return prior_.categories; }

  // The memory's key of a pose: position on a `cell_m` grid and yaw in `yaw_bins` sectors.
  static std::uint64_t pose_key(float x, float z, float yaw, float cell_m = 0.25f, int yaw_bins = 12);

 private:
  LayoutPrior prior_;
  std::vector<double> alpha_;
  std::unordered_set<std::uint64_t> memory_;
};

}  // namespace segnav::models::lstde
