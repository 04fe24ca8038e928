// Golden images: fixed scenes rendered headlessly and compared with tests/golden/*.png.
//
// Tolerances and the failure evidence: golden.hpp.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>

#include "fixtures.hpp"
#include "golden.hpp"
#include "render/image.hpp"
#include "render/renderer.hpp"
#include "render_env.hpp"

namespace comocap::render {
namespace {

using testing::expect_matches_golden;
using testing::kChannelThreshold;
using testing::kMaxDifferingFraction;

class Golden : public ::testing::Test {
 protected:
  void SetUp() override { renderer_ = testing::make_renderer(256, 256); }
  Image render(const Scene& scene) {
    Image image;
    const Status s = renderer_->draw(scene);
    EXPECT_TRUE(s.is_ok()) << s.message();
    EXPECT_TRUE(renderer_->read_color(&image).is_ok());
    return image;
  }
  int add(const avatar::Model& m) {
    int id = -1;
    const Status s = renderer_->add_avatar(m, &id);
    EXPECT_TRUE(s.is_ok()) << s.message();
    return id;
  }
  std::unique_ptr<Renderer> renderer_;
};

AvatarInstance instance(int id, const testing::Pose& pose, const Eigen::Matrix4f& place = Eigen::Matrix4f::Identity()) {
  AvatarInstance i;
  i.avatar = id, i.skin_matrices = pose.skinning.data(), i.skin_matrix_count = pose.skinning.size();
  i.room_from_avatar = place;
  return i;
}

TEST_F(Golden, CapsuleRestAndBent) {
  const avatar::Model m = testing::two_bone_capsule();
  const int id = add(m);
  testing::Pose pose = testing::rest_pose(m);
  AvatarInstance inst = instance(id, pose);
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Front, {0.4f, 1.0f, 0}, 1.2f);
  scene.avatars = &inst, scene.avatar_count = 1;
  expect_matches_golden(render(scene), "capsule_rest_front");
  // Bend the elbow 60 degrees upwards: the tube bends smoothly across the elbow (linear blend).
  ASSERT_TRUE(rotate_node_in_avatar_frame(m, 1, testing::rotation_about(Eigen::Vector3f::UnitZ(), 60), &pose.local, &pose.world).is_ok());
  skinning_matrices(m, pose.world, &pose.skinning);
  inst = instance(id, pose);
  expect_matches_golden(render(scene), "capsule_bent_front");
}

TEST_F(Golden, HumanoidRestFrontAndBentSide) {
  const avatar::Model m = testing::stick_humanoid();
  const int id = add(m);
  const testing::Pose rest = testing::rest_pose(m), bent = testing::bent_arm_pose(m);
  AvatarInstance inst = instance(id, rest);
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  scene.avatars = &inst, scene.avatar_count = 1;
  expect_matches_golden(render(scene), "humanoid_rest_front");
  inst = instance(id, bent);
  scene.camera = camera_preset(CameraPreset::Side, {0, 0.9f, 0}, 2.0f);
  expect_matches_golden(render(scene), "humanoid_bent_side");
}

TEST_F(Golden, TwoHumanoidsWithOverlaysFromTop) {
  const avatar::Model m = testing::stick_humanoid();
  const avatar::Model m2 = testing::stick_humanoid(Eigen::Vector4f(0.95f, 0.6f, 0.45f, 1));
  const int a = add(m), b = add(m2);
  const testing::Pose pa = testing::bent_arm_pose(m), pb = testing::bent_arm_pose(m2, 30, 60, 40);
  AvatarInstance inst[2] = {instance(a, pa, testing::translation(-0.5f, 0, 0) * testing::yaw(90)),
                            instance(b, pb, testing::translation(0.5f, 0, 0) * testing::yaw(-90))};
  // Transceivers at both heads and right hands, four room anchors, links of each kind.
  std::vector<TransceiverMarker> markers;
  auto marker = [&](const Eigen::Vector3f& p, int user, bool env, float sigma) {
    TransceiverMarker t;
    t.position = p, t.user = user, t.environment = env;
    t.covariance = Eigen::Vector3f(sigma * sigma, 0.5f * sigma * sigma, 2.0f * sigma * sigma).asDiagonal();
    markers.push_back(t);
  };
  auto joint_in_room = [&](const AvatarInstance& i, const testing::Pose& p, avatar::HumanBone bone) {
    const int node = m.humanoid[static_cast<size_t>(bone)];
    return Eigen::Vector3f((i.room_from_avatar * p.world[node]).topRightCorner<3, 1>());
  };
  marker(joint_in_room(inst[0], pa, avatar::HumanBone::Head), 0, false, 0.03f);
  marker(joint_in_room(inst[0], pa, avatar::HumanBone::RightHand), 0, false, 0.05f);
  marker(joint_in_room(inst[1], pb, avatar::HumanBone::Head), 1, false, 0.03f);
  marker(joint_in_room(inst[1], pb, avatar::HumanBone::RightHand), 1, false, 0.05f);
  for (auto [x, z] : {std::pair{-1.5f, -1.5f}, std::pair{1.5f, -1.5f}, std::pair{1.5f, 1.5f}, std::pair{-1.5f, 1.5f}})
    marker({x, 0.3f, z}, 0, true, 0);
  std::vector<MeasurementLink> links;
  for (int body = 0; body < 4; ++body)
    for (int env = 4; env < 8; ++env) links.push_back({markers[body].position, markers[env].position, LinkKind::Environment});
  links.push_back({markers[0].position, markers[1].position, LinkKind::IntraUser});
  links.push_back({markers[2].position, markers[3].position, LinkKind::IntraUser});
  links.push_back({markers[1].position, markers[3].position, LinkKind::InterUser});
  links.push_back({markers[0].position, markers[2].position, LinkKind::InterUser});
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Top, {0, 0.9f, 0}, 3.4f);
  scene.avatars = inst, scene.avatar_count = 2;
  scene.markers = markers.data(), scene.marker_count = markers.size();
  scene.links = links.data(), scene.link_count = links.size();
  scene.overlays = kOverlayTransceivers | kOverlayEllipsoids | kOverlayLinks;
  expect_matches_golden(render(scene), "two_humanoids_overlays_top");
  // The contact camera, close on the point between the two right hands, on a non-square image.
  ASSERT_TRUE(renderer_->resize(320, 200).is_ok());
  scene.camera = camera_preset(CameraPreset::Contact, 0.5f * (markers[1].position + markers[3].position), 0.8f);
  expect_matches_golden(render(scene), "two_humanoids_contact");
}

TEST(GoldenComparison, ADifferentPoseFailsTheComparison) {
  // The tolerance is not so loose that a wrong pose would pass: bent arms against the rest golden.
  auto r = testing::make_renderer(256, 256);
  const avatar::Model m = testing::stick_humanoid();
  int id = -1;
  ASSERT_TRUE(r->add_avatar(m, &id).is_ok());
  const testing::Pose bent = testing::bent_arm_pose(m, 10, 10, 10);
  AvatarInstance inst = instance(id, bent);
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  scene.avatars = &inst, scene.avatar_count = 1;
  Image actual, expected;
  ASSERT_TRUE(r->draw(scene).is_ok());
  ASSERT_TRUE(r->read_color(&actual).is_ok());
  ASSERT_TRUE(read_png(std::string(COMOCAP_SOURCE_DIR) + "/tests/golden/humanoid_rest_front.png", &expected).is_ok());
  const ImageDifference d = compare_images(actual, expected, kChannelThreshold);
  EXPECT_GT(d.pixels_over_threshold, static_cast<size_t>(kMaxDifferingFraction * 256 * 256));
}

}  // namespace
}  // namespace comocap::render
