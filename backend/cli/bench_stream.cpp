// segnav bench stream: the service under load, measured from outside like a browser would see it.
// Starts `segnav serve` on a free loopback port with a scratch data folder, then:
//  - runs an eval job at 128x128 streaming RGB + goal mask + map at 30 frames/s with 0, 1 and 10
//    WebSocket viewers, reporting the job's own steps/s each time and, with 1 viewer, the
//    render-to-receipt latency of frames (header "t" is the wall clock when the worker rendered);
//  - hammers GET /api/jobs from keep-alive connections and reports requests/s.
// segnav bench charts: a store holding 50 finished jobs and one with 100,000 train rows, served;
// the time and size of the list, of a chart's downsampled metrics and of an unsampled page.
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <filesystem>
#include <functional>
#include <iostream>
#include <mutex>
#include <sys/socket.h>
#include <thread>
#include <utility>  // before Boost 1.74 asio (std::exchange under C++20)
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <nlohmann/json.hpp>

#include "backend/cli/commands.h"
#include "backend/store/store.h"
#include "sims/core/check.h"
#include "sims/env/evaluation.h"
#include "sims/task/episode.h"

extern char** environ;

namespace segnav::backend::cli {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;

// A `segnav serve` child on a free port with its own data folder; killed and cleaned up on exit.
class ServerProcess {
 public:
  // `prefill` writes into the data folder's store before the server opens it.
  explicit ServerProcess(const sim::task::EpisodeDataset& episodes,
                         const std::function<void(store::Store&)>& prefill = {}) {
    data_ = std::filesystem::temp_directory_path() / ("segnav-bench-" + std::to_string(::getpid()));
    std::filesystem::create_directories(data_ / "episodes");
    sim::task::write_episodes(episodes, (data_ / "episodes" / "bench.json.gz").string());
    if (prefill) {
      store::Store store((data_ / "segnav.db").string());
      prefill(store);
    }
    int out[2];
    SEGNAV_CHECK(::pipe(out) == 0, "pipe failed");
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_adddup2(&actions, out[1], 1);
    posix_spawn_file_actions_addclose(&actions, out[0]);
    const std::string exe = std::filesystem::read_symlink("/proc/self/exe").string(), data = data_.string();
    std::vector<std::string> args = {exe, "serve", "--host", "127.0.0.1", "--port", "0", "--data", data, "--max-jobs", "1"};
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    SEGNAV_CHECK(::posix_spawn(&pid_, exe.c_str(), &actions, nullptr, argv.data(), environ) == 0, "cannot start segnav serve");
    posix_spawn_file_actions_destroy(&actions);
    ::close(out[1]);
    std::string line;
    char c;
    while (::read(out[0], &c, 1) == 1 && c != '\n') line.push_back(c);
    ::close(out[0]);
    const auto colon = line.rfind(':');
    SEGNAV_CHECK(line.find("serving") != std::string::npos && colon != std::string::npos, "segnav serve did not start: " + line);
    port_ = static_cast<unsigned short>(std::stoi(line.substr(colon + 1)));
  }
  ~ServerProcess() {
    ::kill(pid_, SIGTERM);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    std::error_code ec;
    std::filesystem::remove_all(data_, ec);
  }
  unsigned short port() const { return port_; }

 private:
  pid_t pid_ = -1;
  unsigned short port_ = 0;
  std::filesystem::path data_;
};

// A keep-alive HTTP client.
class Client {
 public:
  explicit Client(unsigned short port) : socket_(io_) { socket_.connect({asio::ip::make_address("127.0.0.1"), port}); }
  nlohmann::json request(bhttp::verb verb, const std::string& target, const std::string& body = "") {
    bhttp::request<bhttp::string_body> req{verb, target, 11};
    req.set(bhttp::field::host, "127.0.0.1");
    req.keep_alive(true);
    req.body() = body;
    req.prepare_payload();
    bhttp::write(socket_, req);
    bhttp::response<bhttp::string_body> res;
    bhttp::read(socket_, buffer_, res);
    return nlohmann::json::parse(res.body(), nullptr, false);
  }

 private:
  asio::io_context io_;
  tcp::socket socket_;
  beast::flat_buffer buffer_;
};

struct Viewers {
  std::vector<std::thread> threads;
  std::atomic<bool> stop{false};
  std::vector<double> latencies;  // viewer 0 only, seconds
  std::atomic<long long> frames{0};
  std::mutex mutex;
  std::vector<int> sockets;

  Viewers(unsigned short port, std::int64_t job, int count) {
    latencies.reserve(100000);
    std::atomic<int> connected{0};
    for (int v = 0; v < count; ++v)
      threads.emplace_back([this, port, job, v, &connected] {
        asio::io_context io;
        websocket::stream<tcp::socket> ws(io);
        ws.next_layer().connect({asio::ip::make_address("127.0.0.1"), port});
        ws.handshake("127.0.0.1", "/ws/jobs/" + std::to_string(job));
        {
          std::lock_guard<std::mutex> lock(mutex);
          sockets.push_back(ws.next_layer().native_handle());
        }
        ++connected;
        beast::flat_buffer buffer;
        while (!stop) {
          beast::error_code ec;
          ws.read(buffer, ec);
          if (ec) break;
          const double now = store::now_seconds();
          if (ws.got_binary()) {
            ++frames;
            const auto data = static_cast<const unsigned char*>(buffer.data().data());
            const std::size_t h = data[0];
            const auto header = nlohmann::json::parse(std::string(reinterpret_cast<const char*>(data + 1), h), nullptr, false);
            if (v == 0 && header.contains("t")) latencies.push_back(now - header["t"].get<double>());
          }
          buffer.consume(buffer.size());
        }
        beast::error_code ec;
        ws.next_layer().close(ec);
      });
    while (connected < count) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  // Shutting the sockets down wakes the readers however quiet the stream is.
  void finish() {
    stop = true;
    {
      std::lock_guard<std::mutex> lock(mutex);
      for (int fd : sockets) ::shutdown(fd, SHUT_RDWR);
    }
    for (auto& t : threads) t.join();
  }
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}

// The newest summary metric's (step, time): the job's own cumulative step count and clock.
std::pair<double, double> last_summary(Client& client, std::int64_t id, std::int64_t& since) {
  std::pair<double, double> last{0, 0};
  for (;;) {
    const auto page = client.request(bhttp::verb::get, "/api/jobs/" + std::to_string(id) +
                                                           "/metrics?kind=summary&since=" + std::to_string(since));
    if (page["metrics"].empty()) return last;
    const auto& m = page["metrics"].back();
    last = {m["step"].get<double>(), m["time"].get<double>()};
    since = page["next"].get<std::int64_t>();
  }
}

nlohmann::json run_job(unsigned short port, int viewers, double seconds) {
  Client client(port);
  const nlohmann::json config = {{"episodes_file", "bench.json.gz"}, {"steps_per_s", 0}, {"stream_fps", 30}, {"width", 128},
                                 {"height", 128}, {"envs", 4}, {"threads", 2}, {"dds", false}};
  const auto job = client.request(bhttp::verb::post, "/api/jobs", nlohmann::json{{"kind", "eval"}, {"config", config}}.dump());
  SEGNAV_CHECK(job.contains("id"), "cannot start the bench job: " + job.dump());
  const std::int64_t id = job["id"].get<std::int64_t>();
  // Wait until episodes are generated and the job reports its first summary.
  for (int i = 0; i < 600; ++i) {
    const auto j = client.request(bhttp::verb::get, "/api/jobs/" + std::to_string(id));
    if (j["summary"].contains("steps_per_s")) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  Viewers v(port, id, viewers);
  std::int64_t since = 0;
  const auto [step0, time0] = last_summary(client, id, since);
  const auto before = client.request(bhttp::verb::get, "/api/jobs/" + std::to_string(id))["summary"];
  const auto t0 = std::chrono::steady_clock::now();
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  const auto after = client.request(bhttp::verb::get, "/api/jobs/" + std::to_string(id))["summary"];
  const auto [step1, time1] = last_summary(client, id, since);
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  v.finish();
  client.request(bhttp::verb::post, "/api/jobs/" + std::to_string(id) + "/stop");
  for (int i = 0; i < 200; ++i) {
    const auto j = client.request(bhttp::verb::get, "/api/jobs/" + std::to_string(id));
    if (j["state"] != "running") break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  // Steps/s over the measured window, from the job's own cumulative step count and clock.
  nlohmann::json r = {{"viewers", viewers},
                      {"seconds", elapsed},
                      {"job_steps_per_s", time1 > time0 ? (step1 - step0) / (time1 - time0) : 0.0},
                      {"episodes_in_window", after.value("episodes", 0) - before.value("episodes", 0)},
                      {"frames_received", v.frames.load()}};
  if (!v.latencies.empty())
    r["latency_ms"] = {{"median", 1000 * percentile(v.latencies, 0.5)},
                       {"p90", 1000 * percentile(v.latencies, 0.9)},
                       {"p99", 1000 * percentile(v.latencies, 0.99)},
                       {"frames", v.latencies.size()}};
  return r;
}

nlohmann::json run_rest(unsigned short port, int connections, double seconds) {
  std::atomic<long long> requests{0};
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  for (int c = 0; c < connections; ++c)
    threads.emplace_back([&] {
      Client client(port);
      while (!stop) {
        client.request(bhttp::verb::get, "/api/jobs");
        ++requests;
      }
    });
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  stop = true;
  for (auto& t : threads) t.join();
  return {{"endpoint", "GET /api/jobs"}, {"connections", connections}, {"seconds", seconds},
          {"requests_per_s", static_cast<double>(requests) / seconds}};
}

// Median milliseconds of `repeats` GETs of `target`, with the size of its JSON and its row count.
nlohmann::json time_get(Client& client, const std::string& target, int repeats) {
  std::vector<double> ms;
  nlohmann::json body;
  for (int r = 0; r < repeats; ++r) {
    const auto begin = std::chrono::steady_clock::now();
    body = client.request(bhttp::verb::get, target);
    ms.push_back(1000 * std::chrono::duration<double>(std::chrono::steady_clock::now() - begin).count());
  }
  const auto& rows = body.contains("metrics") ? body["metrics"] : body.contains("jobs") ? body["jobs"] : body;
  return {{"target", target}, {"ms_median", percentile(ms, 0.5)}, {"bytes", body.dump().size()}, {"rows", rows.size()}};
}

}  // namespace

void add_bench_charts_command(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("charts", "the dashboard's data with 50 jobs and a 100,000-row training curve");
  auto rows = std::make_shared<int>(100000);
  auto jobs_count = std::make_shared<int>(50);
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--rows", *rows, "train metric rows of the long job")->capture_default_str();
  cmd->add_option("--jobs", *jobs_count, "finished jobs in the list besides it")->capture_default_str();
  cmd->add_flag("--json", *json, "print JSON on one line");
  cmd->callback([=] {
    std::int64_t long_job = 0;
    ServerProcess server({}, [&](store::Store& store) {
      for (int j = 0; j < *jobs_count; ++j) {
        auto job = store.create_job("eval", {{"agent", "spf"}, {"episodes", 20}, {"seed", j}});
        job.state = store::JobState::kSucceeded;
        job.summary = {{"episodes", 20}, {"success", 1.0}, {"spl", 0.9}};
        store.update_job(job);
      }
      auto job = store.create_job("train-goalreacher", nlohmann::json::object());
      job.state = store::JobState::kSucceeded;
      store.update_job(job);
      long_job = job.id;
      std::vector<store::Metric> metrics;
      for (int k = 0; k < *rows; ++k)
        metrics.push_back({0, job.id, "train", 64LL * k, 0.0,
                           {{"step", 64LL * k}, {"total_loss", 1.0 / (1 + k)}, {"policy_loss", 0.1}, {"value_loss", 0.2},
                            {"entropy", 1.5}, {"success", 0.5}, {"spl", 0.4}, {"learning_rate", 3e-4},
                            {"steps_per_s", 1500.0}, {"phase", "ppo"}}});
      store.add_metrics(metrics);
    });
    Client client(server.port());
    const std::string base = "/api/jobs/" + std::to_string(long_job) + "/metrics?kind=train";
    print_bench({{"jobs", *jobs_count + 1},
                 {"train_rows", *rows},
                 {"list", time_get(client, "/api/jobs", 20)},
                 {"chart", time_get(client, base + "&max_points=2000", 20)},
                 {"unsampled_page", time_get(client, base, 5)}},
                *json);
  });
}

void add_bench_stream_command(CLI::App& bench) {
  auto* cmd = bench.add_subcommand("stream", "live streaming latency, job steps/s under viewers, REST requests/s");
  auto seconds = std::make_shared<double>(10);
  auto json = std::make_shared<bool>(false);
  cmd->add_option("--seconds", *seconds, "measurement window per run")->capture_default_str();
  cmd->add_flag("--json", *json, "print JSON on one line");
  cmd->callback([=] {
    // Enough episodes that the job outlives the three windows: ~70 episodes/s at 128x128.
    const auto task = sim::task::TaskConfig::objectgoal();
    const auto episodes = sim::env::generate_dataset(task, {"val", static_cast<int>(120 * *seconds) + 200, 0, 2});
    ServerProcess server(episodes);
    nlohmann::json runs = nlohmann::json::array();
    for (int viewers : {0, 1, 10}) runs.push_back(run_job(server.port(), viewers, *seconds));
    const double base = runs[0]["job_steps_per_s"].get<double>();
    const nlohmann::json result = {
        {"resolution", "128x128"}, {"streams", "rgb, depth, goal_mask, map at 30 fps"}, {"runs", runs},
        {"steps_per_s_ratio_10_viewers", base > 0 ? runs[2]["job_steps_per_s"].get<double>() / base : 0.0},
        {"rest", run_rest(server.port(), 2, std::min(*seconds, 5.0))}};
    print_bench(result, *json);
  });
}

}  // namespace segnav::backend::cli
