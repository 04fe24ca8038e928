// Where `comocap render` gets its frames: a FrameSource fills, per frame index, the avatars' poses
// and placements and the overlay data. Sources backed by a recording or by the simulator with
// retargeting live in tools/comocap/cmd_render.cpp; make_reach_source below is a kinematic one. Lab
// code (comocap_lab): the tool's, in neither of the renderer's libraries.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "avatar/model.hpp"
#include "core/status.hpp"
#include "render/renderer.hpp"

namespace comocap::render {

struct FrameData {
  double time = 0.0;  // s
  // Per avatar, in the order of the models given to the source.
  std::vector<std::vector<Eigen::Matrix4f>> skinning;    // pose.hpp: skinning_matrices layout
  std::vector<std::vector<Eigen::Matrix4f>> node_world;  // avatar frame
  std::vector<Eigen::Matrix4f> room_from_avatar;
  std::vector<TransceiverMarker> markers;
  std::vector<MeasurementLink> links;
  Eigen::Vector3f focus = Eigen::Vector3f(0.0f, 0.9f, 0.0f);  // what the cameras look at
  float extent = 2.2f;                                          // m that must fit in view
  bool has_contact = false;                                     // the contact camera needs one
  Eigen::Vector3f contact = Eigen::Vector3f::Zero();
  Eigen::Vector3f contact_across = Eigen::Vector3f::UnitZ();    // horizontal view direction for it
  float contact_extent = 0.6f;                                  // m around it that must fit in view
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual size_t frame_count() const = 0;
  virtual double frame_rate() const = 0;
  // Fills `out` for frame `index` (< frame_count()), reusing its storage.
  virtual Status frame(size_t index, FrameData* out) = 0;
};

// "reach": a kinematic sequence of the renderer's own (no tracking involved): two avatars, 2.4 m
// apart and facing each other, close in and raise their straight right arms until their right
// hands touch in the last frame. The overlays show illustrative transceivers at heads and hands
// (fixed 2 cm standard deviation), four room anchors and links of each kind between them.
// Needs exactly two models with humanoid maps (COMOCAP_ERROR_INVALID_ARGUMENT / _BONE_UNMAPPED).
Status make_reach_source(const std::vector<const avatar::Model*>& models, size_t frames, double frame_rate,
                         std::unique_ptr<FrameSource>* out);

// Right-hand vertices (the hand and every node below it) of a posed model, in the room frame.
void right_hand_points(const avatar::Model& model, const std::vector<Eigen::Matrix4f>& skinning,
                       const std::vector<Eigen::Matrix4f>& world, const Eigen::Matrix4f& room_from_avatar,
                       std::vector<Eigen::Vector3f>* out);

}  // namespace comocap::render
