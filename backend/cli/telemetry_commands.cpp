// segnav telemetry echo | list, and segnav bench dds: the DDS telemetry tools (docs/telemetry.md).
// Hidden helpers for tests and the benchmark: telemetry publish-test, telemetry bench-sub.
// Depends only on segnav_telemetry, CLI11 and nlohmann_json, so a test tool can register it alone.
#include <CLI/CLI.hpp>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <iostream>
#include <memory>
#include <thread>
#include <vector>

#include "backend/telemetry/telemetry.h"
#include "backend/telemetry/telemetry_echo.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {

namespace tel = segnav::backend::telemetry;
using nlohmann::ordered_json;

namespace {

std::atomic<bool> g_interrupted{false};
void on_interrupt(int) { g_interrupted = true; }

ordered_json echo_line(const tel::EchoSample& sample) {
  ordered_json line = {{"topic", sample.topic}};
  for (const auto& [key, value] : sample.message.items()) line[key] = value;
  return line;
}

std::string self_exe() {
  std::vector<char> buf(4096);
  const ssize_t n = readlink("/proc/self/exe", buf.data(), buf.size() - 1);
  SEGNAV_CHECK(n > 0, "cannot find this executable (/proc/self/exe) to start the benchmark subscriber");
  return std::string(buf.data(), static_cast<size_t>(n));
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

// The deterministic episode i of publish-test (the tests compare against what it prints).
tel::EpisodeSample test_episode(int i, int count) {
  tel::EpisodeSample s;
  s.episode_id = "ep" + std::to_string(i);
  s.scene = "apt_" + std::to_string(i % 3);
  s.goal_category = i % 2 ? "chair" : "bed";
  s.success = i % 2 == 0;
  s.spl = static_cast<double>(i) / count;
  s.soft_spl = 0.5 + 0.25 * static_cast<double>(i) / count;
  s.dts = 0.125 * i;
  s.steps = 10 + i;
  s.path_length = 0.25 * i + 0.1;
  s.collisions = i % 5;
  return s;
}

ordered_json episode_json(const tel::EpisodeSample& s) {
  return {{"episode_id", s.episode_id}, {"scene", s.scene}, {"goal_category", s.goal_category},
          {"success", s.success}, {"spl", s.spl}, {"soft_spl", s.soft_spl}, {"dts", s.dts},
          {"steps", s.steps}, {"path_length", s.path_length}, {"collisions", s.collisions}};
}

CLI::App* bench_group(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App* a) { return a->get_name() == "bench"; })) return sub;
  auto* bench = app.add_subcommand("bench", "benchmarks (JSON out)");
  bench->require_subcommand(1);
  return bench;
}

void add_echo(CLI::App& telemetry) {
  auto* cmd = telemetry.add_subcommand("echo", "print segnav telemetry samples as JSON lines (like ros2 topic echo)");
  auto options = std::make_shared<tel::EchoOptions>();
  cmd->add_option("--domain", options->domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  cmd->add_option("--job", options->job, "only this job (default: every job)");
  cmd->add_option("--topic", options->stream, "only this stream: status, episode, train, pose, image/rgb, image/goal_mask");
  cmd->add_option("--count", options->count, "exit after N samples (0: no limit)")->capture_default_str();
  cmd->add_option("--timeout", options->timeout_s, "exit after S seconds (0: no limit)")->capture_default_str();
  cmd->callback([options] {
    g_interrupted = false;
    std::signal(SIGINT, on_interrupt);
    std::signal(SIGTERM, on_interrupt);
    // The line on stderr lets a script start the publisher only once this subscriber can see it.
    tel::echo(*options, [](const tel::EchoSample& s) { std::cout << echo_line(s).dump() << std::endl; },
              &g_interrupted,
              [&] { std::cerr << "telemetry echo: listening on domain " << options->domain << std::endl; });
  });
}

void add_list(CLI::App& telemetry) {
  auto* cmd = telemetry.add_subcommand("list", "list the segnav topics on a domain with their types (JSON lines)");
  auto domain = std::make_shared<int>(0);
  auto wait = std::make_shared<double>(2.0);
  cmd->add_option("--domain", *domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  cmd->add_option("--wait", *wait, "seconds to listen for writers")->capture_default_str();
  cmd->callback([=] {
    for (const tel::TopicInfo& t : tel::list_topics(*domain, *wait)) {
      const std::string ros_topic = t.topic.substr(2);  // rt/segnav/... -> /segnav/...
      std::cout << ordered_json{{"topic", t.topic}, {"type", t.type}, {"ros_topic", ros_topic},
                                {"writers", t.writers}}
                       .dump()
                << std::endl;
    }
  });
}

// Publishes `count` deterministic episodes (and status running/done), printing each as a JSON line.
void add_publish_test(CLI::App& telemetry) {
  auto* cmd = telemetry.add_subcommand("publish-test", "publish test episodes (for the integration tests)");
  cmd->group("");  // hidden
  auto config = std::make_shared<tel::TelemetryConfig>();
  auto count = std::make_shared<int>(200);
  auto interval_ms = std::make_shared<int>(15);
  auto wait_subscribers = std::make_shared<int>(0);
  auto half_way_subscribers = std::make_shared<int>(0);
  auto disabled = std::make_shared<bool>(false);
  auto images = std::make_shared<bool>(false);
  auto wait_stream = std::make_shared<std::string>(tel::kEpisodeStream);
  cmd->add_option("--domain", config->domain)->check(CLI::Range(0, 232));
  cmd->add_option("--job", config->job);
  cmd->add_option("--count", *count);
  cmd->add_option("--interval-ms", *interval_ms);
  cmd->add_option("--wait-subscribers", *wait_subscribers, "wait (<= 20 s) for this many episode subscribers");
  cmd->add_option("--half-way-subscribers", *half_way_subscribers, "after half, wait (<= 20 s) for this many");
  cmd->add_flag("--disabled", *disabled, "publish with telemetry disabled (nothing may arrive)");
  cmd->add_option("--wait-topic", *wait_stream, "the stream whose subscribers the waits count");
  cmd->add_flag("--images", *images, "also offer a 480x640 rgb8 frame, a goal mask and a pose per episode");
  cmd->add_option("--linger", config->linger_s, "at the end, keep the history up to S s until a subscriber has matched");
  cmd->callback([=] {
    config->enabled = !*disabled;
    tel::Telemetry telemetry(*config);
    SEGNAV_CHECK(telemetry.ok() || *disabled, telemetry.error());
    const auto wait_for = [&](int n) {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
      while (telemetry.subscribers(*wait_stream) < n && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    };
    wait_for(*wait_subscribers);
    telemetry.status("running", "publishing " + std::to_string(*count) + " episodes");
    for (int i = 0; i < *count; ++i) {
      const tel::EpisodeSample s = test_episode(i, *count);
      telemetry.episode(s);
      if (*images) {
        static const std::vector<uint8_t> rgb(480 * 640 * 3, 7), mask(480 * 640, 1);
        telemetry.image("rgb", 480, 640, "rgb8", rgb.data(), rgb.size());
        telemetry.image("goal_mask", 480, 640, "mono8", mask.data(), mask.size());
        telemetry.pose(s.path_length, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0);
      }
      std::cout << episode_json(s).dump() << std::endl;
      if (i + 1 == *count / 2) wait_for(*half_way_subscribers);  // a late joiner, for the tests
      std::this_thread::sleep_for(std::chrono::milliseconds(*interval_ms));
    }
    telemetry.status("done", "published " + std::to_string(*count) + " episodes");
  });
}

// The benchmark's subscriber process: receives pose, prints one JSON summary with latencies.
void add_bench_sub(CLI::App& telemetry) {
  auto* cmd = telemetry.add_subcommand("bench-sub", "subscriber side of segnav bench dds");
  cmd->group("");  // hidden
  auto options = std::make_shared<tel::EchoOptions>();
  cmd->add_option("--domain", options->domain)->check(CLI::Range(0, 232));
  cmd->add_option("--job", options->job)->required();
  cmd->add_option("--expect", options->count);
  cmd->add_option("--timeout", options->timeout_s);
  cmd->callback([options] {
    options->stream = tel::kPoseStream;
    options->idle_timeout_s = 2.0;
    std::vector<double> latency_us;
    latency_us.reserve(static_cast<size_t>(std::max(0, options->count)));
    tel::echo(*options, [&](const tel::EchoSample& s) {
      const auto& stamp = s.message["header"]["stamp"];
      const auto sent = std::chrono::system_clock::time_point(std::chrono::duration_cast<std::chrono::system_clock::duration>(
          std::chrono::seconds(stamp["sec"].get<int64_t>()) + std::chrono::nanoseconds(stamp["nanosec"].get<int64_t>())));
      latency_us.push_back(std::chrono::duration<double, std::micro>(s.received - sent).count());
    });
    double mean = 0.0;
    for (double v : latency_us) mean += v / static_cast<double>(latency_us.size());
    std::cout << ordered_json{{"received", latency_us.size()},
                              {"latency_us",
                               {{"median", percentile(latency_us, 0.5)}, {"p99", percentile(latency_us, 0.99)},
                                {"max", percentile(latency_us, 1.0)}, {"mean", mean}}}}
                     .dump()
              << std::endl;
  });
}

void add_bench_dds(CLI::App& app) {
  auto* cmd = bench_group(app)->add_subcommand(
      "dds", "DDS pose telemetry: loss and latency from this process to a subscriber process");
  auto rate = std::make_shared<double>(1000.0);
  auto seconds = std::make_shared<double>(10.0);
  auto domain = std::make_shared<int>(0);
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--rate", *rate, "pose samples per second")->capture_default_str()->check(CLI::Range(1.0, 1e6));
  cmd->add_option("--seconds", *seconds, "publishing time")->capture_default_str()->check(CLI::Range(0.1, 3600.0));
  cmd->add_option("--domain", *domain, "DDS domain id")->capture_default_str()->check(CLI::Range(0, 232));
  cmd->add_flag("--json", *json, "print JSON on one line");
  cmd->callback([=] {
    const int total = static_cast<int>(*rate * *seconds);
    tel::TelemetryConfig config;
    config.domain = *domain;
    config.job = "bench-" + std::to_string(getpid());
    config.image_rate_hz = 0.0;
    const std::string child = self_exe() + " telemetry bench-sub --domain " + std::to_string(*domain) + " --job " +
                              config.job + " --expect " + std::to_string(total) + " --timeout " +
                              std::to_string(static_cast<int>(*seconds) + 30);
    FILE* sub = popen(child.c_str(), "r");
    SEGNAV_CHECK(sub, "could not start the subscriber process: " + child);
    tel::Telemetry telemetry(config);
    if (!telemetry.ok()) {
      pclose(sub);
      SEGNAV_CHECK(false, telemetry.error());
    }
    const auto matched_by = std::chrono::steady_clock::now() + std::chrono::seconds(20);
    while (telemetry.subscribers(tel::kPoseStream) < 1 && std::chrono::steady_clock::now() < matched_by)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (telemetry.subscribers(tel::kPoseStream) < 1) {
      pclose(sub);
      SEGNAV_CHECK(false, "the subscriber process did not match within 20 s (DDS discovery failed)");
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // both sides matched, not just ours

    const auto period = std::chrono::duration_cast<std::chrono::steady_clock::duration>(std::chrono::duration<double>(1.0 / *rate));
    const auto start = std::chrono::steady_clock::now();
    for (int i = 0; i < total; ++i) {
      std::this_thread::sleep_until(start + i * period);
      telemetry.pose(0.001 * i, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0);
    }
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

    std::string out;
    char buf[4096];
    while (fgets(buf, sizeof buf, sub)) out += buf;
    const int rc = pclose(sub);
    const size_t brace = out.rfind("\n{", out.size() > 1 ? out.size() - 2 : 0);
    const std::string last = out.substr(brace == std::string::npos ? 0 : brace + 1);
    const auto summary = ordered_json::parse(last, nullptr, false);
    SEGNAV_CHECK(rc == 0 && !summary.is_discarded() && summary.contains("received"),
                 "the subscriber process failed (exit " + std::to_string(rc) + "): " + out);
    const double received = summary["received"].get<double>();
    const ordered_json result = {
        {"topic", "rt/segnav/" + config.job + "/pose"},
        {"type", "geometry_msgs::msg::dds_::PoseStamped_"},
        {"qos", "best_effort keep_last(5)"},
        {"transports", "shared memory + UDPv4 on 127.0.0.1"},
        {"processes", 2},
        {"rate_hz", *rate},
        {"achieved_rate_hz", total / elapsed},
        {"sent", total},
        {"received", summary["received"]},
        {"loss", total > 0 ? 1.0 - received / total : 0.0},
        {"latency_us", summary["latency_us"]}};
    std::cout << (*json ? result.dump() : result.dump(2)) << "\n";
  });
}

}  // namespace

void add_telemetry_commands(CLI::App& app) {
  auto* telemetry = app.add_subcommand("telemetry", "DDS telemetry tools (ROS 2 compatible topics)");
  telemetry->require_subcommand(1);
  add_echo(*telemetry);
  add_list(*telemetry);
  add_publish_test(*telemetry);
  add_bench_sub(*telemetry);
  add_bench_dds(app);
}

}  // namespace segnav::backend::cli
