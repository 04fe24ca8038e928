#include "render/gl_api.hpp"

#include <string>

namespace comocap::render {

Status load_gl_api(GlProcLoader loader, void* user, GlApi* out) {
  GlApi api;
#define COMOCAP_GL_LOAD(ret, name, params)                                                        \
  api.name = reinterpret_cast<ret(APIENTRY*) params>(loader("gl" #name, user));                   \
  if (api.name == nullptr)                                                                        \
    return Status(COMOCAP_ERROR_GL_CONTEXT, "OpenGL entry point gl" #name " is not available");
  COMOCAP_GL_FUNCTIONS(COMOCAP_GL_LOAD)
#undef COMOCAP_GL_LOAD
  *out = api;
  return Status::ok();
}

}  // namespace comocap::render
