// Shared set-up for the renderer tests: one OSMesa context per test binary.
#pragma once

#include <gtest/gtest.h>

#include <memory>

#include "render/context.hpp"
#include "render/renderer.hpp"

namespace comocap::render::testing {

inline GlContext& osmesa() {
  static std::unique_ptr<GlContext> context = [] {
    std::unique_ptr<GlContext> c;
    const Status s = create_osmesa_context(OsmesaOptions{}, &c);
    if (!s) ADD_FAILURE() << s.message();
    return c;
  }();
  return *context;
}

inline std::unique_ptr<Renderer> make_renderer(int width, int height) {
  RendererOptions options;
  options.width = width, options.height = height;
  std::unique_ptr<Renderer> r;
  const Status s = Renderer::create(osmesa(), options, &r);
  EXPECT_TRUE(s.is_ok()) << s.message();
  return r;
}

}  // namespace comocap::render::testing
