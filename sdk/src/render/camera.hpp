// Pinhole cameras and the presets of `comocap render --camera`.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>

#include "core/status.hpp"

namespace comocap::render {

struct Camera {
  Eigen::Vector3f eye{0.0f, 1.0f, 4.0f};
  Eigen::Vector3f target{0.0f, 1.0f, 0.0f};
  Eigen::Vector3f up{0.0f, 1.0f, 0.0f};
  float fov_y_degrees = 40.0f;
  float near_plane = 0.05f, far_plane = 60.0f;

  Eigen::Matrix4f view() const;                       // room -> camera (OpenGL: looks down -Z)
  Eigen::Matrix4f projection(float aspect) const;     // camera -> clip
  // Pixel coordinates (x right, y down, pixel centres at +0.5) of a room point in a w x h image.
  Eigen::Vector2f project(const Eigen::Vector3f& room, int width, int height) const;
};

// front: from +Z (glTF avatars face +Z); side: from +X; top: from above; contact: close up on the
// contact point, from `across` (a horizontal direction, e.g. perpendicular to the line between two
// avatars so that neither body hides the contact) and a little above. `focus` is what the camera
// looks at, `extent` the size (m) of what must fit in the vertical field of view.
enum class CameraPreset { Front, Side, Top, Contact };
Status parse_camera_preset(const std::string& name, CameraPreset* out);
const char* camera_preset_name(CameraPreset preset);
Camera camera_preset(CameraPreset preset, const Eigen::Vector3f& focus, float extent,
                     const Eigen::Vector3f& across = Eigen::Vector3f::UnitZ());

}  // namespace comocap::render
