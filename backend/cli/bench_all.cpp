// segnav bench all: the benchmark table of docs/results/benchmarks.md in one go. Each benchmark
// runs as a child process of this executable with exactly the command the table shows (a fresh
// process each, so no benchmark inherits another's threads), and the results come out as one JSON
// document; with --readme the table between the page's "bench all" markers is written from that
// document, so the numbers and the commands beside them cannot drift apart.
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <sstream>

#include "backend/cli/commands.h"
#include "sims/core/check.h"
#include "sims/core/marked_section.h"
#include "sims/render/render_bench.h"

namespace segnav::backend::cli {
namespace {

using nlohmann::json;

// One row of the table: the benchmark's arguments and how its result reads.
struct BenchRow {
  std::string name;
  std::string environment;  // variables set for the child, shown before the command
  std::string arguments;    // after "segnav bench"
  std::string what;
  std::string target;
  std::function<std::string(const json&)> result;
};

std::string number(double v, int decimals = 0) {
  std::ostringstream out;
  out.setf(std::ios::fixed);
  out.precision(decimals);
  out << v;
  std::string s = out.str();
  if (decimals == 0 && std::fabs(v) >= 1000) {  // thousands separators
    const bool negative = s[0] == '-';
    std::string digits = s.substr(negative ? 1 : 0), grouped;
    for (std::size_t i = 0; i < digits.size(); ++i) {
      if (i > 0 && (digits.size() - i) % 3 == 0) grouped += ',';
      grouped += digits[i];
    }
    s = (negative ? "-" : "") + grouped;
  }
  return s;
}

double at(const json& j, const std::string& pointer) { return j.at(json::json_pointer(pointer)).get<double>(); }

std::string phase_split(const json& phases) {
  std::string s;
  for (const char* k : {"env", "policy", "learn", "wait_rollout", "wait_params"}) {
    if (!phases.contains(k)) continue;
    if (!s.empty()) s += ", ";
    s += std::string(k) + " " + number(100 * phases[k].get<double>()) + " %";
  }
  return s;
}

std::string train_run(const json& run) {
  return "**" + number(run["steps_per_s"].get<double>()) + " env steps/s** (episodes " +
         number(run["mean_episode_steps"].get<double>(), 1) + " steps; " + phase_split(run["phase_fraction_rank0"]) + ")";
}

std::vector<BenchRow> rows() {
  const std::string omp = "OMP_WAIT_POLICY=PASSIVE";
  std::vector<BenchRow> r;
  r.push_back({"render_128", "", "render --seed 0 --rooms 5 --width 128 --height 128 --frames 3000 --threads 2",
               "Render RGB+depth+semantic+instance, 128×128, 5-room apartment, 2 threads; full output against the raw "
               "Embree ray cast of the same rays",
               "≥ 3,000 frames/s; full/raw ≥ 0.80", [](const json& j) {
                 return "**" + number(at(j, "/fps")) + " frames/s**; raw " + number(at(j, "/raw_fps")) +
                        " frames/s; full/raw **" + number(at(j, "/ratio_full_to_raw"), 2) + "**";
               }});
  r.push_back({"render_64", "", "render --seed 0 --rooms 5 --width 64 --height 64 --frames 6000 --threads 2",
               "Render, 64×64, 2 threads", "≥ 10,000 frames/s", [](const json& j) {
                 return "**" + number(at(j, "/fps")) + " frames/s**; full/raw " + number(at(j, "/ratio_full_to_raw"), 2);
               }});
  r.push_back({"render_128_textured", "", "render --seed 0 --rooms 5 --width 128 --height 128 --frames 3000 --threads 2 --textured",
               "Render, 128×128, 2 threads, every triangle textured (256×256 image, bilinear in the mip level the ray's "
               "footprint picks, 16 lanes at once with AVX-512 gathers)",
               "≥ 0.80 of the untextured row", [](const json& j) {
                 return "**" + number(at(j, "/fps")) + " frames/s**; full/raw " + number(at(j, "/ratio_full_to_raw"), 2);
               }});
  // A scan-scale scene: the generated house subdivided 3 times (1.6M triangles), against the raw
  // ray cast of the same rays (the physical limit), with what it costs to build and hold.
  const auto scan_scale = [](const json& j) {
    return "**" + number(at(j, "/fps")) + " frames/s**; raw " + number(at(j, "/raw_fps")) + " (full/raw " +
           number(at(j, "/ratio_full_to_raw"), 2) + "); " + number(at(j, "/triangles")) + " triangles, build " +
           number(at(j, "/build_s"), 1) + " s, peak RSS " + number(at(j, "/peak_resident_mb")) + " MiB";
  };
  const std::string house = "render --seed 0 --preset house --subdivide 3 --width 128 --height 128 --frames 1000 --threads 2";
  r.push_back({"render_house_1m_flat", "", house + " --no-lights --flat",
               "Render, 128×128, 2 threads, a 1.6M-triangle house (house 0 subdivided 3 times), untextured, no lights",
               "≥ 2,500 frames/s", scan_scale});
  r.push_back({"render_house_1m", "", house + " --no-lights",
               "… same, textured (its 12 textures, mip-mapped), no lights", "≥ 2,000 frames/s", scan_scale});
  r.push_back({"render_house_lit", "", "render --seed 0 --preset house --width 128 --height 128 --frames 1000 --threads 2",
               "Render, 128×128, 2 threads, house 0 as generated (25k triangles, textured, 18 lights, shadows)",
               "≥ 1,500 frames/s", [](const json& j) {
                 return "**" + number(at(j, "/fps")) + " frames/s**; full/raw " + number(at(j, "/ratio_full_to_raw"), 2);
               }});
  r.push_back({"env", "", "env --width 64 --height 64",
               "Vectorised env steps/s, 64×64 ObjectGoal, 2 threads (render RGB-D-semantic + step + batch + auto-reset), "
               "N = 1 / 8 / 16; random agent (long episodes) and shortest-path follower (episodes of the task's length)",
               "≥ 5,000 at N = 16 (random)", [](const json& j) {
                 std::string random, follower, length;
                 for (const auto& run : j["runs"]) {
                   auto& s = run["agent"] == "random" ? random : follower;
                   if (!s.empty()) s += " / ";
                   s += number(run["steps_per_s"].get<double>());
                   if (run["agent"] == "follower" && run["envs"] == 16)
                     length = number(run["mean_episode_steps"].get<double>(), 1);
                 }
                 return "random **" + random + "**; follower " + follower + " (episodes " + length + " steps)";
               }});
  r.push_back({"geodesic", "", "env --envs 1 --steps 1000",
               "Geodesic distance queries (apt_0): one cached goal / 16 interleaved cached goals / a new goal per query",
               "≥ 10 M/s cached", [](const json& j) {
                 return "**" + number(at(j, "/geodesic_queries_per_s") / 1e6) + " M/s** / " +
                        number(at(j, "/geodesic_queries_per_s_16_goals") / 1e6) + " M/s / " +
                        number(at(j, "/geodesic_queries_per_s_new_goal")) + " /s";
               }});
  r.push_back({"train_ppo", omp, "train --algo ppo --ranks 1 2",
               "Training loop (PPO from a fresh network, collect + learn), 16 envs × 64 steps per rank, 1 / 2 ranks "
               "(Gloo, loopback), actor and learner overlapped",
               "≥ 1,000 at 1 rank", [](const json& j) {
                 std::string s;
                 for (const auto& run : j["runs"])
                   s += (s.empty() ? "" : "; ") + number(run["ranks"].get<double>()) + " rank" +
                        (run["ranks"] == 1 ? "" : "s") + ": " + train_run(run);
                 return s;
               }});
  r.push_back({"train_ppo_serial", omp, "train --algo ppo --ranks 1 --serial",
               "… same, 1 rank, collect then learn in turn (no overlap)", "—",
               [](const json& j) { return train_run(j["runs"][0]); }});
  r.push_back({"train_ppo_finetune", omp, "train --algo ppo --ranks 1 --init models/checkpoints/goalreacher.pt",
               "… same, 1 rank, PPO from the shipped GoalReacher (trained episode lengths, as in its PPO stages)",
               "≥ 1,000", [](const json& j) { return train_run(j["runs"][0]); }});
  r.push_back({"segmenter", "", "segmenter --config models/configs/segmenter.json",
               "Segmenter speed, 64×64, 2 threads: one frame / per frame in batches of 32; training", "—",
               [](const json& j) {
                 return "**" + number(at(j, "/inference_ms_median"), 1) + " ms** / " +
                        number(at(j, "/batched_inference_ms_per_frame"), 1) + " ms per frame; training **" +
                        number(at(j, "/train_images_per_s")) + " images/s** (batch " +
                        number(at(j, "/train_batch")) + ")";
               }});
  r.push_back({"segdt", "", "segdt --config models/configs/segdt.json",
               "SegDT per-step latency (d 128, 3 layers, 16 tokens per step, 64×64, 2 threads), history t = 1 / 16 / 64; "
               "offline training", "cached ≤ 30 ms, ≥ 5× at t = 64", [](const json& j) {
                 std::string cached, uncached, speedup;
                 for (const auto& l : j["step_latency"]) {
                   cached += (cached.empty() ? "" : " / ") + number(l["cached_ms"].get<double>(), 1);
                   uncached += (uncached.empty() ? "" : " / ") + number(l["uncached_ms"].get<double>(), 1);
                   speedup = number(l["speedup"].get<double>(), 1);
                 }
                 return "cached **" + cached + " ms**; uncached " + uncached + " ms; speed-up at the longest **" + speedup +
                        "×**; training " + number(at(j, "/train_steps_per_s"), 2) + " steps/s";
               }});
  r.push_back({"charts", "", "charts",
               "Dashboard data, 50 finished jobs listed and a training curve of 100,000 stored rows: `GET /api/jobs`; the "
               "chart's metrics downsampled to 2,000 points; one unsampled 10,000-row page for contrast",
               "—", [](const json& j) {
                 return "list **" + number(at(j, "/list/ms_median"), 1) + " ms**; chart **" +
                        number(at(j, "/chart/ms_median"), 1) + " ms** (" + number(at(j, "/chart/rows")) + " rows, " +
                        number(at(j, "/chart/bytes") / 1024) + " KiB); unsampled page " +
                        number(at(j, "/unsampled_page/ms_median"), 1) + " ms (" +
                        number(at(j, "/unsampled_page/bytes") / 1024) + " KiB)";
               }});
  r.push_back({"stream", "", "stream --seconds 5",
               "Live stream, 128×128 eval job, rgb+depth+mask+map at 30 fps: start of the frame's render → viewer receipt; "
               "job steps/s with 10 viewers against none; REST `GET /api/jobs`, 2 keep-alive connections",
               "< 50 ms; ≥ 0.95; ≥ 5,000 requests/s", [](const json& j) {
                 const auto& one = j["runs"][1];
                 return "median **" + number(one["latency_ms"]["median"].get<double>()) + " ms** (p90 " +
                        number(one["latency_ms"]["p90"].get<double>()) + " ms); **" +
                        number(at(j, "/steps_per_s_ratio_10_viewers"), 2) + "**; **" +
                        number(at(j, "/rest/requests_per_s")) + " requests/s**";
               }});
  r.push_back({"dds", "", "dds --rate 1000 --seconds 10",
               "DDS `pose` at 1 kHz for 10 s, one subscriber in another process", "—", [](const json& j) {
                 return "loss **" + number(at(j, "/loss"), 3) + "**, median latency " +
                        number(at(j, "/latency_us/median")) + " µs (p99 " + number(at(j, "/latency_us/p99")) + " µs)";
               }});
  return r;
}

// Runs `segnav bench ARGS --json` as a child with the row's variables; returns its last line.
std::string run_child(const std::string& exe, const BenchRow& row, int& status) {
  std::string command;
  if (!row.environment.empty()) command += "env " + row.environment + " ";
  command += "'" + exe + "' bench " + row.arguments + " --json";
  FILE* pipe = popen(command.c_str(), "r");
  SEGNAV_CHECK(pipe != nullptr, "cannot start: " + command);
  std::string out;
  char buf[4096];
  while (fgets(buf, sizeof buf, pipe)) out += buf;
  status = pclose(pipe);
  while (!out.empty() && (out.back() == '\n' || out.back() == '\r')) out.pop_back();
  const auto newline = out.rfind('\n');
  return newline == std::string::npos ? out : out.substr(newline + 1);
}

std::string markdown_table(const json& document) {
  std::string md =
      "Written by `segnav bench all --readme docs/results/benchmarks.md` (each benchmark's own command is in its row; "
      "`segnav bench all --json` prints every result with the machine it ran on: " +
      document["machine"].value("cpu", std::string("?")) + ", " +
      number(document["machine"].value("logical_cpus", 0)) + " logical CPUs, Embree " +
      (document["machine"]["embree"].value("native_ray16", false) ? "16-wide packets native (AVX-512)"
                                                                 : "16-wide packets split (no AVX-512)") +
      ").\n\n| what | result | target | command |\n|---|---|---|---|\n";
  for (const auto& row : rows()) {
    const auto it = std::find_if(document["benches"].begin(), document["benches"].end(),
                                 [&](const json& b) { return b["name"] == row.name; });
    if (it == document["benches"].end()) continue;
    std::string result;
    if (it->contains("error")) {
      result = "failed: " + (*it)["error"].get<std::string>();
    } else {
      try {
        result = row.result((*it)["result"]);
      } catch (const std::exception& e) {
        result = std::string("unreadable result: ") + e.what();
      }
    }
    md += "| " + row.what + " | " + result + " | " + row.target + " | `" + (*it)["command"].get<std::string>() + "` |\n";
  }
  return md;
}

}  // namespace

void add_bench_all_command(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("all", "every benchmark of docs/results/benchmarks.md's table, one JSON document (a few minutes)");
  auto json_flag = std::make_shared<bool>(false);
  auto readme = std::make_shared<std::string>();
  auto from = std::make_shared<std::string>();
  auto only = std::make_shared<std::vector<std::string>>();
  cmd->add_flag("--json", *json_flag, "print JSON on one line");
  cmd->add_option("--readme", *readme, "write the table into this file between its 'bench all' markers (docs/results/benchmarks.md has them)");
  cmd->add_option("--from", *from, "a document an earlier 'bench all --json' printed, instead of running");
  cmd->add_option("--only", *only, "run these rows only (names as in the document)");
  cmd->callback([=] {
    json document;
    if (!from->empty()) {
      std::ifstream in(*from);
      SEGNAV_CHECK(in.good(), *from + ": cannot read");
      document = json::parse(in, nullptr, false);
      SEGNAV_CHECK(!document.is_discarded() && document.contains("benches") && document.contains("machine"),
                   *from + ": not a 'segnav bench all' document");
    } else {
      const std::string exe = std::filesystem::read_symlink("/proc/self/exe").string();
      document = {{"machine", sim::render::machine_info()}, {"benches", json::array()}};
      bool failed = false;
      for (const auto& row : rows()) {
        if (!only->empty() && std::find(only->begin(), only->end(), row.name) == only->end()) continue;
        std::cerr << "bench all: " << row.name << " ..." << std::endl;
        const auto begin = std::chrono::steady_clock::now();
        int status = 0;
        const std::string last = run_child(exe, row, status);
        json entry = {{"name", row.name},
                      {"command", (row.environment.empty() ? "" : row.environment + " ") + "segnav bench " + row.arguments +
                                      " --json"},
                      {"seconds", std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count()}};
        auto result = json::parse(last, nullptr, false);
        if (status != 0 || result.is_discarded() || !result.is_object()) {
          entry["error"] = "exit status " + std::to_string(WEXITSTATUS(status)) + ": " + last.substr(0, 300);
          failed = true;
        } else {
          result.erase("machine");  // once, at the top
          entry["result"] = result;
        }
        document["benches"].push_back(entry);
      }
      if (failed) std::cerr << "bench all: some benchmarks failed (their 'error' says why)" << std::endl;
    }
    if (!readme->empty()) replace_marked_section(*readme, "bench all", markdown_table(document));
    std::cout << (*json_flag ? document.dump() : document.dump(2)) << "\n";
  });
}

}  // namespace segnav::backend::cli
