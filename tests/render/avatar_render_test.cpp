// The two sample avatars (samples/data/avatars: human-male.glb, a textured glTF facing +Z, and
// cryptovoxels_vrm0.vrm, a VRM 0.x facing -Z) loaded by the avatar layer and drawn at rest and with
// bent arms: golden images, the ID pass against a CPU rasterisation of the same pose, and a
// handshake frame in which their right hands touch.
#include <gtest/gtest.h>

#include <limits>
#include <map>

#include "avatar/gltf_import.hpp"
#include "cpu_raster.hpp"
#include "fixtures.hpp"
#include "golden.hpp"
#include "render_env.hpp"

namespace comocap::render {
namespace {

using avatar::HumanBone;

const avatar::Model& sample(const char* file) {
  static std::map<std::string, avatar::Model> cache;
  auto it = cache.find(file);
  if (it == cache.end()) {
    avatar::Model m;
    const Status s = avatar::load_avatar(std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/" + file, &m);
    EXPECT_TRUE(s.is_ok()) << s.message();
    it = cache.emplace(file, std::move(m)).first;
  }
  return it->second;
}
const avatar::Model& human() { return sample("human-male.glb"); }
const avatar::Model& vrm() { return sample("cryptovoxels_vrm0.vrm"); }

struct Placed {
  const avatar::Model* model;
  testing::Pose pose;
  Eigen::Matrix4f place = Eigen::Matrix4f::Identity();
};

class SampleAvatars : public ::testing::Test {
 protected:
  void SetUp() override {
    renderer_ = testing::make_renderer(512, 512);
    ASSERT_TRUE(renderer_->add_avatar(human(), &human_id_).is_ok());
    ASSERT_TRUE(renderer_->add_avatar(vrm(), &vrm_id_).is_ok());
  }
  int id_of(const avatar::Model* m) const { return m == &human() ? human_id_ : vrm_id_; }
  Status draw(const std::vector<Placed>& placed, const Camera& camera, bool id_pass) {
    inst_.assign(placed.size(), AvatarInstance{});
    for (size_t i = 0; i < placed.size(); ++i) {
      inst_[i].avatar = id_of(placed[i].model);
      inst_[i].skin_matrices = placed[i].pose.skinning.data();
      inst_[i].skin_matrix_count = placed[i].pose.skinning.size();
      inst_[i].node_world = placed[i].pose.world.data();
      inst_[i].node_world_count = placed[i].pose.world.size();
      inst_[i].room_from_avatar = placed[i].place;
    }
    Scene scene;
    scene.camera = camera;
    scene.avatars = inst_.data(), scene.avatar_count = inst_.size();
    scene.id_pass = id_pass;
    return renderer_->draw(scene);
  }
  std::unique_ptr<Renderer> renderer_;
  std::vector<AvatarInstance> inst_;
  int human_id_ = -1, vrm_id_ = -1;
};

TEST_F(SampleAvatars, TheyHaveAbout18700TrianglesTogether) {
  const size_t total = renderer_->triangle_count(human_id_) + renderer_->triangle_count(vrm_id_);
  EXPECT_NEAR(double(total), 18700.0, 100.0);
}

TEST_F(SampleAvatars, GoldenRestAndBentArms) {
  ASSERT_TRUE(renderer_->resize(256, 256).is_ok());
  const Camera front = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  Image image;
  ASSERT_TRUE(draw({{&human(), testing::rest_pose(human())}}, front, false).is_ok());
  ASSERT_TRUE(renderer_->read_color(&image).is_ok());
  testing::expect_matches_golden(image, "human_male_rest_front");
  // Side by side, both facing the camera (the VRM turned round), arms bent.
  const std::vector<Placed> both = {{&human(), testing::bent_arm_pose(human()), testing::translation(-0.45f, 0, 0)},
                                    {&vrm(), testing::bent_arm_pose(vrm()), testing::translation(0.45f, 0, 0) * testing::yaw(180)}};
  ASSERT_TRUE(draw(both, front, false).is_ok());
  ASSERT_TRUE(renderer_->read_color(&image).is_ok());
  testing::expect_matches_golden(image, "two_avatars_bent_front");
}

TEST_F(SampleAvatars, IdPassPutsHandsHeadAndFeetWhereThePoseSays) {
  const std::vector<Placed> both = {{&human(), testing::bent_arm_pose(human()), testing::translation(-0.45f, 0, 0)},
                                    {&vrm(), testing::bent_arm_pose(vrm(), 30, 50, 90), testing::translation(0.45f, 0, 0) * testing::yaw(180)}};
  for (CameraPreset preset : {CameraPreset::Front, CameraPreset::Side}) {
    const Camera camera = camera_preset(preset, {0, 0.9f, 0}, 2.0f);
    ASSERT_TRUE(draw(both, camera, true).is_ok());
    IdImage gpu;
    ASSERT_TRUE(renderer_->read_ids(&gpu).is_ok());
    std::vector<testing::CpuInstance> cpu_in;
    for (const Placed& p : both) cpu_in.push_back({p.model, &p.pose.skinning, &p.pose.world, p.place});
    const IdImage cpu = testing::cpu_id_pass(cpu_in, camera, 512, 512);
    size_t covered = 0, disagree = 0;
    for (size_t k = 0; k < gpu.ids.size(); ++k) {
      covered += gpu.ids[k] != 0 || cpu.ids[k] != 0;
      disagree += gpu.ids[k] != cpu.ids[k];
    }
    std::printf("%s: %zu of %zu covered pixels differ between the GPU and CPU ID passes\n", camera_preset_name(preset),
                disagree, covered);
    EXPECT_LT(double(disagree) / covered, 0.03);
    float worst = 0;
    int checked = 0;
    for (size_t i = 0; i < both.size(); ++i)
      for (HumanBone b : {HumanBone::Head, HumanBone::LeftHand, HumanBone::RightHand, HumanBone::LeftFoot, HumanBone::RightFoot}) {
        const int node = both[i].model->humanoid[static_cast<size_t>(b)];
        ASSERT_GE(node, 0);
        const uint32_t id = make_object_id(static_cast<int>(i), node);
        const testing::Region g = testing::region_of(gpu, id), c = testing::region_of(cpu, id);
        if (c.pixels < 40) continue;  // hidden from this side
        ++checked;
        worst = std::max(worst, (g.centroid - c.centroid).norm());
        // The joint itself projects onto its own avatar.
        const Eigen::Vector3f joint = (both[i].place * both[i].pose.world[node]).topRightCorner<3, 1>();
        const Eigen::Vector2f px = camera.project(joint, 512, 512);
        if (b == HumanBone::Head && preset == CameraPreset::Front) {
          EXPECT_EQ(gpu.at(int(px.x()), int(px.y())) >> 16, i + 1);
        }
      }
    std::printf("%s: %d end parts, largest centroid difference %.3f px\n", camera_preset_name(preset), checked, worst);
    EXPECT_GE(checked, preset == CameraPreset::Front ? 8 : 4);
    EXPECT_LT(worst, 2.0f);
  }
}

// Vertices of the right hand and fingers: those whose dominant node is the hand or below it.
bool under(const avatar::Model& m, int node, int ancestor) {
  for (; node >= 0; node = m.nodes[node].parent)
    if (node == ancestor) return true;
  return false;
}

// Room positions of the right hand's and fingers' vertices (dominant node the hand or below it).
std::vector<Eigen::Vector3f> right_hand_vertices(const Placed& p) {
  const avatar::Model& m = *p.model;
  const int hand = m.humanoid[static_cast<size_t>(HumanBone::RightHand)];
  std::vector<Eigen::Vector3f> out;
  for (size_t n = 0; n < m.nodes.size(); ++n) {
    if (m.nodes[n].mesh < 0) continue;
    const int skin = m.nodes[n].skin;
    for (const avatar::Primitive& prim : m.meshes[m.nodes[n].mesh].primitives)
      for (size_t v = 0; v < prim.positions.size(); ++v) {
        if (!under(m, dominant_node(m, prim, skin, int(n), v), hand)) continue;
        const Eigen::Vector3f x = skinned_position(prim, v, &p.pose.skinning[skin_matrix_offset(m, skin)], p.pose.world[n], skin >= 0);
        out.push_back((p.place * x.homogeneous()).head<3>());
      }
  }
  return out;
}

// The closest pair of points of a and b: b's minus a's.
Eigen::Vector3f closest(const std::vector<Eigen::Vector3f>& a, const std::vector<Eigen::Vector3f>& b, Eigen::Vector3f* mid) {
  float best = std::numeric_limits<float>::infinity();
  Eigen::Vector3f gap = Eigen::Vector3f::Zero();
  for (const auto& x : a)
    for (const auto& y : b)
      if ((y - x).squaredNorm() < best) {
        best = (y - x).squaredNorm();
        gap = y - x;
        *mid = 0.5f * (x + y);
      }
  return gap;
}

// Avatar a at -x facing +X, avatar b at +x facing -X; each aims its straight right arm at the
// meeting point; then they step towards each other until their right hands' closest vertices are
// `gap` apart (0: touching, within 3 mm).
std::vector<Placed> handshake(const avatar::Model& a, const avatar::Model& b, float gap, Eigen::Vector3f* meet) {
  std::vector<Placed> out;
  *meet = Eigen::Vector3f(0, 1.0f, 0);
  for (int side = 0; side < 2; ++side) {
    const avatar::Model& m = side == 0 ? a : b;
    Placed p{&m, testing::rest_pose(m)};
    Eigen::Vector3f forward;
    EXPECT_TRUE(humanoid_forward(m, p.pose.world, &forward).is_ok());
    const Eigen::Vector3f facing(side == 0 ? 1.0f : -1.0f, 0.0f, 0.0f);
    const Eigen::Matrix3f r = Eigen::Quaternionf::FromTwoVectors(forward, facing).toRotationMatrix();
    const float x = side == 0 ? -0.75f : 0.75f;
    p.place = Eigen::Matrix4f::Identity();
    p.place.topLeftCorner<3, 3>() = r;
    p.place.topRightCorner<3, 1>() = Eigen::Vector3f(x, 0, 0);
    const Eigen::Vector3f target = r.transpose() * (*meet - Eigen::Vector3f(x, 0, 0));
    EXPECT_TRUE(aim_right_arm(m, target, &p.pose.local, &p.pose.world).is_ok());
    skinning_matrices(m, p.pose.world, &p.pose.skinning);
    out.push_back(p);
  }
  // Step along the horizontal part of the closest pair's separation, each avatar half of it.
  for (int step = 0; step < 30; ++step) {
    const Eigen::Vector3f g = closest(right_hand_vertices(out[0]), right_hand_vertices(out[1]), meet);
    if (g.norm() - gap < 0.003f) break;
    const Eigen::Vector3f move = 0.5f * (g.norm() - gap) * 0.8f * Eigen::Vector3f(g.x(), 0, g.z()).normalized();
    out[0].place.topRightCorner<3, 1>() += move;
    out[1].place.topRightCorner<3, 1>() -= move;
  }
  return out;
}

TEST_F(SampleAvatars, HandshakeFrameRightHandsTouch) {
  auto hand_set = [](const avatar::Model& m) {
    std::vector<bool> s(m.nodes.size());
    const int hand = m.humanoid[static_cast<size_t>(HumanBone::RightHand)];
    for (size_t n = 0; n < m.nodes.size(); ++n) s[n] = under(m, int(n), hand);
    return s;
  };
  const std::vector<bool> hand_a = hand_set(human()), hand_b = hand_set(vrm());
  auto count_touching = [&](const IdImage& ids) {
    auto in = [&](uint32_t id, uint32_t inst, const std::vector<bool>& set) {
      const uint32_t node = id & 0xFFFF;
      return (id >> 16) == inst && node > 0 && node - 1 < set.size() && set[node - 1];
    };
    size_t n = 0, pixels_a = 0, pixels_b = 0;
    for (int y = 1; y < ids.height - 1; ++y)
      for (int x = 1; x < ids.width - 1; ++x) {
        pixels_b += in(ids.at(x, y), 2, hand_b);
        if (!in(ids.at(x, y), 1, hand_a)) continue;
        ++pixels_a;
        if (in(ids.at(x + 1, y), 2, hand_b) || in(ids.at(x - 1, y), 2, hand_b) || in(ids.at(x, y + 1), 2, hand_b) ||
            in(ids.at(x, y - 1), 2, hand_b))
          ++n;
      }
    EXPECT_GT(pixels_a, 100u);
    EXPECT_GT(pixels_b, 100u);
    return n;
  };
  Eigen::Vector3f meet;
  const std::vector<Placed> shake = handshake(human(), vrm(), 0.0f, &meet);
  const Camera contact = camera_preset(CameraPreset::Contact, meet, 0.5f, Eigen::Vector3f::UnitZ());
  ASSERT_TRUE(draw(shake, contact, true).is_ok());
  IdImage ids;
  ASSERT_TRUE(renderer_->read_ids(&ids).is_ok());
  Image frame;  // kept for people: the handshake frame this test checks
  ASSERT_TRUE(renderer_->read_color(&frame).is_ok());
  ASSERT_TRUE(write_png(std::string(COMOCAP_BINARY_DIR) + "/handshake_contact.png", frame).is_ok());
  const size_t touching_now = count_touching(ids);
  std::printf("handshake: %zu pixels of one right hand touch the other's\n", touching_now);
  EXPECT_GT(touching_now, 0u);
  // 5 cm apart they do not touch: the check can fail.
  const std::vector<Placed> apart = handshake(human(), vrm(), 0.05f, &meet);
  ASSERT_TRUE(draw(apart, contact, true).is_ok());
  ASSERT_TRUE(renderer_->read_ids(&ids).is_ok());
  EXPECT_EQ(count_touching(ids), 0u);
}

}  // namespace
}  // namespace comocap::render
