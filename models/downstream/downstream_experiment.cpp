#include "models/downstream/downstream_experiment.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "models/core/paper_values.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_training.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"

namespace segnav::models::downstream {

namespace {

namespace fs = std::filesystem;
namespace ds = sim::dataset;
using Clock = std::chrono::steady_clock;

// The embodiment paper, Table 3 (models/papers/embodiment.json): training from scratch and
// embodiment for representation learning, by our task name.
struct PaperRow {
  double scratch, pretrained;
};

PaperRow paper_row(Task task) {
  const auto values = paper_table("embodiment", "Table 3").values(task_name(task));
  return {values.at(0), values.at(1)};
}

std::pair<int, int> sizes_of(const DownstreamDataSizes& d, ds::DownstreamKind kind) {
  switch (kind) {
    case ds::DownstreamKind::kPose: return {d.pose_train, d.pose_val};
    case ds::DownstreamKind::kGeometry: return {d.geometry_train, d.geometry_val};
    default: return {d.motion_train, d.motion_val};
  }
}

// Whether the folder's index describes the dataset the request asks for.
bool dataset_matches(const std::string& dir, ds::DownstreamKind kind, int count, const DownstreamDataSizes& d) {
  std::ifstream in(fs::path(dir) / "index.json");
  if (!in) return false;
  const auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_object() && j.value("kind", "") == ds::downstream_kind_name(kind) && j.value("count", -1) == count &&
         j.value("width", -1) == d.width && j.value("height", -1) == d.height && j.value("seed", -1LL) == static_cast<long long>(d.seed);
}

struct Stats {
  double mean = 0, std = 0;
};
Stats stats_of(const std::vector<double>& v) {
  Stats s;
  if (v.empty()) return s;
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(v.size());
  if (v.size() > 1) {
    for (double x : v) s.std += (x - s.mean) * (x - s.mean);
    s.std = std::sqrt(s.std / static_cast<double>(v.size() - 1));
  }
  return s;
}

std::string format_value(Task task, double v) {
  char buf[32];
  if (task == Task::kPose) std::snprintf(buf, sizeof buf, "%.1f %%", 100 * v);
  else if (task == Task::kNormal) std::snprintf(buf, sizeof buf, "%.1f", v);
  else std::snprintf(buf, sizeof buf, "%.3f", v);
  return buf;
}

std::string format_stats(Task task, const Stats& s, std::size_t n) {
  if (n == 0) return "–";
  return format_value(task, s.mean) + (n > 1 ? " ± " + format_value(task, s.std) : "");
}

// A finished run's record when it was trained with config `c` (read through from_json, so a record
// written before a field existed matches when the field has its default); null otherwise.
nlohmann::json kept_run(const nlohmann::json& record, const DownstreamConfig& c) {
  if (!record.is_object() || !record.contains("config") || !record.contains("metric")) return nullptr;
  try {
    if (DownstreamConfig::from_json(record["config"]).to_json() == c.to_json()) return record;
  } catch (const Error&) {
  }
  return nullptr;
}

}  // namespace

std::string ensure_downstream_dataset(const DownstreamExperimentRequest& r, ds::DownstreamKind kind,
                                      const std::string& split, const std::function<void(const std::string&)>& log) {
  const auto [train_count, val_count] = sizes_of(r.data, kind);
  const int count = split == "train" ? train_count : val_count;
  const std::string dir = (fs::path(r.data_dir) / (std::string(ds::downstream_kind_name(kind)) + "_" + split)).string();
  if (dataset_matches(dir, kind, count, r.data)) return dir;
  ds::DownstreamRequest g;
  g.kind = kind;
  g.scenes = split;
  g.count = count;
  g.width = r.data.width;
  g.height = r.data.height;
  g.seed = r.data.seed;
  g.threads = r.threads;
  const auto start = Clock::now();
  ds::write_downstream_dataset(g, dir);
  char line[256];
  std::snprintf(line, sizeof line, "generated %s: %d samples in %.0f s", dir.c_str(), count,
                std::chrono::duration<double>(Clock::now() - start).count());
  log(line);
  return dir;
}

DownstreamExperimentResult run_downstream_experiment(const DownstreamExperimentRequest& r,
                                                     const std::function<void(const std::string&)>& log) {
  SEGNAV_CHECK(r.seeds >= 1, "seeds: at least 1");
  SEGNAV_CHECK(!r.tasks.empty() && !r.inits.empty(), "tasks and inits: at least one each");
  for (const auto& t : r.tasks) task_from_string(t);
  const auto start = Clock::now();
  const torch::Device device = parse_device(r.device);
  fs::create_directories(r.runs_dir);

  nlohmann::json runs = nlohmann::json::array();
  nlohmann::json rows = nlohmann::json::array();
  double train_seconds = 0;
  int trained_here = 0;
  int pretrained_better = 0, compared = 0;
  ResultReport md;
  auto& table = md.table(make_table(
      "Table 3, downstream tasks", std::string(" (") + (r.schedule.freeze_encoder ? "both encoders frozen" : "encoders fine-tuned") +
                                       "; the val scenes' data).",
      "task", {"metric", "floor: one prediction", "from scratch", "SAC-pretrained", "better", "paper: scratch", "paper: embodiment"}));
  for (const auto& name : r.tasks) {
    const Task task = task_from_string(name);
    const auto kind = dataset_kind(task);
    const auto train_dir = ensure_downstream_dataset(r, kind, "train", log);
    const auto val_dir = ensure_downstream_dataset(r, kind, "val", log);
    const double floor = mean_target_floor(task_tensors(open_task_dataset(train_dir, task), task, train_dir),
                                           task_tensors(open_task_dataset(val_dir, task), task, val_dir), task);
    std::map<std::string, std::vector<double>> by_init;
    for (const auto& init : r.inits) {
      for (int seed = 0; seed < r.seeds; ++seed) {
        DownstreamConfig c = r.schedule;
        c.task = name;
        c.init = init;
        c.seed = static_cast<std::uint64_t>(seed);
        c.train_data = train_dir;
        c.val_data = val_dir;
        c.validate();
        const std::string run = name + "_" + init + (c.freeze_encoder ? "_frozen" : "") + "_seed" + std::to_string(seed);
        const fs::path run_file = fs::path(r.runs_dir) / (run + ".json");
        nlohmann::json record;
        if (std::ifstream in(run_file); in) record = kept_run(nlohmann::json::parse(in, nullptr, false), c);
        if (record.is_null()) {
          ++trained_here;
          log("training " + run + " (" + std::to_string(c.steps) + " steps)");
          const auto result = train_downstream(c, "", device);
          record = {{"run", run}, {"config", c.to_json()}, {"metric", result.metric}, {"train_seconds", result.train_seconds},
                    {"train_samples", result.train_samples}, {"val_samples", result.val_samples}};
          write_file_atomically(run_file.string(), record.dump(2) + "\n");
        } else {
          log("kept " + run + " from " + run_file.string());
        }
        char line[160];
        std::snprintf(line, sizeof line, "%s: %s %.4f (%.0f s)", run.c_str(), task_metric(task).name,
                      record["metric"].get<double>(), record["train_seconds"].get<double>());
        log(line);
        train_seconds += record["train_seconds"].get<double>();
        by_init[init].push_back(record["metric"].get<double>());
        runs.push_back(record);
      }
    }
    const auto metric = task_metric(task);
    const auto scratch = stats_of(by_init["scratch"]), pretrained = stats_of(by_init["pretrained"]);
    std::string better = "–";
    if (!by_init["scratch"].empty() && !by_init["pretrained"].empty()) {
      const bool p = metric.higher_is_better ? pretrained.mean > scratch.mean : pretrained.mean < scratch.mean;
      better = p ? "pretrained" : "scratch";
      pretrained_better += p ? 1 : 0;
      ++compared;
    }
    const auto& paper = paper_row(task);
    table.add_row(name, {metric.description, format_value(task, floor), format_stats(task, scratch, by_init["scratch"].size()),
                         format_stats(task, pretrained, by_init["pretrained"].size()), better,
                         format_value(task, paper.scratch), format_value(task, paper.pretrained)});
    rows.push_back({{"task", name}, {"metric", metric.name}, {"higher_is_better", metric.higher_is_better}, {"floor", floor},
                    {"scratch", by_init["scratch"]}, {"pretrained", by_init["pretrained"]},
                    {"scratch_mean", scratch.mean}, {"scratch_std", scratch.std},
                    {"pretrained_mean", pretrained.mean}, {"pretrained_std", pretrained.std}, {"better", better},
                    {"paper_scratch", paper.scratch}, {"paper_pretrained", paper.pretrained}});
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const auto& s = r.schedule;
  char tail[1024];
  std::snprintf(tail, sizeof tail,
                "Mean ± standard deviation over %d seed(s) per cell, each the final network after %lld steps of %d "
                "samples (Adam %g, %s encoder), measured once on the val scenes' dataset. The SAC-pretrained encoder "
                "is better on %d of %d tasks (the paper: 4 of 5). The floor is one prediction for every val sample: "
                "the training targets' per-pixel mean (pose: the most frequent class). Data %dx%d: pose %d / %d pairs, depth and normals "
                "%d / %d frames, flows %d / %d clips (train / val). Encoder: `%s`. Training time of the %d runs %.0f "
                "min; this invocation trained %d of them in %.0f min of wall time (the others were kept from an "
                "earlier one).\n",
                r.seeds, static_cast<long long>(s.steps), s.batch, s.learning_rate, s.freeze_encoder ? "frozen" : "fine-tuned",
                pretrained_better, compared, r.data.width, r.data.height, r.data.pose_train, r.data.pose_val,
                r.data.geometry_train, r.data.geometry_val, r.data.motion_train, r.data.motion_val, s.encoder.c_str(),
                static_cast<int>(runs.size()), train_seconds / 60, trained_here, wall / 60);
  md << tail;
  DownstreamExperimentResult out;
  out.markdown = md.markdown();
  out.tables = md.table_list();
  out.json = {{"rows", rows}, {"runs", runs}, {"seeds", r.seeds}, {"pretrained_better", pretrained_better},
              {"tasks_compared", compared}, {"wall_seconds", wall}, {"train_seconds", train_seconds},
              {"runs_trained_here", trained_here},
              {"schedule", s.to_json()}};
  return out;
}

void write_downstream_into_readme(const std::string& path, const std::string& markdown, bool frozen) {
  replace_marked_section(path, frozen ? "experiment embodiment downstream frozen" : "experiment embodiment downstream", markdown);
}

}  // namespace segnav::models::downstream
