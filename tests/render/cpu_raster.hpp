// A small CPU rasteriser of the ID pass, independent of OpenGL: skins every vertex on the CPU with
// the same matrices, projects with the same camera and z-buffers triangles at pixel centres. The
// GPU's ID image must agree with it, so a wrong pose on the GPU side fails a test.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <limits>
#include <vector>

#include "avatar/model.hpp"
#include "render/camera.hpp"
#include "render/image.hpp"
#include "render/pose.hpp"
#include "render/renderer.hpp"

namespace comocap::render::testing {

struct CpuInstance {
  const avatar::Model* model;
  const std::vector<Eigen::Matrix4f>* skinning;
  const std::vector<Eigen::Matrix4f>* world;
  Eigen::Matrix4f room_from_avatar = Eigen::Matrix4f::Identity();
};

inline IdImage cpu_id_pass(const std::vector<CpuInstance>& instances, const Camera& camera, int width, int height) {
  IdImage out;
  out.width = width, out.height = height;
  out.ids.assign(static_cast<size_t>(width) * height, 0u);
  std::vector<float> depth(out.ids.size(), std::numeric_limits<float>::infinity());
  const Eigen::Matrix4f vp = camera.projection(float(width) / height) * camera.view();
  for (size_t i = 0; i < instances.size(); ++i) {
    const avatar::Model& m = *instances[i].model;
    for (size_t n = 0; n < m.nodes.size(); ++n) {
      const avatar::Node& node = m.nodes[n];
      if (node.mesh < 0) continue;
      for (const avatar::Primitive& p : m.meshes[node.mesh].primitives) {
        const bool skinned = node.skin >= 0 && !p.joints.empty();
        const Eigen::Matrix4f* skin = skinned ? &(*instances[i].skinning)[skin_matrix_offset(m, node.skin)] : nullptr;
        std::vector<Eigen::Vector4f> clip(p.positions.size());
        for (size_t v = 0; v < p.positions.size(); ++v) {
          const Eigen::Vector3f a = skinned_position(p, v, skin, (*instances[i].world)[n], skinned);
          clip[v] = vp * instances[i].room_from_avatar * a.homogeneous();
        }
        for (size_t t = 0; t + 2 < p.indices.size(); t += 3) {
          const uint32_t idx[3] = {p.indices[t], p.indices[t + 1], p.indices[t + 2]};
          Eigen::Vector3f s[3];
          bool behind = false;
          for (int k = 0; k < 3; ++k) {
            const Eigen::Vector4f& c = clip[idx[k]];
            if (c.w() <= 1e-4f) behind = true;
            s[k] = {(c.x() / c.w() * 0.5f + 0.5f) * width, (c.y() / c.w() * 0.5f + 0.5f) * height, c.z() / c.w()};
          }
          if (behind) continue;
          // Counter-clockwise in GL window coordinates (y up) is front-facing.
          const float area = (s[1].x() - s[0].x()) * (s[2].y() - s[0].y()) - (s[2].x() - s[0].x()) * (s[1].y() - s[0].y());
          if (area <= 0) continue;
          const uint32_t id = make_object_id(static_cast<int>(i), dominant_node(m, p, skinned ? node.skin : -1, int(n), idx[2]));
          const int x0 = std::max(0, int(std::floor(std::min({s[0].x(), s[1].x(), s[2].x()}))));
          const int x1 = std::min(width - 1, int(std::ceil(std::max({s[0].x(), s[1].x(), s[2].x()}))));
          const int y0 = std::max(0, int(std::floor(std::min({s[0].y(), s[1].y(), s[2].y()}))));
          const int y1 = std::min(height - 1, int(std::ceil(std::max({s[0].y(), s[1].y(), s[2].y()}))));
          for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
              const float px = x + 0.5f, py = y + 0.5f;
              const float w0 = (s[1].x() - px) * (s[2].y() - py) - (s[2].x() - px) * (s[1].y() - py);
              const float w1 = (s[2].x() - px) * (s[0].y() - py) - (s[0].x() - px) * (s[2].y() - py);
              const float w2 = area - w0 - w1;
              if (w0 < 0 || w1 < 0 || w2 < 0) continue;
              const float z = (w0 * s[0].z() + w1 * s[1].z() + w2 * s[2].z()) / area;
              // GL rows are bottom-up; the image is top-down.
              const size_t at = static_cast<size_t>(height - 1 - y) * width + x;
              if (z < depth[at] && z >= -1.0f && z <= 1.0f) {
                depth[at] = z;
                out.ids[at] = id;
              }
            }
        }
      }
    }
  }
  return out;
}

struct Region {
  size_t pixels = 0;
  Eigen::Vector2f centroid = Eigen::Vector2f::Zero();  // pixel centres, x right, y down
};

inline Region region_of(const IdImage& ids, uint32_t id) {
  Region r;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (int y = 0; y < ids.height; ++y)
    for (int x = 0; x < ids.width; ++x)
      if (ids.at(x, y) == id) {
        ++r.pixels;
        sum += Eigen::Vector2d(x + 0.5, y + 0.5);
      }
  if (r.pixels) r.centroid = (sum / double(r.pixels)).cast<float>();
  return r;
}

}  // namespace comocap::render::testing
