#include "backend/media/plot.h"

#include <cairo-svg.h>
#include <cairo.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <set>

#include "backend/jobs/job_kind.h"
#include "sims/core/check.h"

namespace segnav::backend::media {
namespace {

// matplotlib's tab10: distinguishable, and readable in print.
constexpr unsigned kPalette[] = {0x1f77b4, 0xff7f0e, 0x2ca02c, 0xd62728, 0x9467bd,
                                 0x8c564b, 0xe377c2, 0x7f7f7f, 0xbcbd22, 0x17becf};
constexpr const char* kFont = "DejaVu Sans";

void set_colour(cairo_t* cr, unsigned rgb, double alpha = 1) {
  cairo_set_source_rgba(cr, ((rgb >> 16) & 0xff) / 255.0, ((rgb >> 8) & 0xff) / 255.0, (rgb & 0xff) / 255.0, alpha);
}

// Tick values of a "nice" step covering [lo, hi] with about `count` ticks.
std::vector<double> nice_ticks(double lo, double hi, int count) {
  const double span = hi - lo;
  const double raw = span / std::max(1, count);
  const double magnitude = std::pow(10, std::floor(std::log10(raw)));
  double step = magnitude;
  for (const double m : {1.0, 2.0, 2.5, 5.0, 10.0})
    if (m * magnitude >= raw) {
      step = m * magnitude;
      break;
    }
  std::vector<double> ticks;
  for (double t = std::ceil(lo / step - 1e-9) * step; t <= hi + step * 1e-9; t += step) ticks.push_back(std::abs(t) < step * 1e-9 ? 0 : t);
  return ticks;
}

std::string tick_label(double v, bool steps) {
  char buffer[32];
  const double a = std::abs(v);
  if (steps && a >= 1e6)
    std::snprintf(buffer, sizeof buffer, "%gM", v / 1e6);
  else if (steps && a >= 1e3)
    std::snprintf(buffer, sizeof buffer, "%gk", v / 1e3);
  else if (a != 0 && (a >= 1e5 || a < 1e-3))
    std::snprintf(buffer, sizeof buffer, "%.0e", v);
  else
    std::snprintf(buffer, sizeof buffer, "%g", v);
  return buffer;
}

double text_width(cairo_t* cr, const std::string& text) {
  cairo_text_extents_t e;
  cairo_text_extents(cr, text.c_str(), &e);
  return e.x_advance;
}

void text_at(cairo_t* cr, double x, double y, const std::string& text, double align = 0) {
  cairo_move_to(cr, x - align * text_width(cr, text), y);
  cairo_show_text(cr, text.c_str());
}

void draw(cairo_t* cr, const PlotSpec& spec) {
  const double w = spec.width, h = spec.height, font = std::clamp(h / 30.0, 10.0, 18.0);
  cairo_set_source_rgb(cr, 1, 1, 1);
  cairo_paint(cr);
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_BOLD);
  cairo_set_font_size(cr, font * 1.15);
  cairo_set_source_rgb(cr, 0.1, 0.1, 0.1);
  text_at(cr, font, font * 1.5, spec.title);
  cairo_select_font_face(cr, kFont, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  cairo_set_font_size(cr, font * 0.8);
  cairo_set_source_rgb(cr, 0.4, 0.4, 0.4);
  char smoothing[96];
  if (spec.smoothing > 0)
    std::snprintf(smoothing, sizeof smoothing, "faint: raw; solid: EMA smoothing %.2f%s", spec.smoothing,
                  spec.log_y ? "; log scale" : "");
  else
    std::snprintf(smoothing, sizeof smoothing, "raw values%s", spec.log_y ? "; log scale" : "");
  text_at(cr, w - font, font * 1.5, smoothing, 1);

  // The data's extent (positive values only on a log scale).
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  for (const auto& l : spec.lines)
    for (std::size_t i = 0; i < l.x.size(); ++i) {
      const double y = l.y[i];
      if (!std::isfinite(y) || (spec.log_y && y <= 0)) continue;
      x0 = std::min(x0, l.x[i]);
      x1 = std::max(x1, l.x[i]);
      const double v = spec.log_y ? std::log10(y) : y;
      y0 = std::min(y0, v);
      y1 = std::max(y1, v);
    }
  SEGNAV_CHECK(std::isfinite(x0), "the plot \"" + spec.title + "\" has no finite values to draw");
  if (x1 == x0) x1 = x0 + 1;
  if (y1 == y0) { y0 -= 0.5; y1 += 0.5; }
  const double pad = (y1 - y0) * 0.05;
  y0 -= pad;
  y1 += pad;

  // The legend: one row of swatches under the title.
  cairo_set_font_size(cr, font * 0.85);
  double lx = font, ly = font * 3.1;
  for (std::size_t k = 0; k < spec.lines.size(); ++k) {
    const double item = font * 1.6 + text_width(cr, spec.lines[k].label) + font;
    if (lx + item > w - font && lx > font) {
      lx = font;
      ly += font * 1.3;
    }
    set_colour(cr, kPalette[k % std::size(kPalette)]);
    cairo_set_line_width(cr, 2.5);
    cairo_move_to(cr, lx, ly - font * 0.3);
    cairo_line_to(cr, lx + font * 1.2, ly - font * 0.3);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.15, 0.15, 0.15);
    text_at(cr, lx + font * 1.6, ly, spec.lines[k].label);
    lx += item;
  }

  // The plot area.
  const auto yticks = nice_ticks(y0, y1, 5);
  cairo_set_font_size(cr, font * 0.8);
  double label_width = 0;
  for (const double t : yticks) label_width = std::max(label_width, text_width(cr, tick_label(spec.log_y ? std::pow(10, t) : t, false)));
  const double left = font * 1.8 + label_width + font * 0.5, right = w - font * 1.2, top = ly + font,
               bottom = h - font * 3.2;
  SEGNAV_CHECK(right - left > 40 && bottom - top > 40, "the plot is too small for its legend and labels");
  const auto px = [&](double x) { return left + (x - x0) / (x1 - x0) * (right - left); };
  const auto py = [&](double v) { return bottom - (v - y0) / (y1 - y0) * (bottom - top); };

  cairo_set_line_width(cr, 1);
  for (const double t : yticks) {
    cairo_set_source_rgb(cr, 0.9, 0.9, 0.9);
    cairo_move_to(cr, left, std::round(py(t)) + 0.5);
    cairo_line_to(cr, right, std::round(py(t)) + 0.5);
    cairo_stroke(cr);
    cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
    text_at(cr, left - font * 0.4, py(t) + font * 0.3, tick_label(spec.log_y ? std::pow(10, t) : t, false), 1);
  }
  cairo_set_source_rgb(cr, 0.3, 0.3, 0.3);
  cairo_move_to(cr, left, bottom + 0.5);
  cairo_line_to(cr, right, bottom + 0.5);
  cairo_stroke(cr);
  for (const double t : nice_ticks(x0, x1, 6)) {
    cairo_move_to(cr, std::round(px(t)) + 0.5, bottom);
    cairo_line_to(cr, std::round(px(t)) + 0.5, bottom + font * 0.3);
    cairo_stroke(cr);
    text_at(cr, px(t), bottom + font * 1.3, tick_label(t, true), 0.5);
  }
  cairo_set_font_size(cr, font * 0.9);
  text_at(cr, (left + right) / 2, h - font * 0.7, spec.x_label, 0.5);
  cairo_save(cr);
  cairo_translate(cr, font * 1.1, (top + bottom) / 2);
  cairo_rotate(cr, -M_PI / 2);
  text_at(cr, 0, 0, spec.y_label, 0.5);
  cairo_restore(cr);

  // The lines: raw faint, smoothed solid, clipped to the plot area.
  cairo_save(cr);
  cairo_rectangle(cr, left, top, right - left, bottom - top);
  cairo_clip(cr);
  cairo_set_line_join(cr, CAIRO_LINE_JOIN_ROUND);
  for (std::size_t k = 0; k < spec.lines.size(); ++k) {
    const auto& l = spec.lines[k];
    const auto smoothed = ema(l.y, spec.smoothing);
    for (const bool raw : {true, false}) {
      if (raw && spec.smoothing <= 0) continue;
      const auto& ys = raw ? l.y : smoothed;
      bool drawing = false;
      for (std::size_t i = 0; i < l.x.size(); ++i) {
        const double y = ys[i];
        if (!std::isfinite(y) || (spec.log_y && y <= 0)) {
          drawing = false;
          continue;
        }
        const double v = spec.log_y ? std::log10(y) : y;
        if (drawing)
          cairo_line_to(cr, px(l.x[i]), py(v));
        else
          cairo_move_to(cr, px(l.x[i]), py(v));
        drawing = true;
      }
      set_colour(cr, kPalette[k % std::size(kPalette)], raw ? 0.3 : 1);
      cairo_set_line_width(cr, raw ? 1 : 2);
      cairo_stroke(cr);
    }
  }
  cairo_restore(cr);
}

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  return CAIRO_STATUS_SUCCESS;
}

}  // namespace

std::vector<double> ema(const std::vector<double>& values, double alpha) {
  if (!(alpha > 0)) return values;
  std::vector<double> out(values.size());
  double last = 0;
  int n = 0;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      out[i] = values[i];
      continue;
    }
    last = alpha * last + (1 - alpha) * values[i];
    ++n;
    out[i] = last / (1 - std::pow(alpha, n));
  }
  return out;
}

std::string render_plot(const PlotSpec& spec, const std::string& format) {
  SEGNAV_CHECK(format == "png" || format == "svg", "a plot is written as png or svg, not '" + format + "'");
  SEGNAV_CHECK(spec.width >= 160 && spec.width <= 4096 && spec.height >= 160 && spec.height <= 4096,
               "a plot's size must be 160..4096 on each side, not " + std::to_string(spec.width) + "x" + std::to_string(spec.height));
  SEGNAV_CHECK(!spec.lines.empty(), "the plot \"" + spec.title + "\" has no lines");
  SEGNAV_CHECK(spec.smoothing >= 0 && spec.smoothing < 1, "smoothing must be in [0, 1)");
  std::string bytes;
  cairo_surface_t* surface = format == "png"
                                 ? cairo_image_surface_create(CAIRO_FORMAT_ARGB32, spec.width, spec.height)
                                 : cairo_svg_surface_create_for_stream(append, &bytes, spec.width, spec.height);
  cairo_t* cr = cairo_create(surface);
  try {
    draw(cr, spec);
  } catch (...) {
    cairo_destroy(cr);
    cairo_surface_destroy(surface);
    throw;
  }
  cairo_destroy(cr);
  if (format == "png") cairo_surface_write_to_png_stream(surface, append, &bytes);
  cairo_surface_finish(surface);
  const auto status = cairo_surface_status(surface);
  cairo_surface_destroy(surface);
  SEGNAV_CHECK(status == CAIRO_STATUS_SUCCESS, std::string("drawing the plot failed: ") + cairo_status_to_string(status));
  return bytes;
}

void write_plot(const PlotSpec& spec, const std::string& path) {
  auto extension = std::filesystem::path(path).extension().string();
  SEGNAV_CHECK(extension == ".png" || extension == ".svg", "a plot file ends in .png or .svg, not '" + path + "'");
  const auto bytes = render_plot(spec, extension.substr(1));
  const auto parent = std::filesystem::path(path).parent_path();
  if (!parent.empty()) std::filesystem::create_directories(parent);
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  SEGNAV_CHECK(out.good(), "cannot write " + path);
}

PlotSpec plot_of_jobs(const store::Store& store, const std::vector<std::int64_t>& jobs, const std::vector<std::string>& keys,
                      const std::string& kind, int max_points) {
  SEGNAV_CHECK(!jobs.empty() && !keys.empty(), "a plot needs at least one job and one metric key");
  PlotSpec spec;
  std::set<std::string> reported;
  for (const auto id : jobs) {
    const auto job = store.job(id);
    SEGNAV_CHECK(job.has_value(), "job " + std::to_string(id) + " is not in the store");
    const auto metrics = store.metrics_downsampled(id, kind, max_points);
    for (const auto& m : metrics)
      for (const auto& [k, v] : m.values.items())
        if (v.is_number()) reported.insert(k);
    for (const auto& key : keys) {
      PlotLine line;
      line.label = jobs.size() > 1 ? "#" + std::to_string(id) + " " + job->kind + " " + key : key;
      for (const auto& m : metrics) {
        if (!m.values.contains(key) || !m.values[key].is_number()) continue;
        line.x.push_back(static_cast<double>(m.step));
        line.y.push_back(m.values[key].get<double>());
      }
      if (!line.x.empty()) spec.lines.push_back(std::move(line));
    }
  }
  if (spec.lines.empty()) {
    std::string known;
    for (const auto& k : reported) known += (known.empty() ? "" : ", ") + k;
    throw Error("no " + kind + " metric of the job(s) holds " + keys.front() + (keys.size() > 1 ? " or the other keys" : "") +
                (known.empty() ? "; they report no " + kind + " metrics" : "; they report " + known));
  }
  std::string what;
  for (const auto& k : keys) what += (what.empty() ? "" : ", ") + k;
  spec.y_label = keys.size() == 1 ? keys.front() : "";
  std::string ids;
  for (const auto id : jobs) ids += (ids.empty() ? "" : ", ") + ("#" + std::to_string(id));
  spec.title = what + " (" + kind + ", job" + (jobs.size() > 1 ? "s " : " ") + ids + ")";
  // The x axis as the job kind's charts name it ("environment steps", "optimiser steps").
  const auto* job_kind = jobs::builtin_job_kinds().find(store.job(jobs.front())->kind);
  spec.x_label = kind == "train" && job_kind ? job_kind->charts.x_label : kind == "episode" ? "environment steps" : "step";
  return spec;
}

}  // namespace segnav::backend::media
