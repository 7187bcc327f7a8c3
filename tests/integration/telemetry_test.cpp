// DDS telemetry between real processes: segnav_telemetry_tool (segnav's telemetry commands) runs as
// the publisher and as echo subscribers on a random domain, so parallel runs do not meet.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "tests/support/process.h"

namespace {

using nlohmann::json;

const std::string kTool = SEGNAV_TELEMETRY_TOOL;

int random_domain() { return 100 + static_cast<int>(std::random_device{}() % 100); }

std::string temp_path(const std::string& name) {
  return ::testing::TempDir() + "segnav_telemetry_" + std::to_string(getpid()) + "_" + name;
}

// Starts `args` in the background with stdout into `out_file`; pclose() waits for it.
FILE* start(const std::string& args, const std::string& out_file) {
  const std::string command = kTool + " " + args + " > " + out_file;
  FILE* p = popen(command.c_str(), "r");
  EXPECT_NE(p, nullptr) << command;
  return p;
}

std::vector<json> read_json_lines(const std::string& path) {
  std::vector<json> lines;
  std::ifstream in(path);
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    json j = json::parse(line, nullptr, false);
    EXPECT_FALSE(j.is_discarded()) << path << ": not JSON: " << line;
    if (!j.is_discarded()) lines.push_back(std::move(j));
  }
  return lines;
}

// Fields of `expected` must be equal in `got` (got may have more: topic, header).
void expect_fields(const json& expected, const json& got) {
  for (const auto& [key, value] : expected.items()) EXPECT_EQ(got.value(key, json()), value) << key << " in " << got.dump();
}

TEST(Telemetry, EarlyAndLateSubscribersGetAllEpisodes) {
  const int domain = random_domain();
  const std::string job = "t" + std::to_string(getpid());
  const std::string common = " --domain " + std::to_string(domain) + " --job " + job;
  const std::string early_file = temp_path("early.jsonl"), late_file = temp_path("late.jsonl");
  const std::string echo = "telemetry echo --topic episode --count 200 --timeout 60" + common;

  FILE* early = start(echo, early_file);
  const std::string publish = kTool + " telemetry publish-test --count 200 --interval-ms 15 --wait-subscribers 1 "
                                      "--half-way-subscribers 2" + common;
  FILE* publisher = popen(publish.c_str(), "r");
  ASSERT_NE(publisher, nullptr);
  std::vector<json> published;
  FILE* late = nullptr;
  char buf[4096];
  while (fgets(buf, sizeof buf, publisher)) {
    published.push_back(json::parse(buf));
    if (published.size() == 100) late = start(echo, late_file);  // joins half way (the publisher waits for it)
  }
  EXPECT_EQ(pclose(publisher), 0);
  ASSERT_NE(late, nullptr);
  EXPECT_EQ(pclose(early), 0);
  EXPECT_EQ(pclose(late), 0);

  ASSERT_EQ(published.size(), 200u);
  for (const std::string& file : {early_file, late_file}) {
    const std::vector<json> got = read_json_lines(file);
    ASSERT_EQ(got.size(), 200u) << file;
    for (size_t i = 0; i < got.size(); ++i) {
      EXPECT_EQ(got[i].value("topic", ""), "rt/segnav/" + job + "/episode");
      ASSERT_TRUE(got[i].contains("header") && got[i]["header"].contains("stamp")) << got[i].dump();
      expect_fields(published[i], got[i]);  // a single reliable writer keeps its order
    }
  }
}

// A publisher that is done before anyone subscribed: with --linger its history waits for the first
// subscriber (who gets all of it); without, a subscriber that comes after it finds nothing.
TEST(Telemetry, ALingeringPublisherKeepsItsHistoryForTheFirstLateSubscriber) {
  const int domain = random_domain();
  for (const bool linger : {true, false}) {
    const std::string job = "t" + std::to_string(getpid()) + (linger ? "l" : "n");
    const std::string common = " --domain " + std::to_string(domain) + " --job " + job;
    const std::string late_file = temp_path(job + ".jsonl");
    FILE* publisher = popen((kTool + " telemetry publish-test --count 20 --interval-ms 0" +
                             (linger ? " --linger 60" : "") + common).c_str(), "r");
    ASSERT_NE(publisher, nullptr);
    int printed = 0;
    char buf[4096];
    while (printed < 20 && fgets(buf, sizeof buf, publisher)) ++printed;
    ASSERT_EQ(printed, 20) << "every episode published, with no subscriber";
    if (!linger) {
      EXPECT_EQ(pclose(publisher), 0) << "without linger it is gone before the subscriber comes";
    }
    FILE* late = start("telemetry echo --topic episode --count 20 --timeout " + std::string(linger ? "60" : "5") + common,
                       late_file);
    if (linger) {
      EXPECT_EQ(pclose(publisher), 0) << "it ends once the subscriber has matched";
    }
    EXPECT_EQ(pclose(late), 0);
    EXPECT_EQ(read_json_lines(late_file).size(), linger ? 20u : 0u) << (linger ? "lingering" : "not lingering");
  }
}

TEST(Telemetry, DisabledPublishesNothing) {
  const int domain = random_domain();
  const std::string job = "t" + std::to_string(getpid());
  const std::string common = " --domain " + std::to_string(domain) + " --job " + job;
  const std::string echo_file = temp_path("disabled.jsonl"), publish_file = temp_path("disabled_pub.jsonl");
  // The subscriber is on the domain before anything is published...
  FILE* echo = segnav::test::start_telemetry_echo("--topic episode --count 5 --timeout 60" + common, echo_file, kTool);
  ASSERT_NE(echo, nullptr);
  FILE* publisher = start("telemetry publish-test --disabled --count 100 --interval-ms 2" + common, publish_file);
  EXPECT_EQ(pclose(publisher), 0);
  EXPECT_EQ(read_json_lines(publish_file).size(), 100u);  // it did run
  // ...and the positive control on the same subscriber: an enabled run of 5 episodes reaches it.
  FILE* enabled = start("telemetry publish-test --count 5 --interval-ms 2 --wait-subscribers 1" + common,
                        temp_path("enabled_pub.jsonl"));
  EXPECT_EQ(pclose(enabled), 0);
  EXPECT_EQ(pclose(echo), 0);
  const auto got = read_json_lines(echo_file);
  ASSERT_EQ(got.size(), 5u) << "the subscriber gets the enabled run's episodes";
  for (std::size_t i = 0; i < got.size(); ++i)  // spl = i / count: 5 episodes, not 100
    EXPECT_DOUBLE_EQ(got[i]["spl"].get<double>(), static_cast<double>(i) / 5) << "only the enabled run arrived";
}

TEST(Telemetry, EchoAndListShowStatusAndTypes) {
  const int domain = random_domain();
  const std::string job = "t" + std::to_string(getpid());
  const std::string common = " --domain " + std::to_string(domain) + " --job " + job;
  const std::string status_file = temp_path("status.jsonl"), list_file = temp_path("list.jsonl");
  const std::string publish_file = temp_path("status_pub.jsonl"), image_file = temp_path("image.jsonl");
  FILE* echo = start("telemetry echo --topic status --count 2 --timeout 60" + common, status_file);
  FILE* images = start("telemetry echo --topic image/rgb --count 1 --timeout 60" + common, image_file);
  FILE* publisher = start("telemetry publish-test --images --count 150 --interval-ms 20 --wait-topic image/rgb "
                          "--wait-subscribers 1" + common,
                          publish_file);
  FILE* list = start("telemetry list --wait 2 --domain " + std::to_string(domain), list_file);
  EXPECT_EQ(pclose(list), 0);
  EXPECT_EQ(pclose(publisher), 0);
  EXPECT_EQ(pclose(echo), 0);  // status is transient local: a slow start still gets "running"
  EXPECT_EQ(pclose(images), 0);

  // A 900 KB frame (fragmented on the wire) arrives whole; echo prints its shape, not its bytes.
  const std::vector<json> image = read_json_lines(image_file);
  ASSERT_EQ(image.size(), 1u);
  EXPECT_EQ(image[0]["topic"], "rt/segnav/" + job + "/image/rgb");
  EXPECT_EQ(image[0]["height"], 480);
  EXPECT_EQ(image[0]["width"], 640);
  EXPECT_EQ(image[0]["encoding"], "rgb8");
  EXPECT_EQ(image[0]["step"], 640 * 3);
  EXPECT_EQ(image[0]["data_length"], 480 * 640 * 3);
  EXPECT_FALSE(image[0].contains("data"));

  const std::vector<json> status = read_json_lines(status_file);
  ASSERT_EQ(status.size(), 2u);
  EXPECT_EQ(status[0]["topic"], "rt/segnav/" + job + "/status");
  EXPECT_EQ(status[0]["state"], "running");
  EXPECT_EQ(status[1]["state"], "done");
  EXPECT_EQ(status[1]["message"], "published 150 episodes");
  EXPECT_GT(status[0]["header"]["stamp"]["sec"].get<int64_t>(), 1600000000);

  json types = json::object();
  for (const json& t : read_json_lines(list_file)) types[t["topic"].get<std::string>()] = t["type"];
  const std::string prefix = "rt/segnav/" + job + "/";
  EXPECT_EQ(types.value(prefix + "status", ""), "segnav_msgs::msg::dds_::Status_") << types.dump();
  EXPECT_EQ(types.value(prefix + "episode", ""), "segnav_msgs::msg::dds_::Episode_");
  EXPECT_EQ(types.value(prefix + "train", ""), "segnav_msgs::msg::dds_::Train_");
  EXPECT_EQ(types.value(prefix + "pose", ""), "geometry_msgs::msg::dds_::PoseStamped_");
  EXPECT_EQ(types.value(prefix + "image/rgb", ""), "sensor_msgs::msg::dds_::Image_");
  EXPECT_EQ(types.value(prefix + "image/goal_mask", ""), "sensor_msgs::msg::dds_::Image_");
}

}  // namespace
