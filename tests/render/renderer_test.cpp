// The renderer core on an OSMesa context: what it draws, that it draws the same image twice, that a
// running frame allocates nothing, and every kind of bad input.
#include "render/renderer.hpp"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <new>

#include "fixtures.hpp"
#include "render/pose.hpp"
#include "render/shader_dir.hpp"
#include "render_env.hpp"

// Counts C++ heap allocations while enabled (the per-frame path must make none).
static std::atomic<bool> g_counting{false};
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t size) {
  if (g_counting.load(std::memory_order_relaxed)) g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
// GCC 12 warns (wrongly) that free() does not match the replaced operator new, which uses malloc.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace comocap::render {
namespace {

using testing::make_renderer;
using testing::osmesa;

struct Drawn {
  std::unique_ptr<Renderer> renderer;
  int avatar = -1;
};

Scene front_scene(const AvatarInstance* instances, size_t n) {
  Scene s;
  s.camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  s.avatars = instances;
  s.avatar_count = n;
  return s;
}

TEST(OsmesaContext, GivesACoreContextOfAtLeast33) {
  GlContext& c = osmesa();
  EXPECT_GE(c.major_version() * 10 + c.minor_version(), 33);
  EXPECT_NE(c.gl_renderer().find("llvmpipe"), std::string::npos) << c.gl_renderer();
  EXPECT_NE(c.gl_version().find("Core"), std::string::npos) << c.gl_version();
}

TEST(Renderer, DrawsTheAvatarOverTheFloorAndBackground) {
  auto r = make_renderer(256, 256);
  const avatar::Model model = testing::stick_humanoid();
  int id = -1;
  ASSERT_TRUE(r->add_avatar(model, &id).is_ok());
  EXPECT_GT(r->triangle_count(id), 1000u);
  const testing::Pose pose = testing::rest_pose(model);
  AvatarInstance inst;
  inst.avatar = id;
  inst.skin_matrices = pose.skinning.data();
  inst.skin_matrix_count = pose.skinning.size();
  Scene scene = front_scene(&inst, 1);
  scene.id_pass = true;
  ASSERT_TRUE(r->draw(scene).is_ok());
  Image image;
  IdImage ids;
  ASSERT_TRUE(r->read_color(&image).is_ok());
  ASSERT_TRUE(r->read_ids(&ids).is_ok());
  ASSERT_EQ(image.width, 256);
  // Centre of the chest is the avatar; the top-left corner is background (above the horizon).
  const Eigen::Vector2f chest = scene.camera.project({0, 1.2f, 0.16f}, 256, 256);
  EXPECT_EQ(ids.at(int(chest.x()), int(chest.y())) >> 16, 1u);
  EXPECT_EQ(ids.at(2, 2), 0u);
  const uint8_t* corner = image.pixel(2, 2);
  EXPECT_NEAR(corner[0], 0.16 * 255, 1.5);
  // The bottom rows are floor, lighter than the background: the image is not upside down.
  EXPECT_GT(image.pixel(128, 250)[0], corner[0] + 20);
}

TEST(Renderer, SameInputsGiveTheSameImage) {
  auto r = make_renderer(200, 160);
  const avatar::Model model = testing::stick_humanoid();
  int id = -1;
  ASSERT_TRUE(r->add_avatar(model, &id).is_ok());
  const testing::Pose pose = testing::bent_arm_pose(model);
  AvatarInstance inst;
  inst.avatar = id, inst.skin_matrices = pose.skinning.data(), inst.skin_matrix_count = pose.skinning.size();
  Scene scene = front_scene(&inst, 1);
  Image a, b;
  ASSERT_TRUE(r->draw(scene).is_ok());
  ASSERT_TRUE(r->read_color(&a).is_ok());
  // Something else in between, then the same frame again.
  scene.camera = camera_preset(CameraPreset::Top, {0, 0.9f, 0}, 2.0f);
  ASSERT_TRUE(r->draw(scene).is_ok());
  scene.camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  ASSERT_TRUE(r->draw(scene).is_ok());
  ASSERT_TRUE(r->read_color(&b).is_ok());
  EXPECT_EQ(a.rgba, b.rgba);
}

TEST(Renderer, ARunningFrameAllocatesNothing) {
  auto r = make_renderer(128, 128);
  const avatar::Model model = testing::stick_humanoid();
  int id = -1;
  ASSERT_TRUE(r->add_avatar(model, &id).is_ok());
  testing::Pose pose = testing::bent_arm_pose(model);
  AvatarInstance inst[2];
  for (int k = 0; k < 2; ++k) {
    inst[k].avatar = id, inst[k].skin_matrices = pose.skinning.data(), inst[k].skin_matrix_count = pose.skinning.size();
    inst[k].room_from_avatar = testing::translation(k ? 0.6f : -0.6f, 0, 0);
  }
  TransceiverMarker markers[3];
  markers[0].position = {0, 1.5f, 0}, markers[0].covariance = Eigen::Matrix3f::Identity() * 1e-3f;
  markers[1].position = {1, 0.2f, 1}, markers[1].environment = true;
  markers[2].position = {-0.6f, 1.6f, 0}, markers[2].covariance = Eigen::Matrix3f::Identity() * 4e-4f;
  MeasurementLink links[2];
  links[0].from = markers[0].position, links[0].to = markers[1].position, links[0].kind = LinkKind::Environment;
  links[1].from = markers[0].position, links[1].to = markers[2].position, links[1].kind = LinkKind::InterUser;
  Scene scene = front_scene(inst, 2);
  scene.markers = markers, scene.marker_count = 3, scene.links = links, scene.link_count = 2;
  scene.overlays = kOverlayTransceivers | kOverlayEllipsoids | kOverlayLinks;
  scene.id_pass = true;
  Image image;
  IdImage ids;
  ASSERT_TRUE(r->draw(scene).is_ok());  // warm-up: the images get their storage here
  ASSERT_TRUE(r->read_color(&image).is_ok());
  ASSERT_TRUE(r->read_ids(&ids).is_ok());
  g_allocations = 0;
  g_counting = true;
  bool ok = true;
  for (int f = 0; f < 20; ++f) {
    for (size_t j = 0; j < pose.skinning.size(); ++j) pose.skinning[j](1, 3) += 0.001f;  // a moving pose
    ok = ok && r->draw(scene).is_ok() && r->read_color(&image).is_ok() && r->read_ids(&ids).is_ok();
  }
  g_counting = false;
  EXPECT_TRUE(ok);
  EXPECT_EQ(g_allocations.load(), 0) << "C++ heap allocations in 20 frames";
}

TEST(Renderer, OverlaysDrawInTheirColours) {
  auto r = make_renderer(128, 128);
  TransceiverMarker marker;
  marker.position = {0, 1.0f, 0};
  marker.user = 1;
  MeasurementLink link;
  link.from = {-1, 1.0f, 0}, link.to = {1, 1.0f, 0}, link.kind = LinkKind::InterUser;
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Front, {0, 1.0f, 0}, 1.0f);
  scene.floor = false;
  scene.markers = &marker, scene.marker_count = 1, scene.links = &link, scene.link_count = 1;
  scene.overlays = kOverlayLinks;
  Image image;
  ASSERT_TRUE(r->draw(scene).is_ok());
  ASSERT_TRUE(r->read_color(&image).is_ok());
  // The horizontal link crosses the image's middle row in the inter-user colour.
  const Eigen::Vector4f c = link_color(LinkKind::InterUser);
  int hits = 0;
  for (int y = 60; y < 68; ++y) {
    const uint8_t* p = image.pixel(20, y);
    if (std::abs(p[0] - c[0] * 255) < 3 && std::abs(p[1] - c[1] * 255) < 3 && std::abs(p[2] - c[2] * 255) < 3) ++hits;
  }
  EXPECT_GE(hits, 1);
  // Without the overlay bit, nothing but background.
  scene.overlays = 0;
  ASSERT_TRUE(r->draw(scene).is_ok());
  ASSERT_TRUE(r->read_color(&image).is_ok());
  for (int y = 60; y < 68; ++y) EXPECT_NEAR(image.pixel(20, y)[0], 0.16 * 255, 1.5);
}

TEST(Renderer, RigidPartsFollowTheirNodes) {
  // A model without a skin: one sphere drawn at a node, moved by the node's world matrix.
  avatar::Model m;
  m.source = "rigid";
  testing::add_node(&m, "ball", -1, {0, 0, 0});
  avatar::Mesh mesh;
  avatar::Primitive p;
  testing::add_sphere(&p, {0, 0, 0}, 0.1f, 0);
  p.joints.clear(), p.weights.clear();
  mesh.primitives.push_back(p);
  m.meshes.push_back(mesh);
  m.nodes[0].mesh = 0;
  auto r = make_renderer(128, 128);
  int id = -1;
  ASSERT_TRUE(r->add_avatar(m, &id).is_ok());
  const Eigen::Matrix4f world = testing::translation(0.3f, 1.2f, 0);
  AvatarInstance inst;
  inst.avatar = id, inst.node_world = &world, inst.node_world_count = 1;
  Scene scene = front_scene(&inst, 1);
  scene.id_pass = true;
  ASSERT_TRUE(r->draw(scene).is_ok());
  IdImage ids;
  ASSERT_TRUE(r->read_ids(&ids).is_ok());
  const Eigen::Vector2f at = scene.camera.project({0.3f, 1.2f, 0}, 128, 128);
  EXPECT_EQ(ids.at(int(at.x()), int(at.y())), make_object_id(0, 0));
  // Rigid meshes need node matrices.
  inst.node_world = nullptr, inst.node_world_count = 0;
  const Status s = r->draw(scene);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(s.message().find("node matrices"), std::string::npos) << s.message();
}

TEST(Renderer, PrimitivesWithoutNormalsGetLitNormals) {
  // The capsule without normals: the renderer makes vertex normals from the faces, so the lit side
  // is brighter than the side away from the light, as with the model's own normals.
  avatar::Model with = testing::two_bone_capsule(), without = with;
  without.meshes[0].primitives[0].normals.clear();
  auto r = make_renderer(128, 128);
  Image images[2];
  for (int k = 0; k < 2; ++k) {
    int id = -1;
    ASSERT_TRUE(r->add_avatar(k ? without : with, &id).is_ok());
    const testing::Pose pose = testing::rest_pose(with);
    AvatarInstance inst;
    inst.avatar = id, inst.skin_matrices = pose.skinning.data(), inst.skin_matrix_count = pose.skinning.size();
    Scene scene;
    scene.camera = camera_preset(CameraPreset::Front, {0.4f, 1.0f, 0}, 0.6f);
    scene.avatars = &inst, scene.avatar_count = 1;
    scene.floor = false;
    ASSERT_TRUE(r->draw(scene).is_ok());
    ASSERT_TRUE(r->read_color(&images[k]).is_ok());
  }
  // The tube's top (facing the light, which comes from above) is brighter than its bottom.
  const Eigen::Vector2f top = camera_preset(CameraPreset::Front, {0.4f, 1.0f, 0}, 0.6f).project({0.2f, 1.06f, 0.02f}, 128, 128);
  const Eigen::Vector2f bottom = camera_preset(CameraPreset::Front, {0.4f, 1.0f, 0}, 0.6f).project({0.2f, 0.94f, 0.02f}, 128, 128);
  for (const Image& im : images)
    EXPECT_GT(im.pixel(int(top.x()), int(top.y()))[0], im.pixel(int(bottom.x()), int(bottom.y()))[0] + 10);
  // And close to the image with the model's own normals (they differ at seams and sphere caps;
  // inverted normals differ in about 14% of the pixels).
  EXPECT_LT(compare_images(images[0], images[1], 24).pixels_over_threshold, 128u * 128u / 20u);
}

// ---- bad input ----

TEST(RendererBadInput, SizeZeroOrHugeIsInvalidArgument) {
  for (auto [w, h] : {std::pair{0, 512}, std::pair{512, 0}, std::pair{100000, 100000}, std::pair{-3, 10}}) {
    RendererOptions options;
    options.width = w, options.height = h;
    std::unique_ptr<Renderer> r;
    const Status s = Renderer::create(osmesa(), options, &r);
    EXPECT_EQ(s.code(), COMOCAP_ERROR_INVALID_ARGUMENT) << w << "x" << h;
    EXPECT_NE(s.message().find("outside 1.."), std::string::npos) << s.message();
    EXPECT_EQ(r, nullptr);
  }
  auto r = make_renderer(64, 64);
  EXPECT_EQ(r->resize(100000, 64).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(r->width(), 64);  // unchanged
  EXPECT_TRUE(r->draw(Scene{}).is_ok());
}

// ---- where the shaders come from (render/shader_dir.hpp, docs/renderer.md "Shaders") ----

TEST(ShaderDir, InstalledLayoutBesideTheLibraryThenTheBuildTree) {
  namespace fs = std::filesystem;
  const fs::path root = fs::path(COMOCAP_BINARY_DIR) / "shader-dir-test";
  fs::remove_all(root);
  const fs::path lib = root / "prefix" / "lib", installed = root / "prefix" / "share" / "comocap" / "shaders";
  fs::create_directories(lib);
  const std::string module = (lib / "libcomocap_render.so.0").string();
  std::string dir;
  // Nothing there: FILE_IO naming the directory tried and the module it was relative to.
  Status s = find_shader_dir("", "", module, &dir);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_NE(s.message().find(installed.string() + " is not a directory"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find(module), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("COMOCAP_SHADER_DIR"), std::string::npos) << s.message();
  // An incomplete directory does not count; a complete one does.
  fs::create_directories(installed);
  for (const std::string& name : shader_file_names())
    if (name != "overlay.frag") fs::copy_file(fs::path(COMOCAP_TEST_SHADER_DIR) / name, installed / name);
  s = find_shader_dir("", "", module, &dir);
  EXPECT_NE(s.message().find("has no overlay.frag"), std::string::npos) << s.message();
  fs::copy_file(fs::path(COMOCAP_TEST_SHADER_DIR) / "overlay.frag", installed / "overlay.frag");
  ASSERT_TRUE(find_shader_dir("", "", module, &dir).is_ok());
  EXPECT_EQ(dir, installed.string());
  // Overrides are used alone: the environment's, then the explicit one wins; a wrong one is an error.
  ASSERT_TRUE(find_shader_dir("", COMOCAP_TEST_SHADER_DIR, module, &dir).is_ok());
  EXPECT_EQ(dir, COMOCAP_TEST_SHADER_DIR);
  ASSERT_TRUE(find_shader_dir(installed.string(), COMOCAP_TEST_SHADER_DIR, module, &dir).is_ok());
  EXPECT_EQ(dir, installed.string());
  s = find_shader_dir("", (root / "nowhere").string(), module, &dir);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_NE(s.message().find((root / "nowhere").string() + " (COMOCAP_SHADER_DIR) is not a directory"), std::string::npos)
      << s.message();
  s = find_shader_dir((root / "nowhere").string(), "", module, &dir);
  EXPECT_NE(s.message().find("(the shader_dir given)"), std::string::npos) << s.message();
  fs::remove_all(root);
}

TEST(ShaderDir, InTreeProgramsFindTheBuildTreeLink) {
  namespace fs = std::filesystem;
  // This test program is build/bin/test_render_renderer: its module is found, and the build tree's
  // share/comocap/shaders (a link to the source shaders) is what the lookup answers.
  const std::string module = renderer_module_path();
  EXPECT_EQ(fs::path(module).filename(), "test_render_renderer") << module;
  std::string dir;
  ASSERT_TRUE(find_shader_dir("", "", module, &dir).is_ok());
  EXPECT_EQ(fs::canonical(dir), fs::canonical(COMOCAP_TEST_SHADER_DIR));
  EXPECT_EQ(fs::path(dir), (fs::path(COMOCAP_BINARY_DIR) / "share/comocap/shaders").lexically_normal());
  auto r = make_renderer(16, 16);
  EXPECT_EQ(r->shader_dir(), dir);
}

TEST(RendererBadInput, ShaderThatDoesNotCompileGivesItsLog) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(COMOCAP_BINARY_DIR) / "bad-shaders";
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(COMOCAP_TEST_SHADER_DIR))
    fs::copy_file(e.path(), dir / e.path().filename(), fs::copy_options::overwrite_existing);
  std::ofstream(dir / "avatar.frag") << "#version 330 core\nout vec4 o;\nvoid main() { o = undefined_thing; }\n";
  RendererOptions options;
  options.shader_dir = dir.string();
  std::unique_ptr<Renderer> r;
  const Status s = Renderer::create(osmesa(), options, &r);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_SHADER);
  EXPECT_NE(s.message().find("avatar.frag"), std::string::npos) << s.message();
  EXPECT_NE(s.message().find("undefined_thing"), std::string::npos) << s.message();  // the compiler's log
  EXPECT_EQ(r, nullptr);
  fs::remove(dir / "floor.vert");
  std::ofstream(dir / "avatar.frag") << std::ifstream(fs::path(COMOCAP_TEST_SHADER_DIR) / "avatar.frag").rdbuf();
  const Status missing = Renderer::create(osmesa(), options, &r);
  EXPECT_EQ(missing.code(), COMOCAP_ERROR_FILE_IO);
  EXPECT_NE(missing.message().find(dir.string() + " (the shader_dir given) has no floor.vert"), std::string::npos)
      << missing.message();
}

TEST(RendererBadInput, NoOsmesaLibraryIsAGlContextError) {
  OsmesaOptions options;
  options.library = "/nonexistent/libOSMesa.so.8";
  std::unique_ptr<GlContext> c;
  const Status s = create_osmesa_context(options, &c);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_GL_CONTEXT);
  EXPECT_NE(s.message().find("OSMesa is not available"), std::string::npos) << s.message();
  EXPECT_EQ(c, nullptr);
}

TEST(RendererBadInput, UnsupportedGlVersionIsAGlContextError) {
  OsmesaOptions options;
  options.versions = {{9, 9}};
  std::unique_ptr<GlContext> c;
  const Status s = create_osmesa_context(options, &c);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_GL_CONTEXT);
  EXPECT_NE(s.message().find("9.9"), std::string::npos) << s.message();
  // The 3.3 fallback works (softpipe offers no more; llvmpipe answers 3.3 with its newest core).
  options.versions = {{9, 9}, {3, 3}};
  ASSERT_TRUE(create_osmesa_context(options, &c).is_ok());
  EXPECT_GE(c->major_version() * 10 + c->minor_version(), 33);
  // Keep the shared context current for the other tests.
  c.reset();
  ASSERT_TRUE(osmesa().make_current().is_ok());
}

TEST(RendererBadInput, NoDisplayIsAGlContextError) {
  // This test binary never opens a window, so GLFW sees the environment as set here.
  const char* display = std::getenv("DISPLAY");
  const std::string saved = display ? display : "";
  unsetenv("DISPLAY");
  std::unique_ptr<WindowContext> w;
  const Status s = create_window_context(WindowOptions{}, &w);
  if (!saved.empty()) setenv("DISPLAY", saved.c_str(), 1);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_GL_CONTEXT);
  EXPECT_NE(s.message().find("DISPLAY"), std::string::npos) << s.message();
  EXPECT_EQ(w, nullptr);
  ASSERT_TRUE(osmesa().make_current().is_ok());
}

TEST(RendererBadInput, TextureThatDoesNotDecodeIsAnImageError) {
  auto r = make_renderer(64, 64);
  avatar::Model m = testing::stick_humanoid();
  m.textures[0].rgba.resize(10);  // not width x height x 4
  int id = 7;
  const Status s = r->add_avatar(m, &id);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_IMAGE);
  EXPECT_NE(s.message().find("texture 0"), std::string::npos) << s.message();
  EXPECT_EQ(id, 7);
  // Nothing was kept: the next avatar gets id 0.
  ASSERT_TRUE(r->add_avatar(testing::two_bone_capsule(), &id).is_ok());
  EXPECT_EQ(id, 0);
}

TEST(RendererBadInput, BadGeometryIsRejected) {
  auto r = make_renderer(64, 64);
  int id = -1;
  avatar::Model m = testing::two_bone_capsule();
  m.meshes[0].primitives[0].indices.push_back(1u << 30);
  m.meshes[0].primitives[0].indices.push_back(0);
  m.meshes[0].primitives[0].indices.push_back(0);
  Status s = r->add_avatar(m, &id);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(s.message().find("index"), std::string::npos) << s.message();
  m = testing::two_bone_capsule();
  m.meshes[0].primitives[0].joints[5][1] = 9;  // the skin has 3 joints
  s = r->add_avatar(m, &id);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(s.message().find("joint index 9"), std::string::npos) << s.message();
  m = testing::two_bone_capsule();
  m.meshes[0].primitives[0].normals.pop_back();
  EXPECT_EQ(r->add_avatar(m, &id).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(RendererBadInput, BadFrameDrawsNothing) {
  auto r = make_renderer(64, 64);
  const avatar::Model model = testing::two_bone_capsule();
  int id = -1;
  ASSERT_TRUE(r->add_avatar(model, &id).is_ok());
  testing::Pose pose = testing::rest_pose(model);
  AvatarInstance inst;
  inst.avatar = id, inst.skin_matrices = pose.skinning.data(), inst.skin_matrix_count = 2;  // model has 3
  Scene scene = front_scene(&inst, 1);
  EXPECT_EQ(r->draw(scene).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  inst.skin_matrix_count = 3;
  pose.skinning[1](0, 0) = NAN;
  EXPECT_EQ(r->draw(scene).code(), COMOCAP_ERROR_NOT_FINITE);
  pose.skinning[1](0, 0) = 1;
  inst.avatar = 5;
  EXPECT_EQ(r->draw(scene).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  inst.avatar = id;
  scene.camera.eye = scene.camera.target;
  EXPECT_EQ(r->draw(scene).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(RendererOptions, OverlayListsAndCameraNamesParse) {
  unsigned flags = 0;
  ASSERT_TRUE(parse_overlays("transceivers,links", &flags).is_ok());
  EXPECT_EQ(flags, kOverlayTransceivers | kOverlayLinks);
  ASSERT_TRUE(parse_overlays("", &flags).is_ok());
  EXPECT_EQ(flags, 0u);
  const Status s = parse_overlays("links,sparkles", &flags);
  EXPECT_EQ(s.code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(s.message().find("sparkles"), std::string::npos);
  CameraPreset p;
  for (const char* name : {"front", "side", "top", "contact"}) {
    ASSERT_TRUE(parse_camera_preset(name, &p).is_ok()) << name;
    EXPECT_STREQ(camera_preset_name(p), name);
  }
  EXPECT_EQ(parse_camera_preset("fisheye", &p).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
}

TEST(Camera, ProjectsTheTargetToTheImageCentre) {
  for (CameraPreset p : {CameraPreset::Front, CameraPreset::Side, CameraPreset::Top, CameraPreset::Contact}) {
    const Camera c = camera_preset(p, {0.2f, 1.1f, -0.3f}, 1.5f);
    const Eigen::Vector2f px = c.project({0.2f, 1.1f, -0.3f}, 640, 480);
    EXPECT_TRUE(px.isApprox(Eigen::Vector2f(320, 240), 1e-4f)) << camera_preset_name(p) << " " << px.transpose();
  }
  // Front camera: +X is to the right, +Y up.
  const Camera c = camera_preset(CameraPreset::Front, {0, 1, 0}, 2.0f);
  EXPECT_GT(c.project({0.5f, 1, 0}, 100, 100).x(), 50.0f);
  EXPECT_LT(c.project({0, 1.5f, 0}, 100, 100).y(), 50.0f);
}

}  // namespace
}  // namespace comocap::render
