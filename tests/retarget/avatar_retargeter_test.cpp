// Retargeting onto the sample avatars: a known BVH pose solved and transferred joint by joint,
// facing conventions (VRM 0.x faces -Z), skinning matrices, and hand contact between two people.
#include "retarget/avatar_retargeter.hpp"

#include <gtest/gtest.h>

#include "avatar/gltf_import.hpp"
#include "common/counting_new.hpp"
#include "motion/bvh.hpp"
#include "retarget/bvh_reference.hpp"
#include "retarget/person_solver.hpp"
#include "retarget/room.hpp"

namespace comocap::retarget {
namespace {

using HB = avatar::HumanBone;
const std::string kAvatars = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/";
const std::string kMocap = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/mocap/cmu/";
const char* const kAvatarFiles[] = {"human-male.glb", "cryptovoxels_vrm0.vrm", "VRMAddon_debug_robot_vrm1.vrm"};

double angle_between(const Vec3& a, const Vec3& b) { return std::atan2(a.cross(b).norm(), a.dot(b)); }

struct Subject {
  sim::BvhClip clip;
  BvhReference ref;
  std::vector<Site> sites = joint_centred_sites();
  std::unique_ptr<PersonSolver> solver;
  // calibrated: the body from a calibration window on the default placement, else the clip's own.
  explicit Subject(const char* file, bool calibrated = false) {
    EXPECT_TRUE(sim::load_bvh(kMocap + file, sim::kCmuUnitM, &clip));
    EXPECT_TRUE(BvhReference::create(clip, &ref));
    if (calibrated) sites = default_sites();
    solver = std::make_unique<PersonSolver>(sites);
    if (!calibrated) {
      solver->set_calibration(ref.rest_shape(), sites);
      return;
    }
    std::vector<Observation> window;
    int n = 0;
    for (int f = 1; f < 121; f += 4, ++n) {
      const std::vector<Observation> o = observe(f);
      window.insert(window.end(), o.begin(), o.end());
    }
    EXPECT_TRUE(solver->calibrate(window, n));
  }
  std::vector<Observation> observe(int f) {
    std::vector<Vec3> p;
    ref.site_positions(f, sites, &p);
    std::vector<Observation> obs(sites.size());
    for (size_t i = 0; i < sites.size(); ++i) {
      obs[i].position = p[i];
      obs[i].covariance = Mat3::Identity() * 1e-6;
      obs[i].valid = true;
    }
    return obs;
  }
  void solve_to(int frame, const Vec3& shift = Vec3::Zero()) {
    std::vector<Vec3> p;
    std::vector<Observation> obs(sites.size());
    for (int f = 1; f <= frame; ++f) {
      ref.site_positions(f, sites, &p);
      for (size_t i = 0; i < sites.size(); ++i) {
        obs[i].position = p[i] + shift;
        obs[i].covariance = Mat3::Identity() * 1e-6;
        obs[i].valid = true;
      }
      ASSERT_TRUE(solver->solve(obs.data()));
    }
  }
};

class KnownPose : public ::testing::TestWithParam<bool> {};

TEST_P(KnownPose, JointByJointOnEachAvatar) {
  Subject person("18_01.bvh", GetParam());
  const int frame = 124;  // mid-handshake: right arm raised and forward
  person.solve_to(frame);
  const WorldPose& w = person.solver->world();
  std::array<Vec3, kJointCount> truth;
  person.ref.joint_positions(frame, &truth);
  for (const char* file : kAvatarFiles) {
    avatar::Model model;
    ASSERT_TRUE(avatar::load_avatar(kAvatars + file, &model)) << file;
    std::unique_ptr<AvatarRetargeter> r;
    ASSERT_TRUE(AvatarRetargeter::create(model, &r)) << file;
    r->bind_shape(person.solver->shape());
    r->pose_from(w);
    int checked = 0;
    for (int j = 0; j < kJointCount; ++j) {
      const int node = r->humanoid_node(joint_info(j).bone);
      int c = joint_info(j).child;
      while (c >= 0 && r->humanoid_node(joint_info(c).bone) < 0) c = joint_info(c).child;
      if (node < 0 || c < 0) continue;
      const Vec3 avatar_dir = r->world_position(r->humanoid_node(joint_info(c).bone)) - r->world_position(node);
      const Vec3 solved_dir = w.position[c] - w.position[j];
      const Vec3 bvh_dir = truth[c] - truth[j];
      if (solved_dir.norm() < 0.02 || avatar_dir.norm() < 0.01) continue;  // zero-length (clavicle) bones
      // The avatar's bone points where the solved one does (transfer is exact up to rounding) ...
      EXPECT_LT(angle_between(avatar_dir, solved_dir), 0.02) << file << " " << joint_info(j).name;
      // ... and where the BVH's does, within the solver's error, for the bones the transceivers
      // observe (the neck-to-head and foot-to-toes directions are not observed by any site).
      if (j != kNeck && j != kLeftFoot && j != kRightFoot) {
        EXPECT_LT(angle_between(avatar_dir, bvh_dir), 0.15) << file << " " << joint_info(j).name << " -> " << joint_info(c).name;
      }
      ++checked;
    }
    EXPECT_GE(checked, 14) << file;
    // Upright: the head above the chest above the hips, the feet below.
    const double head = r->world_position(r->humanoid_node(HB::Head)).y(), hips_y = r->world_position(r->humanoid_node(HB::Hips)).y();
    EXPECT_GT(head, hips_y + 0.3) << file;
    EXPECT_LT(r->world_position(r->humanoid_node(HB::LeftFoot)).y(), hips_y - 0.5) << file;
    // The hips are at the person's room position; the height scaled by the hip-height ratio.
    const Vec3 hips = r->world_position(r->humanoid_node(HB::Hips));
    EXPECT_NEAR(hips.x(), w.position[kHips].x(), 1e-9) << file;
    EXPECT_NEAR(hips.z(), w.position[kHips].z(), 1e-9) << file;
    EXPECT_NEAR(hips.y(), r->height_ratio() * w.position[kHips].y(), 1e-9) << file;
  }
}

INSTANTIATE_TEST_SUITE_P(ExactAndCalibratedBody, KnownPose, ::testing::Bool());

TEST(AvatarRetargeter, FacingAndRestPose) {
  // At the person's T-pose every avatar stands facing +Z with its left hand towards +X, VRM 0.x
  // (which faces -Z in its file) included.
  for (const char* file : kAvatarFiles) {
    avatar::Model model;
    ASSERT_TRUE(avatar::load_avatar(kAvatars + file, &model));
    std::unique_ptr<AvatarRetargeter> r;
    ASSERT_TRUE(AvatarRetargeter::create(model, &r));
    Pose rest;
    rest.root = Vec3(0, 1, 0);
    WorldPose w;
    const Shape shape = template_shape(1.75);
    forward_kinematics(shape, rest, &w);
    r->bind_shape(shape);
    r->pose_from(w);
    const Vec3 left = r->hand_position(0), right = r->hand_position(1);
    EXPECT_GT(left.x() - right.x(), 0.8) << file;
    EXPECT_NEAR(left.y(), right.y(), 0.02) << file;
    const int toes = r->humanoid_node(HB::LeftToes) >= 0 ? r->humanoid_node(HB::LeftToes) : -1;
    if (toes >= 0) {
      EXPECT_GT(r->world_position(toes).z(), r->world_position(r->humanoid_node(HB::LeftFoot)).z()) << file;
    }
    if (std::string(file) == "cryptovoxels_vrm0.vrm") {
      EXPECT_NEAR(std::abs(r->facing().w()), 0.0, 0.01);  // a half turn about Y (arms not quite symmetric)
    }
  }
}

TEST(AvatarRetargeter, SkinningMatricesAreJointWorldTimesInverseBind) {
  Subject person("18_01.bvh");
  person.solve_to(60);
  for (const char* file : {"human-male.glb", "cryptovoxels_vrm0.vrm"}) {
    avatar::Model model;
    ASSERT_TRUE(avatar::load_avatar(kAvatars + file, &model));
    std::unique_ptr<AvatarRetargeter> r;
    ASSERT_TRUE(AvatarRetargeter::create(model, &r));
    r->bind_shape(person.solver->shape());
    r->pose_from(person.solver->world());
    r->update_skinning();
    ASSERT_EQ(r->skin_count(), 1u);
    const avatar::Skin& skin = model.skins[0];
    for (size_t j = 0; j < skin.joints.size(); ++j) {
      const Eigen::Matrix4f expected = r->world_matrix(skin.joints[j]).cast<float>() * skin.inverse_bind[j];
      EXPECT_TRUE(r->skinning(0)[j].isApprox(expected, 1e-5f)) << file << " joint " << j;
    }
    // Local rotations reproduce the world matrices down the hierarchy.
    for (size_t n = 0; n < r->node_count(); ++n) {
      const int p = r->node(n).parent;
      if (p < 0) continue;
      const Eigen::Matrix3d rot = r->world_matrix(p).topLeftCorner<3, 3>() *
                                  r->local_rotation(n).toRotationMatrix() * r->node(n).scale.asDiagonal();
      EXPECT_TRUE(rot.isApprox(r->world_matrix(n).topLeftCorner<3, 3>(), 1e-9)) << file << " node " << n;
    }
  }
}

TEST(AvatarRetargeter, HandsMeetAtTheTrackedContact) {
  // Two people from the same clip, the second turned to face the first, right hands 9 cm apart.
  for (const char* file : {"human-male.glb", "cryptovoxels_vrm0.vrm"}) {
    avatar::Model model;
    ASSERT_TRUE(avatar::load_avatar(kAvatars + file, &model));
    Room room;
    const std::vector<Site> sites = default_sites();
    for (int p = 0; p < 2; ++p) room.add_person(sites);
    Pose pa, pb;
    const Shape shape = template_shape(1.8);
    // Person A at the origin facing +Z, right arm reaching forward; B facing -Z, 0.9 m away.
    pa.root = Vec3(0, 0.95, 0);
    pa.local[kRightUpperArm] = Quat(Eigen::AngleAxisd(1.3, Vec3::UnitY()));
    pb = pa;
    pb.local[kHips] = Quat(Eigen::AngleAxisd(M_PI, Vec3::UnitY()));
    room.person(0).set_calibration(shape, sites);
    room.person(1).set_calibration(shape, sites);
    room.person(0).set_pose(pa);
    WorldPose wa;
    forward_kinematics(shape, pa, &wa);
    // Put B so its right hand is 9 cm from A's.
    pb.root = Vec3(0, 0.95, 0);
    WorldPose wb;
    forward_kinematics(shape, pb, &wb);
    pb.root += (wa.position[kRightHand] - wb.position[kRightHand]) + Vec3(0.09, 0, 0);
    room.person(1).set_pose(pb);
    for (int p = 0; p < 2; ++p) {
      std::unique_ptr<AvatarRetargeter> r;
      ASSERT_TRUE(AvatarRetargeter::create(model, &r));
      room.add_avatar(p, std::move(r));
    }
    room.pose_avatars();
    ASSERT_EQ(room.contacts().size(), 1u) << file;
    const Contact& c = room.contacts()[0];
    EXPECT_EQ(c.side_a, 1);
    EXPECT_EQ(c.side_b, 1);
    EXPECT_NEAR(c.distance, 0.09, 1e-6);
    EXPECT_DOUBLE_EQ(c.weight, 1.0);
    const double avatar_distance = (room.avatar(0).hand_position(1) - room.avatar(1).hand_position(1)).norm();
    EXPECT_NEAR(avatar_distance, c.distance, 0.002) << file;
    // A frame (transfer, contacts, reach with lean, skinning) allocates nothing.
    const long before = g_allocations.load();
    room.pose_avatars();
    EXPECT_EQ(g_allocations.load() - before, 0) << file;
    // Without contact handling the hands are wherever rotation transfer leaves them.
    room.set_contact_config(ContactConfig{false, 0.2, 0.35});
    room.pose_avatars();
    const double free_distance = (room.avatar(0).hand_position(1) - room.avatar(1).hand_position(1)).norm();
    EXPECT_GT(std::abs(free_distance - c.distance), 0.01) << file;
  }
}

TEST(AvatarRetargeter, RefusesAvatarWithoutArms) {
  avatar::Model model;
  ASSERT_TRUE(avatar::load_avatar(kAvatars + "human-male.glb", &model));
  model.humanoid[static_cast<int>(HB::LeftUpperArm)] = -1;
  std::unique_ptr<AvatarRetargeter> r;
  const Status st = AvatarRetargeter::create(model, &r);
  EXPECT_EQ(st.code(), COMOCAP_ERROR_BONE_UNMAPPED);
  EXPECT_NE(st.message().find("leftUpperArm"), std::string::npos) << st.message();
  EXPECT_EQ(r, nullptr);
}

}  // namespace
}  // namespace comocap::retarget
