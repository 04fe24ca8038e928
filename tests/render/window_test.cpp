// The GLFW window path: the same renderer core on a window's context. Skipped (with the reason)
// where no display exists; scripts/window-test.sh runs it under `xvfb-run -a`.
#include <gtest/gtest.h>

#include "fixtures.hpp"
#include "render/context.hpp"
#include "render/renderer.hpp"

namespace comocap::render {
namespace {

// One window for the binary; empty (with the reason) when there is no display.
std::unique_ptr<WindowContext>& window(std::string* why) {
  static std::string reason;
  static std::unique_ptr<WindowContext> w = [] {
    std::unique_ptr<WindowContext> out;
    WindowOptions options;
    options.width = 256, options.height = 256, options.visible = false;
    const Status s = create_window_context(options, &out);
    if (!s) reason = s.message();
    return out;
  }();
  *why = reason;
  return w;
}

Image draw_humanoid(GlContext& context, const avatar::Model& model, const testing::Pose& pose, Renderer** keep = nullptr) {
  static std::unique_ptr<Renderer> kept;
  RendererOptions options;
  options.width = 256, options.height = 256;
  std::unique_ptr<Renderer> r;
  EXPECT_TRUE(context.make_current().is_ok());
  const Status s = Renderer::create(context, options, &r);
  EXPECT_TRUE(s.is_ok()) << s.message();
  Image image;
  if (!r) return image;
  int id = -1;
  EXPECT_TRUE(r->add_avatar(model, &id).is_ok());
  AvatarInstance inst;
  inst.avatar = id, inst.skin_matrices = pose.skinning.data(), inst.skin_matrix_count = pose.skinning.size();
  Scene scene;
  scene.camera = camera_preset(CameraPreset::Front, {0, 0.9f, 0}, 2.0f);
  scene.avatars = &inst, scene.avatar_count = 1;
  EXPECT_TRUE(r->draw(scene).is_ok());
  EXPECT_TRUE(r->read_color(&image).is_ok());
  if (keep) {
    kept = std::move(r);
    *keep = kept.get();
  }
  return image;
}

TEST(WindowContext, OpensA33CoreContextAndDrawsLikeOsmesa) {
  std::string why;
  auto& w = window(&why);
  if (!w) GTEST_SKIP() << "no display for the window test (" << why << "); run scripts/window-test.sh";
  EXPECT_GE(w->major_version() * 10 + w->minor_version(), 33) << w->gl_version();
  const avatar::Model model = testing::stick_humanoid();
  const testing::Pose pose = testing::bent_arm_pose(model);
  Renderer* on_window = nullptr;
  const Image windowed = draw_humanoid(*w, model, pose, &on_window);
  ASSERT_EQ(windowed.width, 256);
  // The same frame from an OSMesa context in the same process (GLX/GLVND and OSMesa side by side).
  std::unique_ptr<GlContext> off;
  ASSERT_TRUE(create_osmesa_context(OsmesaOptions{}, &off).is_ok());
  const Image offscreen = draw_humanoid(*off, model, pose);
  const ImageDifference d = compare_images(windowed, offscreen, 24);
  EXPECT_TRUE(d.same_size);
  EXPECT_LT(d.pixels_over_threshold, 256u * 256u / 500u) << "largest difference " << d.max_channel_difference;
  // Present into the window and swap: no GL error, the window stays open.
  off.reset();
  ASSERT_TRUE(w->make_current().is_ok());
  int fw = 0, fh = 0;
  w->framebuffer_size(&fw, &fh);
  EXPECT_GT(fw, 0);
  on_window->present(fw, fh);
  w->swap_buffers();
  w->poll_events();
  EXPECT_EQ(w->gl().GetError(), static_cast<GLenum>(GL_NO_ERROR));
  EXPECT_FALSE(w->should_close());
}

TEST(WindowContext, BadSizeIsInvalidArgument) {
  std::unique_ptr<WindowContext> w;
  WindowOptions options;
  options.width = 0;
  EXPECT_EQ(create_window_context(options, &w).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  options.width = 100000;
  EXPECT_EQ(create_window_context(options, &w).code(), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(w, nullptr);
}

}  // namespace
}  // namespace comocap::render
