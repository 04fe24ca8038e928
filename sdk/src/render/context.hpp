// OpenGL contexts for the renderer: an off-screen OSMesa context (libOSMesa loaded at run time,
// so a machine without it gets an error, not a loader failure) and a GLFW window. Both hand the
// renderer a GlApi loaded through their own GetProcAddress.
#pragma once

#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/status.hpp"
#include "render/gl_api.hpp"

namespace comocap::render {

// The oldest version the renderer's shaders need.
inline constexpr int kMinGlMajor = 3, kMinGlMinor = 3;

class GlContext {
 public:
  virtual ~GlContext() = default;
  GlContext(const GlContext&) = delete;
  GlContext& operator=(const GlContext&) = delete;

  virtual Status make_current() = 0;
  const GlApi& gl() const { return gl_; }
  const std::string& gl_renderer() const { return renderer_; }
  const std::string& gl_version() const { return version_; }
  int major_version() const { return major_; }
  int minor_version() const { return minor_; }

 protected:
  GlContext() = default;
  // Loads the table, reads the version strings and rejects versions below 3.3 core.
  Status init_gl(GlProcLoader loader, void* user, const std::string& what);

  GlApi gl_;
  std::string renderer_, version_;
  int major_ = 0, minor_ = 0;
};

struct OsmesaOptions {
  std::string library = "libOSMesa.so.8";  // dlopen name or path
  // Core-profile versions to ask for, in order (4.5 first; softpipe stops at 3.3).
  std::vector<std::pair<int, int>> versions = {{4, 5}, {3, 3}};
};

// COMOCAP_ERROR_GL_CONTEXT when the library is missing, no asked version can be created, or the
// context is older than 3.3.
Status create_osmesa_context(const OsmesaOptions& options, std::unique_ptr<GlContext>* out);

struct WindowOptions {
  int width = 960, height = 720;
  std::string title = "comocap";
  bool visible = true;
};

class WindowContext : public GlContext {
 public:
  ~WindowContext() override;
  Status make_current() override;
  void swap_buffers();
  void poll_events();
  bool should_close() const;
  void framebuffer_size(int* width, int* height) const;
  // Mouse drag (pixels) and scroll accumulated since the last call, for an orbit camera.
  void take_input(double* drag_x, double* drag_y, double* scroll);
  struct Impl;  // GLFW state, defined in context_window.cpp

 private:
  friend Status create_window_context(const WindowOptions&, std::unique_ptr<WindowContext>*);
  WindowContext() = default;
  std::unique_ptr<Impl> impl_;
};

// COMOCAP_ERROR_GL_CONTEXT when there is no display (the GLFW message is in the error) or no
// 3.3 core context.
Status create_window_context(const WindowOptions& options, std::unique_ptr<WindowContext>* out);

}  // namespace comocap::render
