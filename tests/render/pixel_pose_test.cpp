// Poses checked from pixels, independently of the golden images: the ID pass (avatar instance and
// node per pixel) must put each head, hand and foot where the pose puts it (within 2 px at
// 512x512), agree with a CPU rasterisation of the same skinned meshes, and show two avatars'
// right hands touching in a handshake frame.
#include <gtest/gtest.h>

#include "cpu_raster.hpp"
#include "fixtures.hpp"
#include "render_env.hpp"

namespace comocap::render {
namespace {

using avatar::HumanBone;
constexpr int kSize = 512;
constexpr float kPixelTolerance = 2.0f;

struct Posed {
  const avatar::Model* model;
  testing::Pose pose;
  Eigen::Matrix4f place = Eigen::Matrix4f::Identity();
};

IdImage gpu_ids(Renderer& r, const std::vector<int>& ids, const std::vector<Posed>& posed, const Camera& camera) {
  std::vector<AvatarInstance> inst(posed.size());
  for (size_t i = 0; i < posed.size(); ++i) {
    inst[i].avatar = ids[i];
    inst[i].skin_matrices = posed[i].pose.skinning.data();
    inst[i].skin_matrix_count = posed[i].pose.skinning.size();
    inst[i].node_world = posed[i].pose.world.data();
    inst[i].node_world_count = posed[i].pose.world.size();
    inst[i].room_from_avatar = posed[i].place;
  }
  Scene scene;
  scene.camera = camera;
  scene.avatars = inst.data(), scene.avatar_count = inst.size();
  scene.id_pass = true;
  IdImage out;
  const Status s = r.draw(scene);
  EXPECT_TRUE(s.is_ok()) << s.message();
  EXPECT_TRUE(r.read_ids(&out).is_ok());
  return out;
}

// Where the pose says an end part's sphere centre is, in pixels.
Eigen::Vector2f expected_pixel(const Posed& p, const testing::EndPart& part, const Camera& camera) {
  const int node = p.model->humanoid[static_cast<size_t>(part.bone)];
  const Eigen::Vector4f room = p.place * p.pose.world[node] * part.offset.homogeneous();
  return camera.project(room.head<3>(), kSize, kSize);
}

class PixelPose : public ::testing::Test {
 protected:
  void SetUp() override {
    renderer_ = testing::make_renderer(kSize, kSize);
    ASSERT_TRUE(renderer_->add_avatar(model_, &id_).is_ok());
  }
  // Largest distance between where the pose says a visible part is and the centroid of its pixels.
  float worst_error(const Posed& drawn, const Posed& claimed, const Camera& camera, const std::vector<HumanBone>& bones) {
    const IdImage ids = gpu_ids(*renderer_, {id_}, {drawn}, camera);
    float worst = 0;
    for (const testing::EndPart& part : testing::humanoid_end_parts()) {
      if (std::find(bones.begin(), bones.end(), part.bone) == bones.end()) continue;
      const int node = model_.humanoid[static_cast<size_t>(part.bone)];
      const testing::Region region = testing::region_of(ids, make_object_id(0, node));
      EXPECT_GT(region.pixels, 50u) << "bone " << int(part.bone) << " is not visible";
      const float e = (region.centroid - expected_pixel(claimed, part, camera)).norm();
      worst = std::max(worst, e);
    }
    std::printf("largest end-part error %.3f px\n", worst);
    return worst;
  }
  const avatar::Model model_ = testing::stick_humanoid();
  std::unique_ptr<Renderer> renderer_;
  int id_ = -1;
};

const std::vector<HumanBone> kAllEnds = {HumanBone::Head, HumanBone::LeftHand, HumanBone::RightHand,
                                         HumanBone::LeftFoot, HumanBone::RightFoot};

TEST_F(PixelPose, RestPoseFromTheFront) {
  const Posed p{&model_, testing::rest_pose(model_)};
  const Camera camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  EXPECT_LT(worst_error(p, p, camera, kAllEnds), kPixelTolerance);
}

TEST_F(PixelPose, BentArmsFromTheFrontAndTheSide) {
  const Posed p{&model_, testing::bent_arm_pose(model_), testing::translation(0.1f, 0, -0.2f) * testing::yaw(20)};
  const Camera front = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  EXPECT_LT(worst_error(p, p, front, kAllEnds), kPixelTolerance);
  // From +X the left side faces the camera.
  const Camera side = camera_preset(CameraPreset::Side, {0, 0.9f, 0}, 2.0f);
  EXPECT_LT(worst_error(p, p, side, {HumanBone::Head, HumanBone::LeftHand, HumanBone::LeftFoot}), kPixelTolerance);
}

TEST_F(PixelPose, AWrongPoseIsCaught) {
  // Drawn with bent arms, claimed at rest: the hands are far from where the claim puts them.
  const Posed drawn{&model_, testing::bent_arm_pose(model_)}, claimed{&model_, testing::rest_pose(model_)};
  const Camera camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  EXPECT_GT(worst_error(drawn, claimed, camera, {HumanBone::LeftHand, HumanBone::RightHand}), 20.0f);
  // A small error, 1 cm of the head, is still more than the tolerance at this scale.
  Posed shifted = claimed;
  shifted.place = testing::translation(0.012f, 0, 0);
  EXPECT_GT(worst_error(claimed, shifted, camera, {HumanBone::Head}), kPixelTolerance);
}

TEST_F(PixelPose, GpuIdPassAgreesWithACpuRasterisation) {
  const Posed p{&model_, testing::bent_arm_pose(model_, 40, 60, 80), testing::yaw(-30)};
  for (CameraPreset preset : {CameraPreset::Front, CameraPreset::Side, CameraPreset::Top}) {
    const Camera camera = camera_preset(preset, {0, 0.9f, 0}, 2.0f);
    const IdImage gpu = gpu_ids(*renderer_, {id_}, {p}, camera);
    const IdImage cpu = testing::cpu_id_pass({{&model_, &p.pose.skinning, &p.pose.world, p.place}}, camera, kSize, kSize);
    size_t covered = 0, disagree = 0;
    for (size_t k = 0; k < gpu.ids.size(); ++k) {
      covered += (gpu.ids[k] != 0 || cpu.ids[k] != 0);
      disagree += gpu.ids[k] != cpu.ids[k];
    }
    ASSERT_GT(covered, 2000u);
    std::printf("%s: %zu of %zu covered pixels differ between GPU and CPU ID passes\n", camera_preset_name(preset),
                disagree, covered);
    // Only edge pixels may differ (tie rules and float rounding).
    EXPECT_LT(double(disagree) / covered, 0.02) << camera_preset_name(preset) << ": " << disagree << " of " << covered;
    for (const testing::EndPart& part : testing::humanoid_end_parts()) {
      const uint32_t id = make_object_id(0, model_.humanoid[static_cast<size_t>(part.bone)]);
      const testing::Region g = testing::region_of(gpu, id), c = testing::region_of(cpu, id);
      if (c.pixels < 30) continue;  // hidden from this camera
      EXPECT_LT((g.centroid - c.centroid).norm(), 0.5f) << camera_preset_name(preset) << " bone " << int(part.bone);
    }
  }
}

// Two humanoids face each other across x = 0; each aims its straight right arm at the meeting
// point M so that the two right-hand spheres touch exactly at M. `gap` pulls them apart.
std::vector<Posed> handshake(const avatar::Model& m, float gap, Eigen::Vector3f* contact) {
  const testing::EndPart hand = testing::humanoid_end_parts()[2];  // right hand
  const int shoulder = m.humanoid[static_cast<size_t>(HumanBone::RightUpperArm)];
  const testing::Pose rest = testing::rest_pose(m);
  const Eigen::Vector3f shoulder_rest = rest.world[shoulder].topRightCorner<3, 1>();
  const int hand_node = m.humanoid[static_cast<size_t>(HumanBone::RightHand)];
  const Eigen::Vector3f hand_rest = (rest.world[hand_node] * hand.offset.homogeneous()).head<3>();
  const float reach = (hand_rest - shoulder_rest).norm() + hand.radius;  // shoulder to sphere surface
  const Eigen::Vector3f meet(0, shoulder_rest.y() - 0.25f, 0);
  // Avatar A at (-d, 0, 0) facing +X; its right shoulder is at (-d, y, +0.18) in the room.
  const float lateral = -shoulder_rest.x(), dy = shoulder_rest.y() - meet.y();
  const float d = std::sqrt(reach * reach - dy * dy - lateral * lateral) + gap;
  std::vector<Posed> out;
  for (int side = 0; side < 2; ++side) {
    Posed p{&m, rest};
    p.place = testing::translation(side == 0 ? -d : d, 0, 0) * testing::yaw(side == 0 ? 90.0f : -90.0f);
    // Aim: the meeting point in the avatar frame (solve with the rigid placement, no inverse).
    const Eigen::Matrix3f r = p.place.topLeftCorner<3, 3>();
    const Eigen::Vector3f meet_local = r.transpose() * (meet - p.place.topRightCorner<3, 1>());
    const Eigen::Vector3f aim = (meet_local - shoulder_rest).normalized();
    const Eigen::Matrix3f turn = Eigen::Quaternionf::FromTwoVectors(Eigen::Vector3f(-1, 0, 0), aim).toRotationMatrix();
    EXPECT_TRUE(rotate_node_in_avatar_frame(m, shoulder, turn, &p.pose.local, &p.pose.world).is_ok());
    skinning_matrices(m, p.pose.world, &p.pose.skinning);
    out.push_back(p);
  }
  *contact = meet;
  return out;
}

// Pixels of A's right hand next to (4-neighbour) pixels of B's right hand.
size_t touching_pixels(const IdImage& ids, uint32_t a, uint32_t b) {
  size_t n = 0;
  for (int y = 1; y < ids.height - 1; ++y)
    for (int x = 1; x < ids.width - 1; ++x) {
      if (ids.at(x, y) != a) continue;
      if (ids.at(x + 1, y) == b || ids.at(x - 1, y) == b || ids.at(x, y + 1) == b || ids.at(x, y - 1) == b) ++n;
    }
  return n;
}

TEST(PixelPoseHandshake, TwoAvatarsRightHandsTouch) {
  auto r = testing::make_renderer(kSize, kSize);
  const avatar::Model m = testing::stick_humanoid();
  const avatar::Model m2 = testing::stick_humanoid(Eigen::Vector4f(0.95f, 0.6f, 0.45f, 1));
  int a = -1, b = -1;
  ASSERT_TRUE(r->add_avatar(m, &a).is_ok());
  ASSERT_TRUE(r->add_avatar(m2, &b).is_ok());
  const int hand = m.humanoid[static_cast<size_t>(HumanBone::RightHand)];
  const uint32_t hand_a = make_object_id(0, hand), hand_b = make_object_id(1, hand);
  Eigen::Vector3f contact;
  std::vector<Posed> touching = handshake(m, 0.0f, &contact);
  touching[1].model = &m2;
  // The spheres touch at one point; seen from the side (+Z here is across the line between the
  // two avatars) the silhouettes meet. The contact camera looks at the contact point.
  for (CameraPreset preset : {CameraPreset::Contact, CameraPreset::Front}) {
    const Camera camera = camera_preset(preset, contact, preset == CameraPreset::Contact ? 0.5f : 1.2f);
    const IdImage ids = gpu_ids(*r, {a, b}, touching, camera);
    ASSERT_GT(testing::region_of(ids, hand_a).pixels, 100u);
    ASSERT_GT(testing::region_of(ids, hand_b).pixels, 100u);
    EXPECT_GT(touching_pixels(ids, hand_a, hand_b), 0u) << camera_preset_name(preset);
    // The contact point projects into the image centre for the contact camera, right between the hands.
    if (preset == CameraPreset::Contact) {
      EXPECT_TRUE(camera.project(contact, kSize, kSize).isApprox(Eigen::Vector2f(256, 256), 1e-3f));
    }
  }
  // 4 cm apart, the front view shows a gap between the hands: the check can fail.
  std::vector<Posed> apart = handshake(m, 0.02f, &contact);
  apart[1].model = &m2;
  const Camera front = camera_preset(CameraPreset::Front, contact, 1.2f);
  EXPECT_EQ(touching_pixels(gpu_ids(*r, {a, b}, apart, front), hand_a, hand_b), 0u);
}

}  // namespace
}  // namespace comocap::render
