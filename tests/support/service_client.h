// A segnav service under test: a real `segnav serve` process on a fresh data folder (Server), its
// workers as processes, an HTTP and a WebSocket client with timeouts, and the REST calls the
// integration tests make. Header-only; a test that includes it links GoogleTest, Boost and
// nlohmann_json and gets SEGNAV_BINARY_DEFAULT from CMake.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include "tests/support/process.h"

extern char** environ;

namespace segnav::test::service {

namespace fs = std::filesystem;
namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using nlohmann::json;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

inline std::string read_text(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct TempDir {
  fs::path path;
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "segnav_server_test_XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("mkdtemp failed");
    path = fs::canonical(tmpl);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

// --- processes ------------------------------------------------------------------------------

inline std::vector<std::string> cmdline(const fs::path& proc_dir) {
  const std::string text = read_text(proc_dir / "cmdline");
  std::vector<std::string> args;
  std::string cur;
  for (char c : text) {
    if (c == '\0') {
      args.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(c);
    }
  }
  if (!cur.empty()) args.push_back(cur);
  return args;
}

// Workers the server started for `data_dir` (`segnav worker --job ID --data DIR`); job < 0: any.
inline std::vector<pid_t> worker_pids(const fs::path& data_dir, std::int64_t job = -1) {
  std::vector<pid_t> pids;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || name.find_first_not_of("0123456789") != std::string::npos) continue;
    const auto args = cmdline(entry.path());
    if (args.size() >= 6 && args[1] == "worker" && args[2] == "--job" && args[4] == "--data" &&
        args[5] == data_dir.string() && (job < 0 || args[3] == std::to_string(job)))
      pids.push_back(static_cast<pid_t>(std::stol(name)));
  }
  return pids;
}

inline bool process_gone(pid_t pid) {
  if (::kill(pid, 0) != 0) return true;
  const std::string stat = read_text("/proc/" + std::to_string(pid) + "/stat");
  const auto close = stat.rfind(')');
  return close == std::string::npos || (close + 2 < stat.size() && stat[close + 2] == 'Z');
}

inline bool wait_gone(pid_t pid, std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (!process_gone(pid)) {
    if (Clock::now() > end) return false;
    std::this_thread::sleep_for(20ms);
  }
  return true;
}

inline void kill_workers(const fs::path& data_dir) {
  for (pid_t pid : worker_pids(data_dir)) {
    ::kill(pid, SIGKILL);
    wait_gone(pid, 5s);
  }
}

// One `segnav serve` child with stdout and stderr into a file. Killed (with its workers) when it
// goes out of scope.
class Server {
 public:
  Server(fs::path data_dir, std::vector<std::string> extra = {}) : data_(std::move(data_dir)), extra_(std::move(extra)) {
    static int counter = 0;
    log_ = data_.parent_path() / ("server-" + std::to_string(++counter) + ".log");
  }
  ~Server() {
    if (pid_ > 0 && !reaped_) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
    kill_workers(data_);
  }
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  // Spawns the server and waits for its "serving http://HOST:PORT/" line.
  bool start(std::chrono::milliseconds timeout = 30s) {
    spawn();
    if (pid_ <= 0) return false;
    static const std::regex serving(R"(serving http://127\.0\.0\.1:(\d+)/)");
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      std::smatch m;
      const std::string text = output();
      if (std::regex_search(text, m, serving)) {
        port_ = std::stoi(m[1].str());
        return true;
      }
      if (wait_exit(0ms)) return false;
      std::this_thread::sleep_for(20ms);
    }
    return false;
  }

  void spawn() {
    std::vector<std::string> args = {segnav_binary(), "serve", "--port", "0", "--data", data_.string()};
    if (std::find(extra_.begin(), extra_.end(), "--host") == extra_.end()) {
      args.push_back("--host");
      args.push_back("127.0.0.1");
    }
    args.insert(args.end(), extra_.begin(), extra_.end());
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&actions, 1, 2);
    const int rc = ::posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), environ);
    posix_spawn_file_actions_destroy(&actions);
    if (rc != 0) {
      pid_ = -1;
      ADD_FAILURE() << "cannot start " << args[0] << ": " << std::strerror(rc);
    }
    reaped_ = false;
  }

  // The wait status once the server has exited within `timeout`.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout) {
    if (reaped_) return status_;
    const auto end = Clock::now() + timeout;
    do {
      int status = 0;
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        reaped_ = true;
        status_ = status;
        return status;
      }
      if (Clock::now() >= end) break;
      std::this_thread::sleep_for(20ms);
    } while (true);
    return std::nullopt;
  }

  void signal(int sig) const { ::kill(pid_, sig); }
  int port() const { return port_; }
  pid_t pid() const { return pid_; }
  const fs::path& data() const { return data_; }
  std::string output() const { return read_text(log_); }

 private:
  fs::path data_, log_;
  std::vector<std::string> extra_;
  pid_t pid_ = -1;
  int port_ = 0;
  bool reaped_ = false;
  int status_ = 0;
};

// --- clients ------------------------------------------------------------------------------

// Runs one asynchronous operation on `io`; past `timeout`, `cancel` runs (closing the socket) and
// the result is timed_out.
template <class Start>
beast::error_code run_op(asio::io_context& io, std::chrono::milliseconds timeout, const std::function<void()>& cancel,
                         Start&& start) {
  std::optional<beast::error_code> result;
  bool timed_out = false;
  asio::steady_timer timer(io);
  timer.expires_after(timeout);
  timer.async_wait([&](beast::error_code ec) {
    if (!ec && !result) {
      timed_out = true;
      cancel();
    }
  });
  start([&](beast::error_code ec, auto&&...) {
    result = ec;
    timer.cancel();
  });
  io.restart();
  io.run();
  if (timed_out) return asio::error::timed_out;
  return result.value_or(asio::error::operation_aborted);
}

using Headers = std::vector<std::pair<std::string, std::string>>;

struct HttpResult {
  int status = 0;  // 0: no answer (see error)
  std::string body, content_type, content_disposition, retry_after, error;
  json body_json() const { return json::parse(body, nullptr, false); }
};

inline HttpResult http_request(int port, bhttp::verb method, const std::string& target, const std::string& body = "",
                        const Headers& headers = {}, std::chrono::milliseconds timeout = 15s) {
  HttpResult out;
  asio::io_context io;
  tcp::socket socket(io);
  auto cancel = [&] {
    beast::error_code ignored;
    socket.close(ignored);
  };
  auto ec = run_op(io, timeout, cancel, [&](auto handler) {
    socket.async_connect(tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)), handler);
  });
  if (ec) {
    out.error = "connect: " + ec.message();
    return out;
  }
  bhttp::request<bhttp::string_body> req{method, target, 11};
  req.set(bhttp::field::host, "127.0.0.1:" + std::to_string(port));
  req.set(bhttp::field::connection, "close");
  for (const auto& [k, v] : headers) req.set(k, v);
  if (!body.empty() || method == bhttp::verb::post) {
    req.set(bhttp::field::content_type, "application/json");
    req.body() = body;
  }
  req.prepare_payload();
  ec = run_op(io, timeout, cancel, [&](auto handler) { bhttp::async_write(socket, req, handler); });
  // A server that answers early (413, 431) may reset the connection before the whole request is
  // written: read its answer anyway.
  const std::string write_error = ec ? ec.message() : "";
  beast::flat_buffer buffer;
  bhttp::response_parser<bhttp::string_body> parser;
  parser.body_limit(64 << 20);
  ec = run_op(io, timeout, cancel, [&](auto handler) { bhttp::async_read(socket, buffer, parser, handler); });
  if (ec) {
    out.error = "read: " + ec.message() + (write_error.empty() ? "" : " (write: " + write_error + ")");
    return out;
  }
  const auto& res = parser.get();
  out.status = static_cast<int>(res.result_int());
  out.body = res.body();
  out.content_type = std::string(res[bhttp::field::content_type]);
  out.retry_after = std::string(res[bhttp::field::retry_after]);
  out.content_disposition = std::string(res[bhttp::field::content_disposition]);
  beast::error_code ignored;
  socket.close(ignored);
  return out;
}

inline HttpResult get(int port, const std::string& target) { return http_request(port, bhttp::verb::get, target); }
inline HttpResult post(int port, const std::string& target, const json& body, const Headers& headers = {}) {
  return http_request(port, bhttp::verb::post, target, body.dump(), headers);
}
inline HttpResult del(int port, const std::string& target, const Headers& headers = {}) {
  return http_request(port, bhttp::verb::delete_, target, "", headers);
}

inline std::string describe(const HttpResult& r) {
  return "status " + std::to_string(r.status) + " body " + r.body.substr(0, 500) + (r.error.empty() ? "" : " error " + r.error);
}

class WsClient {
 public:
  struct Message {
    bool binary = false;
    std::string data;
    json text_json() const { return json::parse(data, nullptr, false); }
  };

  // The handshake; handshake_status() is 101 on success, else the server's refusal (401, 429, ...).
  beast::error_code connect(int port, const std::string& target, const Headers& headers = {},
                            std::chrono::milliseconds timeout = 10s) {
    auto ec = run_op(io_, timeout, [this] { close_socket(); }, [&](auto handler) {
      beast::get_lowest_layer(ws_).async_connect(
          tcp::endpoint(asio::ip::make_address("127.0.0.1"), static_cast<unsigned short>(port)), handler);
    });
    if (ec) return ec;
    ws_.set_option(websocket::stream_base::decorator([headers](websocket::request_type& req) {
      for (const auto& [k, v] : headers) req.set(k, v);
    }));
    ws_.read_message_max(16 << 20);
    ec = run_op(io_, timeout, [this] { close_socket(); },
                [&](auto handler) { ws_.async_handshake(response_, "127.0.0.1:" + std::to_string(port), target, handler); });
    return ec;
  }
  int handshake_status() const { return static_cast<int>(response_.result_int()); }

  std::optional<Message> read(std::chrono::milliseconds timeout, beast::error_code* error = nullptr) {
    buffer_.clear();
    const auto ec = run_op(io_, timeout, [this] { close_socket(); }, [&](auto handler) { ws_.async_read(buffer_, handler); });
    if (error) *error = ec;
    if (ec) return std::nullopt;
    return Message{ws_.got_binary(), beast::buffers_to_string(buffer_.data())};
  }

  // The next text message, parsed (binary ones skipped); nullopt on timeout or close.
  std::optional<json> read_text(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      auto m = read(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()));
      if (!m) return std::nullopt;
      if (!m->binary) return m->text_json();
    }
    return std::nullopt;
  }

  void close() {
    beast::error_code ec;
    if (ws_.is_open()) run_op(io_, 2s, [this] { close_socket(); }, [&](auto handler) { ws_.async_close(websocket::close_code::normal, handler); });
    close_socket();
  }
  ~WsClient() { close_socket(); }
  // Drops the connection without a close handshake (a viewer that vanishes).
  void close_socket() {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).close(ignored);
  }

 private:
  asio::io_context io_;
  websocket::stream<tcp::socket> ws_{io_};
  websocket::response_type response_;
  beast::flat_buffer buffer_;
};
// --- helpers ------------------------------------------------------------------------------

// Small, quiet eval configs: 64x64, no DDS, light on the CPUs.
inline json eval_config(json overrides = json::object()) {
  json c = {{"episodes", 2},    {"width", 64},   {"height", 64}, {"stream_fps", 0}, {"steps_per_s", 0},
            {"dds", false},     {"envs", 2},     {"threads", 1}};
  c.update(overrides);
  return c;
}

inline json create_job(int port, const json& config, const Headers& headers = {}) {
  const auto r = post(port, "/api/jobs", {{"kind", "eval"}, {"config", config}}, headers);
  EXPECT_EQ(r.status, 201) << describe(r);
  return r.body_json();
}

inline json get_job(int port, std::int64_t id) {
  const auto r = get(port, "/api/jobs/" + std::to_string(id));
  EXPECT_EQ(r.status, 200) << describe(r);
  return r.body_json();
}

inline json metrics(int port, std::int64_t id, const std::string& query = "") {
  const auto r = get(port, "/api/jobs/" + std::to_string(id) + "/metrics" + query);
  EXPECT_EQ(r.status, 200) << describe(r);
  const auto j = r.body_json();
  return j.is_object() && j.contains("metrics") ? j["metrics"] : json::array();
}

// Polls the job until its state is `state` (or any finished state when "finished"), for at most
// `timeout`: the job's last reading, and whether it got there (a job finished otherwise returns
// at once).
inline std::pair<json, bool> poll_for_state(int port, std::int64_t id, const std::string& state,
                                            std::chrono::milliseconds timeout) {
  static const std::set<std::string> finished = {"succeeded", "failed", "stopped", "cancelled"};
  const auto end = Clock::now() + timeout;
  json job;
  while (Clock::now() < end) {
    job = get_job(port, id);
    if (!job.is_object()) break;
    const std::string s = job.value("state", "");
    if (s == state || (state == "finished" && finished.count(s))) return {job, true};
    if (finished.count(s) && state != s) break;  // finished otherwise: no point waiting
    std::this_thread::sleep_for(50ms);
  }
  return {job, false};
}

inline json wait_for_state(int port, std::int64_t id, const std::string& state, std::chrono::milliseconds timeout = 60s) {
  auto [job, reached] = poll_for_state(port, id, state, timeout);
  if (!reached) ADD_FAILURE() << "job " << id << " did not reach state " << state << "; last: " << job.dump();
  return job;
}

// Waits for the job to reach `state` as long as it makes progress: it fails when neither the job's
// log nor its metrics have grown for `idle` (a stuck job fails then, whatever the machine's speed),
// and in any case after `cap`.
inline json wait_for_state_while_progressing(int port, std::int64_t id, const std::string& state,
                                             std::chrono::seconds idle = 60s, std::chrono::seconds cap = 900s) {
  const auto start = Clock::now();
  std::size_t log_bytes = 0;
  std::int64_t metric_seq = 0;  // the newest metric seen: only newer ones are fetched
  auto last_progress = start;
  json job;
  while (Clock::now() - start < cap) {
    bool reached = false;
    std::tie(job, reached) = poll_for_state(port, id, state, 1s);
    if (reached) return job;
    const std::string s = job.is_object() ? job.value("state", "") : "";
    if (!job.is_object() || s == "succeeded" || s == "failed" || s == "stopped" || s == "cancelled") break;
    const std::size_t bytes = get(port, "/api/jobs/" + std::to_string(id) + "/log").body.size();
    const auto fresh = metrics(port, id, "?since=" + std::to_string(metric_seq));
    if (bytes != log_bytes || !fresh.empty()) {
      log_bytes = bytes;
      if (!fresh.empty()) metric_seq = fresh.back().value("seq", metric_seq);
      last_progress = Clock::now();
    } else if (Clock::now() - last_progress > idle) {
      break;
    }
  }
  ADD_FAILURE() << "job " << id << " did not reach state " << state << " (no progress for " << idle.count()
                << " s, or over " << cap.count() << " s); last: " << job.dump();
  return job;
}

inline void expect_healthy(int port) {
  const auto r = get(port, "/api/health");
  ASSERT_EQ(r.status, 200) << describe(r);
  EXPECT_EQ(r.body_json().value("status", ""), "ok") << r.body;
}

inline void expect_error(const HttpResult& r, int status, const std::string& field = "") {
  EXPECT_EQ(r.status, status) << describe(r);
  const auto j = r.body_json();
  ASSERT_TRUE(j.is_object() && j.contains("error") && j["error"].is_object()) << describe(r);
  EXPECT_TRUE(j["error"].contains("code") && j["error"]["code"].is_string()) << r.body;
  EXPECT_TRUE(j["error"].contains("message") && j["error"]["message"].is_string()) << r.body;
  if (!field.empty()) {
    EXPECT_EQ(j["error"].value("field", ""), field) << r.body;
  }
}


inline std::int64_t id_of(const json& job) { return job.is_object() && job.contains("id") ? job["id"].get<std::int64_t>() : -1; }

inline json create_kind(int port, const std::string& kind, const json& config) {
  const auto r = post(port, "/api/jobs", {{"kind", kind}, {"config", config}});
  EXPECT_EQ(r.status, 201) << describe(r);
  return r.body_json();
}

// Reads a job's stream until its final state: headers of every frame, and the final job; with
// `texts`, every text message too.
inline std::pair<std::vector<json>, json> watch(int port, std::int64_t id, std::vector<json>* texts = nullptr) {
  WsClient ws;
  std::vector<json> headers;
  if (ws.connect(port, "/ws/jobs/" + std::to_string(id))) return {headers, json()};
  // One deadline for the whole job: a job may be quiet for long (building scenes on a loaded machine).
  const auto end = Clock::now() + 180s;
  while (Clock::now() < end) {
    beast::error_code ec;
    const auto m = ws.read(std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()), &ec);
    if (!m) break;
    if (m->binary) {
      const std::size_t h = static_cast<unsigned char>(m->data[0]);
      headers.push_back(json::parse(m->data.substr(1, h), nullptr, false));
      continue;
    }
    const json msg = m->text_json();
    if (texts) texts->push_back(msg);
    if (msg.value("type", "") == "state") {
      const std::string state = msg["job"].value("state", "");
      if (state != "running" && state != "queued") return {headers, msg["job"]};
    }
  }
  return {headers, json()};
}

// The registry rows of one job (the list also holds the reference checkpoints, job_id null).
inline json job_checkpoints(int port, std::int64_t job) {
  const json list = get(port, "/api/checkpoints").body_json();
  json rows = json::array();
  for (const auto& c : list["checkpoints"])
    if (c["job_id"] == job) rows.push_back(c);
  return rows;
}

}  // namespace segnav::test::service
