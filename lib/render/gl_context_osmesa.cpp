// OSMesa driver: Mesa's off-screen library (llvmpipe), an OpenGL core context with no EGL at all.
// OSMesa wants a colour buffer to bind to; the renderer draws into its own framebuffer objects,
// so a 1x1 buffer is enough.
#include "render/gl_context.h"

// osmesa.h pulls in the compatibility gl.h, whose 1.1 declarations would hide glcorearb.h's
// function-pointer types; the core header already has every type osmesa.h needs.
#define __gl_h_
#ifndef GLAPIENTRY
#define GLAPIENTRY APIENTRY
#endif
#include <GL/osmesa.h>

namespace at {

namespace {

class OSMesaGlContext final : public GlContext {
 public:
  OSMesaGlContext() {
    const int attribs[] = {OSMESA_FORMAT, OSMESA_RGBA, OSMESA_DEPTH_BITS, 0, OSMESA_PROFILE, OSMESA_CORE_PROFILE,
                           OSMESA_CONTEXT_MAJOR_VERSION, 3, OSMESA_CONTEXT_MINOR_VERSION, 3, 0};
    ctx_ = OSMesaCreateContextAttribs(attribs, nullptr);
    if (!ctx_) throw RenderError("OSMesa: OSMesaCreateContextAttribs(OpenGL 3.3 core) failed");
    try {
      makeCurrent();
      loadFunctions([](const char* n) { return reinterpret_cast<void*>(OSMesaGetProcAddress(n)); }, "OSMesa");
      releaseCurrent();
    } catch (...) {
      OSMesaDestroyContext(ctx_);
      throw;
    }
  }
  ~OSMesaGlContext() override {
    releaseCurrent();
    OSMesaDestroyContext(ctx_);
  }
  GlBackend backend() const override { return GlBackend::OSMesa; }
  void makeCurrent() override {
    if (OSMesaGetCurrentContext() == ctx_) return;
    if (!OSMesaMakeCurrent(ctx_, pixel_, GL_UNSIGNED_BYTE, 1, 1)) throw RenderError("OSMesa: OSMesaMakeCurrent failed");
  }
  void releaseCurrent() override {
    if (OSMesaGetCurrentContext() == ctx_) OSMesaMakeCurrent(nullptr, nullptr, 0, 0, 0);
  }

 private:
  OSMesaContext ctx_ = nullptr;
  unsigned char pixel_[4] = {0, 0, 0, 0};
};

}  // namespace

std::unique_ptr<GlContext> createOSMesaContext() { return std::make_unique<OSMesaGlContext>(); }

}  // namespace at
