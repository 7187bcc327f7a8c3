#include "models/downstream/downstream_experiment.h"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "models/core/paper_values.h"
#include "models/core/seed_statistics.h"
#include "models/core/torch_runtime.h"
#include "models/downstream/downstream_training.h"
#include "sims/core/atomic_file.h"
#include "sims/core/check.h"
#include "sims/core/file_hash.h"
#include "sims/core/text.h"
#include "sims/core/marked_section.h"
#include "sims/env/scene_library.h"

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
bool dataset_matches(const std::string& dir, ds::DownstreamKind kind, const std::string& split, int count,
                     const DownstreamDataSizes& d) {
  std::ifstream in(fs::path(dir) / "index.json");
  if (!in) return false;
  const auto j = nlohmann::json::parse(in, nullptr, false);
  return j.is_object() && j.value("kind", "") == ds::downstream_kind_name(kind) && j.value("scenes", "") == split &&
         j.value("count", -1) == count &&
         j.value("width", -1) == d.width && j.value("height", -1) == d.height && j.value("seed", -1LL) == static_cast<long long>(d.seed);
}

// Pose accuracy is printed in percent (the metric's description says so), the rest as measured.
double shown(Task task, double v) { return task == Task::kPose ? 100 * v : v; }

std::string format_value(Task task, double v, bool with_sign = false) {
  char buf[32];
  const char* format = task == Task::kNormal || task == Task::kPose ? (with_sign ? "%+.1f" : "%.1f")
                                                                    : (with_sign ? "%+.3f" : "%.3f");
  std::snprintf(buf, sizeof buf, format, shown(task, v));
  return buf;
}

// "mean [low, high]" over the seeds; the mean alone for one seed; "–" for none.
std::string format_interval(Task task, const SeedInterval& s, bool with_sign = false) {
  if (s.runs == 0) return "–";
  if (s.runs == 1) return format_value(task, s.mean, with_sign);
  return format_value(task, s.mean, with_sign) + " [" + format_value(task, s.low, with_sign) + ", " +
         format_value(task, s.high, with_sign) + "]";
}

// The generator's parameters of a dataset folder: its index without the shard list.
nlohmann::json dataset_parameters(const std::string& dir) {
  const auto path = (fs::path(dir) / "index.json").string();
  std::ifstream in(path);
  SEGNAV_CHECK(in, path + ": cannot read the dataset's index");
  auto j = nlohmann::json::parse(in, nullptr, false);
  SEGNAV_CHECK(j.is_object(), path + ": not a JSON object");
  j.erase("shards");
  return j;
}

// What of a run's config its network and schedule read: without the data folders, and without
// the flows' fields for the other tasks (so a new flow choice keeps their runs).
nlohmann::json key_config(const DownstreamConfig& c) {
  auto config = c.to_json();
  for (const char* k : {"train_data", "val_data", "test_data"}) config.erase(k);
  if (!c.is_flow())
    for (const char* k : {"temporal_spatial_kernel", "flow_fusion", "flow_steps"}) config.erase(k);
  return config;
}

// What a kept run must match to stand for a new one: key_config, the encoder's content and the
// train and val datasets' generator parameters (`datasets`: {"train", "val"} dataset_parameters
// of the config's folders). The test data does not change the run; its parameters are kept
// beside the test metric (test_dataset) and must match where it is read.
nlohmann::json run_key(const DownstreamConfig& c, const std::string& encoder_hash, const nlohmann::json& datasets) {
  return {{"config", key_config(c)}, {"encoder_hash", encoder_hash}, {"datasets", datasets}};
}

// A finished run's record when its key is `key` (and, with `test`, its test metric is on the
// dataset whose parameters are `test`); null otherwise.
nlohmann::json kept_run(const nlohmann::json& record, const nlohmann::json& key, const nlohmann::json& test) {
  if (!record.is_object() || !record.contains("key") || !record.contains("metric")) return nullptr;
  if (!test.is_null() && (!record.contains("test_metric") || record.value("test_dataset", nlohmann::json()) != test))
    return nullptr;
  auto kept = record["key"];
  try {
    // Normalised like run_key, through from_json: a record from before a config field existed
    // takes its default and still matches.
    kept["config"] = key_config(DownstreamConfig::from_json(kept.at("config")));
  } catch (const std::exception&) {
    return nullptr;
  }
  return kept == key ? record : nullptr;
}

// Within 5 % of the floor: no better than predicting the training mean (or the commonest class).
bool at_floor(const TaskMetric& metric, double value, double floor) {
  return metric.higher_is_better ? value <= 1.05 * floor : value >= 0.95 * floor;
}

// One task's runs on one split, seed by seed per initialisation.
struct SplitRuns {
  double floor = 0;
  std::map<std::string, std::vector<double>> by_init;
};

// The verdict of a row: "not learned" when both initialisations end at the floor; otherwise the
// side the paired interval of pretrained − scratch points to, or "neither" when it spans 0.
std::string verdict_of(const TaskMetric& metric, const SplitRuns& runs, const SeedInterval& scratch,
                       const SeedInterval& pretrained, const SeedInterval& difference) {
  if (scratch.runs == 0 || pretrained.runs == 0) return "–";
  if (at_floor(metric, scratch.mean, runs.floor) && at_floor(metric, pretrained.mean, runs.floor)) return "not learned";
  // One seed has no interval: the sign alone, marked as such.
  const std::string suffix = difference.runs < 2 ? " (1 seed)" : "";
  if (difference.low > 0) return (metric.higher_is_better ? "pretrained" : "scratch") + suffix;
  if (difference.high < 0) return (metric.higher_is_better ? "scratch" : "pretrained") + suffix;
  return "neither" + suffix;
}

struct SplitSummary {
  int pretrained = 0, scratch = 0, neither = 0, not_learned = 0;
  std::vector<std::string> flows_learned, flows_missed;  // EPE <= 0.8 x floor for both initialisations
};

// One split's table (val or test) and its rows as data.
nlohmann::json add_split_table(ResultReport& md, const std::string& title, const std::string& caption,
                               const std::vector<std::string>& tasks, const std::map<std::string, SplitRuns>& splits,
                               SplitSummary& summary) {
  auto& table = md.table(make_table(title, caption, "task",
                                    {"metric", "floor: one prediction", "from scratch", "SAC-pretrained",
                                     "pretrained − scratch (paired)", "÷ floor (scratch / pretrained)", "better",
                                     "paper: scratch", "paper: embodiment"}));
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& name : tasks) {
    const Task task = task_from_string(name);
    const auto metric = task_metric(task);
    const auto& runs = splits.at(name);
    const auto find = [&](const char* init) {
      const auto it = runs.by_init.find(init);
      return it == runs.by_init.end() ? std::vector<double>{} : it->second;
    };
    const auto scratch_runs = find("scratch"), pretrained_runs = find("pretrained");
    const auto scratch = seed_interval(scratch_runs), pretrained = seed_interval(pretrained_runs);
    const auto difference = paired_seed_difference(scratch_runs, pretrained_runs);
    const auto verdict = verdict_of(metric, runs, scratch, pretrained, difference);
    if (verdict == "not learned") ++summary.not_learned;
    else if (verdict.rfind("pretrained", 0) == 0) ++summary.pretrained;
    else if (verdict.rfind("scratch", 0) == 0) ++summary.scratch;
    else if (verdict.rfind("neither", 0) == 0) ++summary.neither;
    char ratio[64] = "–";
    if (scratch.runs > 0 && pretrained.runs > 0 && runs.floor > 0)
      std::snprintf(ratio, sizeof ratio, "%.2f / %.2f", scratch.mean / runs.floor, pretrained.mean / runs.floor);
    if (is_flow_task(task) && scratch.runs > 0 && pretrained.runs > 0) {
      const bool learned = scratch.mean <= 0.8 * runs.floor && pretrained.mean <= 0.8 * runs.floor;
      (learned ? summary.flows_learned : summary.flows_missed).push_back(name);
    }
    const auto& paper = paper_row(task);
    table.add_row(name, {std::string(metric.description) + (task == Task::kPose ? " (%)" : ""),
                         format_value(task, runs.floor), format_interval(task, scratch), format_interval(task, pretrained),
                         format_interval(task, difference, true), ratio, verdict, format_value(task, paper.scratch),
                         format_value(task, paper.pretrained)});
    rows.push_back({{"task", name}, {"metric", metric.name}, {"higher_is_better", metric.higher_is_better},
                    {"floor", runs.floor}, {"scratch", scratch_runs}, {"pretrained", pretrained_runs},
                    {"scratch_interval", scratch.to_json()}, {"pretrained_interval", pretrained.to_json()},
                    {"pretrained_minus_scratch", difference.to_json()}, {"better", verdict},
                    {"paper_scratch", paper.scratch}, {"paper_pretrained", paper.pretrained}});
  }
  return rows;
}

std::string summary_text(const SplitSummary& s, int tasks) {
  std::string text = "Of " + std::to_string(tasks) + " tasks the SAC-pretrained encoder is better on " +
                     std::to_string(s.pretrained) + ", training from scratch on " + std::to_string(s.scratch) +
                     ", neither (the paired interval spans 0) on " + std::to_string(s.neither) + ", and " +
                     std::to_string(s.not_learned) + " are not learned (the paper: pretrained better on 4 of 5).";
  if (!s.flows_learned.empty() || !s.flows_missed.empty()) {
    text += " Flows learned by both initialisations (EPE ≤ 0.8 × floor): " +
            (s.flows_learned.empty() ? std::string("none") : joined(s.flows_learned, ", ")) + "; not: " +
            (s.flows_missed.empty() ? std::string("none") : joined(s.flows_missed, ", ")) + ".";
  }
  return text;
}

}  // namespace

std::string ensure_downstream_dataset(const DownstreamExperimentRequest& r, ds::DownstreamKind kind,
                                      const std::string& split, const std::function<void(const std::string&)>& log) {
  SEGNAV_CHECK(split == "train" || split == "val" || split == "test" || sim::env::is_selection_set(split),
               "downstream dataset split: train, val, test or a selection split (val-select, val-house-select), not '" +
                   split + "'");
  const auto [train_count, val_count] = sizes_of(r.data, kind);
  const int count = split == "train" ? train_count : val_count;
  const std::string dir = (fs::path(r.data_dir) / (std::string(ds::downstream_kind_name(kind)) + "_" + split)).string();
  if (dataset_matches(dir, kind, split, count, r.data)) return dir;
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
  SEGNAV_CHECK(r.measure_on == "val" || sim::env::is_selection_set(r.measure_on),
               "measure_on: val or a selection split (val-select, val-house-select), not '" + r.measure_on + "'");
  SEGNAV_CHECK(!(r.test && r.measure_on != "val"),
               "a choice made on " + r.measure_on + " does not measure test: leave out the test table, or measure on val");
  SEGNAV_CHECK(!r.tasks.empty() && !r.inits.empty(), "tasks and inits: at least one each");
  for (const auto& t : r.tasks) task_from_string(t);
  const auto start = Clock::now();
  const torch::Device device = parse_device(r.device);
  fs::create_directories(r.runs_dir);
  const std::string encoder_hash = file_content_hash(r.schedule.encoder);

  nlohmann::json runs = nlohmann::json::array();
  double train_seconds = 0;
  int trained_here = 0;
  std::map<std::string, SplitRuns> val_runs, test_runs;
  for (const auto& name : r.tasks) {
    const Task task = task_from_string(name);
    const auto kind = dataset_kind(task);
    const auto train_dir = ensure_downstream_dataset(r, kind, "train", log);
    const auto val_dir = ensure_downstream_dataset(r, kind, r.measure_on, log);
    const auto test_dir = r.test ? ensure_downstream_dataset(r, kind, "test", log) : std::string();
    const auto train_tensors = task_tensors(open_task_dataset(train_dir, task), task, train_dir);
    val_runs[name].floor = mean_target_floor(train_tensors, task_tensors(open_task_dataset(val_dir, task), task, val_dir), task);
    if (r.test)
      test_runs[name].floor = mean_target_floor(train_tensors, task_tensors(open_task_dataset(test_dir, task), task, test_dir), task);
    // What the run cache keys on, read once per task.
    const nlohmann::json datasets = {{"train", dataset_parameters(train_dir)}, {"val", dataset_parameters(val_dir)}};
    const auto test_dataset = r.test ? dataset_parameters(test_dir) : nlohmann::json();
    for (const auto& init : r.inits) {
      for (int seed = 0; seed < r.seeds; ++seed) {
        DownstreamConfig c = r.schedule;
        c.task = name;
        c.init = init;
        c.seed = static_cast<std::uint64_t>(seed);
        c.train_data = train_dir;
        c.val_data = val_dir;
        c.test_data = test_dir;
        c.validate();
        const std::string run = name + "_" + init + (c.freeze_encoder ? "_frozen" : "") + "_seed" + std::to_string(seed);
        const fs::path run_file = fs::path(r.runs_dir) / (run + ".json");
        const auto key = run_key(c, encoder_hash, datasets);
        nlohmann::json record;
        if (std::ifstream in(run_file); in)
          record = kept_run(nlohmann::json::parse(in, nullptr, false), key, test_dataset);
        if (record.is_null()) {
          ++trained_here;
          log("training " + run + " (" + std::to_string(c.total_steps()) + " steps)");
          const auto result = train_downstream(c, "", device);
          record = {{"run", run}, {"key", key}, {"config", c.to_json()}, {"metric", result.metric},
                    {"floor", result.floor}, {"train_seconds", result.train_seconds},
                    {"train_samples", result.train_samples}, {"val_samples", result.val_samples}};
          if (result.test_metric) {
            record["test_metric"] = *result.test_metric;
            record["test_samples"] = result.test_samples;
            record["test_dataset"] = test_dataset;
          }
          write_file_atomically(run_file.string(), record.dump(2) + "\n");
        } else {
          log("kept " + run + " from " + run_file.string());
        }
        char line[160];
        std::snprintf(line, sizeof line, "%s: %s %.4f (%.0f s)", run.c_str(), task_metric(task).name,
                      record["metric"].get<double>(), record["train_seconds"].get<double>());
        log(line);
        train_seconds += record["train_seconds"].get<double>();
        val_runs[name].by_init[init].push_back(record["metric"].get<double>());
        if (r.test) test_runs[name].by_init[init].push_back(record["test_metric"].get<double>());
        runs.push_back(record);
      }
    }
  }
  const double wall = std::chrono::duration<double>(Clock::now() - start).count();
  const auto& s = r.schedule;
  const std::string mode = s.freeze_encoder ? "both encoders frozen" : "encoders fine-tuned";
  ResultReport md;
  SplitSummary val_summary, test_summary;
  const bool selection = r.measure_on != "val";
  const auto val_rows = add_split_table(
      md, selection ? "Table 3's choice on the selection split" : "Table 3, downstream tasks",
      " (" + mode + "; the " + r.measure_on + " scenes' data" + (selection ? ", for a choice: not a result" : "") + ").",
      r.tasks, val_runs, val_summary);
  nlohmann::json test_rows;
  if (r.test)
    test_rows = add_split_table(md, "Table 3 on the test scenes' data", " (" + mode + "; measured once, nothing chosen on it).",
                                r.tasks, test_runs, test_summary);
  char encoder_lr[64] = "";
  if (!s.freeze_encoder && s.encoder_learning_rate > 0)
    std::snprintf(encoder_lr, sizeof encoder_lr, ", the encoder's %g", s.encoder_learning_rate);
  std::string steps_text = std::to_string(s.steps) + " steps";
  if (s.flow_steps > 0 && s.flow_steps != s.steps) steps_text += " (the flows " + std::to_string(s.flow_steps) + ")";
  const std::string fusion = s.flow_fusion == "early" ? "; the flows' frames stacked before the encoder (early fusion)" : "";
  char tail[1024];
  std::snprintf(tail, sizeof tail,
                "Mean over %d seed(s) per cell with its 95 %% interval (Student's t), each the final network after %s "
                "of %d samples (Adam %g%s, %s encoder%s); pretrained − scratch is paired by seed, and a task whose "
                "two initialisations both end within 5 %% of the floor is not learned. The floor is one prediction for "
                "every sample: the training targets' per-pixel mean (pose: the most frequent class). Data %dx%d: pose "
                "%d / %d pairs, depth and normals %d / %d frames, flows %d / %d clips (train / %s%s). Encoder: `%s` "
                "(content %s). Training time of the %d runs %.0f min; this invocation trained %d of them in %.0f min "
                "of wall time (the others were kept from an earlier one).",
                r.seeds, steps_text.c_str(), s.batch, s.learning_rate, encoder_lr, s.freeze_encoder ? "frozen" : "fine-tuned",
                fusion.c_str(), r.data.width, r.data.height, r.data.pose_train, r.data.pose_val, r.data.geometry_train, r.data.geometry_val,
                r.data.motion_train, r.data.motion_val, r.measure_on.c_str(), r.test ? "; test as val" : "", s.encoder.c_str(), encoder_hash.c_str(),
                static_cast<int>(runs.size()), train_seconds / 60, trained_here, wall / 60);
  md << tail << (selection ? " " + r.measure_on + ": " : std::string(" Val: ")) << summary_text(val_summary, static_cast<int>(r.tasks.size()));
  if (r.test) md << " Test: " << summary_text(test_summary, static_cast<int>(r.tasks.size()));
  md << "\n";
  DownstreamExperimentResult out;
  out.markdown = md.markdown();
  out.tables = md.table_list();
  out.json = {{"rows", val_rows}, {"runs", runs}, {"seeds", r.seeds}, {"encoder_hash", encoder_hash},
              {"pretrained_better", val_summary.pretrained}, {"scratch_better", val_summary.scratch},
              {"neither", val_summary.neither}, {"not_learned", val_summary.not_learned},
              {"wall_seconds", wall}, {"train_seconds", train_seconds}, {"runs_trained_here", trained_here},
              {"schedule", s.to_json()}, {"measured_on", r.measure_on}};
  if (r.test) out.json["test_rows"] = test_rows;
  return out;
}

void write_downstream_into_readme(const std::string& path, const std::string& markdown, bool frozen) {
  replace_marked_section(path, frozen ? "experiment embodiment downstream frozen" : "experiment embodiment downstream", markdown);
}

}  // namespace segnav::models::downstream
