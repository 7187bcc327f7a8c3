// The Scenes page's endpoints against a real `segnav serve`: the scene sets and the files under
// DATA/scenes, a generated house's figures (the same as `segnav scene info --json` prints), its
// rendered views and labelled map as PNGs of the asked size, a scene file by path, and the errors
// (a bad parameter named, an unknown id 404, a malformed file 400 with the loader's message).
// The binary comes from $SEGNAV_BINARY (set by CTest), else the path compiled in.
#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>

#include "tests/support/service_client.h"

namespace {

using namespace segnav::test::service;
using segnav::test::segnav_binary;

constexpr const char* kHouse = "house_100000";  // the first scene of val-house

class ScenesApiTest : public ::testing::Test {
 protected:
  void SetUp() override {
    ASSERT_TRUE(fs::is_regular_file(segnav_binary())) << "no segnav binary at " << segnav_binary() << " (set SEGNAV_BINARY)";
    data_ = dir_.path / "data";
    fs::create_directories(data_ / "scenes");
  }
  // A generated apartment written as a scene file under DATA/scenes/`relative`.
  void write_scene_file(const std::string& relative, int seed) {
    fs::create_directories((data_ / "scenes" / relative).parent_path());
    int status = 0;
    const auto out = segnav::test::run(segnav_binary() + " scene generate --seed " + std::to_string(seed) +
                                           " --rooms 2 --out " + (data_ / "scenes" / relative).string(),
                                       status, true);
    ASSERT_EQ(WEXITSTATUS(status), 0) << out;
  }
  TempDir dir_;
  fs::path data_;
};

cv::Mat decode_png(const HttpResult& r) {
  EXPECT_EQ(r.content_type, "image/png") << describe(r);
  return cv::imdecode(std::vector<unsigned char>(r.body.begin(), r.body.end()), cv::IMREAD_COLOR);
}

TEST_F(ScenesApiTest, ListsEverySceneSetAndTheSceneFilesUnderTheDataFolder) {
  write_scene_file("mine/flat_3.glb", 3);
  std::ofstream(data_ / "scenes" / "notes.txt") << "not a scene list entry\n";
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const auto r = get(server.port(), "/api/scenes");
  ASSERT_EQ(r.status, 200) << describe(r);
  const auto body = r.body_json();
  std::map<std::string, json> sets;
  for (const auto& s : body["sets"]) sets[s["name"].get<std::string>()] = s;
  for (const char* name : {"train", "val", "test", "val-atypical", "test-atypical", "train-house", "val-house",
                           "test-house", "val-house-atypical", "test-house-atypical", "val-select", "val-house-select"})
    EXPECT_TRUE(sets.count(name)) << name << " missing from " << r.body;
  const auto& house = sets["val-house"];
  EXPECT_EQ(house["first_seed"], 100000);
  EXPECT_EQ(house["count"], 20);
  EXPECT_EQ(house["house"], true);
  EXPECT_EQ(house["atypical"], false);
  EXPECT_EQ(house["id_template"], "house_{seed}");
  ASSERT_FALSE(house["first_ids"].empty());
  EXPECT_EQ(house["first_ids"][0], kHouse);
  EXPECT_EQ(sets["test-house-atypical"]["first_ids"][0], "house_200000_atypical");
  EXPECT_EQ(sets["train"]["first_ids"][0], "apt_0");
  EXPECT_EQ(body["files"], json::array({"mine/flat_3.glb"})) << r.body;
  EXPECT_EQ(body["files_truncated"], false);
}

TEST_F(ScenesApiTest, AHouseShowsTheFiguresOfSceneInfoItsViewsAndItsLabelledMap) {
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto r = get(port, std::string("/api/scenes/info?id=") + kHouse);
  ASSERT_EQ(r.status, 200) << describe(r);
  const auto info = r.body_json();
  EXPECT_EQ(info["id"], kHouse);
  ASSERT_TRUE(info["rooms"].is_array() && info["rooms"].size() >= 6) << r.body;  // houses have 6-14 rooms
  for (const auto& room : info["rooms"]) {
    EXPECT_TRUE(room["name"].is_string() && room["kind"].is_string()) << room.dump();
    EXPECT_EQ(room["min_xz"].size(), 2u);
    EXPECT_EQ(room["max_xz"].size(), 2u);
  }
  EXPECT_EQ(info["views"], info["rooms"].size());
  EXPECT_GT(info["triangles"].get<int>(), 0);
  EXPECT_GT(info["lights"]["count"].get<int>(), 0);
  EXPECT_GT(info["textures"].get<int>(), 0);
  EXPECT_FALSE(info["objects_per_category"].empty());

  // The same figures as the command line's.
  int status = 0;
  const auto printed = segnav::test::run(segnav_binary() + " scene info " + kHouse + " --json", status);
  ASSERT_EQ(WEXITSTATUS(status), 0) << printed;
  const auto cli = json::parse(printed);
  for (const auto& [key, value] : cli.items()) EXPECT_EQ(info[key], value) << key;

  // Views: the default size, an asked one, every room's index.
  const auto first = get(port, std::string("/api/scenes/view?id=") + kHouse + "&index=0");
  ASSERT_EQ(first.status, 200) << describe(first);
  const cv::Mat view = decode_png(first);
  ASSERT_FALSE(view.empty());
  EXPECT_EQ(view.cols, 256);
  EXPECT_EQ(view.rows, 256);
  EXPECT_GT(cv::countNonZero(view.reshape(1)), static_cast<int>(view.total())) << "a view with something in it";
  const int last = info["views"].get<int>() - 1;
  const auto sized = get(port, std::string("/api/scenes/view?id=") + kHouse + "&index=" + std::to_string(last) +
                                   "&width=96&height=64");
  ASSERT_EQ(sized.status, 200) << describe(sized);
  const cv::Mat small = decode_png(sized);
  EXPECT_EQ(small.cols, 96);
  EXPECT_EQ(small.rows, 64);

  const auto map = get(port, std::string("/api/scenes/map?id=") + kHouse);
  ASSERT_EQ(map.status, 200) << describe(map);
  const cv::Mat image = decode_png(map);
  ASSERT_FALSE(image.empty());
  EXPECT_GT(std::max(image.cols, image.rows), 400);
  expect_healthy(port);
}

TEST_F(ScenesApiTest, ASceneFileUnderTheDataFolderIsShownByItsPath) {
  write_scene_file("mine/flat_5.glb", 5);
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const auto r = get(port, "/api/scenes/info?id=mine/flat_5.glb");
  ASSERT_EQ(r.status, 200) << describe(r);
  const auto info = r.body_json();
  EXPECT_EQ(info["id"], "mine/flat_5.glb");
  EXPECT_GT(info["triangles"].get<int>(), 0);
  EXPECT_GE(info["views"].get<int>(), 1);
  const auto view = get(port, "/api/scenes/view?id=mine/flat_5.glb&width=48&height=32");
  ASSERT_EQ(view.status, 200) << describe(view);
  const cv::Mat image = decode_png(view);
  EXPECT_EQ(image.cols, 48);
  EXPECT_EQ(image.rows, 32);
  const auto map = get(port, "/api/scenes/map?id=mine%2Fflat_5.glb");
  ASSERT_EQ(map.status, 200) << describe(map);
  EXPECT_FALSE(decode_png(map).empty());
}

TEST_F(ScenesApiTest, BadParametersUnknownIdsAndMalformedFilesAreRefusedWithTheirReason) {
  std::ofstream(data_ / "scenes" / "broken.glb") << "this is not a binary glTF file";
  Server server(data_);
  ASSERT_TRUE(server.start()) << server.output();
  const int port = server.port();
  const std::string view = std::string("/api/scenes/view?id=") + kHouse;
  for (const char* size : {"31", "513", "wide", "", "64.5"}) {
    expect_error(get(port, view + "&width=" + size), 400, "width");
    expect_error(get(port, view + "&height=" + size), 400, "height");
  }
  const int rooms = static_cast<int>(get(port, std::string("/api/scenes/info?id=") + kHouse).body_json()["rooms"].size());
  ASSERT_GT(rooms, 0);
  expect_error(get(port, view + "&index=-1"), 400, "index");
  const auto past = get(port, view + "&index=" + std::to_string(rooms));
  expect_error(past, 400, "index");
  EXPECT_NE(past.body.find("[0, " + std::to_string(rooms - 1) + "]"), std::string::npos) << past.body;
  for (const char* endpoint : {"info", "view", "map"}) {
    const std::string base = std::string("/api/scenes/") + endpoint;
    expect_error(get(port, base), 400, "id");
    const auto unknown = get(port, base + "?id=nowhere.glb");
    expect_error(unknown, 404, "id");
    EXPECT_NE(unknown.body.find("nowhere.glb"), std::string::npos) << unknown.body;
    expect_error(get(port, base + "?id=hotel_5"), 404, "id");
    expect_error(get(port, base + "?id=../segnav.db"), 400, "id");
    expect_error(get(port, base + "?id=/etc/hostname"), 400, "id");
    const auto broken = get(port, base + "?id=broken.glb");
    expect_error(broken, 400, "id");
    EXPECT_NE(broken.body.find("broken.glb"), std::string::npos) << broken.body;
  }
  expect_error(get(port, "/api/scenes/elsewhere"), 404);
  expect_error(post(port, "/api/scenes/info?id=apt_1", json::object()), 405);
  expect_healthy(port);
}

}  // namespace
