// A researcher's own scene files, written here as other tools write them: a Z-up GLB with a Habitat
// stage config, a textured glTF with an embedded PNG, an OBJ with an MTL texture, a glTF whose
// texture cannot be decoded, a scene with no floor, a Habitat scene-dataset folder, and a scene
// whose goal cannot be reached. Each test checks rendered pixels or the error text.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "sims/env/evaluation.h"
#include "sims/env/scene_library.h"
#include "sims/render/renderer.h"
#include "sims/scene/scene_io.h"
#include "sims/scene/scene_orientation.h"
#include "tests/support/error_of.h"
#include "tests/unit/sims/nav_test_scenes.h"

namespace segnav::sim {
namespace {

namespace fs = std::filesystem;
using test::error_of;

class UserScenesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() / ("segnav_user_scenes_" + std::to_string(::getpid()) + "_" + std::to_string(rd()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string file(const std::string& name) const { return (dir_ / name).string(); }
  void write(const std::string& name, const std::string& text) const {
    fs::create_directories((dir_ / name).parent_path());
    std::ofstream(file(name), std::ios::binary) << text;
  }
  fs::path dir_;
};

// A 2x2 texture: top-left red, top-right blue, bottom-left green, bottom-right white (BGR for OpenCV).
cv::Mat quadrant_texture() {
  cv::Mat m(2, 2, CV_8UC3);
  m.at<cv::Vec3b>(0, 0) = {0, 0, 255};
  m.at<cv::Vec3b>(0, 1) = {255, 0, 0};
  m.at<cv::Vec3b>(1, 0) = {0, 255, 0};
  m.at<cv::Vec3b>(1, 1) = {255, 255, 255};
  cv::Mat big;
  cv::resize(m, big, {64, 64}, 0, 0, cv::INTER_NEAREST);
  return big;
}

std::string base64(const std::string& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const auto n = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i])) << 16 |
                   static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8 |
                   static_cast<unsigned char>(bytes[i + 2]);
    for (int k = 3; k >= 0; --k) out += table[(n >> (6 * k)) & 63];
  }
  if (i < bytes.size()) {
    std::uint32_t n = static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i])) << 16;
    if (i + 1 < bytes.size()) n |= static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[i + 1])) << 8;
    out += table[(n >> 18) & 63];
    out += table[(n >> 12) & 63];
    out += i + 1 < bytes.size() ? table[(n >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

template <class T>
std::string bytes_of(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// A glTF 2.0 file: a floor (0.2 grey, 4x4 m) and a "picture" quad 2x2 m standing at z = -2 facing
// +Z, x in [-1, 1], y in [0, 2], its texture's top-left at the quad's top-left. `image` is the
// glTF image object; `factor` the picture's base colour factor.
std::string picture_gltf(const nlohmann::json& image, const std::array<float, 3>& factor = {1, 1, 1}) {
  const std::vector<float> positions = {-1, 2, -2, 1, 2, -2, 1, 0, -2, -1, 0, -2,
                                        -2, 0, 2, 2, 0, 2, 2, 0, -2, -2, 0, -2};
  const std::vector<float> uvs = {0, 0, 1, 0, 1, 1, 0, 1};  // the picture's corners; glTF: v down
  const std::vector<std::uint16_t> indices = {0, 3, 2, 0, 2, 1, 0, 1, 2, 0, 2, 3};
  const std::string buffer = bytes_of(positions) + bytes_of(uvs) + bytes_of(indices);
  nlohmann::json j = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", {{{"nodes", {0, 1}}}}},
      {"nodes", {{{"name", "picture"}, {"mesh", 0}}, {{"name", "floor"}, {"mesh", 1}}}},
      {"meshes",
       {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 2}}}, {"indices", 3}, {"material", 0}}}}},
        {{"primitives", {{{"attributes", {{"POSITION", 1}}}, {"indices", 4}, {"material", 1}}}}}}},
      {"materials",
       {{{"name", "canvas"},
         {"pbrMetallicRoughness",
          {{"baseColorTexture", {{"index", 0}}}, {"baseColorFactor", {factor[0], factor[1], factor[2], 1.0}}}}},
        {{"name", "floor"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.2, 0.2, 1.0}}}}}}},
      {"textures", {{{"source", 0}}}},
      {"images", {image}},
      {"buffers",
       {{{"byteLength", buffer.size()}, {"uri", "data:application/octet-stream;base64," + base64(buffer)}}}},
      {"bufferViews",
       {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 48}},
        {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 48}},
        {{"buffer", 0}, {"byteOffset", 96}, {"byteLength", 32}},
        {{"buffer", 0}, {"byteOffset", 128}, {"byteLength", 12}},
        {{"buffer", 0}, {"byteOffset", 140}, {"byteLength", 12}}}},
      {"accessors",
       {{{"bufferView", 0}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}, {"min", {-1, 0, -2}}, {"max", {1, 2, -2}}},
        {{"bufferView", 1}, {"componentType", 5126}, {"count", 4}, {"type", "VEC3"}, {"min", {-2, 0, -2}}, {"max", {2, 0, 2}}},
        {{"bufferView", 2}, {"componentType", 5126}, {"count", 4}, {"type", "VEC2"}},
        {{"bufferView", 3}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}},
        {{"bufferView", 4}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
  };
  return j.dump();
}

// Renders the scene from (0, 1, 0) looking along -Z at the picture.
render::Frame look_at_picture(const Scene& scene) {
  render::Renderer renderer(scene, {});
  render::CameraSpec spec;
  spec.width = spec.height = 64;
  render::Frame frame;
  renderer.render(spec, {{0.f, 1.f, 0.f}, 0.f, 0.f}, render::kOutputRgb | render::kOutputCategory, frame);
  return frame;
}

std::array<int, 3> pixel(const render::Frame& f, float fx, float fy) {
  const int x = static_cast<int>(fx * static_cast<float>(f.width)), y = static_cast<int>(fy * static_cast<float>(f.height));
  const std::size_t k = 3 * (static_cast<std::size_t>(y) * static_cast<std::size_t>(f.width) + static_cast<std::size_t>(x));
  return {f.rgb[k], f.rgb[k + 1], f.rgb[k + 2]};
}

// The picture spans the middle ~60 % of the frame; its quadrants sit at 0.35 / 0.65.
void expect_quadrant_colours(const render::Frame& f) {
  const auto tl = pixel(f, 0.35f, 0.35f), tr = pixel(f, 0.65f, 0.35f), bl = pixel(f, 0.35f, 0.65f),
             br = pixel(f, 0.65f, 0.65f);
  EXPECT_GT(tl[0], 80);
  EXPECT_LT(tl[1], 20);
  EXPECT_LT(tl[2], 20);  // red
  EXPECT_GT(tr[2], 80);
  EXPECT_LT(tr[0], 20);
  EXPECT_LT(tr[1], 20);  // blue
  EXPECT_GT(bl[1], 80);
  EXPECT_LT(bl[0], 20);
  EXPECT_LT(bl[2], 20);  // green
  EXPECT_GT(br[0], 80);
  EXPECT_GT(br[1], 80);
  EXPECT_GT(br[2], 80);  // white
}

TEST_F(UserScenesTest, ATexturedGltfWithAnEmbeddedPngRendersItsTexels) {
  std::vector<uchar> png;
  ASSERT_TRUE(cv::imencode(".png", quadrant_texture(), png));
  const std::string encoded = base64(std::string(png.begin(), png.end()));
  write("painting.gltf", picture_gltf({{"uri", "data:image/png;base64," + encoded}}));
  LoadReport report;
  const Scene scene = load_scene(file("painting.gltf"), {}, &report);
  EXPECT_EQ(scene.textures.size(), 1u);
  EXPECT_EQ(report.textured_triangles, 2);
  EXPECT_TRUE(report.warnings.empty());
  const auto frame = look_at_picture(scene);
  expect_quadrant_colours(frame);
  // The same scene without its texture is flat white: the colours above come from the texels.
  Scene flat = scene;
  flat.textures.clear();
  flat.uvs.clear();
  flat.triangle_texture.clear();
  const auto plain = look_at_picture(flat);
  EXPECT_EQ(pixel(plain, 0.35f, 0.35f), pixel(plain, 0.65f, 0.65f));
}

TEST_F(UserScenesTest, AnObjWithAnMtlTextureRendersItsTexels) {
  ASSERT_TRUE(cv::imwrite(file("canvas.png"), quadrant_texture()));
  write("picture.mtl", "newmtl canvas\nKd 1 1 1\nmap_Kd canvas.png\nnewmtl floor\nKd 0.2 0.2 0.2\n");
  // OBJ texture coordinates have v up from the bottom.
  write("picture.obj",
        "mtllib picture.mtl\n"
        "v -1 2 -2\nv 1 2 -2\nv 1 0 -2\nv -1 0 -2\n"
        "v -2 0 2\nv 2 0 2\nv 2 0 -2\nv -2 0 -2\n"
        "vt 0 1\nvt 1 1\nvt 1 0\nvt 0 0\n"
        "o picture\nusemtl canvas\nf 1/1 4/4 3/3\nf 1/1 3/3 2/2\n"
        "o floor\nusemtl floor\nf 5 6 7\nf 5 7 8\n");
  const Scene scene = load_scene(file("picture.obj"));
  ASSERT_EQ(scene.textures.size(), 1u);
  expect_quadrant_colours(look_at_picture(scene));
}

TEST_F(UserScenesTest, AnUndecodableTextureWarnsNamingItAndFallsBackToTheMaterialColour) {
  write("canvas.ktx2", std::string("\xABKTX 20\xBB\r\n\x1A\n", 12) + std::string(64, '\0'));
  write("ktx.gltf", picture_gltf({{"uri", "canvas.ktx2"}}, {0.1f, 0.9f, 0.1f}));
  LoadReport report;
  const Scene scene = load_scene(file("ktx.gltf"), {}, &report);
  ASSERT_EQ(report.warnings.size(), 1u);
  EXPECT_NE(report.warnings[0].find("canvas.ktx2"), std::string::npos) << report.warnings[0];
  EXPECT_NE(report.warnings[0].find("KTX2"), std::string::npos) << report.warnings[0];
  EXPECT_TRUE(scene.textures.empty());
  const auto c = pixel(look_at_picture(scene), 0.35f, 0.35f);
  EXPECT_GT(c[1], 3 * c[0]) << "the base colour factor (green) shows";
}

// world (x, y, z) in Y-up -> a Z-up file's (x, -z, y) (up +Z, front +Y, as Habitat's MP3D/HM3D stages).
Scene to_z_up(Scene s) {
  for (auto& p : s.positions) p = Eigen::Vector3f(p.x(), -p.z(), p.y());
  return s;
}

TEST_F(UserScenesTest, AZUpGlbWithAHabitatStageConfigLoadsUprightAndWarnsWhenLoadedYUp) {
  const Scene upright = nav::test::two_rooms();
  export_glb(to_z_up(upright), file("scan.glb"));
  write("scan.stage_config.json", R"({"render_asset": "scan.glb", "up": [0, 0, 1], "front": [0, 1, 0]})");
  LoadReport report;
  const Scene loaded = load_scene(file("scan.glb"), {}, &report);
  EXPECT_NE(report.orientation.find("scan.stage_config.json"), std::string::npos) << report.orientation;
  ASSERT_EQ(loaded.triangle_count(), upright.triangle_count());
  EXPECT_LT((loaded.bounds().min - upright.bounds().min).norm(), 1e-5f);
  EXPECT_LT((loaded.bounds().max - upright.bounds().max).norm(), 1e-5f);
  EXPECT_FALSE(check_floor(loaded).warning.has_value());
  // The chair stands at (7.5, 0, 1): seen from (7.5, 0.5, 3) looking -Z it fills the image centre.
  render::Renderer renderer(loaded, {});
  render::CameraSpec spec;
  spec.width = spec.height = 32;
  render::Frame frame;
  renderer.render(spec, {{7.5f, 0.5f, 3.f}, 0.f, 0.f}, render::kOutputCategory, frame);
  EXPECT_EQ(frame.category[16 * 32 + 16], category::kChair);

  // --up y overrides the stage config: the scene lies on its side and the floor check says so.
  LoadOptions y_up;
  y_up.up = "y";
  const Scene sideways = load_scene(file("scan.glb"), y_up);
  const auto floor = check_floor(sideways);
  ASSERT_TRUE(floor.warning.has_value());
  EXPECT_NE(floor.warning->find("--up z"), std::string::npos) << *floor.warning;
}

TEST_F(UserScenesTest, TheSceneDatasetConfigGivesTheStageDefaultsAndUpAxesParse) {
  fs::create_directories(dir_ / "hm3d/val/00001-abc");
  export_glb(to_z_up(nav::test::two_rooms()), file("hm3d/val/00001-abc/abc.glb"));
  write("hm3d/hm3d.scene_dataset_config.json",
        R"({"stages": {"default_attributes": {"up": [0, 0, 1], "front": [0, 1, 0]}}})");
  const auto o = scene_orientation(file("hm3d/val/00001-abc/abc.glb"), "", "", "");
  EXPECT_NE(o.source.find("hm3d.scene_dataset_config.json"), std::string::npos);
  EXPECT_LT((o.up - Eigen::Vector3f(0, 0, 1)).norm(), 1e-6f);
  EXPECT_FALSE(check_floor(load_scene(file("hm3d/val/00001-abc/abc.glb"))).warning.has_value());
  EXPECT_LT((parse_axis("-Z", "--up") - Eigen::Vector3f(0, 0, -1)).norm(), 1e-6f);
  EXPECT_LT((parse_axis("0,0,2", "--up") - Eigen::Vector3f(0, 0, 1)).norm(), 1e-6f);
  EXPECT_NE(error_of([] { parse_axis("sideways", "--up"); }).find("--up: 'sideways' is not an axis"), std::string::npos);
  EXPECT_NE(error_of([&] { scene_orientation(file("x.glb"), "z", "z", ""); }).find("not perpendicular"),
            std::string::npos);
}

TEST_F(UserScenesTest, HabitatSceneIdsResolveAgainstADatasetRootAndPreferTheSemanticMesh) {
  write("datasets/hm3d/val/00800-TEE/TEE.basis.glb", "x");
  const env::SceneSearch root{file("datasets"), {}};
  const env::SceneSearch below{file("datasets/hm3d"), {}};
  const std::string id = "hm3d/val/00800-TEE/TEE.basis.glb";
  EXPECT_EQ(env::resolve_scene_file(id, root), file("datasets/hm3d/val/00800-TEE/TEE.basis.glb"));
  EXPECT_EQ(env::resolve_scene_file(id, below), file("datasets/hm3d/val/00800-TEE/TEE.basis.glb"));
  write("datasets/hm3d/val/00800-TEE/TEE.semantic.glb", "x");
  write("datasets/hm3d/val/00800-TEE/TEE.semantic.txt", "x");
  EXPECT_EQ(env::resolve_scene_file(id, root), file("datasets/hm3d/val/00800-TEE/TEE.semantic.glb"));
  const std::string message = error_of([&] { env::resolve_scene_file("hm3d/val/00900-X/X.basis.glb", root); });
  EXPECT_NE(message.find("also looked in " + file("datasets")), std::string::npos) << message;
  // A folder lists the pair once; a list file names scenes relative to itself.
  const auto ids = env::scene_list(file("datasets"), file("datasets"));
  ASSERT_EQ(ids.size(), 1u);
  EXPECT_EQ(ids[0], id);
  write("datasets/list.txt", "# my scenes\nhm3d/val/00800-TEE/TEE.basis.glb\n\n");
  EXPECT_EQ(env::scene_list(file("datasets/list.txt")), std::vector<std::string>{file("datasets/hm3d/val/00800-TEE/TEE.basis.glb")});
  EXPECT_NE(error_of([&] { env::scene_list(file("nothing_here")); }).find("not a scene set"), std::string::npos);
}

TEST_F(UserScenesTest, ASceneWithNoFloorIsRefusedNamingItAndWhy) {
  Scene s;
  s.name = "floating";
  const int chair = s.add_instance({"chair", category::kChair, -1, {}});
  s.add_box(chair, {0, 1.5f, 0}, {0.3f, 0.3f, 0.3f}, 0.f, {0.5f, 0.5f, 0.5f});
  export_glb(s, file("floating.glb"));
  env::DatasetRequest request;
  request.scenes = file("floating.glb");
  request.count = 3;
  const std::string message =
      error_of([&] { env::generate_dataset(task::TaskConfig::for_kind(task::TaskKind::kObjectGoal), request); });
  EXPECT_NE(message.find("scene " + file("floating.glb") + " refused"), std::string::npos) << message;
  EXPECT_NE(message.find("no navigable area"), std::string::npos) << message;
}

TEST_F(UserScenesTest, AnUnreachableGoalIsAFlaggedFailureAndTheMeansStayNumbers) {
  export_glb(nav::test::two_rooms(0.f), file("closed.glb"));  // no door between the rooms
  task::TaskConfig task = task::TaskConfig::for_kind(task::TaskKind::kPointGoal);
  task::Episode reachable, unreachable;
  reachable.episode_id = "reachable";
  reachable.scene_id = unreachable.scene_id = file("closed.glb");
  reachable.start_position = {1.f, 0.f, 2.5f};
  reachable.goals.push_back({});
  reachable.goals[0].position = {3.f, 0.f, 2.5f};
  unreachable = reachable;
  unreachable.episode_id = "unreachable";
  unreachable.goals[0].position = {8.f, 0.f, 2.5f};
  env::ShortestPathAgent follower;
  env::EvaluationConfig config;
  config.task = task;
  const auto result = env::evaluate(config, {reachable, unreachable}, follower);
  ASSERT_EQ(result.outcomes.size(), 2u);
  int flagged = 0;
  for (const auto& o : result.outcomes) {
    if (o.episode_id == "unreachable") {
      EXPECT_TRUE(o.unreachable);
      EXPECT_FALSE(o.success);
      ++flagged;
    } else {
      EXPECT_FALSE(o.unreachable);
      EXPECT_TRUE(o.success);
    }
  }
  EXPECT_EQ(flagged, 1);
  EXPECT_EQ(result.summary.unreachable, 1);
  EXPECT_NEAR(result.summary.mean.success, 0.5f, 1e-6f);
  EXPECT_TRUE(std::isfinite(result.summary.mean.spl));
  EXPECT_TRUE(std::isfinite(result.summary.mean.soft_spl));
  EXPECT_TRUE(std::isfinite(result.summary.mean.dts));
  const auto json = result.to_json(task.success_distance);
  EXPECT_TRUE(json["overall"]["spl"].is_number());
  EXPECT_TRUE(json["overall"]["dts"].is_number());
  EXPECT_EQ(json["overall"]["unreachable"], 1);
  bool json_flag = false;
  for (const auto& e : json["episodes"]) json_flag |= e.value("unreachable", false);
  EXPECT_TRUE(json_flag);
}

}  // namespace
}  // namespace segnav::sim
