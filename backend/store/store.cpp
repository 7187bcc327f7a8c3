#include "backend/store/store.h"

#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>

#include "sims/core/check.h"

namespace segnav::backend::store {
namespace {

// A prepared statement that finalises itself.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    SEGNAV_CHECK(sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) == SQLITE_OK,
                 std::string("store: cannot prepare '") + sql + "': " + sqlite3_errmsg(db));
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement& bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_, i, v); return *this; }
  Statement& bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); return *this; }
  Statement& bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.data(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
    return *this;
  }
  Statement& bind_null(int i) { sqlite3_bind_null(stmt_, i); return *this; }
  bool step() {
    const int rc = sqlite3_step(stmt_);
    SEGNAV_CHECK(rc == SQLITE_ROW || rc == SQLITE_DONE, std::string("store: ") + sqlite3_errmsg(db_));
    return rc == SQLITE_ROW;
  }
  void reset() { sqlite3_reset(stmt_); sqlite3_clear_bindings(stmt_); }
  std::int64_t integer(int c) const { return sqlite3_column_int64(stmt_, c); }
  double real(int c) const { return sqlite3_column_double(stmt_, c); }
  bool null(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::string text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, c));
    return p ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c))) : std::string();
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

nlohmann::json parse_or_empty(const std::string& text) {
  if (text.empty()) return nlohmann::json::object();
  return nlohmann::json::parse(text, nullptr, false);
}

std::string iso_time(double seconds) {
  if (seconds <= 0) return "";
  const std::time_t t = static_cast<std::time_t>(seconds);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buffer;
}

nlohmann::json time_or_null(double seconds) {
  return seconds > 0 ? nlohmann::json(iso_time(seconds)) : nlohmann::json(nullptr);
}

constexpr const char* kJobColumns =
    "id, kind, config, state, created_at, started_at, finished_at, exit_status, error, summary, executor";

Job read_job(const Statement& s) {
  Job j;
  j.id = s.integer(0);
  j.kind = s.text(1);
  j.config = parse_or_empty(s.text(2));
  const std::string state = s.text(3);
  for (auto candidate : {JobState::kQueued, JobState::kRunning, JobState::kSucceeded, JobState::kFailed, JobState::kStopped,
                         JobState::kCancelled})
    if (state == job_state_name(candidate)) j.state = candidate;
  j.created_at = s.real(4);
  j.started_at = s.real(5);
  j.finished_at = s.real(6);
  if (!s.null(7)) j.exit_status = static_cast<int>(s.integer(7));
  j.error = s.text(8);
  j.summary = parse_or_empty(s.text(9));
  j.executor = parse_or_empty(s.text(10));
  return j;
}

}  // namespace

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

const char* job_state_name(JobState state) {
  switch (state) {
    case JobState::kQueued: return "queued";
    case JobState::kRunning: return "running";
    case JobState::kSucceeded: return "succeeded";
    case JobState::kFailed: return "failed";
    case JobState::kStopped: return "stopped";
    case JobState::kCancelled: return "cancelled";
  }
  return "unknown";
}

bool is_finished(JobState state) {
  return state == JobState::kSucceeded || state == JobState::kFailed || state == JobState::kStopped ||
         state == JobState::kCancelled;
}

nlohmann::json Job::to_json() const {
  return {{"id", id},
          {"kind", kind},
          {"config", config},
          {"state", job_state_name(state)},
          {"created_at", time_or_null(created_at)},
          {"started_at", time_or_null(started_at)},
          {"finished_at", time_or_null(finished_at)},
          {"exit_status", exit_status ? nlohmann::json(*exit_status) : nlohmann::json(nullptr)},
          {"error", error.empty() ? nlohmann::json(nullptr) : nlohmann::json(error)},
          {"summary", summary},
          {"executor", executor}};
}

nlohmann::json Metric::to_json() const {
  return {{"seq", seq}, {"kind", kind}, {"step", step}, {"time", time}, {"values", values}};
}

nlohmann::json Checkpoint::to_json() const {
  return {{"id", id},     {"job_id", job_id},   {"kind", kind},
          {"path", path}, {"step", step},       {"metrics", metrics},
          {"created_at", time_or_null(created_at)}};
}

Store::Store(const std::string& path, bool read_only) : path_(path) {
  const int flags = read_only ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  if (sqlite3_open_v2(path.c_str(), &db_, flags | SQLITE_OPEN_FULLMUTEX, nullptr) != SQLITE_OK) {
    const std::string message = db_ ? sqlite3_errmsg(db_) : "out of memory";
    sqlite3_close(db_);
    db_ = nullptr;
    throw Error(path + ": cannot open the job database: " + message);
  }
  sqlite3_busy_timeout(db_, 5000);
  if (read_only) return;
  exec("PRAGMA journal_mode=WAL");
  exec("PRAGMA synchronous=NORMAL");  // WAL + NORMAL: durable across process kills
  exec("PRAGMA foreign_keys=ON");
  exec(R"sql(
    CREATE TABLE IF NOT EXISTS jobs (
      id INTEGER PRIMARY KEY AUTOINCREMENT, kind TEXT NOT NULL, config TEXT NOT NULL,
      state TEXT NOT NULL, created_at REAL NOT NULL, started_at REAL NOT NULL DEFAULT 0,
      finished_at REAL NOT NULL DEFAULT 0, exit_status INTEGER, error TEXT NOT NULL DEFAULT '',
      summary TEXT NOT NULL DEFAULT '{}');
    CREATE TABLE IF NOT EXISTS metrics (
      seq INTEGER PRIMARY KEY AUTOINCREMENT, job_id INTEGER NOT NULL REFERENCES jobs(id) ON DELETE CASCADE,
      kind TEXT NOT NULL, step INTEGER NOT NULL, time REAL NOT NULL, "values" TEXT NOT NULL);
    CREATE INDEX IF NOT EXISTS metrics_by_job ON metrics(job_id, seq);
    CREATE INDEX IF NOT EXISTS metrics_by_kind ON metrics(job_id, kind, seq);
    CREATE TABLE IF NOT EXISTS trajectories (
      id INTEGER PRIMARY KEY AUTOINCREMENT, job_id INTEGER NOT NULL, scene_id TEXT NOT NULL, episode_id TEXT NOT NULL,
      steps INTEGER NOT NULL, data TEXT NOT NULL);
    CREATE INDEX IF NOT EXISTS trajectories_by_job ON trajectories(job_id, id);
    CREATE TABLE IF NOT EXISTS trajectory_drops (job_id INTEGER PRIMARY KEY, dropped INTEGER NOT NULL);
    CREATE TABLE IF NOT EXISTS checkpoints (
      id INTEGER PRIMARY KEY AUTOINCREMENT, job_id INTEGER, kind TEXT NOT NULL, path TEXT NOT NULL,
      step INTEGER NOT NULL, metrics TEXT NOT NULL, created_at REAL NOT NULL);
  )sql");
  // Databases made before jobs recorded their executor gain the column.
  bool has_executor = false;
  for (Statement s(db_, "PRAGMA table_info(jobs)"); s.step();) has_executor |= s.text(1) == "executor";
  if (!has_executor) exec("ALTER TABLE jobs ADD COLUMN executor TEXT NOT NULL DEFAULT '{}'");
}

Store::~Store() {
  if (db_) sqlite3_close(db_);
}

void Store::exec(const char* sql) const {
  char* message = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &message) != SQLITE_OK) {
    const std::string text = message ? message : "unknown error";
    sqlite3_free(message);
    throw Error(path_ + ": " + text);
  }
}

Job Store::create_job(const std::string& kind, const nlohmann::json& config) {
  Statement s(db_, "INSERT INTO jobs (kind, config, state, created_at) VALUES (?, ?, 'queued', ?)");
  s.bind(1, kind).bind(2, config.dump()).bind(3, now_seconds()).step();
  return *job(sqlite3_last_insert_rowid(db_));
}

std::optional<Job> Store::job(std::int64_t id) const {
  Statement s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs WHERE id = ?").c_str());
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s);
}

std::vector<Job> Store::jobs() const {
  Statement s(db_, (std::string("SELECT ") + kJobColumns + " FROM jobs ORDER BY id DESC").c_str());
  std::vector<Job> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

void Store::update_job(const Job& j) {
  Statement s(db_,
              "UPDATE jobs SET state = ?, started_at = ?, finished_at = ?, exit_status = ?, error = ?, "
              "summary = ?, executor = ? WHERE id = ?");
  s.bind(1, std::string(job_state_name(j.state))).bind(2, j.started_at).bind(3, j.finished_at);
  if (j.exit_status) s.bind(4, static_cast<std::int64_t>(*j.exit_status));
  else s.bind_null(4);
  s.bind(5, j.error).bind(6, j.summary.dump()).bind(7, j.executor.dump()).bind(8, j.id).step();
}

void Store::delete_job(std::int64_t id) {
  Statement(db_, "DELETE FROM metrics WHERE job_id = ?").bind(1, id).step();
  Statement(db_, "DELETE FROM checkpoints WHERE job_id = ?").bind(1, id).step();  // its files go with the job folder
  Statement(db_, "DELETE FROM trajectories WHERE job_id = ?").bind(1, id).step();
  Statement(db_, "DELETE FROM trajectory_drops WHERE job_id = ?").bind(1, id).step();
  Statement(db_, "DELETE FROM jobs WHERE id = ?").bind(1, id).step();
}

int Store::fail_interrupted_jobs() {
  Statement s(db_,
              "UPDATE jobs SET state = 'failed', finished_at = ?, error = 'the server stopped while the job "
              "was running' WHERE state = 'running'");
  s.bind(1, now_seconds()).step();
  return sqlite3_changes(db_);
}

int Store::delete_metrics_after(std::int64_t job_id, std::int64_t step, const std::vector<std::string>& kinds) {
  int removed = 0;
  for (const auto& kind : kinds) {
    Statement(db_, "DELETE FROM metrics WHERE job_id = ? AND kind = ? AND step > ?").bind(1, job_id).bind(2, kind).bind(3, step).step();
    removed += sqlite3_changes(db_);
  }
  return removed;
}

std::int64_t Store::add_metric(std::int64_t job_id, const std::string& kind, std::int64_t step, double time,
                               const nlohmann::json& values) {
  std::vector<Metric> one{{0, job_id, kind, step, time, values}};
  add_metrics(one);
  return one[0].seq;
}

void Store::add_metrics(std::vector<Metric>& metrics) {
  if (metrics.empty()) return;
  exec("BEGIN");
  try {
    Statement s(db_, "INSERT INTO metrics (job_id, kind, step, time, \"values\") VALUES (?, ?, ?, ?, ?)");
    for (auto& m : metrics) {
      s.bind(1, m.job_id).bind(2, m.kind).bind(3, m.step).bind(4, m.time).bind(5, m.values.dump()).step();
      m.seq = sqlite3_last_insert_rowid(db_);
      s.reset();
    }
    exec("COMMIT");
  } catch (...) {
    exec("ROLLBACK");
    throw;
  }
}

std::vector<Metric> Store::metrics(std::int64_t job_id, std::int64_t since, const std::string& kind, int limit) const {
  Statement s(db_, kind.empty()
                       ? "SELECT seq, job_id, kind, step, time, \"values\" FROM metrics WHERE job_id = ? AND seq > ? "
                         "ORDER BY seq LIMIT ?"
                       : "SELECT seq, job_id, kind, step, time, \"values\" FROM metrics WHERE job_id = ? AND seq > ? "
                         "AND kind = ? ORDER BY seq LIMIT ?");
  s.bind(1, job_id).bind(2, since);
  if (kind.empty()) s.bind(3, static_cast<std::int64_t>(limit));
  else s.bind(3, kind).bind(4, static_cast<std::int64_t>(limit));
  std::vector<Metric> out;
  while (s.step())
    out.push_back({s.integer(0), s.integer(1), s.text(2), s.integer(3), s.real(4), parse_or_empty(s.text(5))});
  return out;
}

std::vector<Metric> Store::metrics_downsampled(std::int64_t job_id, const std::string& kind, int max_points,
                                               std::int64_t since, std::int64_t* rows) const {
  // The sequence numbers come from the (job, kind, seq) index alone; only the chosen rows are
  // read whole, each by its key.
  std::vector<std::int64_t> seqs;
  Statement all(db_, "SELECT seq FROM metrics WHERE job_id = ? AND kind = ? AND seq > ? ORDER BY seq");
  all.bind(1, job_id).bind(2, kind).bind(3, since);
  while (all.step()) seqs.push_back(all.integer(0));
  const auto n = static_cast<std::int64_t>(seqs.size());
  if (rows) *rows = n;
  const std::int64_t points = std::max(1, max_points);
  const std::int64_t stride = std::max<std::int64_t>(1, (n + points - 1) / points);
  std::vector<Metric> out;
  Statement one(db_, "SELECT seq, job_id, kind, step, time, \"values\" FROM metrics WHERE seq = ?");
  for (std::int64_t k = 0; k < n; ++k) {
    if (k % stride != 0 && k != n - 1) continue;
    one.reset();
    one.bind(1, seqs[static_cast<std::size_t>(k)]);
    if (one.step())
      out.push_back({one.integer(0), one.integer(1), one.text(2), one.integer(3), one.real(4), parse_or_empty(one.text(5))});
  }
  return out;
}

void Store::add_trajectory(std::int64_t job_id, const std::string& scene_id, const std::string& episode_id,
                           const nlohmann::json& trajectory, int cap) {
  if (cap <= 0) return;
  const auto steps = trajectory.contains("poses") ? static_cast<std::int64_t>(trajectory["poses"].size()) : 0;
  Statement(db_, "INSERT INTO trajectories (job_id, scene_id, episode_id, steps, data) VALUES (?, ?, ?, ?, ?)")
      .bind(1, job_id).bind(2, scene_id).bind(3, episode_id).bind(4, steps).bind(5, trajectory.dump()).step();
  Statement count(db_, "SELECT COUNT(*) FROM trajectories WHERE job_id = ?");
  count.bind(1, job_id);
  const std::int64_t n = count.step() ? count.integer(0) : 0;
  if (n <= cap) return;
  Statement(db_, "DELETE FROM trajectories WHERE id IN (SELECT id FROM trajectories WHERE job_id = ? ORDER BY id LIMIT ?)")
      .bind(1, job_id).bind(2, n - cap).step();
  Statement(db_, "INSERT INTO trajectory_drops (job_id, dropped) VALUES (?, ?) "
                 "ON CONFLICT(job_id) DO UPDATE SET dropped = dropped + excluded.dropped")
      .bind(1, job_id).bind(2, n - cap).step();
}

nlohmann::json Store::trajectories(std::int64_t job_id) const {
  Statement s(db_, "SELECT scene_id, episode_id, steps FROM trajectories WHERE job_id = ? ORDER BY id");
  s.bind(1, job_id);
  nlohmann::json out = nlohmann::json::array();
  while (s.step()) out.push_back({{"scene_id", s.text(0)}, {"episode_id", s.text(1)}, {"steps", s.integer(2)}});
  return out;
}

std::optional<nlohmann::json> Store::trajectory(std::int64_t job_id, const std::string& scene_id,
                                                const std::string& episode_id) const {
  Statement s(db_, "SELECT data FROM trajectories WHERE job_id = ? AND episode_id = ? AND (? = '' OR scene_id = ?) "
                   "ORDER BY id DESC LIMIT 1");
  s.bind(1, job_id).bind(2, episode_id).bind(3, scene_id).bind(4, scene_id);
  if (!s.step()) return std::nullopt;
  return parse_or_empty(s.text(0));
}

std::int64_t Store::trajectories_dropped(std::int64_t job_id) const {
  Statement s(db_, "SELECT dropped FROM trajectory_drops WHERE job_id = ?");
  s.bind(1, job_id);
  return s.step() ? s.integer(0) : 0;
}

std::int64_t Store::register_checkpoint(const Checkpoint& c) {
  const double created = c.created_at > 0 ? c.created_at : now_seconds();
  Statement find(db_, "SELECT id FROM checkpoints WHERE job_id = ? AND path = ?");
  find.bind(1, c.job_id).bind(2, c.path);
  if (find.step()) {
    const std::int64_t id = find.integer(0);
    Statement s(db_, "UPDATE checkpoints SET kind = ?, step = ?, metrics = ?, created_at = ? WHERE id = ?");
    s.bind(1, c.kind).bind(2, c.step).bind(3, c.metrics.dump()).bind(4, created).bind(5, id).step();
    return id;
  }
  Statement s(db_, "INSERT INTO checkpoints (job_id, kind, path, step, metrics, created_at) VALUES (?, ?, ?, ?, ?, ?)");
  s.bind(1, c.job_id).bind(2, c.kind).bind(3, c.path).bind(4, c.step).bind(5, c.metrics.dump()).bind(6, created).step();
  return sqlite3_last_insert_rowid(db_);
}

std::vector<Checkpoint> Store::checkpoints() const {
  Statement s(db_, "SELECT id, job_id, kind, path, step, metrics, created_at FROM checkpoints ORDER BY created_at DESC, id DESC");
  std::vector<Checkpoint> out;
  while (s.step())
    out.push_back({s.integer(0), s.integer(1), s.text(2), s.text(3), s.integer(4), parse_or_empty(s.text(5)), s.real(6)});
  return out;
}

}  // namespace segnav::backend::store
