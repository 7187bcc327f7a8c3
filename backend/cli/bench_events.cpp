// segnav bench events: the worker -> server event path of each executor.
//  - events/s: small (metric-sized, 200 B) and large (frame-sized, 8 KB) events written by the
//    worker's sink and read by the server's own reader: a pipe (the local executor) against TCP on
//    loopback (the Slurm executor: hello, acknowledgements, kept copies until acknowledged);
//  - with --slurm, on a cluster SLURM_CONF names (tests/slurm/slurm_cluster.sh makes one): submit
//    to first event, the median over --jobs one-episode eval jobs, through the Slurm executor and
//    through the local one, both started in this process over a scratch store.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <filesystem>
#include <iostream>
#include <thread>

#include "backend/cli/commands.h"
#include "backend/jobs/event_channel.h"
#include "backend/jobs/event_server.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/local_executor.h"
#include "backend/jobs/slurm_executor.h"
#include "backend/store/store.h"
#include "sims/core/check.h"

namespace segnav::backend::cli {
namespace {

namespace asio = boost::asio;
using Clock = std::chrono::steady_clock;
using jobs::EventType;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Events/s from a writer thread through a pipe into the server's decoder.
double pipe_events_per_s(int count, std::size_t bytes) {
  int fds[2];
  SEGNAV_CHECK(::pipe(fds) == 0, "cannot create a pipe");
  const std::string payload(bytes, 'x');
  const auto start = Clock::now();
  std::thread writer([&] {
    jobs::PipeEventSink sink(fds[1]);
    for (int i = 0; i < count; ++i) sink.send(EventType::kMetric, payload);
    ::close(fds[1]);
  });
  jobs::EventDecoder decoder;
  char buffer[1 << 16];
  int received = 0;
  ssize_t n;
  while ((n = ::read(fds[0], buffer, sizeof buffer)) > 0) {
    decoder.feed(buffer, static_cast<std::size_t>(n));
    while (decoder.next()) ++received;
  }
  writer.join();
  ::close(fds[0]);
  SEGNAV_CHECK(received == count, "the pipe delivered " + std::to_string(received) + " of " + std::to_string(count));
  return count / seconds_since(start);
}

// Events/s from a TcpEventSink to an EventServer on loopback, until every one is acknowledged.
double tcp_events_per_s(int count, std::size_t bytes) {
  asio::io_context io;
  auto guard = asio::make_work_guard(io);
  std::atomic<int> received = 0;
  auto server = std::make_unique<jobs::EventServer>(
      io, "127.0.0.1", 0, jobs::EventServerCallbacks{[&](std::int64_t, std::vector<jobs::Event>& e) { received += static_cast<int>(e.size()); }, {}, {}});
  server->expect(1, "bench");
  std::thread loop([&] { io.run(); });
  const std::string payload(bytes, 'x');
  double rate = 0;
  {
    jobs::TcpEventSinkConfig c;
    c.host = "127.0.0.1";
    c.port = server->port();
    c.job = 1;
    c.secret = "bench";
    const auto start = Clock::now();
    jobs::TcpEventSink sink(c);
    for (int i = 0; i < count; ++i) sink.send(EventType::kMetric, payload);
    SEGNAV_CHECK(sink.flush(60), "the TCP path did not acknowledge every event in 60 s");
    rate = count / seconds_since(start);
  }
  SEGNAV_CHECK(received == count, "the TCP path delivered " + std::to_string(received.load()) + " of " + std::to_string(count));
  asio::post(io, [&] { server.reset(); });
  guard.reset();
  loop.join();
  return rate;
}

// Seconds from an executor's start() to the job's first event, for `jobs` one-episode eval jobs
// in turn; the median.
nlohmann::json submit_to_first_event(const std::string& executor, int count) {
  const auto dir = std::filesystem::temp_directory_path() / ("segnav_bench_events_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  store::Store db((dir / "segnav.db").string());
  const auto* kind = jobs::builtin_job_kinds().find("eval");
  const auto config = jobs::validate_config(
      *kind, {{"episodes", 1}, {"width", 64}, {"height", 64}, {"envs", 1}, {"threads", 1}, {"stream_fps", 0}, {"dds", false}});
  asio::io_context io;
  std::optional<Clock::time_point> first;
  bool ended = false;
  jobs::ExecutorCallbacks callbacks{[&](std::int64_t, std::vector<jobs::Event>&) {
                                      if (!first) first = Clock::now();
                                    },
                                    {},
                                    [&](std::int64_t, const jobs::WorkerEnd&) { ended = true; }};
  const std::string self = std::filesystem::read_symlink("/proc/self/exe").string();
  std::unique_ptr<jobs::Executor> e;
  if (executor == "slurm") {
    jobs::SlurmExecutorConfig c;
    c.data_dir = dir.string();
    c.worker_executable = self;
    c.poll_s = 0.2;
    e = std::make_unique<jobs::SlurmExecutor>(io, c, callbacks);
  } else {
    e = std::make_unique<jobs::LocalExecutor>(io, jobs::LocalExecutorConfig{dir.string(), self, 5}, callbacks);
  }
  std::vector<double> seconds;
  for (int i = 0; i < count; ++i) {
    const auto job = db.create_job("eval", config);
    first.reset();
    ended = false;
    const auto start = Clock::now();
    e->start(job);
    while (!ended && seconds_since(start) < 300) io.run_for(std::chrono::milliseconds(20));
    SEGNAV_CHECK(ended && first, executor + " executor: job " + std::to_string(job.id) + " sent no event in 300 s");
    seconds.push_back(std::chrono::duration<double>(*first - start).count());
  }
  e.reset();
  std::error_code ec;
  std::filesystem::remove_all(dir, ec);
  std::sort(seconds.begin(), seconds.end());
  return {{"median_s", seconds[seconds.size() / 2]}, {"min_s", seconds.front()}, {"max_s", seconds.back()}, {"jobs", count}};
}

}  // namespace

void add_bench_events_command(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("events", "the worker -> server event path: pipe against TCP, and submit to first event on Slurm");
  struct Args {
    int small = 20000, large = 2000, jobs = 3;
    bool slurm = false, json = false;
  };
  auto a = std::make_shared<Args>();
  cmd->add_option("--small", a->small, "200-byte events per path")->capture_default_str();
  cmd->add_option("--large", a->large, "8 KB events per path")->capture_default_str();
  cmd->add_flag("--slurm", a->slurm, "also submit to first event through the Slurm executor (SLURM_CONF names the cluster)");
  cmd->add_option("--jobs", a->jobs, "eval jobs per executor for submit to first event")->capture_default_str()->check(CLI::Range(1, 50));
  cmd->add_flag("--json", a->json, "one line of JSON");
  cmd->callback([a] {
    nlohmann::json out = {
        {"benchmark", "events"},
        {"pipe", {{"small_events_per_s", pipe_events_per_s(a->small, 200)}, {"large_events_per_s", pipe_events_per_s(a->large, 8192)}}},
        {"tcp", {{"small_events_per_s", tcp_events_per_s(a->small, 200)}, {"large_events_per_s", tcp_events_per_s(a->large, 8192)}}},
    };
    out["tcp_over_pipe_small"] = out["tcp"]["small_events_per_s"].get<double>() / out["pipe"]["small_events_per_s"].get<double>();
    out["tcp_over_pipe_large"] = out["tcp"]["large_events_per_s"].get<double>() / out["pipe"]["large_events_per_s"].get<double>();
    if (a->slurm) {
      out["submit_to_first_event"] = {{"local", submit_to_first_event("local", a->jobs)},
                                      {"slurm", submit_to_first_event("slurm", a->jobs)}};
    }
    print_bench(out, a->json);
  });
}

}  // namespace segnav::backend::cli
