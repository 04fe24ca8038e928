// Off-screen contexts from libOSMesa, opened with dlopen so that the process never links libGL's
// gl* symbols against OSMesa's (or the reverse) and a missing library is a reported error.
#include <dlfcn.h>

#include <string>

#include "render/context.hpp"

namespace comocap::render {
namespace {

// From GL/osmesa.h (not included: it drags in GL/gl.h, which conflicts with glcorearb.h).
constexpr int kOsmesaFormat = 0x22, kOsmesaDepthBits = 0x30, kOsmesaStencilBits = 0x31,
              kOsmesaAccumBits = 0x32, kOsmesaProfile = 0x33, kOsmesaCoreProfile = 0x34,
              kOsmesaMajor = 0x36, kOsmesaMinor = 0x37;
using OsmesaHandle = struct osmesa_context*;
using CreateContextAttribsFn = OsmesaHandle (*)(const int* attribs, OsmesaHandle share);
using DestroyContextFn = void (*)(OsmesaHandle);
using MakeCurrentFn = unsigned char (*)(OsmesaHandle, void* buffer, GLenum type, GLsizei w, GLsizei h);
using GetProcAddressFn = void* (*)(const char*);

class OsmesaContext final : public GlContext {
 public:
  ~OsmesaContext() override {
    if (context_ != nullptr) destroy_(context_);
    // The library stays loaded: llvmpipe's worker threads may outlive the context briefly.
  }
  Status make_current() override {
    // All drawing goes to the renderer's framebuffer object; the OSMesa buffer is a 1x1 stub.
    if (!make_current_(context_, stub_, GL_UNSIGNED_BYTE, 1, 1))
      return Status(COMOCAP_ERROR_GL_CONTEXT, "OSMesaMakeCurrent failed");
    return Status::ok();
  }
  static void* load(const char* name, void* self) {
    return static_cast<OsmesaContext*>(self)->get_proc_(name);
  }

  OsmesaHandle context_ = nullptr;
  DestroyContextFn destroy_ = nullptr;
  MakeCurrentFn make_current_ = nullptr;
  GetProcAddressFn get_proc_ = nullptr;
  unsigned char stub_[4] = {0, 0, 0, 0};
  using GlContext::init_gl;
};

}  // namespace

Status create_osmesa_context(const OsmesaOptions& options, std::unique_ptr<GlContext>* out) {
  if (out == nullptr) return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "create_osmesa_context: out is NULL");
  void* lib = dlopen(options.library.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (lib == nullptr) {
    const char* why = dlerror();
    return Status(COMOCAP_ERROR_GL_CONTEXT, "OSMesa is not available: cannot load " + options.library +
                                                ": " + (why ? why : "unknown error"));
  }
  auto ctx = std::unique_ptr<OsmesaContext>(new OsmesaContext());
  auto create = reinterpret_cast<CreateContextAttribsFn>(dlsym(lib, "OSMesaCreateContextAttribs"));
  ctx->destroy_ = reinterpret_cast<DestroyContextFn>(dlsym(lib, "OSMesaDestroyContext"));
  ctx->make_current_ = reinterpret_cast<MakeCurrentFn>(dlsym(lib, "OSMesaMakeCurrent"));
  ctx->get_proc_ = reinterpret_cast<GetProcAddressFn>(dlsym(lib, "OSMesaGetProcAddress"));
  if (!create || !ctx->destroy_ || !ctx->make_current_ || !ctx->get_proc_)
    return Status(COMOCAP_ERROR_GL_CONTEXT, options.library + " lacks the OSMesa 11 entry points "
                                            "(OSMesaCreateContextAttribs and friends)");
  if (options.versions.empty())
    return Status(COMOCAP_ERROR_INVALID_ARGUMENT, "create_osmesa_context: no GL version to ask for");
  std::string tried;
  for (const auto& [major, minor] : options.versions) {
    const int attribs[] = {kOsmesaFormat, static_cast<int>(GL_RGBA), kOsmesaDepthBits, 0,
                           kOsmesaStencilBits, 0, kOsmesaAccumBits, 0,
                           kOsmesaProfile, kOsmesaCoreProfile, kOsmesaMajor, major,
                           kOsmesaMinor, minor, 0};
    ctx->context_ = create(attribs, nullptr);
    tried += (tried.empty() ? "" : ", ") + std::to_string(major) + "." + std::to_string(minor);
    if (ctx->context_ != nullptr) break;
  }
  if (ctx->context_ == nullptr)
    return Status(COMOCAP_ERROR_GL_CONTEXT, "OSMesa could not create a core-profile context of version " + tried);
  COMOCAP_RETURN_IF_ERROR(ctx->make_current());
  COMOCAP_RETURN_IF_ERROR(ctx->init_gl(&OsmesaContext::load, ctx.get(), "OSMesa"));
  *out = std::move(ctx);
  return Status::ok();
}

}  // namespace comocap::render
