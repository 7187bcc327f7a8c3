// Chart images of jobs' metrics, drawn with cairo as PNG or SVG: the lines the dashboard's
// charts draw, for papers and slides. Each line is drawn raw (faint) and smoothed with the page's
// exponential moving average (TensorBoard's, debiased at the start); title, axes with their
// labels, a legend and the smoothing used are part of the image. Plain defaults: white
// background, no frame or grid beyond light horizontal rules, a palette that prints.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "backend/store/store.h"

namespace segnav::backend::media {

struct PlotLine {
  std::string label;
  std::vector<double> x, y;  // y may hold NaN: a gap
};

struct PlotSpec {
  std::string title;
  std::string x_label = "step";
  std::string y_label;
  std::vector<PlotLine> lines;
  double smoothing = 0.6;  // EMA weight in [0, 1): the dashboard's default
  bool log_y = false;
  int width = 640, height = 400;  // pixels (SVG: points)
};

// The page's EMA: weight `alpha`, debiased at the start; NaN stays NaN.
std::vector<double> ema(const std::vector<double>& values, double alpha);

// Encoded as "png" or "svg"; throws segnav::Error for another format, an empty plot or a size
// outside 160..4096.
std::string render_plot(const PlotSpec& spec, const std::string& format);
// Written to `path`, the format from its extension (.png or .svg).
void write_plot(const PlotSpec& spec, const std::string& path);

// A plot of `keys` of `kind` metrics (train by default) of `jobs` from the store, downsampled to
// about `max_points` per job as the dashboard's charts are (Store::metrics_downsampled). One line
// per job and key; throws segnav::Error naming a missing job or a key no job reports (with the
// keys they do).
PlotSpec plot_of_jobs(const store::Store& store, const std::vector<std::int64_t>& jobs, const std::vector<std::string>& keys,
                      const std::string& kind = "train", int max_points = 2000);

}  // namespace segnav::backend::media
