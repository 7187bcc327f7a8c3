// Tests of sims/scene/scene_io: GLB round trip, OBJ/PLY/sidecar categories, HM3D-Semantics
// colour tables (vertex colours and embedded textures), and the error messages users see.
#include "sims/scene/scene_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <set>

#include "sims/core/check.h"
#include "sims/render/renderer.h"
#include "sims/scene/procgen.h"
#include "tests/support/error_of.h"

namespace segnav::sim {
namespace {

namespace fs = std::filesystem;

class SceneIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("segnav_scene_io_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    std::ofstream(file(name), std::ios::binary) << text;
  }

  fs::path dir_;
};

using test::error_of;

Scene make_two_room_scene() {
  Scene s;
  s.name = "test_apartment";
  s.rooms.push_back({RoomKind::kBedroom, "bedroom_1", {0.0f, 0.0f}, {3.5f, 4.25f}});
  s.rooms.push_back({RoomKind::kLivingRoom, "living:room_2", {3.5f, -0.1f}, {8.0f, 4.25f}});
  Material wood;
  wood.color = {0.55f, 0.35f, 0.2f};
  wood.color2 = {0.3f, 0.2f, 0.1f};
  wood.pattern = Pattern::kGrain;
  wood.pattern_scale = 0.1f;
  Material fabric;
  fabric.color = {0.2f, 0.3f, 0.8f};
  fabric.pattern = Pattern::kChecker;
  fabric.pattern_scale = 0.33f;
  const int bed = s.add_instance({"bedroom_1/bed_0", category::kBed, 0, fabric});
  const int chair = s.add_instance({"bedroom_1/chair_0", category::kChair, 0, wood});
  const int sofa = s.add_instance({"living:room_2/sofa #1|big", category::kSofa, 1, fabric});
  s.add_instance({"living:room_2/empty_0", category::kObjects, 1, wood});  // no triangles
  const int plant = s.add_instance({"plant_free", category::kPlant, -1, Material{}});
  s.add_box(bed, {1.0f, 0.3f, 2.0f}, {0.9f, 0.3f, 1.0f}, 0.0f, {0.9f, 0.9f, 0.85f});
  s.add_box(chair, {2.5f, 0.45f, 1.0f}, {0.25f, 0.45f, 0.25f}, 0.7f, {0.4f, 0.25f, 0.1f});
  s.add_box(sofa, {5.0f, 0.4f, 3.0f}, {1.1f, 0.4f, 0.45f}, 0.123f, {0.1f, 0.5f, 0.2f});
  s.add_quad(chair, {2.0f, 0.9f, 0.5f}, {3.0f, 0.9f, 0.5f}, {3.0f, 1.5f, 0.5f}, {2.0f, 1.5f, 0.5f},
             {0.3f, 0.2f, 0.1f});  // a backrest, interleaved after the sofa
  s.add_box(plant, {7.0f, 0.5f, 0.5f}, {0.2f, 0.5f, 0.2f}, 0.0f, {0.1f, 0.6f, 0.1f});
  return s;
}

// Triangle corners (positions and colours) of one instance, in triangle order.
std::vector<std::array<Eigen::Vector3f, 6>> corners_of(const Scene& s, int instance) {
  std::vector<std::array<Eigen::Vector3f, 6>> out;
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    if (s.triangle_instance[t] != instance) continue;
    std::array<Eigen::Vector3f, 6> c;
    for (int k = 0; k < 3; ++k) {
      c[static_cast<std::size_t>(k)] = s.positions[s.triangles[t][static_cast<std::size_t>(k)]];
      c[static_cast<std::size_t>(k) + 3] = s.colors[s.triangles[t][static_cast<std::size_t>(k)]];
    }
    out.push_back(c);
  }
  return out;
}

TEST_F(SceneIoTest, GlbRoundTripRestoresInstancesRoomsMaterialsAndGeometry) {
  const Scene original = make_two_room_scene();
  const std::string path = file("apartment.glb");
  export_glb(original, path);
  ASSERT_TRUE(fs::exists(path));
  const Scene loaded = load_scene(path);

  EXPECT_EQ(loaded.name, original.name);
  EXPECT_EQ(loaded.triangle_count(), original.triangle_count());
  ASSERT_EQ(loaded.rooms.size(), original.rooms.size());
  for (std::size_t r = 0; r < original.rooms.size(); ++r) {
    EXPECT_EQ(loaded.rooms[r].kind, original.rooms[r].kind);
    EXPECT_EQ(loaded.rooms[r].name, original.rooms[r].name);
    EXPECT_EQ(loaded.rooms[r].min_xz, original.rooms[r].min_xz);
    EXPECT_EQ(loaded.rooms[r].max_xz, original.rooms[r].max_xz);
  }
  ASSERT_EQ(loaded.instances.size(), original.instances.size());
  EXPECT_EQ(loaded.triangles_per_instance(), original.triangles_per_instance());
  for (std::size_t i = 0; i < original.instances.size(); ++i) {
    const Instance& a = original.instances[i];
    const Instance& b = loaded.instances[i];
    SCOPED_TRACE(a.name);
    EXPECT_EQ(b.name, a.name);
    EXPECT_EQ(b.category, a.category);
    EXPECT_EQ(b.room, a.room);
    if (original.triangles_per_instance()[i] == 0) {
      // Known limit: a meshless node has no material in glTF, so it comes back white and plain.
      EXPECT_EQ(b.material.pattern, Pattern::kPlain);
      continue;
    }
    EXPECT_EQ(b.material.color, a.material.color);
    EXPECT_EQ(b.material.color2, a.material.color2);
    EXPECT_EQ(b.material.pattern, a.material.pattern);
    EXPECT_EQ(b.material.pattern_scale, a.material.pattern_scale);
    const auto ca = corners_of(original, static_cast<int>(i));
    const auto cb = corners_of(loaded, static_cast<int>(i));
    ASSERT_EQ(ca.size(), cb.size());
    for (std::size_t t = 0; t < ca.size(); ++t)
      for (std::size_t k = 0; k < 6; ++k) {
        EXPECT_LE((ca[t][k] - cb[t][k]).cwiseAbs().maxCoeff(), 1e-6f) << "triangle " << t;
        EXPECT_EQ(ca[t][k], cb[t][k]) << "float32 in glTF should be bit-exact, triangle " << t;
      }
  }
  EXPECT_NO_THROW(loaded.validate(path));
}

TEST_F(SceneIoTest, AHouseRoundTripsThroughGlbToTheSameRender) {
  HouseConfig config;
  config.rooms = 6;
  const Scene original = generate_house(3, config);
  const std::string path = file("house_3.glb");
  export_glb(original, path);
  const Scene loaded = load_scene(path);
  // The textures that surfaces use come back texel for texel (in the order the loader meets them).
  const std::set<std::int32_t> used(original.triangle_texture.begin(), original.triangle_texture.end());
  EXPECT_EQ(loaded.textures.size(), used.size() - used.count(-1));
  for (const Texture& t : loaded.textures)
    EXPECT_TRUE(std::any_of(original.textures.begin(), original.textures.end(), [&](const Texture& o) { return o.rgb == t.rgb; }))
        << t.source;
  ASSERT_EQ(loaded.lights.size(), original.lights.size());
  for (std::size_t k = 0; k < original.lights.size(); ++k) {
    EXPECT_EQ(loaded.lights[k].position, original.lights[k].position);
    EXPECT_EQ(loaded.lights[k].intensity, original.lights[k].intensity);
    EXPECT_EQ(loaded.lights[k].room, original.lights[k].room);
  }
  EXPECT_EQ(loaded.ambient, original.ambient);
  // The same frames, pixel for pixel, from a few places in the house.
  render::Renderer a(original, {.threads = 1}), b(loaded, {.threads = 1});
  const render::CameraSpec spec{.width = 64, .height = 64, .hfov_deg = 79.f, .near_m = 0.01f, .far_m = 10.f};
  std::size_t pixels = 0, same_rgb = 0, same_category = 0;
  for (std::size_t r = 0; r < original.rooms.size(); ++r) {
    const Room& room = original.rooms[r];
    render::CameraPose pose;
    pose.position = {(room.min_xz.x() + room.max_xz.x()) / 2, 1.2f, (room.min_xz.y() + room.max_xz.y()) / 2};
    pose.yaw = 0.7f * static_cast<float>(r);
    pose.pitch = -0.2f;
    render::Frame fa, fb;
    a.render(spec, pose, render::kOutputRgbDepthSemantic, fa);
    b.render(spec, pose, render::kOutputRgbDepthSemantic, fb);
    for (std::size_t i = 0; i < fa.category.size(); ++i) {
      ++pixels;
      same_category += fa.category[i] == fb.category[i];
      same_rgb += std::equal(&fa.rgb[3 * i], &fa.rgb[3 * i] + 3, &fb.rgb[3 * i]);
      EXPECT_NEAR(fa.depth[i], fb.depth[i], 1e-4f);
    }
  }
  // Triangles come back grouped by instance, so a ray through a shared edge may pick the other
  // triangle: a handful of pixels at most.
  EXPECT_GE(static_cast<double>(same_rgb) / static_cast<double>(pixels), 0.999);
  EXPECT_GE(static_cast<double>(same_category) / static_cast<double>(pixels), 0.999);
}

TEST_F(SceneIoTest, ObjCategoriesComeFromObjectAndMaterialNames) {
  write("room.obj",
        "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
        "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
        "o chair_1\nusemtl wood\nf 1 2 3 4\n"                // quad -> 2 triangles
        "o thing_3\nusemtl sofa_fabric\nf 5 6 7\nf 5 7 8\n"  // category from the material
        "o blob_7\nusemtl plastic\nf 1 5 8\n");
  const Scene s = load_scene(file("room.obj"));
  ASSERT_EQ(s.instances.size(), 3u);
  EXPECT_EQ(s.triangle_count(), 5u);
  std::map<std::string, CategoryId> by_name;
  for (const auto& inst : s.instances) by_name[inst.name] = inst.category;
  EXPECT_EQ(by_name.at("chair_1"), category::kChair);
  EXPECT_EQ(by_name.at("thing_3"), category::kSofa);
  EXPECT_EQ(by_name.at("blob_7"), category::kUnlabeled);
  EXPECT_EQ(s.triangles_per_instance(), (std::vector<int>{2, 2, 1}));
  EXPECT_EQ(s.instances[0].material.color, Eigen::Vector3f::Ones());
}

TEST_F(SceneIoTest, SidecarMapsNamesThatTheTableDoesNotKnow) {
  write("blobs.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\no blob_7\nf 1 2 3\no blob_8\nf 1 3 2\n");
  write("blobs.json", R"({"BLOB_7": "couch", "blob_8": "tv_monitor"})");
  LoadOptions options;
  options.categories_file = file("blobs.json");
  const Scene s = load_scene(file("blobs.obj"), options);
  ASSERT_EQ(s.instances.size(), 2u);
  EXPECT_EQ(s.instances[0].category, category::kSofa);
  EXPECT_EQ(s.instances[1].category, category::kTvMonitor);
}

TEST_F(SceneIoTest, SidecarWinsOverNames) {
  write("chairs.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\no chair_1\nf 1 2 3\n");
  write("map.json", R"({"chair_1": "stool"})");
  LoadOptions options;
  options.categories_file = file("map.json");
  EXPECT_EQ(load_scene(file("chairs.obj"), options).instances.at(0).category, category::kStool);
}

TEST_F(SceneIoTest, AsciiPlyWithVertexColoursAndSidecarOnTheFileName) {
  write("scan_42.ply",
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
        "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\n"
        "element face 2\nproperty list uchar int vertex_indices\nend_header\n"
        "0 0 0 255 0 0\n1 0 0 255 0 0\n1 1 0 0 0 255\n0 1 0 0 0 255\n3 0 1 2\n3 0 2 3\n");
  write("scan.json", R"({"scan_42": "bed"})");
  LoadOptions options;
  options.categories_file = file("scan.json");
  const Scene s = load_scene(file("scan_42.ply"), options);
  EXPECT_EQ(s.triangle_count(), 2u);
  ASSERT_EQ(s.instances.size(), 1u);
  EXPECT_EQ(s.instances[0].category, category::kBed);
  bool red = false, blue = false;
  for (const auto& c : s.colors) {
    red |= c.isApprox(Eigen::Vector3f(1, 0, 0));
    blue |= c.isApprox(Eigen::Vector3f(0, 0, 1));
  }
  EXPECT_TRUE(red && blue) << "PLY vertex colours should reach Scene::colors";
}

TEST_F(SceneIoTest, Hm3dVertexColoursGroupTrianglesIntoObjects) {
  // The semantic mesh of HM3D has no object names: only colours, listed in the .semantic.txt.
  Scene semantic;
  const int all = semantic.add_instance({"mesh", category::kUnlabeled, -1, Material{}});
  const auto rgb = [](int hex) {
    return Eigen::Vector3f(static_cast<float>((hex >> 16) & 255) / 255.0f,
                           static_cast<float>((hex >> 8) & 255) / 255.0f,
                           static_cast<float>(hex & 255) / 255.0f);
  };
  semantic.add_box(all, {0, 0.5f, 0}, {0.5f, 0.5f, 0.5f}, 0, rgb(0xA2C8F0));          // couch: 12
  semantic.add_box(all, {2, 0.5f, 0}, {0.3f, 0.3f, 0.1f}, 0, rgb(0x112233));          // tv: 12
  semantic.add_quad(all, {0, 0, 5}, {1, 0, 5}, {1, 1, 5}, {0, 1, 5}, rgb(0x010203));  // unlisted
  semantic.add_box(all, {4, 0.5f, 0}, {0.5f, 0.5f, 0.5f}, 0, rgb(0xA2C8F0));          // couch again
  export_glb(semantic, file("00800-TEEsavR23oF.semantic.glb"));
  write("00800-TEEsavR23oF.semantic.txt",
        "HM3D Semantic Annotations\n1,A2C8F0,\"couch\",3\n2,112233,\"tv\",3\n"
        "3,FFFFFF,\"ceiling, sloped\",0\n");
  const Scene s = load_scene(file("00800-TEEsavR23oF.semantic.glb"));
  EXPECT_EQ(s.triangle_count(), semantic.triangle_count());
  ASSERT_EQ(s.instances.size(), 3u);  // couch, tv, unlabeled (ceiling has no triangles)
  EXPECT_EQ(s.instances[0].category, category::kSofa);
  EXPECT_EQ(s.instances[1].category, category::kTvMonitor);
  EXPECT_EQ(s.instances[2].category, category::kUnlabeled);
  EXPECT_NE(s.instances[0].name.find("couch"), std::string::npos);
  EXPECT_NE(s.instances[0].name.find("3"), std::string::npos) << "region kept in the name";
  EXPECT_EQ(s.triangles_per_instance(), (std::vector<int>{24, 12, 2}));
}

// Writes a binary glTF by hand: two quads textured by a 2x2 embedded PNG (top row: couch, tv;
// bottom row: a colour the table does not list), the way HM3D semantic meshes carry object colours
// in a texture.
std::string textured_semantic_glb() {
  std::vector<float> pos = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0,   // quad 1
                            2, 0, 0, 3, 0, 0, 3, 1, 0, 2, 1, 0};  // quad 2
  // glTF texture coordinates: origin at the image's top-left, so v < 0.5 is the top row.
  std::vector<float> uv = {0.1f, 0.45f, 0.4f, 0.45f, 0.4f, 0.05f, 0.1f, 0.05f,
                           0.6f, 0.45f, 0.9f, 0.45f, 0.9f, 0.05f, 0.6f, 0.05f};
  std::vector<std::uint32_t> idx = {0, 1, 2, 0, 2, 3, 4, 5, 6, 4, 6, 7};
  cv::Mat image(2, 2, CV_8UC3, cv::Scalar(0x66, 0x55, 0x44));  // bottom row: unlisted 445566
  image.at<cv::Vec3b>(0, 0) = {0xF0, 0xC8, 0xA2};              // BGR of A2C8F0
  image.at<cv::Vec3b>(0, 1) = {0x33, 0x22, 0x11};              // BGR of 112233
  std::vector<std::uint8_t> png;
  cv::imencode(".png", image, png);

  std::string bin;
  nlohmann::json views = nlohmann::json::array();
  const auto add = [&](const void* data, std::size_t bytes) {
    while (bin.size() % 4) bin.push_back('\0');
    views.push_back({{"buffer", 0}, {"byteOffset", bin.size()}, {"byteLength", bytes}});
    bin.append(static_cast<const char*>(data), bytes);
  };
  add(pos.data(), pos.size() * 4);
  add(uv.data(), uv.size() * 4);
  add(idx.data(), idx.size() * 4);
  add(png.data(), png.size());
  while (bin.size() % 4) bin.push_back('\0');
  nlohmann::json j = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0}}}}},
      {"nodes", {{{"mesh", 0}, {"name", "semantic"}}}},
      {"meshes",
       {{{"primitives",
          {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}},
            {"indices", 2},
            {"material", 0}}}}}}},
      {"materials", {{{"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}}},
      {"textures", {{{"source", 0}}}},
      {"images", {{{"bufferView", 3}, {"mimeType", "image/png"}}}},
      {"accessors",
       {{{"bufferView", 0},
         {"componentType", 5126},
         {"count", 8},
         {"type", "VEC3"},
         {"min", {0, 0, 0}},
         {"max", {3, 1, 0}}},
        {{"bufferView", 1}, {"componentType", 5126}, {"count", 8}, {"type", "VEC2"}},
        {{"bufferView", 2}, {"componentType", 5125}, {"count", 12}, {"type", "SCALAR"}}}},
      {"bufferViews", views},
      {"buffers", {{{"byteLength", bin.size()}}}}};
  std::string json = j.dump();
  while (json.size() % 4) json.push_back(' ');
  std::string glb;
  const auto u32 = [&](std::uint32_t v) { glb.append(reinterpret_cast<const char*>(&v), 4); };
  u32(0x46546C67);  // "glTF"
  u32(2);
  u32(static_cast<std::uint32_t>(12 + 8 + json.size() + 8 + bin.size()));
  u32(static_cast<std::uint32_t>(json.size()));
  u32(0x4E4F534A);  // "JSON"
  glb += json;
  u32(static_cast<std::uint32_t>(bin.size()));
  u32(0x004E4942);  // "BIN\0"
  glb += bin;
  return glb;
}

TEST_F(SceneIoTest, Hm3dEmbeddedTextureIsSampledPerTriangle) {
  write("tex.semantic.glb", textured_semantic_glb());
  write("tex.semantic.txt", "header\n7,112233,\"TV\",1\n5,A2C8F0,\"couch\",2\n");
  const Scene s = load_scene(file("tex.semantic.glb"));
  EXPECT_EQ(s.triangle_count(), 4u);
  ASSERT_EQ(s.instances.size(), 2u);  // table order: tv first
  EXPECT_EQ(s.instances[0].category, category::kTvMonitor);
  EXPECT_EQ(s.instances[1].category, category::kSofa);
  // Quad 1 (x in [0,1]) is the couch, quad 2 the tv.
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    const bool left = s.positions[s.triangles[t][0]].x() < 1.5f;
    EXPECT_EQ(s.triangle_instance[t], left ? 1 : 0) << "triangle " << t;
  }
}

TEST_F(SceneIoTest, MalformedSemanticTableNamesTheLine) {
  Scene semantic;
  const int all = semantic.add_instance({"mesh", category::kChair, -1, Material{}});
  semantic.add_box(all, {0, 0.5f, 0}, {0.5f, 0.5f, 0.5f}, 0, {1, 0, 0});
  export_glb(semantic, file("bad.semantic.glb"));
  write("bad.semantic.txt", "header\n1,FF0000,\"chair\",0\n2,XYZ,\"couch\",0\n");
  const std::string message = error_of([&] { load_scene(file("bad.semantic.glb")); });
  EXPECT_NE(message.find(file("bad.semantic.txt") + ":3"), std::string::npos) << message;
  EXPECT_NE(message.find("XYZ"), std::string::npos) << message;
}

TEST_F(SceneIoTest, CorruptFileIsReportedWithAssimpsReason) {
  std::string bytes(4096, '\0');
  std::mt19937 rng(7);
  for (char& c : bytes) c = static_cast<char>(rng());
  write("corrupt.glb", bytes);
  const std::string message = error_of([&] { load_scene(file("corrupt.glb")); });
  EXPECT_EQ(message.rfind(file("corrupt.glb"), 0), 0u) << message;
  EXPECT_NE(message.find("cannot read the scene (assimp: "), std::string::npos) << message;
}

TEST_F(SceneIoTest, MissingFileIsReported) {
  const std::string message = error_of([&] { load_scene(file("nowhere.glb")); });
  EXPECT_EQ(message.rfind(file("nowhere.glb"), 0), 0u) << message;
  EXPECT_NE(message.find("no such file"), std::string::npos) << message;
}

TEST_F(SceneIoTest, MeshWithoutFacesHasNoTriangles) {
  write("points.obj", "o chair_1\nv 0 0 0\nv 1 0 0\nv 1 1 0\n");
  const std::string message = error_of([&] { load_scene(file("points.obj")); });
  EXPECT_EQ(message.rfind(file("points.obj"), 0), 0u) << message;
  EXPECT_NE(message.find("no triangles"), std::string::npos) << message;
}

TEST_F(SceneIoTest, FileWithoutCategoryNamesSuggestsASidecar) {
  write("unnamed.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\no blob_7\nf 1 2 3\n");
  const std::string message = error_of([&] { load_scene(file("unnamed.obj")); });
  EXPECT_EQ(message.rfind(file("unnamed.obj"), 0), 0u) << message;
  EXPECT_NE(message.find("--categories FILE.json"), std::string::npos) << message;
  EXPECT_NE(message.find("mpcat40"), std::string::npos) << message;
}

TEST_F(SceneIoTest, BadSidecarNamesTheKey) {
  write("one.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0\no blob_7\nf 1 2 3\n");
  write("bad.json", R"({"blob_7": "spaceship"})");
  LoadOptions options;
  options.categories_file = file("bad.json");
  std::string message = error_of([&] { load_scene(file("one.obj"), options); });
  EXPECT_EQ(message.rfind(file("bad.json"), 0), 0u) << message;
  EXPECT_NE(message.find("\"blob_7\""), std::string::npos) << message;

  write("bad2.json", R"({"blob_7": 3})");
  options.categories_file = file("bad2.json");
  message = error_of([&] { load_scene(file("one.obj"), options); });
  EXPECT_NE(message.find("\"blob_7\""), std::string::npos) << message;

  write("bad3.json", R"({"blob_7": )");
  options.categories_file = file("bad3.json");
  message = error_of([&] { load_scene(file("one.obj"), options); });
  EXPECT_NE(message.find("not valid JSON"), std::string::npos) << message;
}

TEST_F(SceneIoTest, ExportToAMissingFolderThrows) {
  const std::string path = file("no/such/folder/out.glb");
  const std::string message = error_of([&] { export_glb(make_two_room_scene(), path); });
  EXPECT_EQ(message.rfind(path, 0), 0u) << message;
}

}  // namespace
}  // namespace segnav::sim
