// Jobs on a real Slurm cluster: one node on 127.0.0.1 (slurm_cluster.sh: munged, slurmctld and
// slurmd from Debian's packages), started for each test and stopped after it, and a real
// `segnav serve --executor slurm` driven through its REST API and WebSocket stream.
#include <gtest/gtest.h>

#include <cstdio>

#include "backend/jobs/event_channel.h"
#include "tests/support/service_client.h"

namespace segnav::test::service {
namespace {

// The cluster for one test.
class SlurmTest : public ::testing::Test {
 protected:
  void SetUp() override {
    cluster_ = scratch_.path / "cluster";
    int status = 0;
    const std::string out = run("bash " + script() + " start " + cluster_.string(), status, true);
    ASSERT_EQ(status, 0) << out;
    const auto at = out.find("export SLURM_CONF=");
    ASSERT_NE(at, std::string::npos) << out;
    std::string conf = out.substr(at + 18);
    conf = conf.substr(0, conf.find('\n'));
    ::setenv("SLURM_CONF", conf.c_str(), 1);  // the server, sbatch and scontrol read it
    data_ = scratch_.path / "data";
    fs::create_directories(data_);
  }
  void TearDown() override {
    // What the cluster saw, for a failure that depends on Slurm's timing.
    if (HasFailure())
      for (const char* log : {"slurmctld.log", "slurmd.log"})
        std::cerr << "--- " << log << " (last lines)\n" << slurm("tail -n 40 " + (cluster_ / "log" / log).string()) << "\n";
    int status = 0;
    run("bash " + script() + " stop " + cluster_.string(), status, true);
    ::unsetenv("SLURM_CONF");
  }
  static std::string script() { return std::string(SEGNAV_SOURCE_DIR) + "/tests/slurm/slurm_cluster.sh"; }

  // `command` against the test cluster; its output.
  static std::string slurm(const std::string& command) {
    int status = 0;
    return run(command, status, true);
  }
  static std::int64_t slurm_id(const json& job) { return job["executor"].value("slurm_job_id", std::int64_t{-1}); }
  // A requeued job waits about two minutes (BeginTime): start it now. Not in the second its last
  // run ended, though: slurmd refuses a credential of that second for the job id it has just
  // revoked ("Job credential revoked"), which is why Slurm's own delay exists.
  static void release(const std::string& sid) {
    std::this_thread::sleep_for(2s);
    slurm("scontrol update JobId=" + sid + " StartTime=now");
  }

  // Polls the job until `pred` holds for it.
  static json wait_for(int port, std::int64_t id, const std::function<bool(const json&)>& pred, const std::string& what,
                       std::chrono::seconds timeout = 120s) {
    const auto end = Clock::now() + timeout;
    json job;
    while (Clock::now() < end) {
      job = get_job(port, id);
      if (pred(job)) return job;
      std::this_thread::sleep_for(100ms);
    }
    ADD_FAILURE() << "job " << id << ": " << what << " did not happen in " << timeout.count() << " s; last " << job.dump();
    return job;
  }

  // The job's train metrics' steps, in order.
  static std::vector<std::int64_t> train_steps(int port, std::int64_t id) {
    std::vector<std::int64_t> steps;
    for (const auto& m : metrics(port, id, "?kind=train")) steps.push_back(m["step"].get<std::int64_t>());
    return steps;
  }

  TempDir scratch_;
  fs::path cluster_, data_;
};

int event_port(const Server& server) {
  static const std::regex line(R"(workers send events to 127\.0\.0\.1:(\d+))");
  std::smatch m;
  const std::string text = server.output();
  return std::regex_search(text, m, line) ? std::stoi(m[1].str()) : -1;
}

// A short DD-PPO run: 2 environments x 16 steps per rank and update, a resume state every update.
json training_config(const fs::path& data, long long steps, int tasks) {
  const auto file = data / "goalreacher_small.json";
  std::ofstream(file) << R"({"train": {"checkpoint_every": 1}})";
  return {{"config_file", file.string()}, {"envs", 2}, {"rollout_steps", 16}, {"dagger_steps", steps},
          {"ppo_steps", 0},  {"threads", 1}, {"stream_fps", 0},  {"dds", false},
          {"tasks_per_node", tasks}, {"cpus_per_task", 1}};
}

// The pid of rank `rank` of job `id` (its SLURM_PROCID), or -1.
pid_t rank_pid(const fs::path& data, std::int64_t id, int rank) {
  for (pid_t pid : worker_pids(data, id)) {
    const std::string env = read_text("/proc/" + std::to_string(pid) + "/environ");
    if (env.find(std::string("SLURM_PROCID=") + std::to_string(rank) + '\0') != std::string::npos) return pid;
  }
  return -1;
}

std::string environment_value(pid_t pid, const std::string& name) {
  const std::string env = read_text("/proc/" + std::to_string(pid) + "/environ");
  const auto at = env.find(name + "=");
  if (at == std::string::npos) return "";
  const auto start = at + name.size() + 1;
  return env.substr(start, env.find('\0', start) - start);
}

TEST_F(SlurmTest, AnEvalJobRunsOnSlurmStreamsFramesAndStoresWhatALocalRunStores) {
  const json config = eval_config({{"episodes", 3}, {"stream_fps", 20}, {"steps_per_s", 40}});
  json local_episodes;
  {
    Server local(data_ / "local");
    fs::create_directories(data_ / "local");
    ASSERT_TRUE(local.start()) << local.output();
    const auto id = id_of(create_job(local.port(), config));
    EXPECT_EQ(wait_for_state(local.port(), id, "succeeded", 120s).value("state", ""), "succeeded");
    local_episodes = metrics(local.port(), id, "?kind=episode");
  }
  Server server(data_ / "slurm", {"--executor", "slurm", "--slurm-poll", "0.3"});
  fs::create_directories(data_ / "slurm");
  ASSERT_TRUE(server.start()) << server.output();
  EXPECT_EQ(get(server.port(), "/api/job-kinds").body_json().value("executor", ""), "slurm");
  const auto id = id_of(create_job(server.port(), config));
  const auto [frames, final_job] = watch(server.port(), id);
  ASSERT_EQ(final_job.value("state", ""), "succeeded") << final_job.dump() << server.output();
  EXPECT_GT(frames.size(), 3u) << "frames reach a WebSocket viewer over the TCP event path";
  const json job = get_job(server.port(), id);
  EXPECT_EQ(job["executor"].value("executor", ""), "slurm");
  EXPECT_EQ(job["executor"].value("slurm_state", ""), "COMPLETED");
  EXPECT_EQ(job["executor"].value("nodes", ""), slurm("hostname -s").substr(0, slurm("hostname -s").find('\n')));
  EXPECT_GT(slurm_id(job), 0);
  // The same episodes, the same outcomes.
  const json slurm_episodes = metrics(server.port(), id, "?kind=episode");
  ASSERT_EQ(slurm_episodes.size(), local_episodes.size());
  ASSERT_EQ(slurm_episodes.size(), 3u);
  std::map<std::string, json> by_id;
  for (const auto& m : local_episodes) by_id[m["values"].value("episode_id", "")] = m["values"];
  for (const auto& m : slurm_episodes) {
    const auto& v = m["values"];
    ASSERT_TRUE(by_id.count(v.value("episode_id", ""))) << v.dump();
    const auto& l = by_id[v.value("episode_id", "")];
    for (const char* key : {"success", "spl", "steps", "path_length"}) EXPECT_EQ(v[key], l[key]) << key << " of " << v.dump();
  }
  // The batch script the server submitted.
  const std::string script = read_text(job["executor"].value("batch_script", ""));
  EXPECT_NE(script.find("#SBATCH --ntasks-per-node=1"), std::string::npos) << script;
  EXPECT_NE(script.find(" launch --job " + std::to_string(id)), std::string::npos) << script;
  EXPECT_EQ(script.find("SEGNAV_EVENT_SECRET="), std::string::npos) << "the secret stays out of the script";
}

TEST_F(SlurmTest, ATwoTaskDdppoJobTrainsInStepAndRegistersItsCheckpoint) {
  Server server(data_, {"--executor", "slurm", "--slurm-poll", "0.3"});
  ASSERT_TRUE(server.start()) << server.output();
  const auto id = id_of(create_kind(server.port(), "train-goalreacher", training_config(data_, 256, 2)));
  const json job = wait_for_state(server.port(), id, "succeeded", 240s);
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump() << "\n" << read_text(data_ / "jobs" / std::to_string(id) / "log.txt");
  const std::string log = read_text(data_ / "jobs" / std::to_string(id) / "log.txt");
  EXPECT_NE(log.find("rank 0 of 2"), std::string::npos) << log;
  EXPECT_NE(log.find("rank 1 of 2"), std::string::npos) << log;
  // 2 ranks x 2 environments x 16 steps per update, counted over all ranks.
  const auto steps = train_steps(server.port(), id);
  ASSERT_EQ(steps.size(), 4u);
  for (std::size_t i = 0; i < steps.size(); ++i) EXPECT_EQ(steps[i], static_cast<std::int64_t>(64 * (i + 1)));
  EXPECT_FALSE(job_checkpoints(server.port(), id).empty()) << "latest.pt is in the registry";
  EXPECT_EQ(job["executor"].value("world_size", 0), 2);
}

TEST_F(SlurmTest, APreemptedJobIsRequeuedAndResumesWhereItStopped) {
  Server server(data_, {"--executor", "slurm", "--slurm-poll", "0.3"});
  ASSERT_TRUE(server.start()) << server.output();
  const auto id = id_of(create_kind(server.port(), "train-goalreacher", training_config(data_, 32 * 24, 1)));
  wait_for(server.port(), id, [&](const json&) { return train_steps(server.port(), id).size() >= 3; }, "three updates");
  const std::string sid = std::to_string(slurm_id(get_job(server.port(), id)));
  // The preemption notice to the batch step, as Slurm's --signal=B:USR1 sends it.
  slurm("scancel -b --signal=USR1 " + sid);
  const json requeued = wait_for(server.port(), id, [](const json& j) { return j["executor"].value("requeues", 0) >= 1; },
                                 "the requeue");
  EXPECT_EQ(requeued.value("state", ""), "running") << "a requeued job is still the same job";
  wait_for(server.port(), id, [](const json& j) { return j["executor"].value("slurm_state", "") == "PENDING"; }, "pending");
  release(sid);
  const json job = wait_for_state(server.port(), id, "succeeded", 240s);
  const std::string log = read_text(data_ / "jobs" / std::to_string(id) / "log.txt");
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump() << log;
  EXPECT_NE(log.find("preempted: stopped with its resume state saved"), std::string::npos) << log;
  EXPECT_NE(log.find("resuming from this job's resume state"), std::string::npos) << log;
  // One curve: every update once, none missing.
  const auto steps = train_steps(server.port(), id);
  ASSERT_EQ(steps.size(), 24u);
  for (std::size_t i = 0; i < steps.size(); ++i) EXPECT_EQ(steps[i], static_cast<std::int64_t>(32 * (i + 1))) << i;
}

TEST_F(SlurmTest, ALostRankRestartsTheJobWithTheRanksThatRemain) {
  Server server(data_, {"--executor", "slurm", "--slurm-poll", "0.3"});
  ASSERT_TRUE(server.start()) << server.output();
  json config = training_config(data_, 64 * 20, 2);
  config["min_ranks"] = 1;
  const auto id = id_of(create_kind(server.port(), "train-goalreacher", config));
  wait_for(server.port(), id, [&](const json&) { return train_steps(server.port(), id).size() >= 3; }, "three updates");
  const pid_t victim = rank_pid(data_, id, 1);
  ASSERT_GT(victim, 0);
  ::kill(victim, SIGKILL);
  const json job = wait_for_state(server.port(), id, "succeeded", 300s);
  const std::string log = read_text(data_ / "jobs" / std::to_string(id) / "log.txt");
  ASSERT_EQ(job.value("state", ""), "succeeded") << job.dump() << log;
  EXPECT_EQ(job["executor"].value("rank_restarts", 0), 1) << job.dump();
  EXPECT_EQ(job["executor"].value("world_size", 0), 1) << job.dump();
  EXPECT_NE(log.find("1 rank(s) lost; restarting with 1"), std::string::npos) << log;
  // The curve continues from the resume state: no step twice, in order, to the end.
  const auto steps = train_steps(server.port(), id);
  ASSERT_GE(steps.size(), 4u);
  for (std::size_t i = 1; i < steps.size(); ++i) EXPECT_GT(steps[i], steps[i - 1]) << i;
  EXPECT_GE(steps.back(), 64 * 20);
}

// SAC on a tiny network at 16 x 16: the learner is rank 0, a rollout worker rank 1.
json sac_config(const fs::path& data, long long updates) {
  const auto file = data / "sac_tiny.json";
  std::ofstream(file) << json{
      {"model", {{"base_channels", 4}, {"groups", 2}, {"temporal_channels", 8}, {"sensor_hidden", 16},
                 {"fusion_dim", 16}, {"head_hidden", 16}}},
      {"sac", {{"batch_size", 8}, {"learning_starts", 64}, {"replay_capacity", 5000}}},
      {"train", {{"envs_per_worker", 2}, {"chunk_steps", 4}, {"scenes", "train:2"}, {"eval_scenes", "val:2"},
                 {"eval_episodes_per_scene", 2}, {"push_every", 5}, {"log_every", 10}, {"checkpoint_every", 10},
                 {"timeout_s", 30}}},
      {"task", {{"width", 16}, {"height", 16}, {"max_steps", 30}}}}.dump();
  return {{"config_file", file.string()}, {"workers", 1}, {"evaluators", 0}, {"updates", updates},
          {"client_steps_per_s", 0}, {"threads", 1}, {"stream_fps", 0}, {"dds", false}, {"tasks_per_node", 2}};
}

TEST_F(SlurmTest, SacRunsItsLearnerAndWorkerAsTasksAndResumesWithItsReplayAfterAPreemption) {
  Server server(data_, {"--executor", "slurm", "--slurm-poll", "0.3"});
  ASSERT_TRUE(server.start()) << server.output();
  const auto id = id_of(create_kind(server.port(), "train-sac", sac_config(data_, 100000)));
  const auto learning = [&](const json&) {
    for (const auto& m : metrics(server.port(), id, "?kind=train"))
      if (m["values"].value("phase", "") == "learning" && m["step"].get<long long>() >= 20) return true;
    return false;
  };
  wait_for(server.port(), id, learning, "learning", 180s);
  const std::string sid = std::to_string(slurm_id(get_job(server.port(), id)));
  slurm("scancel -b --signal=USR1 " + sid);
  wait_for(server.port(), id, [](const json& j) { return j["executor"].value("requeues", 0) >= 1 &&
                                                        j["executor"].value("slurm_state", "") == "PENDING"; },
           "the requeue");
  const std::string log_before = read_text(data_ / "jobs" / std::to_string(id) / "log.txt");
  EXPECT_NE(log_before.find("saved the resume state at update"), std::string::npos) << log_before;
  release(sid);
  wait_for(server.port(), id, [&](const json&) {
    return read_text(data_ / "jobs" / std::to_string(id) / "log.txt").find("resumed with the replay") != std::string::npos;
  }, "the resume", 120s);
  // Stop it there: a stop saves and ends as stopped.
  std::this_thread::sleep_for(2s);
  post(server.port(), "/api/jobs/" + std::to_string(id) + "/stop", json::object());
  const json job = wait_for_state(server.port(), id, "stopped", 120s);
  const std::string log = read_text(data_ / "jobs" / std::to_string(id) / "log.txt");
  EXPECT_EQ(job.value("state", ""), "stopped") << job.dump() << log;
  EXPECT_NE(log.find("SAC rollout worker for the learner at"), std::string::npos) << log;
  // The learner's curve (its warm-up reports repeat update 0): every logged update once, in order.
  std::vector<long long> steps;
  for (const auto& m : metrics(server.port(), id, "?kind=train"))
    if (m["values"].value("phase", "") != "warm-up") steps.push_back(m["step"].get<long long>());
  ASSERT_GE(steps.size(), 4u);
  for (std::size_t i = 1; i < steps.size(); ++i) EXPECT_GT(steps[i], steps[i - 1]) << "one curve across the resume";
}

TEST_F(SlurmTest, WrongAndReusedSecretsAreRefusedAndScancelShowsAsCancelled) {
  Server server(data_, {"--executor", "slurm", "--slurm-poll", "0.3"});
  ASSERT_TRUE(server.start()) << server.output();
  const int port = event_port(server);
  ASSERT_GT(port, 0) << server.output();
  const auto id = id_of(create_job(server.port(), eval_config({{"episodes", 200}, {"steps_per_s", 20}})));
  wait_for(server.port(), id, [&](const json&) { return !worker_pids(data_, id).empty(); }, "a worker");
  const std::string secret = environment_value(worker_pids(data_, id).front(), "SEGNAV_EVENT_SECRET");
  ASSERT_EQ(secret.size(), 32u);
  auto refusal = [&](const std::string& s) {
    backend::jobs::TcpEventSinkConfig c;
    c.host = "127.0.0.1";
    c.port = port;
    c.job = id;
    c.secret = s;
    c.reconnect_s = 2;
    try {
      backend::jobs::TcpEventSink sink(c);
    } catch (const std::exception& e) {
      return std::string(e.what());
    }
    return std::string("accepted");
  };
  EXPECT_NE(refusal("0123456789abcdef0123456789abcdef").find("wrong secret"), std::string::npos);
  // scancel from outside segnav.
  slurm("scancel " + std::to_string(slurm_id(get_job(server.port(), id))));
  const json job = wait_for_state(server.port(), id, "cancelled", 60s);
  EXPECT_EQ(job.value("state", ""), "cancelled") << job.dump();
  EXPECT_NE(job.value("error", "").find("scancel"), std::string::npos) << job.dump();
  // The job's own secret, once the job has ended, is a reused one.
  EXPECT_NE(refusal(secret).find("has ended"), std::string::npos);
  const std::string log = server.output();
  EXPECT_NE(log.find("event stream refused: wrong secret for job " + std::to_string(id)), std::string::npos) << log;
  EXPECT_NE(log.find("has ended; its secret is not accepted again"), std::string::npos) << log;
}

TEST_F(SlurmTest, AStopFromTheDashboardSavesAndEndsAsStopped) {
  Server server(data_, {"--executor", "slurm", "--slurm-poll", "0.3"});
  ASSERT_TRUE(server.start()) << server.output();
  const auto id = id_of(create_kind(server.port(), "train-goalreacher", training_config(data_, 32 * 200, 1)));
  wait_for(server.port(), id, [&](const json&) { return !train_steps(server.port(), id).empty(); }, "an update");
  const auto r = post(server.port(), "/api/jobs/" + std::to_string(id) + "/stop", json::object());
  EXPECT_EQ(r.status, 202) << describe(r);
  const json job = wait_for_state(server.port(), id, "stopped", 90s);
  EXPECT_EQ(job.value("state", ""), "stopped") << job.dump();
  EXPECT_TRUE(fs::exists(data_ / "jobs" / std::to_string(id) / "latest.pt"));
}

TEST_F(SlurmTest, AMissingSbatchAndTasksWhereThereCanBeNoneAreClearErrors) {
  int status = 0;
  const std::string out = run("env PATH=/nonexistent " + segnav_binary() + " serve --executor slurm --port 0 --data " +
                                  data_.string(), status, true);
  EXPECT_EQ(WEXITSTATUS(status), 2) << out;
  EXPECT_NE(out.find("--executor slurm needs Slurm's sbatch on PATH"), std::string::npos) << out;
  {
    Server local(data_ / "local");
    fs::create_directories(data_ / "local");
    ASSERT_TRUE(local.start()) << local.output();
    const auto r = post(local.port(), "/api/jobs", {{"kind", "train-goalreacher"}, {"config", {{"tasks_per_node", 2}}}});
    expect_error(r, 400, "config.tasks_per_node");
    EXPECT_NE(r.body.find("need the Slurm executor"), std::string::npos) << r.body;
  }
  Server server(data_ / "slurm", {"--executor", "slurm"});
  fs::create_directories(data_ / "slurm");
  ASSERT_TRUE(server.start()) << server.output();
  auto refused = [&](const std::string& kind, const json& config, const std::string& field, const std::string& says) {
    const auto r = post(server.port(), "/api/jobs", {{"kind", kind}, {"config", config}});
    expect_error(r, 400, field);
    EXPECT_NE(r.body.find(says), std::string::npos) << r.body;
  };
  refused("eval", {{"tasks_per_node", 2}}, "config.tasks_per_node", "runs as one task");
  refused("train-segdt", {{"phase", "offline"}, {"tasks_per_node", 2}}, "config.tasks_per_node", "the offline phase runs as one task");
  refused("train-goalreacher", {{"tasks_per_node", 2}, {"min_ranks", 3}}, "config.min_ranks", "more than the job's 2 task(s)");
  refused("eval", {{"time_limit", "soon"}}, "config.time_limit", "not a Slurm time");
}

}  // namespace
}  // namespace segnav::test::service
