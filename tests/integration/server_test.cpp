// The segnav service against a real `segnav serve` process: REST API, token, static files and
// traversal, limits, the WebSocket stream (frames decoded, metrics against the store), a worker
// killed with SIGKILL, and server restarts (clean and crashed) on the same data folder.
// The binary comes from $SEGNAV_BINARY (set by CTest), else the path compiled in.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <set>

#include "tests/support/service_client.h"

namespace {

using namespace segnav::test::service;
using namespace std::chrono_literals;
using segnav::test::segnav_binary;
using segnav::test::start_telemetry_echo;

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::is_regular_file(segnav_binary())) << "no segnav binary at " << segnav_binary() << " (set SEGNAV_BINARY)";
    data_ = dir_.path / "data";
  }
  TempDir dir_;
  fs::path data_;
};


// --- 1. API -------------------------------------------------------------------------------

TEST_F(ServerTest, CreateListGetStopDelete) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();

  const auto kinds = get(port, "/api/job-kinds");
  ASSERT_EQ(kinds.status, 200) << describe(kinds);
  json fields;
  const json kinds_json = kinds.body_json();
  for (const auto& k : kinds_json["kinds"])
    if (k["name"] == "eval") fields = k["fields"];
  ASSERT_TRUE(fields.is_array() && !fields.empty()) << kinds.body;

  // Create: 201, every schema field present, the ones not given at their defaults.
  const json given = eval_config();
  const json first = create_job(port, given);
  ASSERT_GT(id_of(first), 0) << first.dump();
  EXPECT_EQ(first["kind"], "eval");
  EXPECT_TRUE(first["state"] == "queued" || first["state"] == "running") << first.dump();
  EXPECT_TRUE(first["created_at"].is_string());
  EXPECT_TRUE(first["finished_at"].is_null());
  EXPECT_TRUE(first["exit_status"].is_null());
  EXPECT_TRUE(first["error"].is_null());
  for (const auto& f : fields) {
    const std::string name = f["name"];
    ASSERT_TRUE(first["config"].contains(name)) << "config lacks " << name << ": " << first.dump();
    EXPECT_EQ(first["config"][name], given.contains(name) ? given[name] : f["default"]) << name;
  }
  EXPECT_EQ(first["config"].size(), fields.size());

  const json second = create_job(port, given);
  const json long_job = create_job(port, eval_config({{"episodes", 30}, {"steps_per_s", 10}, {"stream_fps", 5}}));
  const std::int64_t a = id_of(first), b = id_of(second), c = id_of(long_job);
  EXPECT_LT(a, b);
  EXPECT_LT(b, c);

  // List: newest first.
  const auto list = get(port, "/api/jobs");
  ASSERT_EQ(list.status, 200) << describe(list);
  std::vector<std::int64_t> ids;
  const json list_json = list.body_json();
  for (const auto& j : list_json["jobs"]) ids.push_back(id_of(j));
  EXPECT_EQ(ids, (std::vector<std::int64_t>{c, b, a}));

  // Get.
  const json got = get_job(port, a);
  EXPECT_EQ(id_of(got), a);
  EXPECT_EQ(got["config"], first["config"]);
  EXPECT_EQ(got["created_at"], first["created_at"]);

  // Delete a running job: 409, and it is still there.
  wait_for_state(port, c, "running", 30s);
  expect_error(del(port, "/api/jobs/" + std::to_string(c)), 409);
  EXPECT_EQ(get_job(port, c)["state"], "running");

  // Stop: 202 with the job, then stopped.
  const auto stop = post(port, "/api/jobs/" + std::to_string(c) + "/stop", json::object());
  EXPECT_EQ(stop.status, 202) << describe(stop);
  EXPECT_EQ(id_of(stop.body_json()), c) << stop.body;
  const json stopped = wait_for_state(port, c, "stopped", 30s);
  EXPECT_TRUE(stopped["finished_at"].is_string()) << stopped.dump();

  // Delete a finished job: 204, then 404 for it and for deleting it again.
  wait_for_state(port, a, "succeeded");
  const auto deleted = del(port, "/api/jobs/" + std::to_string(a));
  EXPECT_EQ(deleted.status, 204) << describe(deleted);
  EXPECT_TRUE(deleted.body.empty());
  expect_error(get(port, "/api/jobs/" + std::to_string(a)), 404);
  expect_error(get(port, "/api/jobs/" + std::to_string(a) + "/metrics"), 404);
  expect_error(del(port, "/api/jobs/" + std::to_string(a)), 404);
  EXPECT_FALSE(fs::exists(data_ / "jobs" / std::to_string(a)));
  const auto deleted_stopped = del(port, "/api/jobs/" + std::to_string(c));
  EXPECT_EQ(deleted_stopped.status, 204) << describe(deleted_stopped);

  ids.clear();
  const json after = get(port, "/api/jobs").body_json();
  for (const auto& j : after["jobs"]) ids.push_back(id_of(j));
  EXPECT_EQ(ids, (std::vector<std::int64_t>{b}));
  expect_healthy(port);
}

TEST_F(ServerTest, ValidationErrors) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  auto job = [](json config) { return json{{"kind", "eval"}, {"config", std::move(config)}}; };

  expect_error(post(port, "/api/jobs", job({{"bogus", 1}})), 400, "config.bogus");
  expect_error(post(port, "/api/jobs", job({{"width", "wide"}})), 400, "config.width");
  expect_error(post(port, "/api/jobs", job({{"width", 64.5}})), 400, "config.width");
  expect_error(post(port, "/api/jobs", job({{"dds", 1}})), 400, "config.dds");
  expect_error(post(port, "/api/jobs", job({{"agent", "genius"}})), 400, "config.agent");
  const auto narrow = post(port, "/api/jobs", job({{"width", 8}}));
  expect_error(narrow, 400, "config.width");
  EXPECT_EQ(narrow.body_json()["error"].value("code", ""), "invalid_config") << narrow.body;
  expect_error(post(port, "/api/jobs", job({{"width", 513}})), 400, "config.width");
  expect_error(post(port, "/api/jobs", job({{"stream_fps", -1}})), 400, "config.stream_fps");
  // Values of the right type that still cannot work are refused before a job exists.
  const auto no_scenes = post(port, "/api/jobs", job({{"scenes", ""}}));
  expect_error(no_scenes, 400, "config.scenes");
  EXPECT_NE(no_scenes.body.find("unknown scene set"), std::string::npos) << no_scenes.body;
  expect_error(post(port, "/api/jobs", job({{"scenes", "hotel"}})), 400, "config.scenes");
  const auto thermal = post(port, "/api/jobs", job({{"streams", "semantic, thermal"}}));
  expect_error(thermal, 400, "config.streams");
  EXPECT_NE(thermal.body.find("'thermal' is not an image sensor"), std::string::npos) << thermal.body;
  expect_error(post(port, "/api/jobs", job({{"streams", "gps_compass"}})), 400, "config.streams");
  expect_error(post(port, "/api/jobs", job(json::array())), 400, "config");
  expect_error(post(port, "/api/jobs", {{"kind", "teleport"}, {"config", json::object()}}), 400, "kind");
  expect_error(post(port, "/api/jobs", {{"config", json::object()}}), 400, "kind");
  expect_error(http_request(port, bhttp::verb::post, "/api/jobs", "{\"kind\": \"eval\", \"config\": {"), 400);
  expect_error(http_request(port, bhttp::verb::post, "/api/jobs", "[1, 2]"), 400);
  expect_error(http_request(port, bhttp::verb::post, "/api/jobs", ""), 400);

  // None of them made a job.
  const auto list = get(port, "/api/jobs");
  ASSERT_EQ(list.status, 200);
  EXPECT_TRUE(list.body_json()["jobs"].empty()) << list.body;
  expect_healthy(port);
}

TEST_F(ServerTest, NotFoundAndMethodNotAllowed) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const std::int64_t id = id_of(create_job(port, eval_config()));
  ASSERT_GT(id, 0);
  const std::string job = "/api/jobs/" + std::to_string(id);

  expect_error(get(port, "/api/jobs/99999"), 404);
  expect_error(get(port, "/api/jobs/99999/metrics"), 404);
  expect_error(get(port, "/api/jobs/99999/log"), 404);
  expect_error(post(port, "/api/jobs/99999/stop", json::object()), 404);
  expect_error(del(port, "/api/jobs/99999"), 404);
  expect_error(get(port, "/api/jobs/abc"), 404);
  expect_error(get(port, "/api/jobs/0"), 404);
  expect_error(get(port, "/api/nope"), 404);
  expect_error(get(port, "/api/jobs/1/bogus"), 404);
  expect_error(get(port, "/api/"), 404);
  // A stream asked for without the WebSocket upgrade: 426, saying how to open it.
  const auto plain = get(port, "/ws/jobs/" + std::to_string(id));
  expect_error(plain, 426);
  EXPECT_NE(plain.body.find("Upgrade: websocket"), std::string::npos) << plain.body;
  expect_error(get(port, "/ws/nowhere"), 404);

  expect_error(http_request(port, bhttp::verb::put, "/api/jobs", "{}"), 405);
  expect_error(http_request(port, bhttp::verb::delete_, "/api/jobs"), 405);
  expect_error(http_request(port, bhttp::verb::put, job, "{}"), 405);
  expect_error(http_request(port, bhttp::verb::post, job, "{}"), 405);
  expect_error(get(port, job + "/stop"), 405);
  expect_error(http_request(port, bhttp::verb::post, job + "/metrics", "{}"), 405);
  expect_error(http_request(port, bhttp::verb::delete_, job + "/log"), 405);
  expect_error(http_request(port, bhttp::verb::post, "/api/health", "{}"), 405);
  expect_error(http_request(port, bhttp::verb::delete_, "/api/job-kinds"), 405);
  expect_error(http_request(port, bhttp::verb::post, "/index.html", "{}"), 405);

  // The job is untouched by all that.
  EXPECT_EQ(id_of(get_job(port, id)), id);
  expect_healthy(port);
}

TEST_F(ServerTest, QueuedJobsAreBoundedWithRetryAfter) {
  Server server(data_, {"--max-jobs", "1", "--max-queued", "2"});
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  // One running (paced, long), two waiting: the queue is full.
  const json slow = eval_config({{"episodes", 200}, {"steps_per_s", 5}});
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 3; ++i) ids.push_back(id_of(create_job(port, slow)));
  for (const auto id : ids) ASSERT_GT(id, 0);
  wait_for_state(port, ids[0], "running");
  const auto refused = post(port, "/api/jobs", {{"kind", "eval"}, {"config", slow}});
  expect_error(refused, 429);
  EXPECT_EQ(refused.body_json()["error"].value("code", ""), "too_many_queued") << refused.body;
  EXPECT_EQ(refused.retry_after, "10");
  EXPECT_EQ(get(port, "/api/jobs").body_json()["jobs"].size(), 3u) << "the refused job was not made";
  // A waiting job stopped frees its place.
  ASSERT_EQ(post(port, "/api/jobs/" + std::to_string(ids[2]) + "/stop", json::object()).status, 202);
  wait_for_state(port, ids[2], "stopped");
  EXPECT_GT(id_of(create_job(port, slow)), 0);
  for (const auto id : ids) post(port, "/api/jobs/" + std::to_string(id) + "/stop", json::object());
  expect_healthy(port);
}

// --- 2. token -----------------------------------------------------------------------------

TEST_F(ServerTest, TokenGuardsMutationsAndWebSockets) {
  Server server(data_, {"--token", "secret"});
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const json body = {{"kind", "eval"}, {"config", eval_config()}};

  expect_error(post(port, "/api/jobs", body), 401);
  expect_error(post(port, "/api/jobs", body, {{"Authorization", "Bearer wrong"}}), 401);
  expect_error(post(port, "/api/jobs", body, {{"Authorization", "secret"}}), 401);
  expect_error(post(port, "/api/jobs?token=secret", body), 401);  // the query token is for WebSockets only
  const auto created = post(port, "/api/jobs", body, {{"Authorization", "Bearer secret"}});
  ASSERT_EQ(created.status, 201) << describe(created);
  const std::int64_t id = id_of(created.body_json());
  EXPECT_TRUE(get(port, "/api/jobs").body_json()["jobs"].size() == 1);
  EXPECT_EQ(get(port, "/api/jobs/" + std::to_string(id)).status, 200);  // reading needs no token

  wait_for_state(port, id, "finished");
  expect_error(del(port, "/api/jobs/" + std::to_string(id)), 401);
  expect_error(post(port, "/api/jobs/" + std::to_string(id) + "/stop", json::object()), 401);

  const std::string stream = "/ws/jobs/" + std::to_string(id);
  {
    WsClient ws;
    EXPECT_TRUE(ws.connect(port, stream));
    EXPECT_EQ(ws.handshake_status(), 401);
  }
  {
    WsClient ws;
    EXPECT_TRUE(ws.connect(port, stream + "?token=wrong"));
    EXPECT_EQ(ws.handshake_status(), 401);
  }
  {
    WsClient ws;
    ASSERT_FALSE(ws.connect(port, stream + "?token=secret"));
    EXPECT_EQ(ws.handshake_status(), 101);
    const auto hello = ws.read_text(10s);
    ASSERT_TRUE(hello.has_value());
    EXPECT_EQ((*hello)["type"], "hello") << hello->dump();
    EXPECT_EQ(id_of((*hello)["job"]), id);
  }
  {
    WsClient ws;
    ASSERT_FALSE(ws.connect(port, stream, {{"Authorization", "Bearer secret"}}));
    EXPECT_EQ(ws.handshake_status(), 101);
    ASSERT_TRUE(ws.read_text(10s).has_value());
  }
  const auto deleted = del(port, "/api/jobs/" + std::to_string(id), {{"Authorization", "Bearer secret"}});
  EXPECT_EQ(deleted.status, 204) << describe(deleted);
  expect_healthy(port);
}

TEST_F(ServerTest, PublicAddressWithoutTokenRefusesToStart) {
  Server server(data_, {"--host", "0.0.0.0"});
  EXPECT_FALSE(server.start(15s)) << "the server started on 0.0.0.0 without a token: " << server.output();
  const auto status = server.wait_exit(15s);
  ASSERT_TRUE(status.has_value()) << "still running: " << server.output();
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) != 0) << "wait status " << *status;
  EXPECT_NE(server.output().find("--token"), std::string::npos) << server.output();
}

// --- 3. static files ----------------------------------------------------------------------

TEST_F(ServerTest, StaticFilesAndTraversal) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const fs::path web = fs::path(SEGNAV_SOURCE_DIR) / "web_static";

  const auto index = get(port, "/");
  ASSERT_EQ(index.status, 200) << describe(index);
  EXPECT_EQ(index.content_type.rfind("text/html", 0), 0u) << index.content_type;
  EXPECT_EQ(index.body, read_text(web / "index.html"));
  const auto index2 = get(port, "/index.html");
  EXPECT_EQ(index2.status, 200);
  EXPECT_EQ(index2.body, index.body);
  const auto app = get(port, "/app.js");
  ASSERT_EQ(app.status, 200) << describe(app);
  EXPECT_EQ(app.content_type.rfind("text/javascript", 0), 0u) << app.content_type;
  EXPECT_EQ(app.body, read_text(web / "app.js"));
  const auto css = get(port, "/style.css");
  ASSERT_EQ(css.status, 200) << describe(css);
  EXPECT_EQ(css.content_type.rfind("text/css", 0), 0u) << css.content_type;
  EXPECT_EQ(get(port, "/missing.js").status, 404);
  EXPECT_EQ(get(port, "/vendor/").status, 404);

  for (const std::string target :
       {"/../CMakeLists.txt", "/%2e%2e/CMakeLists.txt", "/%2E%2E%2FCMakeLists.txt", "/..%2fCMakeLists.txt",
        "/..%2FCMakeLists.txt", "/%2e%2e%2f%2e%2e%2fetc%2fpasswd", "//etc/passwd", "/web_static/../../etc/passwd",
        "/vendor/../../CMakeLists.txt", "/vendor/..%2f..%2fCMakeLists.txt", "/..", "/.%2e/CMakeLists.txt",
        "/%2e%2e", "/..\\CMakeLists.txt", "/%00index.html", "/index.html%00.js", "/%zz"}) {
    const auto r = get(port, target);
    EXPECT_TRUE(r.status == 404 || r.status == 400) << target << ": " << describe(r);
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << target;
    EXPECT_EQ(r.body.find("cmake_minimum_required"), std::string::npos) << target;
  }
  expect_healthy(port);
}

TEST_F(ServerTest, SymlinkOutOfWebRootIsNotServed) {
  const fs::path web = dir_.path / "web";
  fs::copy(fs::path(SEGNAV_SOURCE_DIR) / "web_static", web, fs::copy_options::recursive);
  fs::create_symlink("/etc/passwd", web / "evil.txt");
  fs::create_directory_symlink("/etc", web / "evil_dir");
  fs::create_symlink(web / "app.js", web / "alias.js");  // inside the root: fine
  std::ofstream(web / "marker.txt") << "served from the copy\n";

  Server server(data_, {"--web", web.string()});
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto marker = get(port, "/marker.txt");
  ASSERT_EQ(marker.status, 200) << describe(marker);  // it serves the copy
  EXPECT_EQ(marker.body, "served from the copy\n");
  for (const std::string target : {"/evil.txt", "/evil_dir/passwd", "/evil_dir/hostname", "/evil_dir/"}) {
    const auto r = get(port, target);
    EXPECT_TRUE(r.status == 404 || r.status == 400) << target << ": " << describe(r);
    EXPECT_EQ(r.body.find("root:"), std::string::npos) << target;
  }
  EXPECT_EQ(get(port, "/alias.js").status, 200);
  expect_healthy(port);
}

// --- 4. limits ----------------------------------------------------------------------------

TEST_F(ServerTest, BodyAndHeaderLimits) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();

  // Exactly at the limit is parsed (and refused as JSON: 400), one byte more is 413.
  std::string padded = "{\"kind\": \"eval\", \"config\": {}, \"pad\": \"";
  padded += std::string((1 << 20) - padded.size() - 2, 'x') + "\"}";
  ASSERT_EQ(padded.size(), 1u << 20);
  const auto at_limit = http_request(port, bhttp::verb::post, "/api/jobs", padded);
  expect_error(at_limit, 400, "pad");
  expect_healthy(port);

  const auto big = http_request(port, bhttp::verb::post, "/api/jobs", std::string((1 << 20) + 1, ' '));
  expect_error(big, 413);
  expect_healthy(port);
  const auto bigger = http_request(port, bhttp::verb::post, "/api/jobs", std::string(4 << 20, ' '));
  expect_error(bigger, 413);
  expect_healthy(port);

  const auto small_headers = http_request(port, bhttp::verb::get, "/api/health", "", {{"X-Pad", std::string(8 << 10, 'p')}});
  EXPECT_EQ(small_headers.status, 200) << describe(small_headers);
  const auto huge_headers = http_request(port, bhttp::verb::get, "/api/health", "", {{"X-Pad", std::string(20 << 10, 'p')}});
  expect_error(huge_headers, 431);
  expect_healthy(port);
  const auto many_headers = [&] {
    Headers h;
    for (int i = 0; i < 400; ++i) h.push_back({"X-Pad-" + std::to_string(i), std::string(60, 'p')});
    return http_request(port, bhttp::verb::get, "/api/health", "", h);
  }();
  expect_error(many_headers, 431);
  expect_healthy(port);
  EXPECT_TRUE(get(port, "/api/jobs").body_json()["jobs"].empty());
}

TEST_F(ServerTest, SeventeenthViewerIsRefused) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const std::int64_t id = id_of(create_job(port, eval_config({{"episodes", 1}})));
  ASSERT_GT(id, 0);
  wait_for_state(port, id, "finished");
  const std::string stream = "/ws/jobs/" + std::to_string(id);

  std::vector<std::unique_ptr<WsClient>> viewers;
  for (int i = 0; i < 16; ++i) {
    viewers.push_back(std::make_unique<WsClient>());
    ASSERT_FALSE(viewers.back()->connect(port, stream)) << "viewer " << i;
    ASSERT_EQ(viewers.back()->handshake_status(), 101) << "viewer " << i;
    const auto hello = viewers.back()->read_text(10s);  // the server has registered it
    ASSERT_TRUE(hello.has_value()) << "viewer " << i;
    EXPECT_EQ((*hello)["type"], "hello");
  }
  {
    WsClient extra;
    EXPECT_TRUE(extra.connect(port, stream));
    EXPECT_EQ(extra.handshake_status(), 429);
  }
  expect_healthy(port);
  // Other jobs have their own budget.
  const std::int64_t other = id_of(create_job(port, eval_config({{"episodes", 1}})));
  {
    WsClient ws;
    ASSERT_FALSE(ws.connect(port, "/ws/jobs/" + std::to_string(other)));
    EXPECT_EQ(ws.handshake_status(), 101);
  }
  // A viewer that leaves frees its place.
  viewers.back()->close();
  viewers.pop_back();
  bool admitted = false;
  for (int attempt = 0; attempt < 50 && !admitted; ++attempt) {
    WsClient again;
    if (!again.connect(port, stream) && again.handshake_status() == 101) admitted = true;
    else std::this_thread::sleep_for(50ms);
  }
  EXPECT_TRUE(admitted);
  // Unknown streams.
  {
    WsClient ws;
    EXPECT_TRUE(ws.connect(port, "/ws/jobs/99999"));
    EXPECT_EQ(ws.handshake_status(), 404);
  }
  {
    WsClient ws;
    EXPECT_TRUE(ws.connect(port, "/ws/nope"));
    EXPECT_EQ(ws.handshake_status(), 404);
  }
  viewers.clear();
  expect_healthy(port);
}

// --- 5. the live stream -------------------------------------------------------------------

TEST_F(ServerTest, StreamFramesAndMetricsMatchTheStore) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const std::int64_t id =
      id_of(create_job(port, eval_config({{"episodes", 12}, {"steps_per_s", 60}, {"stream_fps", 30}})));
  ASSERT_GT(id, 0);

  WsClient ws;
  ASSERT_FALSE(ws.connect(port, "/ws/jobs/" + std::to_string(id)));
  ASSERT_EQ(ws.handshake_status(), 101);
  const auto hello = ws.read_text(10s);
  ASSERT_TRUE(hello.has_value());
  ASSERT_EQ((*hello)["type"], "hello") << hello->dump();
  EXPECT_EQ(id_of((*hello)["job"]), id);

  std::vector<json> ws_metrics;
  std::map<std::string, int> decoded;  // stream -> frames decoded
  int frames = 0, logs = 0;
  json final_job;
  const double wall_start = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  const auto end = Clock::now() + 60s;
  while (Clock::now() < end && final_job.is_null()) {
    beast::error_code ec;
    const auto m = ws.read(10s, &ec);
    ASSERT_TRUE(m.has_value()) << "stream ended: " << ec.message();
    if (m->binary) {
      ++frames;
      ASSERT_GE(m->data.size(), 2u);
      const std::size_t h = static_cast<unsigned char>(m->data[0]);
      ASSERT_LT(h + 1, m->data.size());
      const json header = json::parse(m->data.substr(1, h), nullptr, false);
      ASSERT_TRUE(header.is_object()) << m->data.substr(1, h);
      ASSERT_TRUE(header.contains("stream") && header.contains("t") && header.contains("width") && header.contains("height"))
          << header.dump();
      EXPECT_TRUE(header.contains("step") && header.contains("episode")) << header.dump();
      EXPECT_NEAR(header["t"].get<double>(), wall_start, 120.0);
      const std::string stream = header["stream"];
      if (decoded[stream] < 3) {
        const std::vector<unsigned char> jpeg(m->data.begin() + static_cast<std::ptrdiff_t>(h) + 1, m->data.end());
        ASSERT_GE(jpeg.size(), 4u);
        EXPECT_EQ(jpeg[0], 0xFF);
        EXPECT_EQ(jpeg[1], 0xD8);
        const cv::Mat image = cv::imdecode(jpeg, cv::IMREAD_UNCHANGED);
        ASSERT_FALSE(image.empty()) << stream << " frame does not decode";
        EXPECT_EQ(image.cols, header["width"].get<int>()) << stream;
        EXPECT_EQ(image.rows, header["height"].get<int>()) << stream;
        if (stream == "rgb" || stream == "depth" || stream == "goal_mask") {
          EXPECT_EQ(image.cols, 64) << stream;
          EXPECT_EQ(image.rows, 64) << stream;
        }
        ++decoded[stream];
      }
      continue;
    }
    const json msg = m->text_json();
    ASSERT_TRUE(msg.is_object()) << m->data;
    const std::string type = msg.value("type", "");
    if (type == "metric") {
      ws_metrics.push_back(msg["metric"]);
    } else if (type == "log") {
      ++logs;
      EXPECT_TRUE(msg["line"].is_string());
    } else if (type == "state") {
      EXPECT_EQ(id_of(msg["job"]), id);
      const std::string state = msg["job"].value("state", "");
      if (state != "running" && state != "queued") final_job = msg["job"];
    } else {
      ADD_FAILURE() << "unexpected message " << m->data;
    }
  }
  ASSERT_FALSE(final_job.is_null()) << "no final state message";
  EXPECT_EQ(final_job["state"], "succeeded") << final_job.dump();
  EXPECT_EQ(final_job["exit_status"], 0);
  for (const char* s : {"rgb", "depth", "goal_mask", "map"}) EXPECT_GT(decoded[s], 0) << "no " << s << " frames";
  EXPECT_GT(frames, 8);
  ASSERT_FALSE(ws_metrics.empty());

  // What the viewer saw equals the store from its first metric on: no gaps, no duplicates.
  std::int64_t first_seq = ws_metrics.front()["seq"];
  for (std::size_t i = 1; i < ws_metrics.size(); ++i)
    EXPECT_GT(ws_metrics[i]["seq"].get<std::int64_t>(), ws_metrics[i - 1]["seq"].get<std::int64_t>());
  std::vector<json> ws_episodes, store_episodes, store_all;
  json last_summary;
  for (const auto& m : ws_metrics) {
    if (m["kind"] == "episode") ws_episodes.push_back(m);
    if (m["kind"] == "summary") last_summary = m;
  }
  for (const auto& m : metrics(port, id, "?kind=episode"))
    if (m["seq"].get<std::int64_t>() >= first_seq) store_episodes.push_back(m);
  for (const auto& m : metrics(port, id, "?since=" + std::to_string(first_seq - 1))) store_all.push_back(m);
  EXPECT_GE(ws_episodes.size(), 6u) << "the viewer saw only " << ws_episodes.size() << " of 12 episodes";
  EXPECT_EQ(ws_episodes, store_episodes);
  EXPECT_EQ(ws_metrics, store_all);
  for (const auto& m : store_episodes) {
    EXPECT_EQ(m["kind"], "episode");
    for (const char* k : {"episode_id", "scene_id", "success", "spl", "soft_spl", "steps"})
      EXPECT_TRUE(m["values"].contains(k)) << k << " missing: " << m.dump();
  }
  EXPECT_EQ(metrics(port, id, "?kind=episode").size(), 12u);

  // The job's summary is the last summary metric.
  ASSERT_TRUE(last_summary.is_object());
  const json job = get_job(port, id);
  EXPECT_EQ(job["state"], "succeeded");
  EXPECT_EQ(job["summary"], last_summary["values"]);
  EXPECT_EQ(final_job["summary"], last_summary["values"]);
  EXPECT_EQ(job["summary"].value("episodes", 0), 12);
  const auto stored_summaries = metrics(port, id, "?kind=summary");
  ASSERT_FALSE(stored_summaries.empty());
  EXPECT_EQ(stored_summaries.back(), last_summary);

  // next / since paging.
  const auto page = get(port, "/api/jobs/" + std::to_string(id) + "/metrics?since=" + std::to_string(first_seq));
  ASSERT_EQ(page.status, 200);
  const json pj = page.body_json();
  ASSERT_FALSE(pj["metrics"].empty());
  EXPECT_EQ(pj["metrics"].front()["seq"].get<std::int64_t>(), first_seq + 1);
  EXPECT_EQ(pj["next"], pj["metrics"].back()["seq"]);
  const auto log = get(port, "/api/jobs/" + std::to_string(id) + "/log");
  EXPECT_EQ(log.status, 200);
  EXPECT_NE(log.body.find("finished"), std::string::npos) << log.body;
  EXPECT_GT(logs, 0);
}

// --- 6. a worker killed with SIGKILL ------------------------------------------------------

TEST_F(ServerTest, KilledWorkerFailsItsJobOnly) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const std::int64_t id =
      id_of(create_job(port, eval_config({{"episodes", 30}, {"steps_per_s", 10}, {"stream_fps", 10}})));
  ASSERT_GT(id, 0);

  WsClient ws;
  ASSERT_FALSE(ws.connect(port, "/ws/jobs/" + std::to_string(id)));
  std::vector<json> seen;
  int episodes_seen = 0;
  const auto end = Clock::now() + 30s;
  while (Clock::now() < end && (episodes_seen < 1 || seen.size() < 5)) {
    const auto m = ws.read_text(10s);
    ASSERT_TRUE(m.has_value()) << "stream ended";
    if ((*m)["type"] == "metric") {
      seen.push_back((*m)["metric"]);
      episodes_seen += (*m)["metric"]["kind"] == "episode";
    }
  }
  ASSERT_GE(episodes_seen, 1);
  const auto pids = worker_pids(data_, id);
  ASSERT_EQ(pids.size(), 1u) << "expected one worker for job " << id;
  ASSERT_EQ(::kill(pids[0], SIGKILL), 0);

  json failed;
  const auto end2 = Clock::now() + 30s;
  while (Clock::now() < end2 && failed.is_null()) {
    const auto m = ws.read_text(10s);
    ASSERT_TRUE(m.has_value()) << "stream ended before the failure";
    if ((*m)["type"] == "metric") seen.push_back((*m)["metric"]);
    if ((*m)["type"] == "state" && (*m)["job"]["state"] != "running") failed = (*m)["job"];
  }
  ASSERT_FALSE(failed.is_null());
  EXPECT_EQ(failed["state"], "failed") << failed.dump();
  const json job = get_job(port, id);
  EXPECT_EQ(job["state"], "failed") << job.dump();
  EXPECT_EQ(job["exit_status"], 137) << job.dump();
  ASSERT_TRUE(job["error"].is_string()) << job.dump();
  EXPECT_NE(job["error"].get<std::string>().find("signal 9"), std::string::npos) << job.dump();
  EXPECT_TRUE(job["finished_at"].is_string());
  EXPECT_TRUE(wait_gone(pids[0], 5s));
  expect_healthy(port);
  EXPECT_EQ(get(port, "/api/health").body_json()["jobs_running"], 0);

  // Every metric the viewer saw is in the store, as it was seen.
  std::map<std::int64_t, json> stored;
  for (const auto& m : metrics(port, id)) stored[m["seq"].get<std::int64_t>()] = m;
  for (const auto& m : seen) {
    const auto it = stored.find(m["seq"].get<std::int64_t>());
    ASSERT_NE(it, stored.end()) << "metric not in the store: " << m.dump();
    EXPECT_EQ(it->second, m);
  }

  // The server goes on running jobs.
  const std::int64_t next = id_of(create_job(port, eval_config({{"episodes", 3}})));
  const json done = wait_for_state(port, next, "succeeded");
  EXPECT_EQ(done["exit_status"], 0);
  EXPECT_EQ(metrics(port, next, "?kind=episode").size(), 3u);
  EXPECT_EQ(get_job(port, id)["state"], "failed");
}

// --- 7. restarts --------------------------------------------------------------------------

TEST_F(ServerTest, HistorySurvivesCleanRestart) {
  json before_jobs;
  std::map<std::int64_t, json> before_metrics;
  std::int64_t a = 0, b = 0, running = 0;
  {
    Server server(data_);
    ASSERT_TRUE(server.start()) << server.output();
    const int port = server.port();
    a = id_of(create_job(port, eval_config({{"episodes", 3}})));
    b = id_of(create_job(port, eval_config({{"episodes", 2}, {"agent", "random"}})));
    wait_for_state(port, a, "succeeded");
    wait_for_state(port, b, "finished");
    running = id_of(create_job(port, eval_config({{"episodes", 30}, {"steps_per_s", 10}, {"stream_fps", 5}})));
    wait_for_state(port, running, "running");
    const auto end = Clock::now() + 20s;
    while (Clock::now() < end && metrics(port, running).empty()) std::this_thread::sleep_for(50ms);
    ASSERT_FALSE(metrics(port, running).empty());
    before_jobs = get(port, "/api/jobs").body_json()["jobs"];
    for (auto id : {a, b}) before_metrics[id] = metrics(port, id);
    ASSERT_FALSE(before_metrics[a].empty());

    // SIGTERM: the running job is stopped gracefully and the server exits 0.
    server.signal(SIGTERM);
    const auto status = server.wait_exit(30s);
    ASSERT_TRUE(status.has_value()) << "the server did not stop: " << server.output();
    EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0) << "wait status " << *status << "\n" << server.output();
    EXPECT_TRUE(worker_pids(data_).empty()) << "a worker outlived the clean stop";
  }
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const json after_jobs = get(port, "/api/jobs").body_json()["jobs"];
  ASSERT_EQ(after_jobs.size(), 3u) << after_jobs.dump();
  EXPECT_EQ(id_of(after_jobs[0]), running);
  EXPECT_EQ(after_jobs[0]["state"], "stopped") << after_jobs[0].dump();
  EXPECT_EQ(after_jobs[0]["exit_status"], 0) << after_jobs[0].dump();
  EXPECT_TRUE(after_jobs[0]["error"].is_null()) << after_jobs[0].dump();
  EXPECT_EQ(after_jobs[1], before_jobs[1]);
  EXPECT_EQ(after_jobs[2], before_jobs[2]);
  EXPECT_EQ(after_jobs[2]["state"], "succeeded");
  for (auto id : {a, b}) EXPECT_EQ(metrics(port, id), before_metrics[id]) << "job " << id;
  EXPECT_FALSE(get(port, "/api/jobs/" + std::to_string(a) + "/log").body.empty());

  // New ids continue after the old ones.
  const std::int64_t next = id_of(create_job(port, eval_config({{"episodes", 1}})));
  EXPECT_GT(next, running);
  wait_for_state(port, next, "succeeded");
}

TEST_F(ServerTest, JobRunningWhenTheServerDiesIsFailedAfterRestart) {
  std::int64_t done = 0, id = 0;
  std::size_t stored_before = 0;
  {
    Server server(data_);
    ASSERT_TRUE(server.start()) << server.output();
    const int port = server.port();
    done = id_of(create_job(port, eval_config({{"episodes", 2}})));
    wait_for_state(port, done, "succeeded");
    id = id_of(create_job(port, eval_config({{"episodes", 30}, {"steps_per_s", 10}, {"stream_fps", 5}})));
    wait_for_state(port, id, "running");
    const auto end = Clock::now() + 20s;
    while (Clock::now() < end && metrics(port, id).empty()) std::this_thread::sleep_for(50ms);
    stored_before = metrics(port, id).size();
    ASSERT_GT(stored_before, 0u);
    const auto workers = worker_pids(data_, id);
    ASSERT_EQ(workers.size(), 1u);

    server.signal(SIGKILL);
    ASSERT_TRUE(server.wait_exit(10s).has_value());
    // The orphaned worker would run on; end it.
    for (pid_t pid : workers) {
      ::kill(pid, SIGKILL);
      EXPECT_TRUE(wait_gone(pid, 5s));
    }
  }
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const json job = get_job(port, id);
  EXPECT_EQ(job["state"], "failed") << job.dump();
  ASSERT_TRUE(job["error"].is_string()) << job.dump();
  EXPECT_NE(job["error"].get<std::string>().find("the server stopped while the job was running"), std::string::npos)
      << job.dump();
  EXPECT_TRUE(job["finished_at"].is_string()) << job.dump();
  EXPECT_GE(metrics(port, id).size(), stored_before);
  EXPECT_EQ(get_job(port, done)["state"], "succeeded");
  EXPECT_EQ(get(port, "/api/health").body_json()["jobs_running"], 0);
  EXPECT_EQ(del(port, "/api/jobs/" + std::to_string(id)).status, 204);  // a failed job is finished
}

}  // namespace

// --- 7. the segmenter's jobs: train, then stream its masks next to the ground truth -------------

TEST_F(ServerTest, SegmenterTrainsThenItsMasksStreamNextToTheGroundTruth) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  // A real, tiny run: 48 frames generated from two training scenes, 6 steps.
  const auto train_id = id_of(create_kind(port, "train-segmenter",
                                          {{"config_file", ""}, {"dataset", "segmentation/tiny"}, {"dataset_frames", 48},
                                           {"dataset_scenes", "train:2"}, {"steps", 6}, {"batch", 4}, {"threads", 1},
                                           {"dds", false}}));
  ASSERT_GT(train_id, 0);
  const auto trained = wait_for_state_while_progressing(port, train_id, "succeeded");
  ASSERT_EQ(trained["state"], "succeeded") << trained.dump();
  EXPECT_TRUE(fs::exists(data_ / "segmentation" / "tiny" / "index.json"));
  const auto train_metrics = metrics(port, train_id, "?kind=train");
  ASSERT_FALSE(train_metrics.empty());
  EXPECT_EQ(train_metrics.back()["values"]["step"], 6);
  EXPECT_GT(train_metrics.back()["values"]["loss"].get<double>(), 0);
  const auto checkpoint = data_ / "jobs" / std::to_string(train_id) / "latest.pt";
  ASSERT_TRUE(fs::is_regular_file(checkpoint));
  const auto registry = job_checkpoints(port, train_id);
  ASSERT_EQ(registry.size(), 1u) << registry.dump();
  EXPECT_EQ(registry[0]["kind"], "segmenter");
  EXPECT_EQ(registry[0]["job_id"], train_id);
  EXPECT_EQ(fs::path(registry[0]["path"].get<std::string>()), fs::absolute(checkpoint));
  EXPECT_EQ(registry[0]["step"], 6);

  // GoalReacher on the segmenter's goal masks: the stream carries baseline_mask frames.
  const auto goalreacher = fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "goalreacher.pt";
  const auto eval_id = id_of(create_job(
      port, eval_config({{"agent", "goalreacher"}, {"checkpoint", goalreacher.string()}, {"segmenter", checkpoint.string()},
                         {"goal_masks", "predicted"}, {"stream_fps", 30}, {"steps_per_s", 40}, {"envs", 1}})));
  ASSERT_GT(eval_id, 0);
  const auto [headers, final_job] = watch(port, eval_id);
  ASSERT_TRUE(final_job.is_object()) << "no final state";
  EXPECT_EQ(final_job["state"], "succeeded") << final_job.dump();
  // Frames of each (episode, step) go out together; a viewer whose queue is full loses its oldest
  // queued frame, whichever stream it belongs to, so a loaded machine may drop one of a pair.
  std::set<std::pair<std::string, int>> baseline, truth;
  for (const auto& h : headers) {
    const std::pair<std::string, int> key{h.value("episode", ""), h.value("step", -1)};
    if (h["stream"] == "baseline_mask") baseline.insert(key);
    if (h["stream"] == "goal_mask") truth.insert(key);
    if (h["stream"] == "baseline_mask" && h.contains("iou")) {
      EXPECT_GE(h["iou"].get<double>(), 0);
      EXPECT_LE(h["iou"].get<double>(), 1);
    }
  }
  EXPECT_GT(baseline.size(), 0u);
  std::size_t paired = 0;
  for (const auto& k : baseline) paired += truth.count(k);
  EXPECT_GE(paired, 9 * std::max(baseline.size(), truth.size()) / 10)
      << "every live frame pairs the prediction with the ground truth (" << baseline.size() << " baseline, "
      << truth.size() << " ground truth, " << paired << " paired)";
  EXPECT_TRUE(final_job["summary"].contains("goal_mask_iou")) << final_job.dump();

  // Without a segmenter, goal_masks "predicted" is a clear error of the job.
  const auto bad = id_of(create_job(port, eval_config({{"agent", "goalreacher"}, {"checkpoint", goalreacher.string()},
                                                       {"goal_masks", "predicted"}})));
  EXPECT_EQ(wait_for_state(port, bad, "failed", 60s)["state"], "failed");
  const auto log = get(port, "/api/jobs/" + std::to_string(bad) + "/log");
  EXPECT_NE(log.body.find("needs a segmenter checkpoint"), std::string::npos) << log.body;

  // A stop confidence of 1 reaches the agent: no stop passes, so every episode runs to the limit.
  const auto unsure = id_of(create_job(port, eval_config({{"agent", "goalreacher"}, {"checkpoint", goalreacher.string()},
                                                          {"stop_confidence", 1.0}})));
  const auto unsure_job = wait_for_state_while_progressing(port, unsure, "succeeded");
  ASSERT_EQ(unsure_job["state"], "succeeded") << unsure_job.dump();
  EXPECT_EQ(unsure_job["summary"]["success"], 0.0) << unsure_job.dump();
  EXPECT_EQ(unsure_job["summary"]["steps"], 64) << "the ObjectGoal task's step limit: " << unsure_job.dump();

  // mIoU on follower trajectories, with the colour-only floor next to it.
  const auto miou_id = id_of(create_kind(port, "eval-segmenter",
                                         {{"checkpoint", checkpoint.string()}, {"scenes", "val:1"}, {"episodes", 2},
                                          {"threads", 1}, {"stream_fps", 30}, {"dds", false}}));
  const auto [miou_headers, miou_job] = watch(port, miou_id);
  ASSERT_TRUE(miou_job.is_object());
  EXPECT_EQ(miou_job["state"], "succeeded") << miou_job.dump();
  const auto& s = miou_job["summary"];
  for (const char* k : {"miou_goal", "miou_all", "colour_miou_goal", "frames"}) EXPECT_TRUE(s.contains(k)) << s.dump();
  EXPECT_GT(s["frames"].get<int>(), 0);
  EXPECT_FALSE(miou_headers.empty());
  EXPECT_EQ(metrics(port, miou_id, "?kind=segmentation").size(), 1u);
}

// --- 8. GoalReacher training as a job: frames, curves, DDS, and its checkpoints registered -------

TEST_F(ServerTest, GoalReacherTrainingStreamsCurvesAndTelemetryAndRegistersItsCheckpoint) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const int domain = 100 + static_cast<int>(std::random_device{}() % 100);  // parallel runs do not meet
  // A real DDS subscriber on the train topic, started before the job (job 1 of a fresh data folder).
  const fs::path echo_file = dir_.path / "train.jsonl";
  FILE* subscriber = start_telemetry_echo(
      "--domain " + std::to_string(domain) + " --job 1 --topic train --count 2 --timeout 120", echo_file.string());
  ASSERT_NE(subscriber, nullptr);

  // Both phases, tiny: 3 DAgger updates then 3 PPO updates of 2 environments x 16 steps.
  const auto id = id_of(create_kind(port, "train-goalreacher",
                                    {{"envs", 2}, {"rollout_steps", 16}, {"dagger_steps", 96}, {"ppo_steps", 96},
                                     {"threads", 1}, {"stream_fps", 30}, {"dds", true}, {"dds_domain", domain},
                                     {"dds_linger_s", 60}}));  // the job is shorter than discovery may be
  ASSERT_EQ(id, 1);
  std::vector<json> texts;
  const auto [headers, final_job] = watch(port, id, &texts);
  ASSERT_TRUE(final_job.is_object()) << "no final state";
  ASSERT_EQ(final_job["state"], "succeeded") << final_job.dump() << get(port, "/api/jobs/1/log").body;
  EXPECT_FALSE(headers.empty()) << "the job streams live frames of environment 0";

  const auto curves = metrics(port, id, "?kind=train");
  ASSERT_EQ(curves.size(), 6u);
  EXPECT_EQ(curves.front()["values"]["phase"], "dagger");
  EXPECT_EQ(curves.back()["values"]["phase"], "ppo");
  EXPECT_EQ(curves.back()["step"], 192);
  for (const char* k : {"policy_loss", "value_loss", "entropy", "steps_per_s", "success", "spl"})
    EXPECT_TRUE(curves.back()["values"].contains(k)) << k;
  EXPECT_FALSE(metrics(port, id, "?kind=episode").empty());

  // The checkpoint: announced on the stream, in the registry, and good for an eval job.
  const auto latest = fs::absolute(data_ / "jobs" / "1" / "latest.pt");
  ASSERT_TRUE(fs::is_regular_file(latest));
  int announced = 0;
  for (const auto& t : texts)
    if (t.value("type", "") == "checkpoint") {
      ++announced;
      EXPECT_EQ(fs::path(t["checkpoint"]["path"].get<std::string>()), latest);
    }
  EXPECT_GE(announced, 1);
  const auto registry = job_checkpoints(port, id);
  ASSERT_EQ(registry.size(), 1u) << "latest.pt written again keeps one row: " << registry.dump();
  EXPECT_EQ(registry[0]["job_id"], id);
  EXPECT_EQ(registry[0]["kind"], "goalreacher");
  EXPECT_EQ(fs::path(registry[0]["path"].get<std::string>()), latest);
  EXPECT_EQ(registry[0]["step"], 192);
  EXPECT_EQ(registry[0]["metrics"]["phase"], "ppo");
  const auto eval_id = id_of(create_job(
      port, eval_config({{"agent", "goalreacher"}, {"checkpoint", registry[0]["path"]}, {"episodes", 2}})));
  EXPECT_EQ(wait_for_state_while_progressing(port, eval_id, "succeeded")["state"], "succeeded");

  // The train topic reached the subscriber, one sample per update.
  EXPECT_EQ(pclose(subscriber), 0);
  std::vector<json> samples;
  std::ifstream in(echo_file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) samples.push_back(json::parse(line, nullptr, false));
  ASSERT_EQ(samples.size(), 2u) << "the subscriber said: " << read_text(echo_file.string() + ".err")
                               << "\nthe job's DDS status: " << metrics(port, id, "?kind=status").dump()
                               << "\nthe job's log: " << get(port, "/api/jobs/1/log").body;
  EXPECT_EQ(samples[0]["topic"], "rt/segnav/1/train");
  EXPECT_EQ(samples[0]["step"], 32);
  EXPECT_EQ(samples[1]["step"], 64);

  // Deleting the job removes its folder and its registry rows.
  EXPECT_EQ(del(port, "/api/jobs/1").status, 204);
  EXPECT_FALSE(fs::exists(latest));
  EXPECT_TRUE(job_checkpoints(port, 1).empty());
}

// --- 8b. L-sTDE: training as a job, then evaluated live with its layout panel and DDS topic -----

TEST_F(ServerTest, LstdeTrainsThenStreamsItsLayoutReadingLiveAndOnDds) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const int domain = 100 + static_cast<int>(std::random_device{}() % 100);
  // Setting III, tiny: 2 DAgger updates of 2 environments x 16 steps, half the episodes masked, the
  // layout prior counted over 2 training scenes.
  const auto id = id_of(create_kind(port, "train-lstde",
                                    {{"config_file", ""}, {"setting", "III"}, {"prior_scenes", "train:2"}, {"envs", 2}, {"rollout_steps", 16},
                                     {"dagger_steps", 64}, {"ppo_steps", 0}, {"threads", 1}, {"stream_fps", 30}}));
  const json trained = wait_for_state_while_progressing(port, id, "finished");
  ASSERT_EQ(trained["state"], "succeeded") << trained.dump() << get(port, "/api/jobs/" + std::to_string(id) + "/log").body;
  const auto registry = job_checkpoints(port, id);
  ASSERT_EQ(registry.size(), 1u) << registry.dump();
  EXPECT_EQ(registry[0]["kind"], "lstde");
  EXPECT_EQ(metrics(port, id, "?kind=train").size(), 2u);

  // The checkpoint navigating with sTDE at epsilon 0 (active wherever the layout gap is positive),
  // a real DDS subscriber on the layout topic. The layout topic is best effort, so the job waits for
  // the subscriber to match before its first step (dds_wait_s).
  const fs::path echo_file = dir_.path / "layout.jsonl";
  const auto eval_id = id + 1;
  FILE* subscriber = start_telemetry_echo("--domain " + std::to_string(domain) + " --job " + std::to_string(eval_id) +
                                              " --topic layout --count 3 --timeout 240",
                                          echo_file.string());
  ASSERT_NE(subscriber, nullptr);
  const auto created = id_of(create_job(
      port, eval_config({{"agent", "lstde"}, {"checkpoint", registry[0]["path"]}, {"task", "objectnav"}, {"episodes", 3},
                         {"navigate", "stde"}, {"epsilon", 0.0}, {"stream_fps", 30}, {"steps_per_s", 200},
                         {"dds", true}, {"dds_domain", domain}, {"dds_wait_s", 60}})));
  ASSERT_EQ(created, eval_id);
  const json done = wait_for_state_while_progressing(port, eval_id, "finished");
  const std::string eval_log = get(port, "/api/jobs/" + std::to_string(eval_id) + "/log").body;
  ASSERT_EQ(done["state"], "succeeded") << eval_log;
  EXPECT_NE(eval_log.find("DDS: a subscriber matched after"), std::string::npos) << eval_log;
  const auto layout = metrics(port, eval_id, "?kind=layout");
  ASSERT_FALSE(layout.empty()) << "the layout panel's readings are streamed and stored";
  bool positive_gap = false, active = false;
  for (const auto& m : layout) {
    const auto& v = m["values"];
    ASSERT_TRUE(v["goal_row"].is_object()) << v.dump();
    double sum = 0;
    for (const auto& [name, w] : v["goal_row"].items()) sum += w.get<double>();
    EXPECT_GT(sum, 0.5) << "the goal row holds the goal categories and every category above 1 %: " << v.dump();
    EXPECT_LE(sum, 1.0 + 1e-9);
    EXPECT_TRUE(v["goal_row"].contains(v["goal"].get<std::string>())) << v.dump();
    positive_gap |= v["gap"].get<double>() > 0;
    active |= v["stde_active"].get<bool>();
    EXPECT_EQ(v["stde_active"].get<bool>(), v["gap"].get<double>() > 0) << v.dump();
    // a's and a-bar's action distributions, each summing to 1 over the same actions
    for (const char* which : {"a", "abar"}) {
      ASSERT_EQ(v[which].size(), 4u) << which << ": " << v.dump();
      double total = 0;
      for (const auto& [name, p] : v[which].items()) total += p.get<double>();
      EXPECT_NEAR(total, 1.0, 1e-6) << which;
      EXPECT_TRUE(v[which].contains("forward")) << v.dump();
    }
  }
  EXPECT_TRUE(positive_gap) << "new views with the goal's co-detected categories move the layout";
  EXPECT_TRUE(active);
  EXPECT_TRUE(metrics(port, eval_id, "?kind=summary").back()["values"].contains("mean_layout_gap"));

  EXPECT_EQ(pclose(subscriber), 0) << read_text(echo_file.string() + ".err");
  std::vector<json> samples;
  std::ifstream in(echo_file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty()) samples.push_back(json::parse(line, nullptr, false));
  ASSERT_EQ(samples.size(), 3u) << read_text(echo_file.string() + ".err");
  EXPECT_EQ(samples[0]["topic"], "rt/segnav/" + std::to_string(eval_id) + "/layout");
  EXPECT_EQ(samples[0]["goal_row"].size(), 42u);
  EXPECT_TRUE(samples[0]["layout_gap"].is_number());
  EXPECT_EQ(samples[0]["action_probs"].size(), 4u);
  EXPECT_EQ(samples[0]["counterfactual_probs"].size(), 4u);
}

// --- 8b. A downstream 3D task as a job: datasets generated under DATA, curves, a checkpoint ------

TEST_F(ServerTest, DownstreamTrainsOnTheShippedEncoderWithValCurvesAndRegistersItsCheckpoint) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto encoder = fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "sac_pointgoal.pt";
  // A wrong task is refused at the door, naming the field.
  const auto refused = post(port, "/api/jobs", {{"kind", "train-downstream"}, {"config", {{"task", "segmentation"}}}});
  expect_error(refused, 400, "config.task");
  const auto id = id_of(create_kind(port, "train-downstream",
                                    {{"task", "depth"}, {"init", "pretrained"}, {"encoder", encoder.string()},
                                     {"steps", 20}, {"batch", 4}, {"eval_every", 10}, {"resolution", 32},
                                     {"train_samples", 16}, {"val_samples", 8}, {"threads", 1}, {"dds", false}}));
  const json done = wait_for_state_while_progressing(port, id, "finished");
  ASSERT_EQ(done["state"], "succeeded") << done.dump() << get(port, "/api/jobs/" + std::to_string(id) + "/log").body;
  EXPECT_TRUE(fs::exists(data_ / "downstream" / "geometry_train" / "index.json"));
  EXPECT_TRUE(fs::exists(data_ / "downstream" / "geometry_val" / "index.json"));
  const auto train = metrics(port, id, "?kind=train");
  ASSERT_FALSE(train.empty());
  EXPECT_EQ(train.back()["values"]["step"], 20);
  int val_points = 0;
  for (const auto& m : train) val_points += m["values"].contains("val_abs_rel") ? 1 : 0;
  EXPECT_EQ(val_points, 2) << "one periodic pass at step 10 and the final one";
  const auto summary = metrics(port, id, "?kind=summary");
  ASSERT_EQ(summary.size(), 1u);
  EXPECT_GT(summary[0]["values"]["abs_rel"].get<double>(), 0);
  EXPECT_EQ(summary[0]["values"]["val_samples"], 8);
  const auto registry = job_checkpoints(port, id);
  ASSERT_EQ(registry.size(), 1u) << registry.dump();
  EXPECT_EQ(registry[0]["kind"], "downstream");
  EXPECT_TRUE(fs::is_regular_file(registry[0]["path"].get<std::string>()));
}

// --- 8b. SAC PointGoal: a learner with worker and evaluator processes as a job ------------------

TEST_F(ServerTest, SacTrainsWithWorkerProcessesStreamingCurvesFramesEpisodesAndDds) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const int domain = 100 + static_cast<int>(std::random_device{}() % 100);
  const fs::path echo_file = dir_.path / "sac_train.jsonl";
  FILE* subscriber = start_telemetry_echo(
      "--domain " + std::to_string(domain) + " --job 1 --topic train --count 1 --timeout 180", echo_file.string());
  ASSERT_NE(subscriber, nullptr);
  // A tiny network on 16 x 16 frames, 2 training scenes, 2 evaluation scenes x 2 short episodes.
  const fs::path config = dir_.path / "sac_tiny.json";
  std::ofstream(config) << json{
      {"model", {{"base_channels", 4}, {"groups", 2}, {"temporal_channels", 8}, {"sensor_hidden", 16},
                 {"fusion_dim", 16}, {"head_hidden", 16}}},
      {"sac", {{"batch_size", 8}, {"learning_starts", 64}, {"replay_capacity", 5000}}},
      {"train", {{"envs_per_worker", 2}, {"chunk_steps", 4}, {"scenes", "train:2"}, {"eval_scenes", "val:2"},
                 {"eval_episodes_per_scene", 2}, {"push_every", 5}, {"log_every", 10}, {"timeout_s", 20}}},
      {"task", {{"width", 16}, {"height", 16}, {"max_steps", 30}}}}.dump();
  const auto id = id_of(create_kind(port, "train-sac",
                                    {{"config_file", config.string()}, {"workers", 1}, {"evaluators", 1},
                                     {"updates", 300}, {"client_steps_per_s", 0}, {"threads", 1}, {"stream_fps", 30},
                                     {"dds", true}, {"dds_domain", domain}, {"dds_linger_s", 60}}));
  ASSERT_EQ(id, 1);
  const auto [headers, final_job] = watch(port, id);
  ASSERT_TRUE(final_job.is_object()) << "no final state";
  ASSERT_EQ(final_job["state"], "succeeded") << final_job.dump() << get(port, "/api/jobs/1/log").body;
  const auto curves = metrics(port, id, "?kind=train");
  ASSERT_FALSE(curves.empty());
  EXPECT_EQ(curves.back()["values"]["updates"], 300);
  for (const char* k : {"critic_loss", "actor_loss", "alpha", "return", "success", "spl", "eval_spl", "updates_per_s",
                        "env_steps_per_s", "worker_steps_per_s", "transport_fraction"})
    EXPECT_TRUE(curves.back()["values"].contains(k)) << k;
  EXPECT_FALSE(metrics(port, id, "?kind=episode").empty()) << "the workers' training episodes";
  EXPECT_FALSE(metrics(port, id, "?kind=evaluation").empty()) << "the evaluation agent's episodes";
  int rgb = 0;
  for (const auto& h : headers) rgb += h["stream"] == "rgb";
  EXPECT_GT(rgb, 0) << "frames of the worker's environment 0";
  const auto registry = job_checkpoints(port, id);
  ASSERT_FALSE(registry.empty());
  EXPECT_EQ(registry.back()["kind"], "sac");
  const auto log = get(port, "/api/jobs/1/log").body;
  EXPECT_NE(log.find("worker"), std::string::npos) << log;
  EXPECT_NE(log.find("evaluator"), std::string::npos) << log;
  EXPECT_NE(log.find("joined (pid"), std::string::npos) << log;
  EXPECT_EQ(pclose(subscriber), 0);
  std::ifstream in(echo_file);
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << "no train sample on DDS";
  EXPECT_EQ(json::parse(line)["topic"], "rt/segnav/1/train");
}

// --- 9. SegDT: offline training as a job, then SegDT evaluated live beside the baseline --------

TEST_F(ServerTest, SegDTTrainsOfflineThenStreamsItsPredictedMaskBesideTheBaseline) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const int domain = 100 + static_cast<int>(std::random_device{}() % 100);
  const fs::path echo_file = dir_.path / "segdt_train.jsonl";
  FILE* subscriber = start_telemetry_echo(
      "--domain " + std::to_string(domain) + " --job 1 --topic train --count 1 --timeout 180", echo_file.string());
  ASSERT_NE(subscriber, nullptr);

  // A real, tiny run: 4 follower episodes recorded on two training scenes, 4 steps of 2 windows,
  // from the shipped segmenter.
  const auto segmenter = fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "segmenter.pt";
  const auto config = fs::path(SEGNAV_SOURCE_DIR) / "models" / "configs" / "segdt.json";
  const auto id = id_of(create_kind(port, "train-segdt",
                                    {{"config_file", config.string()}, {"dataset", "trajectories/tiny"},
                                     {"dataset_teacher", "spf"}, {"dataset_episodes", 4}, {"dataset_scenes", "train:2"},
                                     {"segmenter", segmenter.string()}, {"steps", 4}, {"batch", 2}, {"threads", 1},
                                     {"dds", true}, {"dds_domain", domain},
                                     {"dds_linger_s", 60}}));  // the job is shorter than discovery may be
  ASSERT_EQ(id, 1);
  const auto [headers, final_job] = watch(port, id);
  ASSERT_TRUE(final_job.is_object()) << "no final state";
  ASSERT_EQ(final_job["state"], "succeeded") << final_job.dump() << get(port, "/api/jobs/1/log").body;
  EXPECT_TRUE(fs::exists(data_ / "trajectories" / "tiny" / "index.json"));
  const auto curves = metrics(port, id, "?kind=train");
  ASSERT_FALSE(curves.empty());
  EXPECT_EQ(curves.back()["values"]["step"], 4);
  for (const char* k : {"action_loss", "value_loss", "segmentation_loss", "action_accuracy", "goal_iou", "learning_rate"})
    EXPECT_TRUE(curves.back()["values"].contains(k)) << k;
  int predicted = 0, truth = 0;
  for (const auto& h : headers) {
    predicted += h["stream"] == "predicted_mask";
    truth += h["stream"] == "goal_mask";
  }
  EXPECT_GT(predicted, 0) << "training frames stream with the predicted goal mask";
  EXPECT_EQ(predicted, truth);
  const auto registry = job_checkpoints(port, id);
  ASSERT_EQ(registry.size(), 1u) << registry.dump();
  EXPECT_EQ(registry[0]["kind"], "segdt");
  EXPECT_EQ(registry[0]["step"], 4);
  EXPECT_EQ(pclose(subscriber), 0);
  std::ifstream in(echo_file);
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << "no train sample on DDS";
  EXPECT_EQ(json::parse(line)["topic"], "rt/segnav/1/train");

  // The trained checkpoint evaluated on its own masks, the shipped segmenter alongside: both
  // masks stream with their IoU, and every episode reports both.
  const auto eval_id = id_of(create_job(
      port, eval_config({{"agent", "segdt"}, {"checkpoint", registry[0]["path"]}, {"goal_masks", "predicted"},
                         {"segmenter", segmenter.string()}, {"stream_fps", 30}, {"steps_per_s", 40}, {"envs", 1}})));
  const auto [eval_headers, eval_job] = watch(port, eval_id);
  ASSERT_TRUE(eval_job.is_object());
  ASSERT_EQ(eval_job["state"], "succeeded") << eval_job.dump();
  int predicted_frames = 0, baseline_frames = 0, rgb_frames = 0;
  for (const auto& h : eval_headers) {
    predicted_frames += h["stream"] == "predicted_mask";
    baseline_frames += h["stream"] == "baseline_mask";
    rgb_frames += h["stream"] == "rgb";
    if ((h["stream"] == "predicted_mask" || h["stream"] == "baseline_mask") && h.contains("iou")) {
      EXPECT_GE(h["iou"].get<double>(), 0);
      EXPECT_LE(h["iou"].get<double>(), 1);
    }
  }
  EXPECT_GT(predicted_frames, 0);
  EXPECT_EQ(predicted_frames, rgb_frames) << "every live frame carries SegDT's mask";
  EXPECT_EQ(baseline_frames, rgb_frames) << "and the baseline's";

  // Each kept step stores both predicted masks (run lengths over the 64 x 64 frame), so that a
  // video shows them beside the RGB with their IoU.
  const auto kept = get(port, "/api/jobs/" + std::to_string(eval_id) + "/trajectories").body_json()["trajectories"];
  ASSERT_FALSE(kept.empty());
  const auto stored = get(port, "/api/jobs/" + std::to_string(eval_id) + "/trajectory?episode=" +
                                    kept[0]["episode_id"].get<std::string>()).body_json();
  for (const char* key : {"predicted_mask", "baseline_mask"}) {
    ASSERT_EQ(stored[key].size(), stored["poses"].size()) << key;
    for (const auto& runs : stored[key]) {
      long long pixels = 0;
      for (const auto& n : runs) pixels += n.get<long long>();
      ASSERT_EQ(pixels, 64 * 64) << key;
    }
  }
  const auto video = post(port, "/api/jobs", {{"kind", "render-video"},
                                              {"config", {{"job", eval_id}, {"episode", kept[0]["episode_id"]},
                                                          {"layout", "rgb,predicted_mask,baseline_mask,map"}, {"dds", false}}}});
  ASSERT_EQ(video.status, 201) << describe(video);
  EXPECT_EQ(wait_for_state(port, id_of(video.body_json()), "succeeded", 60s)["state"], "succeeded");
  EXPECT_EQ(metrics(port, id_of(video.body_json()), "?kind=video")[0]["values"]["frames"], stored["poses"].size());

  // The online phase from that checkpoint, on the shipped RNN's rollouts: curves with the PPO loss
  // and the training episodes' success, frames with the predicted mask, both models' checkpoints.
  const auto teacher = fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "goalreacher.pt";
  const auto online_id = id_of(create_kind(port, "train-segdt",
                                           {{"phase", "online"}, {"config_file", config.string()},
                                            {"init", registry[0]["path"]}, {"teacher_checkpoint", teacher.string()},
                                            {"segmenter", segmenter.string()}, {"updates", 2}, {"envs", 2},
                                            {"rollout_steps", 8}, {"threads", 1}}));
  const auto [online_headers, online_job] = watch(port, online_id);
  ASSERT_TRUE(online_job.is_object());
  ASSERT_EQ(online_job["state"], "succeeded") << online_job.dump() << get(port, "/api/jobs/" + std::to_string(online_id) + "/log").body;
  const auto online_curves = metrics(port, online_id, "?kind=train");
  ASSERT_EQ(online_curves.size(), 2u);
  EXPECT_EQ(online_curves.back()["values"]["phase"], "online");
  EXPECT_EQ(online_curves.back()["values"]["env_steps"], 2 * 2 * 8);
  for (const char* k : {"ppo_loss", "action_loss", "segmentation_loss", "success", "rnn_success"})
    EXPECT_TRUE(online_curves.back()["values"].contains(k)) << k;
  int online_predicted = 0;
  for (const auto& h : online_headers) online_predicted += h["stream"] == "predicted_mask";
  EXPECT_GT(online_predicted, 0);
  const auto online_registry = job_checkpoints(port, online_id);
  ASSERT_FALSE(online_registry.empty());
  EXPECT_TRUE(fs::exists(fs::path(online_registry.back()["path"].get<std::string>()).parent_path() / "rnn.pt"));
  EXPECT_TRUE(eval_job["summary"].contains("predicted_mask_iou")) << eval_job.dump();
  EXPECT_TRUE(eval_job["summary"].contains("goal_mask_iou")) << eval_job.dump();
  EXPECT_EQ(metrics(port, eval_id, "?kind=episode").size(), 2u);

  // A segmenter checkpoint given as SegDT's is refused at submit, naming the field.
  const auto bad = post(port, "/api/jobs", {{"kind", "eval"}, {"config", eval_config({{"agent", "segdt"}, {"checkpoint", segmenter.string()}})}});
  expect_error(bad, 400, "config.checkpoint");
  EXPECT_NE(bad.body.find("segdt"), std::string::npos) << bad.body;
}

// What cannot work is refused at submit with the field named, not left to fail as a job; a
// learned agent's camera left out comes from its checkpoint.
TEST_F(ServerTest, AnEvalThatCannotWorkIsRefusedAtSubmitAndTheCameraComesFromTheCheckpoint) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto goalreacher = (fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "goalreacher.pt").string();
  json config = eval_config({{"agent", "goalreacher"}, {"checkpoint", goalreacher}, {"episodes", 1}, {"envs", 1}});
  config.erase("width");
  config.erase("height");
  const auto made = create_job(port, config);
  EXPECT_EQ(made["config"]["width"], 64) << "the shipped GoalReacher's camera";
  EXPECT_EQ(made["config"]["height"], 64);
  EXPECT_EQ(wait_for_state_while_progressing(port, id_of(made), "succeeded")["state"], "succeeded");
  const json oracle = create_job(port, eval_config({{"agent", "spf"}, {"width", 0}, {"height", 0}, {"episodes", 1}}));
  EXPECT_EQ(oracle["config"]["width"], 128) << "an oracle has no checkpoint: 128";

  const auto refused = [&](json overrides, const std::string& field, const std::string& says) {
    json c = config;
    c.update(overrides);
    const auto r = post(port, "/api/jobs", {{"kind", "eval"}, {"config", c}});
    expect_error(r, 400, field);
    EXPECT_NE(r.body.find(says), std::string::npos) << r.body;
  };
  refused({{"width", 96}}, "config.width", "differs from the camera");
  refused({{"checkpoint", "no/such/goalreacher.pt"}}, "config.checkpoint", "no file no/such/goalreacher.pt");
  refused({{"agent", "lstde"}}, "config.checkpoint", "lstde");
  refused({{"segmenter", "no/such/segmenter.pt"}}, "config.segmenter", "no file");
  refused({{"width", 8}}, "config.width", "at least 16");
}

// --- image sensors by name: a tile's stream for viewers and an image topic on DDS --------------

TEST_F(ServerTest, ImageSensorsNamedInStreamsGoToViewersAndToDds) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const int domain = 100 + static_cast<int>(std::random_device{}() % 100);
  const fs::path echo_file = dir_.path / "semantic.jsonl";
  FILE* subscriber = start_telemetry_echo(
      "--domain " + std::to_string(domain) + " --job 1 --topic image/semantic --count 1 --timeout 120", echo_file.string());
  ASSERT_NE(subscriber, nullptr);
  // Paced random walks (episodes of 64 steps, ~6 s in all): images are best effort, so the job
  // must outlast the subscriber's discovery of its image topic by a few images.
  const auto id = id_of(create_job(port, eval_config({{"agent", "random"}, {"episodes", 4}, {"steps_per_s", 20}, {"stream_fps", 30},
                                                      {"streams", "semantic, instance"}, {"dds", true},
                                                      {"dds_domain", domain}})));
  ASSERT_EQ(id, 1);
  const auto [headers, final_job] = watch(port, id);
  ASSERT_TRUE(final_job.is_object());
  EXPECT_EQ(final_job["state"], "succeeded") << final_job.dump();
  std::map<std::string, int> frames;
  for (const auto& h : headers) ++frames[h.value("stream", "")];
  for (const char* stream : {"rgb", "depth", "goal_mask", "map", "semantic", "instance"})
    EXPECT_GT(frames[stream], 0) << stream;
  EXPECT_EQ(frames["semantic"], frames["rgb"]) << "every composed frame carries the named sensors";
  EXPECT_EQ(frames["normal"], 0) << "only the sensors named";
  EXPECT_EQ(pclose(subscriber), 0);
  std::ifstream in(echo_file);
  std::string line;
  ASSERT_TRUE(std::getline(in, line)) << "no image/semantic sample; the subscriber said: "
                                      << read_text(echo_file.string() + ".err") << "\nthe job's log: "
                                      << get(port, "/api/jobs/1/log").body;
  const auto sample = json::parse(line);
  EXPECT_EQ(sample["topic"], "rt/segnav/1/image/semantic");
  EXPECT_EQ(sample["encoding"], "rgb8");
  EXPECT_EQ(sample["width"], 64);
  EXPECT_EQ(sample["data_length"], 64 * 64 * 3);
}

// --- 9. reference checkpoints: the shipped *.pt files are listed next to the jobs' ones ---------

TEST_F(ServerTest, ReferenceCheckpointsAreListedAndBrokenFilesSkipped) {
  const fs::path folder = dir_.path / "reference";
  fs::create_directories(folder);
  fs::copy_file(fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "segmenter.pt", folder / "segmenter.pt");
  std::ofstream(folder / "broken.pt") << "not a checkpoint";
  std::ofstream(folder / "notes.md") << "not a .pt file";
  Server server(data_, {"--checkpoints", folder.string()});
  ASSERT_TRUE(server.start()) << server.output();
  const auto list = get(server.port(), "/api/checkpoints").body_json()["checkpoints"];
  ASSERT_EQ(list.size(), 1u) << list.dump();
  EXPECT_TRUE(list[0]["job_id"].is_null());
  EXPECT_EQ(list[0]["kind"], "segmenter");
  EXPECT_EQ(fs::path(list[0]["path"].get<std::string>()), fs::absolute(folder / "segmenter.pt"));
  EXPECT_GT(list[0]["step"].get<int>(), 0);
  EXPECT_EQ(list[0]["step"], list[0]["metrics"]["step"]) << "the step comes from the file's own metadata";
  EXPECT_FALSE(list[0]["metrics"].contains("colour_classifier"));
  EXPECT_GT(list[0]["created_at"].get<double>(), 1.6e9);
  EXPECT_NE(server.output().find("skipping " + fs::absolute(folder / "broken.pt").string()), std::string::npos)
      << server.output();
  EXPECT_EQ(list[0]["role"], "unlisted") << "no manifest in this folder";
}

// The folder's manifest gives each file its role, method and card, and reference files come first.
TEST_F(ServerTest, ReferenceCheckpointsCarryTheirManifestRoleAndComeFirst) {
  const fs::path folder = dir_.path / "reference";
  fs::create_directories(folder);
  const auto shipped = fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints";
  fs::copy_file(shipped / "segmenter.pt", folder / "a_seed.pt");
  fs::copy_file(shipped / "segmenter.pt", folder / "z_reference.pt");
  fs::copy_file(shipped / "segmenter.pt", folder / "m_unlisted.pt");
  std::ofstream(folder / "manifest.json") << R"({"files": [
      {"file": "a_seed.pt", "role": "seed", "method": "segmenter", "card": "a.md"},
      {"file": "z_reference.pt", "role": "reference", "method": "segmenter", "card": "z.md"}]})";
  Server server(data_, {"--checkpoints", folder.string()});
  ASSERT_TRUE(server.start()) << server.output();
  const auto list = get(server.port(), "/api/checkpoints").body_json()["checkpoints"];
  ASSERT_EQ(list.size(), 3u) << list.dump();
  EXPECT_EQ(fs::path(list[0]["path"].get<std::string>()).filename(), "z_reference.pt");
  EXPECT_EQ(list[0]["role"], "reference");
  EXPECT_EQ(list[0]["method"], "segmenter");
  EXPECT_EQ(fs::path(list[0]["card"].get<std::string>()), fs::absolute(folder / "z.md"));
  EXPECT_EQ(list[1]["role"], "seed");
  EXPECT_EQ(list[2]["role"], "unlisted");
  EXPECT_TRUE(list[2]["card"].is_null());

  // A manifest with a bad role is ignored, and the server says why.
  std::ofstream(folder / "manifest.json") << R"({"files": [{"file": "a_seed.pt", "role": "favourite"}]})";
  Server second(data_, {"--checkpoints", folder.string()});
  ASSERT_TRUE(second.start()) << second.output();
  const auto again = get(second.port(), "/api/checkpoints").body_json()["checkpoints"];
  ASSERT_EQ(again.size(), 3u);
  for (const auto& row : again) EXPECT_EQ(row["role"], "unlisted");
  EXPECT_NE(second.output().find("a_seed.pt: role must be reference, table-row or seed, not 'favourite'"), std::string::npos)
      << second.output();
}

// --- Scene files of the user's own --------------------------------------------------------

TEST_F(ServerTest, AnEvalJobRunsOnSceneFilesUnderTheDataFolder) {
  fs::create_directories(data_ / "scenes" / "mine");
  for (const char* seed : {"7", "8"}) {
    int status = 0;
    const auto out = segnav::test::run(segnav_binary() + " scene generate --seed " + seed + " --rooms 2 --out " +
                                           (data_ / "scenes" / "mine" / (std::string("flat_") + seed + ".glb")).string(),
                                       status, true);
    ASSERT_EQ(WEXITSTATUS(status), 0) << out;
  }
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto id = id_of(create_job(port, eval_config({{"scenes", "mine"}, {"episodes", 4}})));
  ASSERT_GT(id, 0);
  const auto job = wait_for_state_while_progressing(port, id, "succeeded");
  ASSERT_EQ(job["state"], "succeeded") << job.dump() << get(port, "/api/jobs/" + std::to_string(id) + "/log").body;
  const auto episodes = metrics(port, id, "?kind=episode");
  ASSERT_EQ(episodes.size(), 4u);
  for (const auto& e : episodes) {
    const auto scene = e["values"]["scene_id"].get<std::string>();
    EXPECT_TRUE(scene.rfind("mine/flat_", 0) == 0) << scene;
  }
  // Episodes generated on those files beforehand, named by file.
  fs::create_directories(data_ / "episodes");
  int status = 0;
  const auto generated = segnav::test::run(segnav_binary() + " episodes generate --scenes " + (data_ / "scenes" / "mine").string() +
                                               " --scene-dir " + (data_ / "scenes").string() + " --count 3 --out " +
                                               (data_ / "episodes" / "mine.json.gz").string(),
                                           status, true);
  ASSERT_EQ(WEXITSTATUS(status), 0) << generated;
  const auto from_file = id_of(create_job(port, eval_config({{"episodes_file", "mine.json.gz"}})));
  const auto done = wait_for_state_while_progressing(port, from_file, "succeeded");
  ASSERT_EQ(done["state"], "succeeded") << get(port, "/api/jobs/" + std::to_string(from_file) + "/log").body;
  EXPECT_EQ(metrics(port, from_file, "?kind=episode").size(), 3u);
  // A folder that is not there, or a path leaving DATA, is refused before a job exists.
  const auto missing = post(port, "/api/jobs", {{"kind", "eval"}, {"config", eval_config({{"scenes", "theirs"}})}});
  expect_error(missing, 400, "config.scenes");
  EXPECT_NE(missing.body.find("DATA/scenes/theirs does not exist"), std::string::npos) << missing.body;
  expect_error(post(port, "/api/jobs", {{"kind", "eval"}, {"config", eval_config({{"scenes", "../x"}})}}), 400,
               "config.scenes");
}

// The layout-guided exploring oracle runs as an eval job (its prior counted on the server) and
// stores its episodes.
TEST_F(ServerTest, TheLayoutGuidedOracleRunsAsAnEvalJob) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto id = id_of(create_job(port, eval_config({{"agent", "layout-explorer"}, {"task", "objectnav"}, {"episodes", 2}})));
  ASSERT_EQ(wait_for_state_while_progressing(port, id, "succeeded")["state"], "succeeded") << server.output();
  EXPECT_EQ(metrics(port, id, "?kind=episode").size(), 2u);
}

// `segnav experiment world` as a job: one "experiment" metric with the premises as tables, a
// column per world, the SegDT paper's numbers on the perception rows.
TEST_F(ServerTest, TheWorldExperimentRunsAsAJobWithItsTables) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  auto shipped = [](const char* file) { return (fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / file).string(); };
  const json config = {{"name", "world"},
                       {"episodes", 1},
                       {"envs", 2},
                       {"threads", 2},
                       {"house_prior_scenes", "train-house:2"},
                       {"prior_scenes", "train:2"},
                       {"segmenter", shipped("segmenter.pt")},
                       {"goalreacher", shipped("goalreacher.pt")},
                       {"house_segmenter", shipped("segmenter_house.pt")},
                       {"house_goalreacher", shipped("goalreacher_house.pt")}};
  const auto r = post(port, "/api/jobs", {{"kind", "experiment"}, {"config", config}});
  ASSERT_EQ(r.status, 201) << describe(r);
  const auto id = id_of(r.body_json());
  ASSERT_EQ(wait_for_state_while_progressing(port, id, "succeeded")["state"], "succeeded") << server.output();
  const auto rows = metrics(port, id, "?kind=experiment");
  ASSERT_EQ(rows.size(), 1u);
  const auto& result = rows[0]["values"];
  EXPECT_EQ(result["experiment"], "world");
  ASSERT_EQ(result["tables"].size(), 1u);
  const auto& table = result["tables"][0];
  EXPECT_EQ(table["columns"], json::array({"houses", "apartments"}));
  bool gap_row = false;
  for (const auto& row : table["rows"]) {
    ASSERT_EQ(row["cells"].size(), 2u) << row.dump();
    if (row["name"] != "3. RNN GT − predicted, SR (paired)") continue;
    gap_row = true;
    EXPECT_NEAR(row["cells"][0]["paper"].get<double>(), 0.179, 1e-9);
    EXPECT_EQ(row["cells"][0]["ours"], result["premises"]["houses"]["perception_gap_sr"]);
  }
  EXPECT_TRUE(gap_row) << table.dump();

  // The page's tables as paper-ready downloads: LaTeX (booktabs) and a tidy CSV, in percent.
  const auto latex = get(port, "/api/jobs/" + std::to_string(id) + "/tables?format=latex");
  ASSERT_EQ(latex.status, 200) << describe(latex);
  EXPECT_NE(latex.content_disposition.find("experiment_" + std::to_string(id) + ".tex"), std::string::npos);
  EXPECT_NE(latex.body.find("\\toprule\nrow & houses & houses (paper) & apartments & apartments (paper) \\\\"), std::string::npos)
      << latex.body;
  EXPECT_NE(latex.body.find("3. RNN GT $-$ predicted, SR (paired) & "), std::string::npos) << latex.body;
  const auto csv = get(port, "/api/jobs/" + std::to_string(id) + "/tables?format=csv");
  ASSERT_EQ(csv.status, 200) << describe(csv);
  const double gap = 100 * result["premises"]["houses"]["perception_gap_sr"]["mean"].get<double>();
  char cell[32];
  std::snprintf(cell, sizeof cell, "%.1f", gap);
  EXPECT_NE(csv.body.find("The premises,\"3. RNN GT − predicted, SR (paired)\",houses,\"" + std::string(cell) + " ["), std::string::npos)
      << csv.body;
  expect_error(get(port, "/api/jobs/" + std::to_string(id) + "/tables?format=docx"), 400, "format");

  // A world experiment whose checkpoint is missing fails with its name in the log.
  json bad = config;
  bad["house_goalreacher"] = "no/such/goalreacher_house.pt";
  const auto failed = id_of(post(port, "/api/jobs", {{"kind", "experiment"}, {"config", bad}}).body_json());
  EXPECT_EQ(wait_for_state_while_progressing(port, failed, "finished")["state"], "failed");
}

TEST_F(ServerTest, AnEvalOnTestScenesGoesIntoItsCheckpointsTestLedger) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto checkpoint = dir_.path / "g.pt";
  fs::copy_file(fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "goalreacher.pt", checkpoint);
  const json config = eval_config({{"agent", "goalreacher"}, {"checkpoint", checkpoint.string()}, {"scenes", "test:1"},
                                   {"episodes", 1}, {"envs", 1}});
  const auto first = id_of(create_job(port, config));
  ASSERT_EQ(wait_for_state_while_progressing(port, first, "succeeded")["state"], "succeeded");
  const auto ledger_file = dir_.path / "g.pt.test-ledger.json";
  ASSERT_TRUE(fs::exists(ledger_file));
  auto ledger = json::parse(read_text(ledger_file));
  ASSERT_EQ(ledger["records"].size(), 1u);
  EXPECT_EQ(ledger["records"][0]["command"].get<std::string>().rfind("eval job " + std::to_string(first) + " {", 0), 0u)
      << ledger.dump();
  EXPECT_EQ(ledger["records"][0]["result"]["episodes"], 1);

  // A second test evaluation is refused at submit, naming the field that would allow it.
  const auto again = post(port, "/api/jobs", {{"kind", "eval"}, {"config", config}});
  expect_error(again, 400, "config.again");
  EXPECT_NE(again.body.find("was evaluated on the test split already"), std::string::npos) << again.body;
  json with_reason = config;
  with_reason["again"] = "a check of the ledger";
  const auto second = id_of(create_job(port, with_reason));
  ASSERT_EQ(wait_for_state_while_progressing(port, second, "succeeded")["state"], "succeeded");
  ledger = json::parse(read_text(ledger_file));
  ASSERT_EQ(ledger["records"].size(), 2u);
  EXPECT_EQ(ledger["records"][1]["again"], "a check of the ledger");
}

// An experiment whose tables are Markdown (the embodiment paper's Table 2) runs as a job too: its
// metric holds the Markdown, the paper-ready downloads come from its tables, and on test scenes
// it goes through the policy's test ledger like an eval job.
TEST_F(ServerTest, TheEmbodimentExperimentRunsAsAJobThroughTheTestLedger) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto policy = dir_.path / "p.pt";
  fs::copy_file(fs::path(SEGNAV_SOURCE_DIR) / "models" / "checkpoints" / "sac_pointgoal_drq.pt", policy);
  const json config = {{"name", "embodiment"}, {"part", "navigation"}, {"checkpoint", policy.string()},
                       {"scenes", "test:1"},   {"episodes_per_scene", 1}, {"envs", 1}, {"threads", 1}};
  const auto r = post(port, "/api/jobs", {{"kind", "experiment"}, {"config", config}});
  ASSERT_EQ(r.status, 201) << describe(r);
  const auto id = id_of(r.body_json());
  ASSERT_EQ(wait_for_state_while_progressing(port, id, "succeeded")["state"], "succeeded")
      << get(port, "/api/jobs/" + std::to_string(id) + "/log").body;
  const auto rows = metrics(port, id, "?kind=experiment");
  ASSERT_EQ(rows.size(), 1u);
  const auto& result = rows[0]["values"];
  EXPECT_EQ(result["experiment"], "embodiment");
  EXPECT_EQ(result["episodes"], 1);
  EXPECT_NE(result["markdown"].get<std::string>().find("Table 2"), std::string::npos) << result.dump();
  ASSERT_EQ(result["result_tables"].size(), 1u) << "its tables as data, for the page and the downloads";
  EXPECT_EQ(result["result_tables"][0]["row_header"], "#");
  EXPECT_EQ(result["result_tables"][0]["rows"].size(), 2u) << "the scene and the mean";
  const auto csv = get(port, "/api/jobs/" + std::to_string(id) + "/tables?format=csv");
  ASSERT_EQ(csv.status, 200) << describe(csv);
  EXPECT_EQ(csv.body.rfind("# Made by experiment job " + std::to_string(id) + " (`segnav experiment embodiment`, 1 episodes)", 0), 0u)
      << csv.body;
  EXPECT_NE(csv.body.find("\"Table 2, PointGoal navigation, SAC [10 waypoints]\",1,scene,apt_"), std::string::npos)
      << "a row per scene: " << csv.body;

  // The evaluation is in the policy's ledger, and a second one is refused at submit.
  const auto ledger = json::parse(read_text(dir_.path / "p.pt.test-ledger.json"));
  ASSERT_EQ(ledger["records"].size(), 1u);
  EXPECT_EQ(ledger["records"][0]["command"], "experiment job " + std::to_string(id) + " embodiment");
  EXPECT_EQ(ledger["records"][0]["result"]["episodes"], 1);
  const auto again = post(port, "/api/jobs", {{"kind", "experiment"}, {"config", config}});
  expect_error(again, 400, "config.again");
  // An option of the wrong type or out of range is refused at submit, naming its field.
  json bad = config;
  bad["scenes"] = "val:1";
  bad["epsilons"] = {1, "x"};
  expect_error(post(port, "/api/jobs", {{"kind", "experiment"}, {"config", bad}}), 400, "config.epsilons[1]");
}

TEST_F(ServerTest, CompareListsTheJobsAndOnlyTheConfigFieldsThatDiffer) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto a = id_of(create_job(port, eval_config({{"agent", "spf"}})));
  const auto b = id_of(create_job(port, eval_config({{"agent", "random"}, {"seed", 3}})));
  ASSERT_EQ(wait_for_state(port, a, "succeeded", 60s)["state"], "succeeded");
  ASSERT_EQ(wait_for_state(port, b, "succeeded", 60s)["state"], "succeeded");
  const auto r = get(port, "/api/compare?jobs=" + std::to_string(a) + "," + std::to_string(b));
  ASSERT_EQ(r.status, 200) << describe(r);
  const auto j = r.body_json();
  ASSERT_EQ(j["jobs"].size(), 2u);
  EXPECT_EQ(j["jobs"][0]["id"], a);
  const auto& diff = j["config_diff"];
  EXPECT_EQ(diff.size(), 2u) << diff.dump();
  EXPECT_EQ(diff["agent"][std::to_string(a)], "spf");
  EXPECT_EQ(diff["agent"][std::to_string(b)], "random");
  EXPECT_EQ(diff["seed"][std::to_string(b)], 3);
  EXPECT_FALSE(diff.contains("width"));
  expect_error(get(port, "/api/compare?jobs=" + std::to_string(a)), 400, "jobs");
  expect_error(get(port, "/api/compare?jobs=" + std::to_string(a) + ",999"), 404, "jobs");
  // Downsampled metrics: the rows stored, a bounded page, the last row kept.
  const auto all = metrics(port, a, "?kind=episode");
  const auto few = get(port, "/api/jobs/" + std::to_string(a) + "/metrics?kind=episode&max_points=2");
  ASSERT_EQ(few.status, 200) << describe(few);
  const auto fj = few.body_json();
  EXPECT_EQ(fj["rows"], all.size());
  EXPECT_LE(fj["metrics"].size(), 2u);
  EXPECT_EQ(fj["metrics"].back()["seq"], all.back()["seq"]);
  expect_error(get(port, "/api/jobs/" + std::to_string(a) + "/metrics?max_points=2"), 400, "max_points");
}
