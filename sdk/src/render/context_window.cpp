// A GLFW window with a 3.3 core context. GLFW 3.3 has no headless platform: without a display
// glfwInit fails and that failure, with GLFW's own message, is returned.
#define GLFW_INCLUDE_NONE
#include <GLFW/glfw3.h>

#include <string>

#include "render/context.hpp"

namespace comocap::render {
namespace {

thread_local std::string g_glfw_error;  // the last GLFW error on this thread, for messages
int g_windows = 0;                      // glfwTerminate when the last window closes

void on_glfw_error(int code, const char* text) {
  g_glfw_error = "GLFW error " + std::to_string(code) + ": " + (text ? text : "");
}

}  // namespace

struct WindowContext::Impl {
  GLFWwindow* window = nullptr;
  double last_x = 0, last_y = 0, drag_x = 0, drag_y = 0, scroll = 0;
  bool dragging = false;
};

static void* load_window_proc(const char* name, void*) {
  return reinterpret_cast<void*>(glfwGetProcAddress(name));
}

Status create_window_context(const WindowOptions& options, std::unique_ptr<WindowContext>* out) {
  if (out == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "create_window_context: out is NULL");
  if (options.width < 1 || options.height < 1 || options.width > 16384 || options.height > 16384)
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "window size " + std::to_string(options.width) + "x" +
                                                      std::to_string(options.height) + " is outside 1..16384");
  glfwSetErrorCallback(on_glfw_error);
  g_glfw_error.clear();
  if (!glfwInit())
    return Status(COMOCAP_ERROR_GL_CONTEXT, "no display for a window: " + g_glfw_error);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MAJOR, kMinGlMajor);
  glfwWindowHint(GLFW_CONTEXT_VERSION_MINOR, kMinGlMinor);
  glfwWindowHint(GLFW_OPENGL_PROFILE, GLFW_OPENGL_CORE_PROFILE);
  glfwWindowHint(GLFW_OPENGL_FORWARD_COMPAT, GLFW_TRUE);
  glfwWindowHint(GLFW_VISIBLE, options.visible ? GLFW_TRUE : GLFW_FALSE);
  GLFWwindow* window = glfwCreateWindow(options.width, options.height, options.title.c_str(), nullptr, nullptr);
  if (window == nullptr) {
    if (g_windows == 0) glfwTerminate();
    return Status(COMOCAP_ERROR_GL_CONTEXT, "cannot open a window with an OpenGL 3.3 core context: " + g_glfw_error);
  }
  ++g_windows;
  auto ctx = std::unique_ptr<WindowContext>(new WindowContext());
  ctx->impl_ = std::make_unique<WindowContext::Impl>();
  ctx->impl_->window = window;
  glfwSetWindowUserPointer(window, ctx->impl_.get());
  glfwSetScrollCallback(window, [](GLFWwindow* w, double, double dy) {
    static_cast<WindowContext::Impl*>(glfwGetWindowUserPointer(w))->scroll += dy;
  });
  glfwMakeContextCurrent(window);
  glfwSwapInterval(0);
  COMOCAP_RETURN_IF_ERROR(ctx->init_gl(&load_window_proc, nullptr, "GLFW window"));
  *out = std::move(ctx);
  return Status::ok();
}

WindowContext::~WindowContext() {
  if (impl_ && impl_->window) {
    glfwDestroyWindow(impl_->window);
    if (--g_windows == 0) glfwTerminate();
  }
}

Status WindowContext::make_current() {
  glfwMakeContextCurrent(impl_->window);
  return Status::ok();
}

void WindowContext::swap_buffers() { glfwSwapBuffers(impl_->window); }

void WindowContext::poll_events() {
  glfwPollEvents();
  double x = 0, y = 0;
  glfwGetCursorPos(impl_->window, &x, &y);
  const bool down = glfwGetMouseButton(impl_->window, GLFW_MOUSE_BUTTON_LEFT) == GLFW_PRESS;
  if (down && impl_->dragging) {
    impl_->drag_x += x - impl_->last_x;
    impl_->drag_y += y - impl_->last_y;
  }
  impl_->dragging = down;
  impl_->last_x = x, impl_->last_y = y;
}

bool WindowContext::should_close() const { return glfwWindowShouldClose(impl_->window) != 0; }

void WindowContext::framebuffer_size(int* width, int* height) const {
  glfwGetFramebufferSize(impl_->window, width, height);
}

void WindowContext::take_input(double* drag_x, double* drag_y, double* scroll) {
  *drag_x = impl_->drag_x, *drag_y = impl_->drag_y, *scroll = impl_->scroll;
  impl_->drag_x = impl_->drag_y = impl_->scroll = 0;
}

}  // namespace comocap::render
