#include "render/gl_context.h"

namespace at {

const char* glBackendName(GlBackend b) {
  switch (b) {
    case GlBackend::Auto: return "auto";
    case GlBackend::Egl: return "egl";
    case GlBackend::OSMesa: return "osmesa";
  }
  return "?";
}

void GlContext::loadFunctions(void* (*getProcAddress)(const char*), const std::string& platform) {
  std::string missing;
#define AT_GL_LOAD(type, name)                                          \
  gl_.name = reinterpret_cast<type>(getProcAddress("gl" #name));        \
  if (!gl_.name) missing += " gl" #name;
  AT_GL_FUNCTIONS(AT_GL_LOAD)
#undef AT_GL_LOAD
  if (!missing.empty()) throw RenderError(platform + ": OpenGL lacks" + missing);
  auto str = [&](GLenum e) {
    const auto* s = reinterpret_cast<const char*>(gl_.GetString(e));
    return std::string(s ? s : "?");
  };
  description_ = platform + ": " + str(GL_RENDERER) + ", OpenGL " + str(GL_VERSION);
}

std::unique_ptr<GlContext> createGlContext(GlBackend backend) {
  if (backend == GlBackend::Egl) return createEglContext();
  if (backend == GlBackend::OSMesa) return createOSMesaContext();
  std::string egl;
  try {
    return createEglContext();
  } catch (const RenderError& e) {
    egl = e.what();
  }
  try {
    return createOSMesaContext();
  } catch (const RenderError& e) {
    throw RenderError("no OpenGL 3.3 context: " + egl + "; " + e.what() +
                      " (install libegl-mesa0 and libosmesa6, or set backend=egl|osmesa)");
  }
}

}  // namespace at
