// The pinhole camera: intrinsics (CameraSpec), pose (CameraPose) and the ray/projection maths
// shared by the renderer, optical/scene flow and anything that reasons about what is in view.
//
// Conventions (Habitat's): Y up; yaw rotates about +Y, yaw 0 looks along -Z, positive yaw turns
// left; positive pitch looks up; positive roll turns the camera clockwise as seen from behind it
// (the image's top tilts to the right, so the scene turns anticlockwise in the image). All three
// are right-handed rotations: yaw about world up, pitch about the camera's right, roll about its
// forward axis, applied in that order. Depth is the distance along the optical axis, so primary rays
// are built with a unit forward component and the Embree hit distance t *is* the depth.
#pragma once

#include <Eigen/Core>

namespace segnav::sim::render {

struct CameraSpec {
  int width = 128;
  int height = 128;
  float hfov_deg = 79.f;   // SegDT / Habitat ObjectNav HM3D camera
  float near_m = 0.01f;    // hits closer than this are ignored
  float far_m = 20.f;      // beyond this the pixel is empty (depth 0, category void)
  void validate() const;   // throws segnav::Error naming the bad field
};

struct CameraPose {
  Eigen::Vector3f position{0, 0, 0};
  float yaw = 0;    // radians
  float pitch = 0;  // radians
  float roll = 0;   // radians, about the optical axis; positive: clockwise seen from behind
};

// The camera's world-frame axes for one pose.
struct CameraBasis {
  Eigen::Vector3f origin, forward, right, up;
  explicit CameraBasis(const CameraPose& pose);
};

// tan(hfov/2) and the vertical counterpart for square pixels.
struct ImagePlane {
  float tan_x, tan_y;
  explicit ImagePlane(const CameraSpec& spec);
  // Normalised image coordinates of a pixel centre: x right, y up, in [-tan, tan].
  float x_of(const CameraSpec& spec, float px) const { return (2.f * (px + 0.5f) / spec.width - 1.f) * tan_x; }
  float y_of(const CameraSpec& spec, float py) const { return (1.f - 2.f * (py + 0.5f) / spec.height) * tan_y; }
};

// Unnormalised ray direction through pixel (px, py), with unit forward component.
Eigen::Vector3f pixel_ray(const CameraSpec& spec, const CameraBasis& basis, int px, int py);

// World point -> camera frame (x right, y up, z forward = depth).
Eigen::Vector3f world_to_camera(const CameraBasis& basis, const Eigen::Vector3f& world);
Eigen::Vector3f camera_to_world(const CameraBasis& basis, const Eigen::Vector3f& camera);

// Camera-frame point -> continuous pixel coordinates (pixel centres at +0.5). z must be > 0.
Eigen::Vector2f project(const CameraSpec& spec, const Eigen::Vector3f& camera_point);

}  // namespace segnav::sim::render
