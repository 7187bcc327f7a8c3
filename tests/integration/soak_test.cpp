// A bounded soak of the service (about a minute, loopback only): viewers connect and leave while
// jobs start, are stopped and have their workers killed. The server's memory stays bounded, it
// answers throughout, and every job that finished has its complete record in SQLite.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <random>

#include "tests/support/service_client.h"

namespace {

using namespace segnav::test::service;
using namespace std::chrono_literals;
using segnav::test::segnav_binary;

// Resident memory of a process, in kB (0 when it is gone).
long rss_kb(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
  return 0;
}

TEST(Soak, ViewersComeAndGoWhileJobsRunStopAndDie) {
  TempDir dir;
  const fs::path data = dir.path / "data";
  Server server(data, {"--max-jobs", "2"});
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  constexpr int kEpisodes = 3;
  const json job_config = eval_config({{"episodes", kEpisodes}, {"steps_per_s", 40}, {"stream_fps", 15}});

  // Warm-up: one job with a viewer, then the baseline memory.
  const auto first = id_of(create_job(port, job_config));
  ASSERT_GT(first, 0);
  watch(port, first);
  const long baseline_kb = rss_kb(server.pid());
  ASSERT_GT(baseline_kb, 0);

  std::atomic<bool> done{false};
  std::atomic<long> viewer_sessions{0}, frames{0};
  std::vector<std::int64_t> jobs{first};
  std::mutex jobs_mutex;
  std::vector<std::thread> viewers;
  for (int v = 0; v < 20; ++v) {
    viewers.emplace_back([&, v] {
      std::mt19937 rng(static_cast<unsigned>(v));
      while (!done) {
        std::int64_t id;
        {
          std::lock_guard lock(jobs_mutex);
          id = jobs[rng() % jobs.size()];
        }
        WsClient ws;
        if (!ws.connect(port, "/ws/jobs/" + std::to_string(id))) {
          ++viewer_sessions;
          const auto leave = Clock::now() + std::chrono::milliseconds(200 + rng() % 1500);
          while (Clock::now() < leave) {
            const auto m = ws.read(300ms);
            if (!m) break;
            if (m->binary) ++frames;
          }
          if (rng() % 2) ws.close();  // the others just drop the connection
          else ws.close_socket();
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(rng() % 100));
      }
    });
  }

  // Jobs: started in a stream; some stopped, some killed, the rest run to the end.
  std::vector<std::int64_t> stopped, killed;
  const auto end = Clock::now() + 50s;
  for (int k = 0; Clock::now() < end; ++k) {
    const auto id = id_of(create_job(port, job_config));
    ASSERT_GT(id, 0) << "the server accepts jobs throughout";
    {
      std::lock_guard lock(jobs_mutex);
      jobs.push_back(id);
    }
    std::this_thread::sleep_for(1500ms);
    if (k % 4 == 1) {
      post(port, "/api/jobs/" + std::to_string(id) + "/stop", json::object());
      stopped.push_back(id);
    } else if (k % 4 == 3) {
      for (const pid_t pid : worker_pids(data, id)) ::kill(pid, SIGKILL);
      killed.push_back(id);
    }
    expect_healthy(port);
  }
  // Let everything finish, then the viewers go.
  for (const auto id : jobs)
    for (const auto until = Clock::now() + 120s; Clock::now() < until;) {
      const auto state = get_job(port, id).value("state", "");
      if (state != "queued" && state != "running") break;
      std::this_thread::sleep_for(200ms);
    }
  done = true;
  for (auto& t : viewers) t.join();
  EXPECT_GT(viewer_sessions.load(), 100) << "viewers came and went";
  EXPECT_GT(frames.load(), 0);

  // Memory: bounded (no growth with the number of jobs, viewers and frames relayed).
  const long after_kb = rss_kb(server.pid());
  std::printf("soak: %zu jobs (%zu stopped, %zu killed), %ld viewer sessions, %ld frames; server RSS %ld -> %ld kB\n",
              jobs.size(), stopped.size(), killed.size(), viewer_sessions.load(), frames.load(), baseline_kb, after_kb);
  EXPECT_LT(after_kb, baseline_kb + 64 * 1024) << "server RSS " << baseline_kb << " kB -> " << after_kb << " kB over "
                                               << jobs.size() << " jobs, " << viewer_sessions << " viewer sessions";

  // Every job ended; the finished ones have their whole record in the store.
  auto is_in = [](const std::vector<std::int64_t>& list, std::int64_t id) {
    return std::find(list.begin(), list.end(), id) != list.end();
  };
  int succeeded = 0;
  for (const auto id : jobs) {
    const auto job = get_job(port, id);
    const std::string state = job.value("state", "");
    if (is_in(killed, id)) {
      EXPECT_TRUE(state == "failed" || state == "succeeded") << id << ": " << job.dump();  // it may have finished first
    } else if (is_in(stopped, id)) {
      EXPECT_TRUE(state == "stopped" || state == "succeeded") << id << ": " << job.dump();
    } else {
      EXPECT_EQ(state, "succeeded") << id << ": " << job.dump();
    }
    if (state == "succeeded") {
      ++succeeded;
      EXPECT_EQ(metrics(port, id, "?kind=episode").size(), static_cast<std::size_t>(kEpisodes)) << id;
      EXPECT_FALSE(metrics(port, id, "?kind=summary").empty()) << id;
      EXPECT_EQ(job["summary"]["episodes"], kEpisodes) << id << ": " << job.dump();
    }
  }
  EXPECT_GE(succeeded, 5);
  expect_healthy(port);
}

}  // namespace
