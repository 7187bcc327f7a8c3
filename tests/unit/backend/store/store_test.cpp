// The SQLite store on a real file: jobs, metrics and checkpoints written, read back after reopening,
// the crash rule for interrupted jobs, and a file that is not a database refused by name.
#include "backend/store/store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include "tests/support/error_of.h"

namespace segnav::backend::store {
namespace {

namespace fs = std::filesystem;
using test::error_of;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("segnav_store_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    path_ = (dir_ / "segnav.db").string();
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
  std::string path_;
};

TEST_F(StoreTest, JobsMetricsAndCheckpointsSurviveReopening) {
  std::int64_t id = 0;
  {
    Store store(path_);
    auto job = store.create_job("eval", {{"episodes", 3}});
    id = job.id;
    EXPECT_GT(id, 0);
    EXPECT_EQ(job.state, JobState::kQueued);
    job.state = JobState::kSucceeded;
    job.exit_status = 0;
    job.summary = {{"success", 0.5}};
    job.finished_at = now_seconds();
    store.update_job(job);
    std::vector<Metric> burst;
    for (int i = 0; i < 3; ++i) burst.push_back({0, id, "episode", i, now_seconds(), {{"i", i}}});
    store.add_metrics(burst);
    EXPECT_LT(burst[0].seq, burst[2].seq) << "seq filled in order";
    store.add_metric(id, "summary", 3, now_seconds(), {{"success", 0.5}});
    Checkpoint c;
    c.job_id = id;
    c.kind = "goalreacher";
    c.path = "/x/latest.pt";
    c.step = 10;
    const auto first = store.register_checkpoint(c);
    c.step = 20;
    EXPECT_EQ(store.register_checkpoint(c), first) << "the same file written again keeps its row";
  }
  Store store(path_);
  const auto job = store.job(id);
  ASSERT_TRUE(job);
  EXPECT_EQ(job->kind, "eval");
  EXPECT_EQ(job->config["episodes"], 3);
  EXPECT_EQ(job->state, JobState::kSucceeded);
  EXPECT_EQ(job->summary["success"], 0.5);
  EXPECT_EQ(store.metrics(id).size(), 4u);
  EXPECT_EQ(store.metrics(id, 0, "episode").size(), 3u);
  const auto after_first = store.metrics(id, store.metrics(id).front().seq);
  EXPECT_EQ(after_first.size(), 3u) << "since = a seq gives the ones after it";
  ASSERT_EQ(store.checkpoints().size(), 1u);
  EXPECT_EQ(store.checkpoints()[0].step, 20);
  store.delete_job(id);
  EXPECT_FALSE(store.job(id));
  EXPECT_TRUE(store.metrics(id).empty());
  EXPECT_TRUE(store.checkpoints().empty()) << "a job's rows go with it";
}

TEST_F(StoreTest, ARunningJobOfADeadServerIsFailedAndAQueuedOneWaits) {
  Store store(path_);
  auto running = store.create_job("eval", nlohmann::json::object());
  running.state = JobState::kRunning;
  running.started_at = now_seconds();
  store.update_job(running);
  const auto queued = store.create_job("eval", nlohmann::json::object());
  EXPECT_EQ(store.fail_interrupted_jobs(), 1);
  EXPECT_EQ(store.job(running.id)->state, JobState::kFailed);
  EXPECT_NE(store.job(running.id)->error.find("server stopped"), std::string::npos);
  EXPECT_EQ(store.job(queued.id)->state, JobState::kQueued);
  EXPECT_EQ(store.jobs().front().id, queued.id) << "newest first";
}

TEST_F(StoreTest, ChartsGetEvenlySpacedRowsEndingWithTheLast) {
  Store store(path_);
  const auto job = store.create_job("train-goalreacher", nlohmann::json::object());
  std::vector<Metric> rows;
  for (int k = 0; k < 100000; ++k) {
    rows.push_back({0, job.id, "train", k, 0.0, {{"loss", 1.0 / (k + 1)}}});
    if (k % 10 == 0) rows.push_back({0, job.id, "episode", k, 0.0, {{"success", 1}}});
  }
  store.add_metrics(rows);
  std::int64_t stored = 0;
  const auto points = store.metrics_downsampled(job.id, "train", 2000, 0, &stored);
  EXPECT_EQ(stored, 100000);
  ASSERT_GE(points.size(), 2000u);
  ASSERT_LE(points.size(), 2001u);
  EXPECT_EQ(points.front().step, 0);
  EXPECT_EQ(points.back().step, 99999) << "the newest row is always there";
  for (std::size_t k = 1; k + 1 < points.size(); ++k) {
    ASSERT_EQ(points[k].kind, "train");
    ASSERT_EQ(points[k].step - points[k - 1].step, 50) << "every 50th row";
  }
  // Fewer rows than points: all of them.
  const auto episodes = store.metrics_downsampled(job.id, "episode", 20000);
  EXPECT_EQ(episodes.size(), 10000u);
}

TEST_F(StoreTest, AFileThatIsNotADatabaseIsRefusedByName) {
  std::ofstream(path_) << "this is not sqlite, just some text that is long enough to have a header page";
  const auto why = error_of([&] {
    Store store(path_);
    store.jobs();
  });
  EXPECT_NE(why.find(path_), std::string::npos) << why;
}

}  // namespace
}  // namespace segnav::backend::store
