// comocap_render.h through the public header only: an avatar drawn off-screen, bad input refused.
#include "comocap/comocap_render.h"

#include <gtest/gtest.h>
#include <stdlib.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "common/small_stack.hpp"

namespace {

const std::string kAvatar = std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars/human-male.glb";

struct Fixture : ::testing::Test {
  comocap_avatar avatar = nullptr;
  comocap_renderer renderer = nullptr;
  void SetUp() override {
    ASSERT_EQ(comocap_avatar_create(&avatar), COMOCAP_SUCCESS);
    comocap_avatar_load_info li = COMOCAP_AVATAR_LOAD_INFO_INIT;
    li.path = kAvatar.c_str();
    ASSERT_EQ(comocap_avatar_load(avatar, &li), COMOCAP_SUCCESS) << comocap_avatar_last_error(avatar);
  }
  void TearDown() override {
    comocap_renderer_destroy(renderer);
    comocap_avatar_destroy(avatar);
  }
  comocap_result create(int w, int h) {
    comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
    ci.width = w, ci.height = h;
    return comocap_renderer_create(&ci, &renderer);
  }
};

// Pixels that differ from the top-left one (the background).
size_t non_background(const std::vector<uint8_t>& px) {
  size_t n = 0;
  for (size_t i = 4; i + 3 < px.size(); i += 4)
    if (px[i] != px[0] || px[i + 1] != px[1] || px[i + 2] != px[2]) ++n;
  return n;
}

// The shaders are found beside build/lib/libcomocap_render.so (build/share/comocap/shaders, the
// build tree's link to shaders/); COMOCAP_SHADER_DIR and shader_dir override it, alone.
TEST_F(Fixture, ShadersAreFoundBesideTheLibraryOrWhereTold) {
  namespace fs = std::filesystem;
  ASSERT_EQ(create(16, 16), COMOCAP_SUCCESS) << comocap_thread_last_error();
  const char* dir = nullptr;
  ASSERT_EQ(comocap_renderer_get_shader_dir(renderer, &dir), COMOCAP_SUCCESS);
  EXPECT_EQ(fs::path(dir), (fs::path(COMOCAP_BINARY_DIR) / "share/comocap/shaders").lexically_normal());
  EXPECT_EQ(comocap_renderer_get_shader_dir(renderer, nullptr), COMOCAP_ERROR_INVALID_ARGUMENT);
  comocap_renderer_destroy(renderer);
  renderer = nullptr;

  const std::string missing = std::string(COMOCAP_BINARY_DIR) + "/no-such-shaders";
  ASSERT_EQ(setenv("COMOCAP_SHADER_DIR", missing.c_str(), 1), 0);
  EXPECT_EQ(create(16, 16), COMOCAP_ERROR_FILE_IO);
  EXPECT_EQ(renderer, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find(missing + " (COMOCAP_SHADER_DIR) is not a directory"), std::string::npos) << comocap_thread_last_error();
  // The explicit directory wins over the environment.
  comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
  ci.width = ci.height = 16;
  const std::string source_shaders = COMOCAP_TEST_SHADER_DIR;
  ci.shader_dir = source_shaders.c_str();
  ASSERT_EQ(comocap_renderer_create(&ci, &renderer), COMOCAP_SUCCESS) << comocap_thread_last_error();
  ASSERT_EQ(comocap_renderer_get_shader_dir(renderer, &dir), COMOCAP_SUCCESS);
  EXPECT_EQ(std::string(dir), source_shaders);
  unsetenv("COMOCAP_SHADER_DIR");
}

TEST_F(Fixture, DrawsTheAvatarInItsRestPose) {
  ASSERT_EQ(create(128, 96), COMOCAP_SUCCESS) << comocap_thread_last_error();
  comocap_render_avatar_info ai = COMOCAP_RENDER_AVATAR_INFO_INIT;
  ai.avatar = avatar;
  uint32_t index = 99;
  ASSERT_EQ(comocap_renderer_add_avatar(renderer, &ai, &index), COMOCAP_SUCCESS) << comocap_renderer_last_error(renderer);
  EXPECT_EQ(index, 0u);
  uint32_t size = 0;
  ASSERT_EQ(comocap_renderer_read_pixels(renderer, 0, &size, nullptr), COMOCAP_SUCCESS);
  ASSERT_EQ(size, 128u * 96u * 4u);
  std::vector<uint8_t> px(size);
  EXPECT_EQ(comocap_renderer_read_pixels(renderer, size, &size, px.data()), COMOCAP_ERROR_CALL_ORDER);  // nothing drawn

  // Without the floor and hidden: background only. Shown: the avatar covers a good part of the frame.
  comocap_render_frame_info fi = COMOCAP_RENDER_FRAME_INFO_INIT;
  fi.floor = 0;
  const comocap_bool32 hidden = COMOCAP_FALSE, shown = COMOCAP_TRUE;
  fi.visible = &hidden, fi.visible_count = 1;
  ASSERT_EQ(comocap_renderer_draw(renderer, &fi), COMOCAP_SUCCESS) << comocap_renderer_last_error(renderer);
  ASSERT_EQ(comocap_renderer_read_pixels(renderer, size, &size, px.data()), COMOCAP_SUCCESS);
  EXPECT_EQ(non_background(px), 0u);
  fi.visible = &shown;
  ASSERT_EQ(comocap_renderer_draw(renderer, &fi), COMOCAP_SUCCESS) << comocap_renderer_last_error(renderer);
  ASSERT_EQ(comocap_renderer_read_pixels(renderer, size, &size, px.data()), COMOCAP_SUCCESS);
  EXPECT_GT(non_background(px), 128u * 96u / 50);

  // A transceiver overlay adds pixels.
  comocap_render_marker m = {{0.3f, 1.0f, 0.2f}, {0}, 0u, 0};
  fi.markers = &m, fi.marker_count = 1;
  const size_t before = non_background(px);
  ASSERT_EQ(comocap_renderer_draw(renderer, &fi), COMOCAP_SUCCESS) << comocap_renderer_last_error(renderer);
  ASSERT_EQ(comocap_renderer_read_pixels(renderer, size, &size, px.data()), COMOCAP_SUCCESS);
  EXPECT_GT(non_background(px), before);

  std::vector<uint8_t> small(10);
  EXPECT_EQ(comocap_renderer_read_pixels(renderer, 10, &size, small.data()), COMOCAP_ERROR_SIZE_INSUFFICIENT);

  const std::string png = std::string(COMOCAP_BINARY_DIR) + "/render_api_test.png";
  EXPECT_EQ(comocap_render_write_png(png.c_str(), 128, 96, px.data()), COMOCAP_SUCCESS) << comocap_thread_last_error();
  FILE* f = std::fopen(png.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  unsigned char magic[4] = {0};
  EXPECT_EQ(std::fread(magic, 1, 4, f), 4u);
  std::fclose(f);
  EXPECT_EQ(magic[1], 'P');
}

TEST_F(Fixture, BadSizesAreRefused) {
  EXPECT_EQ(create(0, 64), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(renderer, nullptr);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("outside 1..8192"), std::string::npos) << comocap_thread_last_error();
  EXPECT_EQ(create(64, 9000), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(create(-5, 64), COMOCAP_ERROR_INVALID_ARGUMENT);
  comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
  ci.type = COMOCAP_TYPE_RENDER_FRAME_INFO;
  EXPECT_EQ(comocap_renderer_create(&ci, &renderer), COMOCAP_ERROR_STRUCTURE_TYPE);
  uint8_t px[4] = {0, 0, 0, 255};
  EXPECT_EQ(comocap_render_write_png("/tmp/x.png", 0, 1, px), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_EQ(comocap_render_write_png("/no/such/dir/x.png", 1, 1, px), COMOCAP_ERROR_IMAGE);
  EXPECT_NE(std::string(comocap_thread_last_error()).find("/no/such/dir/x.png"), std::string::npos) << comocap_thread_last_error();
}

TEST_F(Fixture, BadAvatarsAndFramesChangeNothing) {
  ASSERT_EQ(create(64, 64), COMOCAP_SUCCESS) << comocap_thread_last_error();
  comocap_render_avatar_info ai = COMOCAP_RENDER_AVATAR_INFO_INIT;
  // An avatar that was never loaded has no asset to draw: refused, nothing added.
  comocap_avatar empty = nullptr;
  ASSERT_EQ(comocap_avatar_create(&empty), COMOCAP_SUCCESS);
  ai.avatar = empty;
  uint32_t index = 0;
  EXPECT_EQ(comocap_renderer_add_avatar(renderer, &ai, &index), COMOCAP_ERROR_INVALID_ARGUMENT);
  EXPECT_NE(std::string(comocap_renderer_last_error(renderer)).find("not loaded"), std::string::npos)
      << comocap_renderer_last_error(renderer);
  comocap_avatar_destroy(empty);
  ai.avatar = empty;  // destroyed: its handle is refused the same way
  EXPECT_EQ(comocap_renderer_add_avatar(renderer, &ai, &index), COMOCAP_ERROR_INVALID_ARGUMENT);
  comocap_render_frame_info fi = COMOCAP_RENDER_FRAME_INFO_INIT;
  const comocap_bool32 shown = COMOCAP_TRUE;
  fi.visible = &shown, fi.visible_count = 1;  // no avatar was added
  EXPECT_EQ(comocap_renderer_draw(renderer, &fi), COMOCAP_ERROR_INVALID_ARGUMENT);
  fi.visible = nullptr, fi.visible_count = 0;
  comocap_render_link link = {{0, 0, 0}, {1, 1, 1}, 7u};
  fi.links = &link, fi.link_count = 1;
  EXPECT_EQ(comocap_renderer_draw(renderer, &fi), COMOCAP_ERROR_INVALID_ARGUMENT);
  fi.link_count = 0;
  fi.extent = -1.0f;
  EXPECT_EQ(comocap_renderer_draw(renderer, &fi), COMOCAP_ERROR_NOT_FINITE);
  EXPECT_EQ(comocap_renderer_present(renderer), COMOCAP_ERROR_CALL_ORDER);
  EXPECT_EQ(comocap_renderer_draw(nullptr, &fi), COMOCAP_ERROR_HANDLE_INVALID);
}

// Every render call in normal use on a 256 KB thread stack (tests/common/small_stack.hpp): the
// context is made, every shipped avatar is added and the frame drawn with overlays on that one
// thread, which owns the renderer.
TEST(RenderSmallStack, DrawsEveryShippedAvatarOnA256KbStack) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(std::string(COMOCAP_SAMPLE_DATA_DIR) + "/avatars")) {
    const std::string ext = e.path().extension().string();
    if (ext == ".glb" || ext == ".vrm") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 4u);
  size_t drawn = 0;
  const comocap::testing::StackUse u = comocap::testing::run_on_small_stack(
      "render: OSMesa context, add every shipped avatar, draw with overlays, read pixels, PNG", [&] {
        std::vector<comocap_avatar> avatars;
        comocap_renderer r = nullptr;
        comocap_renderer_config ci = COMOCAP_RENDERER_CONFIG_INIT;
        ci.width = 160, ci.height = 120;
        ASSERT_EQ(comocap_renderer_create(&ci, &r), COMOCAP_SUCCESS) << comocap_thread_last_error();
        for (const std::string& f : files) {
          comocap_avatar a = nullptr;
          ASSERT_EQ(comocap_avatar_create(&a), COMOCAP_SUCCESS);
          avatars.push_back(a);
          comocap_avatar_load_info li = COMOCAP_AVATAR_LOAD_INFO_INIT;
          li.path = f.c_str();
          ASSERT_EQ(comocap_avatar_load(a, &li), COMOCAP_SUCCESS) << f << ": " << comocap_avatar_last_error(a);
          comocap_render_avatar_info ai = COMOCAP_RENDER_AVATAR_INFO_INIT;
          ai.avatar = a;
          uint32_t index = 0;
          ASSERT_EQ(comocap_renderer_add_avatar(r, &ai, &index), COMOCAP_SUCCESS) << f << ": " << comocap_renderer_last_error(r);
        }
        comocap_render_frame_info fi = COMOCAP_RENDER_FRAME_INFO_INIT;
        comocap_render_marker m = {{0.3f, 1.0f, 0.2f}, {0}, 0u, 0};
        comocap_render_link link = {{0, 1, 0}, {0.3f, 1.0f, 0.2f}, 0u};
        fi.markers = &m, fi.marker_count = 1;
        fi.links = &link, fi.link_count = 1;
        ASSERT_EQ(comocap_renderer_draw(r, &fi), COMOCAP_SUCCESS) << comocap_renderer_last_error(r);
        uint32_t size = 0;
        ASSERT_EQ(comocap_renderer_read_pixels(r, 0, &size, nullptr), COMOCAP_SUCCESS);
        std::vector<uint8_t> px(size);
        ASSERT_EQ(comocap_renderer_read_pixels(r, size, &size, px.data()), COMOCAP_SUCCESS);
        drawn = non_background(px);
        const std::string png = std::string(COMOCAP_BINARY_DIR) + "/render_small_stack_test.png";
        EXPECT_EQ(comocap_render_write_png(png.c_str(), 160, 120, px.data()), COMOCAP_SUCCESS) << comocap_thread_last_error();
        comocap_renderer_destroy(r);
        for (comocap_avatar a : avatars) comocap_avatar_destroy(a);
      });
  EXPECT_TRUE(u.ran);
  EXPECT_GT(drawn, 160u * 120u / 50);
}

}  // namespace
