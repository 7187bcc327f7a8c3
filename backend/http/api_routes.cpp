#include "backend/http/api_routes.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>

#include "backend/cli/provenance.h"
#include "backend/http/reference_checkpoints.h"
#include "backend/http/scene_routes.h"
#include "backend/http/static_files.h"
#include "backend/jobs/job_kind.h"
#include "backend/media/plot.h"
#include "backend/media/stored_episode.h"
#include "models/core/result_tables.h"
#include "sims/core/text.h"
#include "sims/task/episode.h"

namespace segnav::backend::http {
namespace {

// One request on its way through a route.
struct ApiCall {
  App& app;
  const Request& req;
  const std::string& path;
  const std::map<std::string, std::string>& query;
  std::smatch match;              // the route's groups
  std::optional<store::Job> job;  // a route that names a job: the job
};

struct ApiRoute {
  std::regex path;                   // the whole path
  std::vector<bhttp::verb> methods;  // any other: 405
  bool names_job;                    // group 1 is a job id: 404 when there is no such job
  Response (*handle)(ApiCall&);
};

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
  if (reported.empty() || !(reported.back().values.contains("result_tables") || reported.back().values.contains("tables") ||
                            reported.back().values.contains("markdown")))
    return error_response(req, bhttp::status::not_found, "not_found",
                          "job " + std::to_string(job.id) + " has reported no experiment tables" +
                              (job.kind == "experiment" ? " yet" : " (it is not an experiment job)"));
  const auto& result = reported.back().values;
  // The tables as the run gave them (where it draws page tables, those: in percent); a job recorded
  // before its metric carried them: its page tables, else its Markdown's.
  const bool percent = result.contains("tables");
  const auto tables = result.contains("result_tables") ? models::tables_from_data(result["result_tables"])
                      : percent                        ? models::tables_from_json(result["tables"])
                                                       : models::tables_from_markdown(result["markdown"].get<std::string>());
  const std::string caption = "Made by experiment job " + std::to_string(job.id) + " (`segnav experiment " +
                              job.config.value("name", std::string("?")) + "`" +
                              (result.contains("episodes") && result["episodes"].is_number()
                                   ? ", " + std::to_string(result["episodes"].get<long long>()) + " episodes" : "") +
                              ") at commit " + cli::source_commit() + (percent ? "; percent" : "; numbers as in the results page");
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

// GET /api/health: the server is up, its version and its job counts.
Response get_health(ApiCall& c) {
  auto& sup = *c.app.supervisor;
  const auto& req = c.req;
  return json_response(req, bhttp::status::ok,
                       {{"status", "ok"}, {"version", kVersion}, {"jobs_running", sup.running()}, {"jobs_queued", sup.queued()},
                        {"executor", sup.executor().name()}});
}

// GET /api/compare?jobs=3,7: several jobs side by side: the jobs, their kinds' chart groups, and the
// config fields whose values differ between them (a field a job's config lacks counts as null).
Response get_compare(ApiCall& c) {
  auto& sup = *c.app.supervisor;
  const auto& req = c.req;
  const auto& query = c.query;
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

// GET /api/job-kinds: every kind's schema and charts, and the server's executor.
Response get_job_kinds(ApiCall& c) {
  auto& sup = *c.app.supervisor;
  const auto& req = c.req;
  nlohmann::json kinds = nlohmann::json::array();
  for (const auto& k : jobs::builtin_job_kinds().all()) kinds.push_back(k.to_json());
  return json_response(req, bhttp::status::ok, {{"kinds", kinds}, {"executor", sup.executor().name()}});
}

// GET /api/scenes[/...]: the Scenes page (scene_routes.h).
Response get_scenes(ApiCall& c) {
  auto& app = c.app;
  const auto& req = c.req;
  const auto& query = c.query;
  if (!app.scenes) app.scenes = std::make_unique<SceneBrowser>(app.config.data_dir);
  const auto answer = answer_scenes(*app.scenes, c.path, query);
  Response res{static_cast<bhttp::status>(answer.status), req.version()};
  res.set(bhttp::field::server, "segnav");
  res.set(bhttp::field::content_type, answer.content_type);
  res.set(bhttp::field::cache_control, answer.cache_control);
  res.keep_alive(req.keep_alive());
  res.body() = answer.body;
  res.prepare_payload();
  return res;
}

// GET /api/episodes: the episode files under DATA/episodes.
Response get_episodes(ApiCall& c) { return json_response(c.req, bhttp::status::ok, episode_files(c.app.config.data_dir)); }

// GET /api/checkpoints: the jobs' checkpoints, then the shipped ones.
Response get_checkpoints(ApiCall& c) {
  auto& app = c.app;
  const auto& req = c.req;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& kept : app.store.checkpoints()) {
    auto row = kept.to_json();
    row["camera"] = checkpoint_camera(kept.path);
    list.push_back(row);
  }
  for (const auto& shipped : app.reference_checkpoints) list.push_back(shipped);
  return json_response(req, bhttp::status::ok, {{"checkpoints", list}});
}

// GET /api/jobs: every job.
Response get_jobs(ApiCall& c) {
  auto& sup = *c.app.supervisor;
  const auto& req = c.req;
  nlohmann::json list = nlohmann::json::array();
  for (const auto& [id, job] : sup.jobs()) list.push_back(job.to_json());
  return json_response(req, bhttp::status::ok, {{"jobs", list}});
}

// POST /api/jobs {"kind", "config"}: a job, its config checked against its kind (400 naming the
// field) and queued (429 while the queue is full).
Response post_job(ApiCall& c) {
  auto& sup = *c.app.supervisor;
  auto& app = c.app;
  const auto& req = c.req;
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

// GET /api/plot: a figure of stored metrics (plot_response).
Response get_plot(ApiCall& c) { return plot_response(c.app, c.req, c.query); }

// GET /api/jobs/{id}: the job. DELETE: removes a finished job (409 while it runs).
Response job_itself(ApiCall& c) {
  auto& sup = *c.app.supervisor;
  const auto& req = c.req;
  const auto& job = c.job;
  const std::int64_t id = job->id;
  if (req.method() == bhttp::verb::get) return json_response(req, bhttp::status::ok, job->to_json());
  if (!store::is_finished(job->state))
    return error_response(req, bhttp::status::conflict, "conflict",
                          "job " + std::to_string(id) + " is " + store::job_state_name(job->state) + "; stop it first");
  sup.remove(id);
  Response res{bhttp::status::no_content, req.version()};
  res.keep_alive(req.keep_alive());
  res.prepare_payload();
  return res;
}

// POST /api/jobs/{id}/stop: asks the job to stop (202).
Response stop_job(ApiCall& c) { return json_response(c.req, bhttp::status::accepted, c.app.supervisor->stop(c.job->id)->to_json()); }

// GET /api/jobs/{id}/tables | trajectories | trajectory | replay | metrics | log.
Response job_reading(ApiCall& c) {
  auto& app = c.app;
  const auto& req = c.req;
  const auto& query = c.query;
  const auto& job = c.job;
  const std::int64_t id = job->id;
  const std::string action = c.match[2].str();
  if (action == "tables") return experiment_tables_response(app, req, *job, query);
  if (action == "trajectories") {
    return json_response(req, bhttp::status::ok,
                         {{"trajectories", app.store.trajectories(id)},
                          {"cap", job->config.value("trajectory_cap", 0)},
                          {"dropped", app.store.trajectories_dropped(id)}});
  }
  if (action == "trajectory" || action == "replay") {
    const std::string episode = query.count("episode") ? query.at("episode") : "";
    const std::string scene = query.count("scene") ? query.at("scene") : "";
    if (episode.empty())
      return error_response(req, bhttp::status::bad_request, "bad_request", "give the episode id: ?episode=ID", "episode");
    const auto trajectory = app.store.trajectory(id, scene, episode);
    if (!trajectory)
      return error_response(req, bhttp::status::not_found, "not_found",
                            "job " + std::to_string(id) + " keeps no trajectory of episode " + episode +
                                (scene.empty() ? "" : " in " + scene) + " (see GET /api/jobs/" + std::to_string(id) +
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
      const auto metrics = app.store.metrics_downsampled(id, kind, static_cast<int>(*points), since, &rows);
      nlohmann::json list = nlohmann::json::array();
      for (const auto& mt : metrics) list.push_back(mt.to_json());
      return json_response(req, bhttp::status::ok,
                           {{"metrics", list}, {"next", metrics.empty() ? since : metrics.back().seq}, {"rows", rows},
                            {"downsampled", static_cast<std::int64_t>(metrics.size()) < rows}});
    }
    const auto metrics = app.store.metrics(id, since, kind);
    nlohmann::json list = nlohmann::json::array();
    for (const auto& mt : metrics) list.push_back(mt.to_json());
    return json_response(req, bhttp::status::ok, {{"metrics", list}, {"next", metrics.empty() ? since : metrics.back().seq}});
  }
  // log
  std::ifstream in(std::filesystem::path(app.config.data_dir) / "jobs" / std::to_string(id) / "log.txt");
  std::stringstream text;
  text << in.rdbuf();
  Response res{bhttp::status::ok, req.version()};
  res.set(bhttp::field::content_type, "text/plain; charset=utf-8");
  res.keep_alive(req.keep_alive());
  res.body() = text.str();
  res.prepare_payload();
  return res;
}

// GET /api/jobs/{id}/videos[/{file}] (job_video_response).
Response job_videos(ApiCall& c) { return job_video_response(c.app, c.req, c.job->id, c.match[3].str()); }

// The routes, tried in this order; the first whose pattern matches the whole path answers.
const std::vector<ApiRoute>& api_routes() {
  using bhttp::verb;
  static const std::vector<ApiRoute> routes = {
      {std::regex("/api/health"), {verb::get}, false, get_health},
      {std::regex("/api/compare"), {verb::get}, false, get_compare},
      {std::regex("/api/job-kinds"), {verb::get}, false, get_job_kinds},
      {std::regex("/api/scenes(/.*)?"), {verb::get}, false, get_scenes},
      {std::regex("/api/episodes"), {verb::get}, false, get_episodes},
      {std::regex("/api/checkpoints"), {verb::get}, false, get_checkpoints},
      {std::regex("/api/jobs"), {verb::get}, false, get_jobs},
      {std::regex("/api/jobs"), {verb::post}, false, post_job},
      {std::regex("/api/plot"), {verb::get}, false, get_plot},
      {std::regex("/api/jobs/([^/]+)/videos(/([^/]+))?"), {verb::get}, true, job_videos},
      {std::regex("/api/jobs/([^/]+)"), {verb::get, verb::delete_}, true, job_itself},
      {std::regex("/api/jobs/([^/]+)/stop"), {verb::post}, true, stop_job},
      {std::regex("/api/jobs/([^/]+)/(metrics|log|trajectories|trajectory|replay|tables)"), {verb::get}, true, job_reading},
  };
  return routes;
}

}  // namespace

Response handle_api(App& app, const Request& req, const std::string& path, const std::map<std::string, std::string>& query) {
  const auto method = req.method();
  if ((method == bhttp::verb::post || method == bhttp::verb::delete_) && !authorised(app, req, ""))
    return error_response(req, bhttp::status::unauthorized, "unauthorized", "this server needs Authorization: Bearer <token>");
  ApiCall call{app, req, path, query, {}, std::nullopt};
  bool path_known = false;
  for (const auto& route : api_routes()) {
    std::smatch match;
    if (!std::regex_match(path, match, route.path)) continue;
    if (route.names_job && !path_known) {
      const auto id = parse_id(match[1].str());
      call.job = id ? app.supervisor->job(*id) : std::nullopt;
      if (!call.job) return error_response(req, bhttp::status::not_found, "not_found", "no job " + match[1].str());
    }
    path_known = true;
    if (std::find(route.methods.begin(), route.methods.end(), method) == route.methods.end()) continue;
    call.match = std::move(match);
    return route.handle(call);
  }
  if (path_known)
    return error_response(req, bhttp::status::method_not_allowed, "method_not_allowed",
                          std::string(req.method_string()) + " is not allowed on " + path);
  return error_response(req, bhttp::status::not_found, "not_found", "no API endpoint " + path);
}

}  // namespace segnav::backend::http
