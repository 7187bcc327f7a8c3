// The TCP event stream between a worker and the server, both ends real, on loopback: order and
// exactly-once delivery across broken connections, and refusals of wrong, unknown and reused
// secrets; the Slurm text the executor reads.
#include <gtest/gtest.h>

#include <atomic>
#include <future>
#include <thread>

#include "backend/jobs/event_channel.h"
#include "backend/jobs/event_server.h"
#include "backend/jobs/slurm_commands.h"
#include "models/rl/distributed_config.h"

namespace segnav::backend::jobs {
namespace {

// An EventServer on its own io thread, recording what it receives.
struct ServerOnThread {
  boost::asio::io_context io;
  std::unique_ptr<EventServer> server;
  std::mutex mutex;
  std::vector<std::string> received;  // payloads in arrival order
  std::vector<std::string> log;
  std::thread thread;
  boost::asio::executor_work_guard<boost::asio::io_context::executor_type> work{io.get_executor()};

  ServerOnThread() {
    server = std::make_unique<EventServer>(io, "127.0.0.1", 0,
                                           EventServerCallbacks{[this](std::int64_t, std::vector<Event>& events) {
                                                                  std::lock_guard<std::mutex> lock(mutex);
                                                                  for (auto& e : events) received.push_back(e.payload);
                                                                },
                                                                {},
                                                                [this](const std::string& line) {
                                                                  std::lock_guard<std::mutex> lock(mutex);
                                                                  log.push_back(line);
                                                                }});
    thread = std::thread([this] { io.run(); });
  }
  ~ServerOnThread() {
    boost::asio::post(io, [this] { server.reset(); });
    work.reset();
    thread.join();
  }
  template <class F>
  void on_io(F f) {
    std::promise<void> done;
    boost::asio::post(io, [&] {
      f();
      done.set_value();
    });
    done.get_future().wait();
  }
  std::vector<std::string> payloads() {
    std::lock_guard<std::mutex> lock(mutex);
    return received;
  }
  std::string joined_log() {
    std::lock_guard<std::mutex> lock(mutex);
    std::string out;
    for (const auto& l : log) out += l + "\n";
    return out;
  }
};

TcpEventSinkConfig sink_config(int port, const std::string& secret) {
  TcpEventSinkConfig c;
  c.host = "127.0.0.1";
  c.port = port;
  c.job = 7;
  c.secret = secret;
  c.reconnect_s = 5;
  return c;
}

TEST(EventChannel, EventsArriveInOrderOnceAcrossBrokenConnections) {
  ServerOnThread s;
  s.on_io([&] { s.server->expect(7, "right"); });
  TcpEventSink sink(sink_config(s.server->port(), "right"));
  for (int i = 0; i < 600; ++i) {
    ASSERT_TRUE(sink.send(EventType::kLog, "event " + std::to_string(i)));
    if (i == 100 || i == 350 || i == 351) sink.break_connection();  // network blips, some mid-burst
  }
  ASSERT_TRUE(sink.flush(10));
  EXPECT_EQ(sink.acknowledged(), 600u);
  EXPECT_GE(sink.connections(), 3);
  const auto got = s.payloads();
  ASSERT_EQ(got.size(), 600u);
  for (int i = 0; i < 600; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], "event " + std::to_string(i));
}

TEST(EventChannel, WrongUnknownAndReusedSecretsAreRefusedAndLogged) {
  ServerOnThread s;
  s.on_io([&] { s.server->expect(7, "right"); });
  auto refusal = [&](const std::string& secret, std::int64_t job) {
    auto c = sink_config(s.server->port(), secret);
    c.job = job;
    try {
      TcpEventSink sink(c);
    } catch (const Error& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(refusal("wrong", 7).find("wrong secret for job 7"), std::string::npos);
  EXPECT_NE(refusal("right", 8).find("job 8 is not running"), std::string::npos);
  {
    TcpEventSink sink(sink_config(s.server->port(), "right"));
    ASSERT_TRUE(sink.send(EventType::kLog, "while running"));
    ASSERT_TRUE(sink.flush(5));
  }
  s.on_io([&] { s.server->retire(7); });
  EXPECT_NE(refusal("right", 7).find("has ended"), std::string::npos);
  EXPECT_EQ(s.payloads(), std::vector<std::string>{"while running"});
  const auto log = s.joined_log();
  EXPECT_NE(log.find("refused: wrong secret for job 7"), std::string::npos) << log;
  EXPECT_NE(log.find("has ended"), std::string::npos) << log;
}

TEST(EventChannel, ANewStreamForTheJobStartsItsCountAfresh) {
  ServerOnThread s;
  s.on_io([&] { s.server->expect(7, "right"); });
  {
    TcpEventSink first(sink_config(s.server->port(), "right"));
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(first.send(EventType::kLog, "first " + std::to_string(i)));
    ASSERT_TRUE(first.flush(5));
  }
  // A restarted worker is a new stream: its events are new, none is taken for a resend.
  TcpEventSink second(sink_config(s.server->port(), "right"));
  ASSERT_TRUE(second.send(EventType::kLog, "second 0"));
  ASSERT_TRUE(second.flush(5));
  EXPECT_EQ(s.payloads().size(), 6u);
  EXPECT_EQ(s.payloads().back(), "second 0");
}

TEST(SlurmText, ScontrolRecordsHostListsAndTimes) {
  const auto r = parse_scontrol_record(
      "JobId=12 JobName=segnav-3-eval UserId=root(0) JobState=PENDING Reason=BeginTime Dependency=(null) Requeue=1 "
      "Restarts=1 ExitCode=0:0 NodeList=(null) Command=/tmp/a b/slurm.sh WorkDir=/tmp\n");
  EXPECT_EQ(r.at("JobId"), "12");
  EXPECT_EQ(r.at("JobState"), "PENDING");
  EXPECT_EQ(r.at("Reason"), "BeginTime");
  EXPECT_EQ(r.at("Restarts"), "1");
  EXPECT_EQ(r.at("Command"), "/tmp/a b/slurm.sh");
  EXPECT_EQ(r.at("WorkDir"), "/tmp");
  EXPECT_EQ(models::rl::first_slurm_host("node[03-05,7],gpu1"), "node03");
  EXPECT_EQ(models::rl::first_slurm_host("vm"), "vm");
  EXPECT_EQ(models::rl::first_slurm_host("a1,b[1-2]"), "a1");
  EXPECT_EQ(slurm_time_seconds("45"), 45 * 60);
  EXPECT_EQ(slurm_time_seconds("1:30"), 90);
  EXPECT_EQ(slurm_time_seconds("2:00:00"), 7200);
  EXPECT_EQ(slurm_time_seconds("1-02"), 26 * 3600);
  EXPECT_EQ(slurm_time_seconds("soon"), -1);
}

}  // namespace
}  // namespace segnav::backend::jobs
