// segnav dataset segmentation: rendered RGB + semantic frames for training segmenters.
// segnav dataset downstream: pose pairs, depth + normal frames or motion clips with their flow.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "backend/cli/commands.h"
#include "backend/cli/progress.h"
#include "sims/dataset/downstream_data.h"
#include "sims/dataset/segmentation_data.h"
#include "sims/scene/categories.h"

namespace segnav::backend::cli {
namespace {

using Clock = std::chrono::steady_clock;

// One line, redrawn in place on a terminal; on a pipe (job logs) a line every few seconds.
class ProgressLine {
 public:
  explicit ProgressLine(Clock::time_point start) : start_(start), tty_(::isatty(2)) {}

  void update(int done, int total) {
    const auto now = Clock::now();
    const double elapsed = std::chrono::duration<double>(now - start_).count();
    const double interval = tty_ ? 0.2 : 5.0;
    if (done < total && std::chrono::duration<double>(now - last_).count() < interval) return;
    last_ = now;
    const double rate = elapsed > 0 ? done / elapsed : 0;
    const double eta = rate > 0 ? (total - done) / rate : 0;
    std::fprintf(stderr, "%sframes %d/%d (%.1f%%) | %.0f frames/s | elapsed %s ETA %s%s", tty_ ? "\r" : "", done, total,
                 100.0 * done / std::max(1, total), rate, duration(elapsed).c_str(), duration(eta).c_str(),
                 tty_ ? "" : "\n");
    std::fflush(stderr);
  }
  void end() const {
    if (tty_) std::fputc('\n', stderr);
  }

 private:
  Clock::time_point start_, last_{};
  bool tty_;
};

// From the index, so the summary costs nothing next to the frames.
void print_summary(const std::string& out, double seconds) {
  const auto index = nlohmann::json::parse(std::ifstream(std::filesystem::path(out) / "index.json"));
  const auto pixels = index["category_pixels"].get<std::vector<long long>>();
  long long total = 0;
  for (auto n : pixels) total += n;
  auto fraction = [&](int c) { return static_cast<double>(pixels.at(static_cast<std::size_t>(c))) / static_cast<double>(std::max(1LL, total)); };
  const int count = index["count"].get<int>();
  std::printf("wrote %d frames (%dx%d, %zu shard files) to %s in %.1f s (%.0f frames/s)\n", count,
              index["width"].get<int>(), index["height"].get<int>(), index["shards"].size(), out.c_str(), seconds,
              count / seconds);
  std::printf("pixel fractions:");
  for (auto c : sim::kGoalCategories) std::printf(" %s %.4f", std::string(sim::category_info(c).name).c_str(), fraction(c));
  std::printf(" | void %.4f\n", fraction(sim::category::kVoid));
}

void add_segmentation(CLI::App& dataset) {
  auto* cmd = dataset.add_subcommand("segmentation", "RGB + mpcat40 semantic frames for segmenters (shards + index.json)");
  auto request = std::make_shared<sim::dataset::SegDatasetRequest>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("--scenes", request->scenes, "scene set: train | val | test (or train-house | val-house | test-house), optionally :N for the first N")
      ->capture_default_str();
  cmd->add_option("--count", request->count, "frames in all (spread evenly over the scenes)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000000));
  cmd->add_option("--width", request->width, "frame width")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--height", request->height, "frame height")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--seed", request->seed, "sampling seed (same seed, same bytes at any thread count)")
      ->capture_default_str();
  cmd->add_option("--threads", request->threads, "scenes rendered in parallel")->capture_default_str();
  cmd->add_option("--trajectory-fraction", request->trajectory_fraction,
                  "fraction of frames along shortest-path-follower trajectories (the rest: random poses)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--frames-per-shard", request->frames_per_shard, "frames per shard file")->capture_default_str();
  cmd->add_option("--out", *out, "output folder (index.json + shard_NNNNN.bin)")->required();
  cmd->callback([=] {
    const auto start = Clock::now();
    ProgressLine line(start);
    sim::dataset::write_segmentation_dataset(*request, *out, [&](int done, int total) { line.update(done, total); });
    line.end();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    print_summary(*out, seconds);
  });
}

void add_downstream(CLI::App& dataset) {
  auto* cmd = dataset.add_subcommand("downstream", "data for the downstream 3D tasks: pose pairs, depth + normals, "
                                                   "optical + scene flow clips (shards + index.json)");
  auto request = std::make_shared<sim::dataset::DownstreamRequest>();
  auto kind = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  // Checked by the generator, so a bad kind is one "error:" line like any other bad input.
  cmd->add_option("--kind", *kind, "pose | geometry | motion")->required();
  cmd->add_option("--scenes", request->scenes, "scene set: train | val | test (or train-house | val-house | test-house), optionally :N for the first N")
      ->capture_default_str();
  cmd->add_option("--count", request->count, "samples in all (spread evenly over the scenes)")
      ->capture_default_str()
      ->check(CLI::Range(1, 100000000));
  cmd->add_option("--width", request->width, "image width")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--height", request->height, "image height")->capture_default_str()->check(CLI::Range(1, 4096));
  cmd->add_option("--depth-max", request->depth_max_m, "geometry: depth clipped to this many metres and divided by it")
      ->capture_default_str();
  cmd->add_option("--seed", request->seed, "sampling seed (same seed, same bytes at any thread count)")
      ->capture_default_str();
  cmd->add_option("--threads", request->threads, "scenes rendered in parallel")->capture_default_str();
  cmd->add_option("--samples-per-shard", request->samples_per_shard, "samples per shard file")->capture_default_str();
  cmd->add_option("--out", *out, "output folder (index.json + shard_NNNNN.bin)")->required();
  cmd->callback([=] {
    request->kind = sim::dataset::downstream_kind_from_string(*kind);
    const auto start = Clock::now();
    ProgressLine line(start);
    sim::dataset::write_downstream_dataset(*request, *out, [&](int done, int total) { line.update(done, total); });
    line.end();
    const double seconds = std::chrono::duration<double>(Clock::now() - start).count();
    const auto index = nlohmann::json::parse(std::ifstream(std::filesystem::path(*out) / "index.json"));
    std::uintmax_t bytes = 0;
    for (const auto& entry : std::filesystem::directory_iterator(*out))
      if (entry.is_regular_file()) bytes += entry.file_size();
    const int count = index["count"].get<int>();
    std::printf("wrote %d %s samples (%dx%d, %.1f MB, %zu shard files) to %s in %.1f s (%.1f samples/s)\n", count,
                kind->c_str(), index["width"].get<int>(), index["height"].get<int>(), static_cast<double>(bytes) / 1e6,
                index["shards"].size(), out->c_str(), seconds, count / seconds);
  });
}

}  // namespace

void add_dataset_commands(CLI::App& app) {
  auto* dataset = app.add_subcommand("dataset", "datasets rendered from the scene sets");
  dataset->require_subcommand(1);
  add_segmentation(*dataset);
  add_downstream(*dataset);
}

}  // namespace segnav::backend::cli
