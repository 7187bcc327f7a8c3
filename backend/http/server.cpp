#include "backend/http/server.h"

#include <utility>  // before Boost 1.74 asio, whose awaitable.hpp needs std::exchange under C++20
#include <boost/asio.hpp>
#include <boost/beast.hpp>
#include <algorithm>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <regex>
#include <set>
#include <sstream>

#include "backend/cli/provenance.h"
#include "backend/http/reference_checkpoints.h"
#include "backend/media/plot.h"
#include "backend/media/replay_renderer.h"
#include "backend/media/stored_episode.h"
#include "backend/http/scene_routes.h"
#include "backend/http/static_files.h"
#include "backend/jobs/job_kind.h"
#include "backend/jobs/local_executor.h"
#include "backend/jobs/slurm_executor.h"
#include "backend/jobs/supervisor.h"
#include "backend/store/store.h"
#include "models/core/result_tables.h"
#include "sims/core/check.h"
#include "sims/core/text.h"
#include "sims/task/episode.h"

namespace segnav::backend::http {
namespace {

namespace asio = boost::asio;
namespace beast = boost::beast;
namespace bhttp = beast::http;
namespace websocket = beast::websocket;
using tcp = asio::ip::tcp;
using Request = bhttp::request<bhttp::string_body>;
using Response = bhttp::response<bhttp::string_body>;

constexpr const char* kVersion = "0.1.0";

class WebSocketSession;

// Everything the sessions share; lives on the io_context thread.
struct App {
  ServerConfig config;
  asio::io_context& io;
  store::Store store;
  std::unique_ptr<jobs::Supervisor> supervisor;
  nlohmann::json reference_checkpoints = nlohmann::json::array();  // read at start-up
  std::unique_ptr<media::ReplayRenderer> replay;                           // episodes rendered again
  std::unique_ptr<SceneBrowser> scenes;                             // the Scenes page's scenes
  std::map<std::int64_t, std::vector<std::weak_ptr<WebSocketSession>>> viewers;
  App(const ServerConfig& c, asio::io_context& io_context)
      : config(c), io(io_context), store((std::filesystem::path(c.data_dir) / "segnav.db").string()) {}
  void broadcast_text(std::int64_t job, const std::string& text);
  void broadcast_frame(std::int64_t job, std::shared_ptr<const std::string> frame);
  int viewer_count(std::int64_t job);
};

Response json_response(const Request& req, bhttp::status status, const nlohmann::json& body) {
  Response res{status, req.version()};
  res.set(bhttp::field::server, "segnav");
  res.set(bhttp::field::content_type, "application/json");
  res.set(bhttp::field::cache_control, "no-store");
  res.keep_alive(req.keep_alive());
  res.body() = body.dump();
  res.prepare_payload();
  return res;
}

Response error_response(const Request& req, bhttp::status status, const std::string& code, const std::string& message,
                        const std::string& field = "") {
  nlohmann::json error = {{"code", code}, {"message", message}};
  if (!field.empty()) error["field"] = field;
  return json_response(req, status, {{"error", error}});
}

// "Authorization: Bearer T" (or ?token=T on WebSocket URLs, which browsers cannot give headers).
bool authorised(const App& app, const Request& req, const std::string& query_token) {
  if (app.config.token.empty()) return true;
  const auto header = req[bhttp::field::authorization];
  return header == "Bearer " + app.config.token || query_token == app.config.token;
}

std::map<std::string, std::string> parse_query(std::string_view query) {
  std::map<std::string, std::string> out;
  std::stringstream in{std::string(query)};
  std::string pair;
  while (std::getline(in, pair, '&')) {
    const auto eq = pair.find('=');
    out[percent_decode(pair.substr(0, eq), true).value_or("")] =
        eq == std::string::npos ? "" : percent_decode(pair.substr(eq + 1), true).value_or("");
  }
  return out;
}

std::optional<std::int64_t> parse_id(const std::string& text) {
  try {
    std::size_t used = 0;
    const long long v = std::stoll(text, &used);
    if (used == text.size() && v > 0) return v;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

nlohmann::json episode_files(const std::string& data_dir) {
  nlohmann::json files = nlohmann::json::array();
  const auto dir = std::filesystem::path(data_dir) / "episodes";
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_regular_file() || name.find(".json") == std::string::npos) continue;
    nlohmann::json f = {{"name", name}, {"bytes", entry.file_size()}};
    try {
      f["episodes"] = sim::task::read_episodes(entry.path().string()).episodes.size();
    } catch (const std::exception& e) {
      f["error"] = e.what();
    }
    files.push_back(f);
  }
  return {{"files", files}};
}

// GET /api/plot?job=1,2&metric=a,b[&kind=train&smoothing=0.6&log=1&format=png|svg&width=&height=&title=]:
// the figure `segnav plot` draws, from the same store (media/plot.h).
Response plot_response(const App& app, const Request& req, const std::map<std::string, std::string>& query) {
  const auto list = [&](const char* key) { return split_list(query.count(key) ? query.at(key) : ""); };
  const std::string format = query.count("format") ? query.at("format") : "png";
  std::string field = "job";
  try {
    std::vector<std::int64_t> jobs;
    for (const auto& j : list("job")) {
      const auto id = parse_id(j);
      if (!id) throw Error("job must be job ids separated by commas, got '" + j + "'");
      jobs.push_back(*id);
    }
    const auto keys = list("metric");
    if (jobs.empty()) throw Error("give the jobs: ?job=ID[,ID...]");
    field = "metric";
    if (keys.empty()) throw Error("give the metric keys: ?metric=KEY[,KEY...]");
    const auto number = [&](const char* key, double fallback) {
      field = key;
      return query.count(key) ? std::stod(query.at(key)) : fallback;
    };
    auto spec = media::plot_of_jobs(app.store, jobs, keys, query.count("kind") ? query.at("kind") : "train");
    spec.smoothing = number("smoothing", spec.smoothing);
    spec.width = static_cast<int>(number("width", spec.width));
    spec.height = static_cast<int>(number("height", spec.height));
    spec.log_y = query.count("log") && query.at("log") != "0" && query.at("log") != "false";
    if (query.count("title") && !query.at("title").empty()) spec.title = query.at("title");
    field = "format";
    const auto bytes = media::render_plot(spec, format);
    Response res{bhttp::status::ok, req.version()};
    res.set(bhttp::field::content_type, format == "svg" ? "image/svg+xml" : "image/png");
    res.keep_alive(req.keep_alive());
    res.body() = bytes;
    res.prepare_payload();
    return res;
  } catch (const std::exception& e) {
    return error_response(req, bhttp::status::bad_request, "bad_request", e.what(), field);
  }
}

// GET /api/jobs/{id}/tables?format=csv|latex: an experiment job's tables, paper-ready
// (models/core/result_tables.h), as a download.
Response experiment_tables_response(const App& app, const Request& req, const store::Job& job,
                                    const std::map<std::string, std::string>& query) {
  const std::string format = query.count("format") ? query.at("format") : "csv";
  if (format != "csv" && format != "latex")
    return error_response(req, bhttp::status::bad_request, "bad_request", "format must be csv or latex", "format");
  const auto reported = app.store.metrics(job.id, 0, "experiment");
  if (reported.empty() || !reported.back().values.contains("tables"))
    return error_response(req, bhttp::status::not_found, "not_found",
                          "job " + std::to_string(job.id) + " has reported no experiment tables" +
                              (job.kind == "experiment" ? " yet" : " (it is not an experiment job)"));
  const auto& result = reported.back().values;
  const auto tables = models::tables_from_json(result["tables"]);
  const std::string caption = "Made by experiment job " + std::to_string(job.id) + " (`segnav experiment " +
                              job.config.value("name", std::string("?")) + "`, " +
                              std::to_string(result.value("episodes", 0)) + " episodes) at commit " + cli::source_commit() +
                              "; percent";
  const std::string name = "experiment_" + std::to_string(job.id) + (format == "csv" ? ".csv" : ".tex");
  Response res{bhttp::status::ok, req.version()};
  res.set(bhttp::field::content_type, mime_type(name));
  res.set(bhttp::field::content_disposition, "attachment; filename=\"" + name + "\"");
  res.keep_alive(req.keep_alive());
  res.body() = format == "csv" ? models::tables_csv(tables, caption) : models::tables_latex(tables, caption);
  res.prepare_payload();
  return res;
}

// GET /api/jobs/{id}/videos: the job's episode videos (DATA/videos/<id>/), newest last;
// GET /api/jobs/{id}/videos/{file}: one of them, as a download.
Response job_video_response(const App& app, const Request& req, std::int64_t id, const std::string& file) {
  const std::filesystem::path dir = media::job_video_dir(app.config.data_dir, id);
  if (file.empty()) {
    nlohmann::json list = nlohmann::json::array();
    std::error_code ec;
    std::vector<std::filesystem::directory_entry> entries;
    for (const auto& e : std::filesystem::directory_iterator(dir, ec))
      if (e.is_regular_file() && e.path().filename().string().rfind(".", 0) != 0) entries.push_back(e);
    std::sort(entries.begin(), entries.end(),
              [](const auto& a, const auto& b) { return a.last_write_time() < b.last_write_time(); });
    for (const auto& e : entries)
      list.push_back({{"name", e.path().filename().string()}, {"bytes", e.file_size()},
                      {"url", "/api/jobs/" + std::to_string(id) + "/videos/" + e.path().filename().string()}});
    return json_response(req, bhttp::status::ok, {{"videos", list}});
  }
  const auto name = percent_decode(file);
  if (!name || name->find('/') != std::string::npos || name->find("..") != std::string::npos || name->empty() ||
      (*name)[0] == '.' || !std::filesystem::is_regular_file(dir / *name))
    return error_response(req, bhttp::status::not_found, "not_found",
                          "job " + std::to_string(id) + " has no video " + file + " (see GET /api/jobs/" +
                              std::to_string(id) + "/videos)");
  std::ifstream in(dir / *name, std::ios::binary);
  std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  Response res{bhttp::status::ok, req.version()};
  res.set(bhttp::field::content_type, mime_type(*name));
  res.set(bhttp::field::content_disposition, "attachment; filename=\"" + *name + "\"");
  res.keep_alive(req.keep_alive());
  res.body() = std::move(body);
  res.prepare_payload();
  return res;
}

Response handle_api(App& app, const Request& req, const std::string& path, const std::map<std::string, std::string>& query) {
  const auto method = req.method();
  const bool mutating = method == bhttp::verb::post || method == bhttp::verb::delete_;
  if (mutating && !authorised(app, req, ""))
    return error_response(req, bhttp::status::unauthorized, "unauthorized", "this server needs Authorization: Bearer <token>");
  auto& sup = *app.supervisor;
  auto method_not_allowed = [&] {
    return error_response(req, bhttp::status::method_not_allowed, "method_not_allowed",
                          std::string(req.method_string()) + " is not allowed on " + path);
  };

  // The read-only endpoints answer GET alone (405 otherwise, as the API contract says).
  if ((path == "/api/health" || path == "/api/job-kinds" || path == "/api/scenes" || path == "/api/episodes" ||
       path == "/api/checkpoints" || path == "/api/compare") &&
      method != bhttp::verb::get)
    return method_not_allowed();
  if (path == "/api/health") {
    return json_response(req, bhttp::status::ok,
                         {{"status", "ok"}, {"version", kVersion}, {"jobs_running", sup.running()}, {"jobs_queued", sup.queued()},
                          {"executor", sup.executor().name()}});
  }
  if (path == "/api/compare") {
    // Several jobs side by side: the jobs, their kinds' chart groups, and the config fields whose
    // values differ between them (a field a job's config lacks counts as null).
    const std::string ids = query.count("jobs") ? query.at("jobs") : "";
    nlohmann::json jobs_json = nlohmann::json::array();
    std::vector<store::Job> chosen;
    std::size_t start = 0;
    while (start <= ids.size() && !ids.empty()) {
      const auto comma = ids.find(',', start);
      const std::string token = ids.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
      const auto id = parse_id(token);
      const auto job = id ? sup.job(*id) : std::nullopt;
      if (!job) return error_response(req, bhttp::status::not_found, "not_found", "no job " + token, "jobs");
      chosen.push_back(*job);
      if (comma == std::string::npos) break;
      start = comma + 1;
    }
    if (chosen.size() < 2 || chosen.size() > 12)
      return error_response(req, bhttp::status::bad_request, "bad_request",
                            "jobs must list 2 to 12 job ids, comma-separated (e.g. ?jobs=3,7)", "jobs");
    std::set<std::string> keys;
    for (const auto& j : chosen)
      for (const auto& [key, value] : j.config.items()) keys.insert(key);
    nlohmann::json diff = nlohmann::json::object();
    for (const auto& key : keys) {
      nlohmann::json values = nlohmann::json::object();
      std::set<std::string> distinct;
      for (const auto& j : chosen) {
        const auto v = j.config.contains(key) ? j.config[key] : nlohmann::json();
        values[std::to_string(j.id)] = v;
        distinct.insert(v.dump());
      }
      if (distinct.size() > 1) diff[key] = values;
    }
    nlohmann::json charts = nlohmann::json::object();
    for (const auto& j : chosen) {
      jobs_json.push_back(j.to_json());
      if (const auto* kind = jobs::builtin_job_kinds().find(j.kind); kind && !kind->charts.groups.empty())
        charts[j.kind] = kind->charts.to_json();
    }
    return json_response(req, bhttp::status::ok, {{"jobs", jobs_json}, {"config_diff", diff}, {"charts", charts}});
  }
  if (path == "/api/job-kinds") {
    nlohmann::json kinds = nlohmann::json::array();
    for (const auto& k : jobs::builtin_job_kinds().all()) kinds.push_back(k.to_json());
    return json_response(req, bhttp::status::ok, {{"kinds", kinds}, {"executor", sup.executor().name()}});
  }
  if (is_scenes_route(path)) {
    if (method != bhttp::verb::get) return method_not_allowed();
    if (!app.scenes) app.scenes = std::make_unique<SceneBrowser>(app.config.data_dir);
    const auto answer = answer_scenes(*app.scenes, path, query);
    Response res{static_cast<bhttp::status>(answer.status), req.version()};
    res.set(bhttp::field::server, "segnav");
    res.set(bhttp::field::content_type, answer.content_type);
    res.set(bhttp::field::cache_control, answer.cache_control);
    res.keep_alive(req.keep_alive());
    res.body() = answer.body;
    res.prepare_payload();
    return res;
  }
  if (path == "/api/episodes") return json_response(req, bhttp::status::ok, episode_files(app.config.data_dir));
  if (path == "/api/checkpoints") {
    nlohmann::json list = nlohmann::json::array();
    for (const auto& c : app.store.checkpoints()) {
      auto row = c.to_json();
      row["camera"] = checkpoint_camera(c.path);
      list.push_back(row);
    }
    for (const auto& c : app.reference_checkpoints) list.push_back(c);
    return json_response(req, bhttp::status::ok, {{"checkpoints", list}});
  }
  if (path == "/api/jobs") {
    if (method == bhttp::verb::get) {
      nlohmann::json list = nlohmann::json::array();
      for (const auto& [id, job] : sup.jobs()) list.push_back(job.to_json());
      return json_response(req, bhttp::status::ok, {{"jobs", list}});
    }
    if (method != bhttp::verb::post) return method_not_allowed();
    const auto body = nlohmann::json::parse(req.body(), nullptr, false);
    if (body.is_discarded() || !body.is_object())
      return error_response(req, bhttp::status::bad_request, "bad_request", "the body must be a JSON object {\"kind\": ..., \"config\": {...}}");
    if (!body.contains("kind") || !body["kind"].is_string())
      return error_response(req, bhttp::status::bad_request, "invalid_kind", "\"kind\" must name a job kind", "kind");
    const auto* kind = jobs::builtin_job_kinds().find(body["kind"].get<std::string>());
    if (!kind)
      return error_response(req, bhttp::status::bad_request, "invalid_kind",
                            "unknown job kind '" + body["kind"].get<std::string>() + "' (see GET /api/job-kinds)", "kind");
    for (const auto& [key, value] : body.items())
      if (key != "kind" && key != "config")
        return error_response(req, bhttp::status::bad_request, "bad_request", "unknown key '" + key + "'", key);
    try {
      const auto config = jobs::validate_config(*kind, body.value("config", nlohmann::json::object()), app.config.data_dir);
      jobs::check_placement(*kind, config, sup.executor().name());
      if (sup.queued() >= app.config.max_queued_jobs) {
        auto busy = error_response(req, bhttp::status::too_many_requests, "too_many_queued",
                                   std::to_string(sup.queued()) + " jobs are already waiting (--max-queued " +
                                       std::to_string(app.config.max_queued_jobs) + "); try again when one has started");
        busy.set(bhttp::field::retry_after, "10");
        return busy;
      }
      return json_response(req, bhttp::status::created, sup.submit(kind->name, config).to_json());
    } catch (const jobs::ConfigError& e) {
      return error_response(req, bhttp::status::bad_request, "invalid_config", e.what(), e.field);
    }
  }
  if (path == "/api/plot") {
    if (method != bhttp::verb::get) return method_not_allowed();
    return plot_response(app, req, query);
  }
  static const std::regex video_route(R"(/api/jobs/([^/]+)/videos(/([^/]+))?)");
  std::smatch v;
  if (std::regex_match(path, v, video_route)) {
    const auto id = parse_id(v[1].str());
    if (!id || !sup.job(*id)) return error_response(req, bhttp::status::not_found, "not_found", "no job " + v[1].str());
    if (method != bhttp::verb::get) return method_not_allowed();
    return job_video_response(app, req, *id, v[3].str());
  }
  static const std::regex job_route(R"(/api/jobs/([^/]+)(/(stop|metrics|log|trajectories|trajectory|replay|tables))?)");
  std::smatch m;
  if (std::regex_match(path, m, job_route)) {
    const auto id = parse_id(m[1].str());
    const auto job = id ? sup.job(*id) : std::nullopt;
    if (!job) return error_response(req, bhttp::status::not_found, "not_found", "no job " + m[1].str());
    const std::string action = m[3].str();
    if (action.empty()) {
      if (method == bhttp::verb::get) return json_response(req, bhttp::status::ok, job->to_json());
      if (method != bhttp::verb::delete_) return method_not_allowed();
      if (!store::is_finished(job->state))
        return error_response(req, bhttp::status::conflict, "conflict",
                              "job " + std::to_string(*id) + " is " + store::job_state_name(job->state) + "; stop it first");
      sup.remove(*id);
      Response res{bhttp::status::no_content, req.version()};
      res.keep_alive(req.keep_alive());
      res.prepare_payload();
      return res;
    }
    if (action == "stop") {
      if (method != bhttp::verb::post) return method_not_allowed();
      return json_response(req, bhttp::status::accepted, sup.stop(*id)->to_json());
    }
    if (method != bhttp::verb::get) return method_not_allowed();
    if (action == "tables") return experiment_tables_response(app, req, *job, query);
    if (action == "trajectories") {
      return json_response(req, bhttp::status::ok,
                           {{"trajectories", app.store.trajectories(*id)},
                            {"cap", job->config.value("trajectory_cap", 0)},
                            {"dropped", app.store.trajectories_dropped(*id)}});
    }
    if (action == "trajectory" || action == "replay") {
      const std::string episode = query.count("episode") ? query.at("episode") : "";
      const std::string scene = query.count("scene") ? query.at("scene") : "";
      if (episode.empty())
        return error_response(req, bhttp::status::bad_request, "bad_request", "give the episode id: ?episode=ID", "episode");
      const auto trajectory = app.store.trajectory(*id, scene, episode);
      if (!trajectory)
        return error_response(req, bhttp::status::not_found, "not_found",
                              "job " + std::to_string(*id) + " keeps no trajectory of episode " + episode +
                                  (scene.empty() ? "" : " in " + scene) + " (see GET /api/jobs/" + std::to_string(*id) +
                                  "/trajectories)");
      if (action == "trajectory") return json_response(req, bhttp::status::ok, *trajectory);
      int step = 0;
      try {
        step = query.count("step") ? std::stoi(query.at("step")) : 0;
      } catch (const std::exception&) {
        return error_response(req, bhttp::status::bad_request, "bad_request", "step must be an integer", "step");
      }
      std::vector<unsigned char> jpeg;
      try {
        if (!app.replay) app.replay = std::make_unique<media::ReplayRenderer>(app.config.data_dir);
        jpeg = app.replay->render(job->config, *trajectory, step, query.count("sensor") ? query.at("sensor") : "rgb");
      } catch (const std::exception& e) {
        return error_response(req, bhttp::status::bad_request, "bad_request", e.what(), "step");
      }
      Response res{bhttp::status::ok, req.version()};
      res.set(bhttp::field::content_type, query.count("sensor") && query.at("sensor") == "map" ? "image/png" : "image/jpeg");
      res.set(bhttp::field::cache_control, "max-age=3600");
      res.keep_alive(req.keep_alive());
      res.body().assign(jpeg.begin(), jpeg.end());
      res.prepare_payload();
      return res;
    }
    if (action == "metrics") {
      std::int64_t since = 0;
      if (query.count("since")) {
        const auto s = parse_id(query.at("since"));
        if (!s && query.at("since") != "0")
          return error_response(req, bhttp::status::bad_request, "bad_request", "since must be a sequence number", "since");
        since = s.value_or(0);
      }
      const std::string kind = query.count("kind") ? query.at("kind") : "";
      if (query.count("max_points")) {
        // For charts: evenly spaced rows of one kind, however many the job stored.
        const auto points = parse_id(query.at("max_points"));
        if (!points || *points < 2 || *points > 100000 || kind.empty())
          return error_response(req, bhttp::status::bad_request, "bad_request",
                                "max_points must be an integer in [2, 100000], with a kind", "max_points");
        std::int64_t rows = 0;
        const auto metrics = app.store.metrics_downsampled(*id, kind, static_cast<int>(*points), since, &rows);
        nlohmann::json list = nlohmann::json::array();
        for (const auto& mt : metrics) list.push_back(mt.to_json());
        return json_response(req, bhttp::status::ok,
                             {{"metrics", list}, {"next", metrics.empty() ? since : metrics.back().seq}, {"rows", rows},
                              {"downsampled", static_cast<std::int64_t>(metrics.size()) < rows}});
      }
      const auto metrics = app.store.metrics(*id, since, kind);
      nlohmann::json list = nlohmann::json::array();
      for (const auto& mt : metrics) list.push_back(mt.to_json());
      return json_response(req, bhttp::status::ok, {{"metrics", list}, {"next", metrics.empty() ? since : metrics.back().seq}});
    }
    // log
    std::ifstream in(std::filesystem::path(app.config.data_dir) / "jobs" / std::to_string(*id) / "log.txt");
    std::stringstream text;
    text << in.rdbuf();
    Response res{bhttp::status::ok, req.version()};
    res.set(bhttp::field::content_type, "text/plain; charset=utf-8");
    res.keep_alive(req.keep_alive());
    res.body() = text.str();
    res.prepare_payload();
    return res;
  }
  return error_response(req, bhttp::status::not_found, "not_found", "no API endpoint " + path);
}

Response handle_static(const App& app, const Request& req, const std::string& path) {
  if (req.method() != bhttp::verb::get && req.method() != bhttp::verb::head)
    return error_response(req, bhttp::status::method_not_allowed, "method_not_allowed", "static files are GET only");
  const auto file = resolve_static_path(app.config.web_root, path);
  if (!file) return error_response(req, bhttp::status::not_found, "not_found", "no file " + path);
  std::ifstream in(*file, std::ios::binary);
  std::stringstream bytes;
  bytes << in.rdbuf();
  Response res{bhttp::status::ok, req.version()};
  res.set(bhttp::field::server, "segnav");
  res.set(bhttp::field::content_type, mime_type(*file));
  res.set(bhttp::field::cache_control, "no-cache");
  res.keep_alive(req.keep_alive());
  res.body() = req.method() == bhttp::verb::head ? std::string() : bytes.str();
  res.prepare_payload();
  return res;
}

// One viewer of one job. Text messages are never dropped; frames beyond the queue cap drop the
// oldest queued frame, so a slow viewer costs only itself.
class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(App& app, tcp::socket socket, std::int64_t job) : app_(app), ws_(std::move(socket)), job_(job) {}

  void start(Request req) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.read_message_max(64 << 10);
    ws_.async_accept(req, beast::bind_front_handler(&WebSocketSession::on_accept, shared_from_this()));
  }

  void send_text(std::shared_ptr<const std::string> text) { enqueue({std::move(text), false}); }
  void send_frame(std::shared_ptr<const std::string> frame) {
    std::size_t frames = 0;
    for (std::size_t i = 1; i < queue_.size(); ++i) frames += queue_[i].binary;
    if (frames >= app_.config.viewer_frame_queue) {
      for (std::size_t i = 1; i < queue_.size(); ++i)
        if (queue_[i].binary) {
          queued_bytes_ -= queue_[i].data->size();
          queue_.erase(queue_.begin() + static_cast<std::ptrdiff_t>(i));
          ++dropped_;
          break;
        }
    }
    enqueue({std::move(frame), true});
  }

 private:
  struct Message {
    std::shared_ptr<const std::string> data;
    bool binary;
  };

  void on_accept(beast::error_code ec) {
    if (ec) return;
    app_.viewers[job_].push_back(weak_from_this());
    const auto job = app_.supervisor->job(job_);
    if (job) send_text(std::make_shared<const std::string>(nlohmann::json{{"type", "hello"}, {"job", job->to_json()}}.dump()));
    read();
  }

  void read() {
    ws_.async_read(read_buffer_, [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;  // closed: the hub forgets expired sessions
      self->read_buffer_.consume(self->read_buffer_.size());
      self->read();
    });
  }

  void enqueue(Message m) {
    queued_bytes_ += m.data->size();
    // A viewer that has not read 64 MiB of metrics is gone for practical purposes.
    if (queued_bytes_ > (64u << 20)) {
      beast::get_lowest_layer(ws_).close();
      return;
    }
    queue_.push_back(std::move(m));
    if (queue_.size() == 1) write();
  }

  void write() {
    ws_.binary(queue_.front().binary);
    ws_.async_write(asio::buffer(*queue_.front().data), [self = shared_from_this()](beast::error_code ec, std::size_t) {
      if (ec) return;
      self->queued_bytes_ -= self->queue_.front().data->size();
      self->queue_.pop_front();
      if (!self->queue_.empty()) self->write();
    });
  }

  App& app_;
  websocket::stream<beast::tcp_stream> ws_;
  std::int64_t job_;
  beast::flat_buffer read_buffer_;
  std::deque<Message> queue_;
  std::size_t queued_bytes_ = 0;
  std::size_t dropped_ = 0;
};

void App::broadcast_text(std::int64_t job, const std::string& text) {
  const auto it = viewers.find(job);
  if (it == viewers.end()) return;
  const auto shared = std::make_shared<const std::string>(text);
  for (auto& w : it->second)
    if (auto s = w.lock()) s->send_text(shared);
}

void App::broadcast_frame(std::int64_t job, std::shared_ptr<const std::string> frame) {
  const auto it = viewers.find(job);
  if (it == viewers.end()) return;
  for (auto& w : it->second)
    if (auto s = w.lock()) s->send_frame(frame);
}

int App::viewer_count(std::int64_t job) {
  auto& list = viewers[job];
  list.erase(std::remove_if(list.begin(), list.end(), [](const auto& w) { return w.expired(); }), list.end());
  return static_cast<int>(list.size());
}

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(App& app, tcp::socket socket) : app_(app), stream_(std::move(socket)) {}
  void start() { read(); }

 private:
  void read() {
    parser_.emplace();
    parser_->header_limit(static_cast<std::uint32_t>(app_.config.header_limit));
    parser_->body_limit(app_.config.body_limit);
    stream_.expires_after(std::chrono::seconds(30));
    bhttp::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec == bhttp::error::end_of_stream || ec == beast::error::timeout) return close();
    if (ec == bhttp::error::header_limit || ec == bhttp::error::body_limit) {
      Request probe;
      probe.version(11);
      probe.keep_alive(false);
      const bool header = ec == bhttp::error::header_limit;
      return send(error_response(probe, header ? bhttp::status::request_header_fields_too_large : bhttp::status::payload_too_large,
                                 header ? "headers_too_large" : "body_too_large",
                                 header ? "request headers exceed " + std::to_string(app_.config.header_limit) + " bytes"
                                        : "request body exceeds " + std::to_string(app_.config.body_limit) + " bytes"));
    }
    if (ec) return close();
    Request req = parser_->release();
    const std::string target(req.target());
    const auto q = target.find('?');
    const std::string raw_path = target.substr(0, q);
    const auto query = parse_query(q == std::string::npos ? "" : std::string_view(target).substr(q + 1));
    const auto path = percent_decode(raw_path);
    if (!path || path->empty() || path->front() != '/')
      return send(error_response(req, bhttp::status::bad_request, "bad_request", "malformed request target"));

    static const std::regex ws_route(R"(/ws/jobs/(\d+))");
    std::smatch m;
    if (websocket::is_upgrade(req)) {
      if (!std::regex_match(*path, m, ws_route))
        return send(error_response(req, bhttp::status::not_found, "not_found", "no stream " + *path));
      const auto id = parse_id(m[1].str());
      if (!authorised(app_, req, query.count("token") ? query.at("token") : ""))
        return send(error_response(req, bhttp::status::unauthorized, "unauthorized", "this server needs a token"));
      if (!id || !app_.supervisor->job(*id))
        return send(error_response(req, bhttp::status::not_found, "not_found", "no job " + m[1].str()));
      if (app_.viewer_count(*id) >= app_.config.max_viewers_per_job)
        return send(error_response(req, bhttp::status::too_many_requests, "too_many_viewers",
                                   "job " + m[1].str() + " already has " + std::to_string(app_.config.max_viewers_per_job) + " viewers"));
      stream_.expires_never();
      std::make_shared<WebSocketSession>(app_, stream_.release_socket(), *id)->start(std::move(req));
      return;
    }
    if (std::regex_match(*path, m, ws_route))
      return send(error_response(req, bhttp::status::upgrade_required, "upgrade_required",
                                 *path + " is a WebSocket stream: open it with an Upgrade: websocket request"));
    Response res;
    try {
      res = path->rfind("/api/", 0) == 0 ? handle_api(app_, req, *path, query) : handle_static(app_, req, *path);
    } catch (const std::exception& e) {
      res = error_response(req, bhttp::status::internal_server_error, "internal", e.what());
    }
    send(std::move(res));
  }

  void send(Response res) {
    auto shared = std::make_shared<Response>(std::move(res));
    bhttp::async_write(stream_, *shared, [self = shared_from_this(), shared](beast::error_code ec, std::size_t) {
      if (ec || shared->need_eof()) return self->close();
      self->read();
    });
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  App& app_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<bhttp::request_parser<bhttp::string_body>> parser_;
};

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  Listener(App& app, tcp::endpoint endpoint) : app_(app), acceptor_(app.io) {
    beast::error_code ec;
    acceptor_.open(endpoint.protocol(), ec);
    acceptor_.set_option(asio::socket_base::reuse_address(true), ec);
    acceptor_.bind(endpoint, ec);
    SEGNAV_CHECK(!ec, "cannot listen on " + endpoint.address().to_string() + ":" + std::to_string(endpoint.port()) + ": " +
                          ec.message() + " (is another segnav serve running? pick another --port)");
    acceptor_.listen(asio::socket_base::max_listen_connections, ec);
    SEGNAV_CHECK(!ec, "cannot listen: " + ec.message());
  }
  unsigned short port() const { return acceptor_.local_endpoint().port(); }
  void start() { accept(); }

 private:
  void accept() {
    acceptor_.async_accept(asio::make_strand(app_.io), [self = shared_from_this()](beast::error_code ec, tcp::socket socket) {
      if (!ec) std::make_shared<HttpSession>(self->app_, std::move(socket))->start();
      self->accept();
    });
  }
  App& app_;
  tcp::acceptor acceptor_;
};

}  // namespace

void serve(const ServerConfig& config) {
  boost::system::error_code ec;
  const auto address = asio::ip::make_address(config.host, ec);
  SEGNAV_CHECK(!ec, "--host '" + config.host + "' is not an IP address");
  SEGNAV_CHECK(address.is_loopback() || !config.token.empty(),
               "binding " + config.host + " exposes the server beyond this machine: pass --token T as well");
  SEGNAV_CHECK(std::filesystem::is_regular_file(std::filesystem::path(config.web_root) / "index.html"),
               "--web '" + config.web_root + "' has no index.html (point it at segnav's web_static folder)");
  std::filesystem::create_directories(std::filesystem::path(config.data_dir) / "episodes");

  asio::io_context io(1);
  App app(config, io);
  app.reference_checkpoints = read_reference_checkpoints(config.reference_checkpoints);
  jobs::SupervisorConfig sc;
  sc.data_dir = std::filesystem::absolute(config.data_dir).string();
  sc.max_running = config.max_running_jobs;
  const std::string executable = std::filesystem::read_symlink("/proc/self/exe").string();
  SEGNAV_CHECK(config.executor == "local" || config.executor == "slurm",
               "--executor must be local or slurm, not '" + config.executor + "'");
  jobs::ExecutorFactory make_executor = [&](jobs::ExecutorCallbacks callbacks) -> std::unique_ptr<jobs::Executor> {
    if (config.executor == "slurm") {
      jobs::SlurmExecutorConfig c;
      c.data_dir = sc.data_dir;
      c.worker_executable = executable;
      c.partition = config.slurm_partition;
      c.account = config.slurm_account;
      c.callback_host = config.callback_host;
      c.poll_s = config.slurm_poll_s;
      c.stop_timeout_s = config.stop_timeout_s;
      auto e = std::make_unique<jobs::SlurmExecutor>(io, c, std::move(callbacks));
      std::cout << "segnav: jobs run on Slurm; workers send events to " << c.callback_host << ":" << e->event_port()
                << std::endl;
      return e;
    }
    return std::make_unique<jobs::LocalExecutor>(io, jobs::LocalExecutorConfig{sc.data_dir, executable, config.stop_timeout_s},
                                                 std::move(callbacks));
  };
  app.supervisor = std::make_unique<jobs::Supervisor>(
      app.store, sc,
      jobs::SupervisorListener{[&app](std::int64_t job, const std::string& text) { app.broadcast_text(job, text); },
                               [&app](std::int64_t job, std::shared_ptr<const std::string> frame) {
                                 app.broadcast_frame(job, std::move(frame));
                               }},
      make_executor);
  auto listener = std::make_shared<Listener>(app, tcp::endpoint(address, config.port));
  listener->start();
  std::cout << "segnav serving http://" << config.host << ":" << listener->port() << "/ (data " << config.data_dir << ")"
            << std::endl;

  // Clean stop: stop the jobs gracefully (their last metrics land), then leave.
  asio::signal_set signals(io, SIGINT, SIGTERM);
  asio::steady_timer drain(io);
  auto deadline = std::chrono::steady_clock::now();
  std::function<void()> wait_for_jobs = [&] {
    if (app.supervisor->running() == 0 ||
        std::chrono::steady_clock::now() - deadline > std::chrono::seconds(static_cast<int>(config.stop_timeout_s) + 5)) {
      io.stop();
      return;
    }
    drain.expires_after(std::chrono::milliseconds(50));
    drain.async_wait([&](beast::error_code) { wait_for_jobs(); });
  };
  signals.async_wait([&](beast::error_code, int) {
    std::cout << "segnav stopping: " << app.supervisor->running() << " running job(s)" << std::endl;
    deadline = std::chrono::steady_clock::now();
    app.supervisor->stop_all();
    wait_for_jobs();
  });
  io.run();
}

}  // namespace segnav::backend::http
