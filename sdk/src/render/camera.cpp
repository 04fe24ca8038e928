#include "render/camera.hpp"

#include <cmath>

namespace comocap::render {

Eigen::Matrix4f Camera::view() const {
  const Eigen::Vector3f f = (target - eye).normalized();
  const Eigen::Vector3f s = f.cross(up).normalized();
  const Eigen::Vector3f u = s.cross(f);
  Eigen::Matrix4f m = Eigen::Matrix4f::Identity();
  m.block<1, 3>(0, 0) = s.transpose();
  m.block<1, 3>(1, 0) = u.transpose();
  m.block<1, 3>(2, 0) = -f.transpose();
  m(0, 3) = -s.dot(eye), m(1, 3) = -u.dot(eye), m(2, 3) = f.dot(eye);
  return m;
}

Eigen::Matrix4f Camera::projection(float aspect) const {
  const float t = 1.0f / std::tan(0.5f * fov_y_degrees * static_cast<float>(M_PI) / 180.0f);
  Eigen::Matrix4f p = Eigen::Matrix4f::Zero();
  p(0, 0) = t / aspect;
  p(1, 1) = t;
  p(2, 2) = (far_plane + near_plane) / (near_plane - far_plane);
  p(2, 3) = 2.0f * far_plane * near_plane / (near_plane - far_plane);
  p(3, 2) = -1.0f;
  return p;
}

Eigen::Vector2f Camera::project(const Eigen::Vector3f& room, int width, int height) const {
  const Eigen::Vector4f clip = projection(float(width) / float(height)) * view() * room.homogeneous();
  const float ndc_x = clip.x() / clip.w(), ndc_y = clip.y() / clip.w();
  return {(ndc_x * 0.5f + 0.5f) * width, (0.5f - ndc_y * 0.5f) * height};
}

Status parse_camera_preset(const std::string& name, CameraPreset* out) {
  for (CameraPreset p : {CameraPreset::Front, CameraPreset::Side, CameraPreset::Top, CameraPreset::Contact})
    if (name == camera_preset_name(p)) {
      *out = p;
      return Status::ok();
    }
  return Status(COMOCAP_ERROR_INVALID_ARGUMENT,
                "unknown camera \"" + name + "\" (expected front, side, top or contact)");
}

const char* camera_preset_name(CameraPreset preset) {
  switch (preset) {
    case CameraPreset::Front: return "front";
    case CameraPreset::Side: return "side";
    case CameraPreset::Top: return "top";
    case CameraPreset::Contact: return "contact";
  }
  return "front";
}

Camera camera_preset(CameraPreset preset, const Eigen::Vector3f& focus, float extent, const Eigen::Vector3f& across) {
  Camera c;
  c.target = focus;
  // Distance at which `extent` fills 90% of the vertical field of view.
  const float half = std::tan(0.5f * c.fov_y_degrees * static_cast<float>(M_PI) / 180.0f);
  const float distance = 0.5f * extent / (0.9f * half);
  switch (preset) {
    case CameraPreset::Front: c.eye = focus + Eigen::Vector3f(0.0f, 0.0f, distance); break;
    case CameraPreset::Side: c.eye = focus + Eigen::Vector3f(distance, 0.0f, 0.0f); break;
    case CameraPreset::Top:
      c.eye = focus + Eigen::Vector3f(0.0f, distance, 0.0f);
      c.up = Eigen::Vector3f(0.0f, 0.0f, -1.0f);
      break;
    case CameraPreset::Contact: {
      Eigen::Vector3f horizontal(across.x(), 0.0f, across.z());
      if (horizontal.norm() < 1e-6f) horizontal = Eigen::Vector3f::UnitZ();
      c.eye = focus + (horizontal.normalized() + Eigen::Vector3f(0.0f, 0.35f, 0.0f)).normalized() * distance;
      break;
    }
  }
  c.near_plane = std::max(0.01f, 0.05f * distance);
  return c;
}

}  // namespace comocap::render
