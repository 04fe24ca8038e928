#include <cstdio>
#include <string>

#include "render/context.hpp"

namespace comocap::render {

Status GlContext::init_gl(GlProcLoader loader, void* user, const std::string& what) {
  COMOCAP_RETURN_IF_ERROR(load_gl_api(loader, user, &gl_));
  const GLubyte* renderer = gl_.GetString(GL_RENDERER);
  const GLubyte* version = gl_.GetString(GL_VERSION);
  if (renderer == nullptr || version == nullptr)
    return Status(COMOCAP_ERROR_GL_CONTEXT, what + ": glGetString returned NULL (is the context current?)");
  renderer_ = reinterpret_cast<const char*>(renderer);
  version_ = reinterpret_cast<const char*>(version);
  if (std::sscanf(version_.c_str(), "%d.%d", &major_, &minor_) != 2)
    return Status(COMOCAP_ERROR_GL_CONTEXT, what + ": cannot read the GL version from \"" + version_ + "\"");
  if (major_ < kMinGlMajor || (major_ == kMinGlMajor && minor_ < kMinGlMinor))
    return Status(COMOCAP_ERROR_GL_CONTEXT, what + ": OpenGL " + version_ +
                                                " is older than the 3.3 core profile the renderer needs");
  return Status::ok();
}

}  // namespace comocap::render
