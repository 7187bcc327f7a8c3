// segnav render: one frame of a scene from one pose, written as images.
#include <CLI/CLI.hpp>
#include <cmath>
#include <iostream>
#include <optional>
#include <sstream>

#include "backend/cli/commands.h"
#include "backend/cli/scene_source.h"
#include "sims/core/check.h"
#include "sims/render/image_io.h"
#include "sims/render/renderer.h"

namespace segnav::backend::cli {
namespace {

// "x,y,z,yaw,pitch[,roll]" with the angles in degrees.
sim::render::CameraPose parse_pose(const std::string& text, const char* option) {
  std::vector<float> values;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    try {
      std::size_t used = 0;
      values.push_back(std::stof(item, &used));
      SEGNAV_CHECK(used == item.size(), "");
    } catch (const std::exception&) {
      throw Error(std::string(option) + " '" + text + "': '" + item + "' is not a number; expected x,y,z,yaw,pitch[,roll]");
    }
  }
  SEGNAV_CHECK(values.size() == 5 || values.size() == 6,
               std::string(option) + " '" + text + "': expected 5 or 6 numbers x,y,z,yaw,pitch[,roll] (metres, degrees), got " +
                   std::to_string(values.size()));
  sim::render::CameraPose pose;
  pose.position = Eigen::Vector3f(values[0], values[1], values[2]);
  pose.yaw = values[3] * static_cast<float>(M_PI) / 180.f;
  pose.pitch = values[4] * static_cast<float>(M_PI) / 180.f;
  if (values.size() == 6) pose.roll = values[5] * static_cast<float>(M_PI) / 180.f;
  return pose;
}

}  // namespace

void add_render_commands(CLI::App& app) {
  auto* cmd = app.add_subcommand("render", "render one frame: rgb, depth, semantic, instance, normals; with --flow-to, "
                                           "the optical and scene flow to a second pose");
  auto source = std::make_shared<SceneSource>();
  auto pose_text = std::make_shared<std::string>();
  auto camera = std::make_shared<sim::render::CameraSpec>();
  auto out = std::make_shared<std::string>("out/render");
  auto threads = std::make_shared<int>(2);
  source->add_options(*cmd, true);
  cmd->add_option("--pose", *pose_text, "camera x,y,z,yaw,pitch[,roll] (metres, degrees); default: centre of the first room, 0.88 m up");
  auto flow_to = std::make_shared<std::string>();
  cmd->add_option("--flow-to", *flow_to, "a second camera x,y,z,yaw,pitch[,roll]: also write the flow from --pose to it "
                                         "(flow.flo, flow.png, scene_flow.pfm, scene_flow.png)");
  cmd->add_option("--width", camera->width, "image width")->capture_default_str();
  cmd->add_option("--height", camera->height, "image height")->capture_default_str();
  cmd->add_option("--hfov", camera->hfov_deg, "horizontal field of view, degrees")->capture_default_str();
  cmd->add_option("--near", camera->near_m, "nearest depth, metres")->capture_default_str();
  cmd->add_option("--far", camera->far_m, "farthest depth, metres")->capture_default_str();
  cmd->add_option("--threads", *threads, "render threads")->capture_default_str();
  cmd->add_option("--out", *out, "output folder")->capture_default_str();
  cmd->callback([=] {
    std::optional<sim::render::CameraPose> second;  // read first: a bad --flow-to writes nothing
    if (!flow_to->empty()) second = parse_pose(*flow_to, "--flow-to");
    const sim::Scene scene = source->load();
    sim::render::CameraPose pose;
    if (!pose_text->empty()) {
      pose = parse_pose(*pose_text, "--pose");
    } else if (!scene.rooms.empty()) {
      const Eigen::Vector2f c = (scene.rooms[0].min_xz + scene.rooms[0].max_xz) / 2.f;
      pose.position = Eigen::Vector3f(c.x(), 0.88f, c.y());
    } else {
      const sim::Bounds b = scene.bounds();
      pose.position = (b.min + b.max) / 2.f;
    }
    sim::render::RendererConfig config;
    config.threads = *threads;
    sim::render::Renderer renderer(scene, config);
    sim::render::Frame frame;
    renderer.render(*camera, pose, sim::render::kOutputAll, frame);
    for (const auto& path : sim::render::write_frame_images(frame, *out)) std::cout << path << "\n";
    if (!second) return;
    const auto flow = sim::render::compute_flow(*camera, pose, frame.depth, *second);
    for (const auto& path : sim::render::write_flow_images(flow, *out)) std::cout << path << "\n";
  });
}

}  // namespace segnav::backend::cli
