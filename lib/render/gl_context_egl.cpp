// EGL driver: Mesa's surfaceless platform (no display, no window system), else the device
// platform (a GPU, or Mesa's software device). The context draws into framebuffer objects only,
// so it needs no surface (EGL_KHR_surfaceless_context). The EGLDisplay is shared by everyone in
// the process and is never terminated here: terminating it would pull it from under other users.
#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <vector>

#include "render/gl_context.h"

namespace at {

namespace {

std::string eglErrorText(const char* what) {
  char buf[96];
  snprintf(buf, sizeof buf, "%s failed (EGL error 0x%04x)", what, static_cast<unsigned>(eglGetError()));
  return buf;
}

bool hasExtension(EGLDisplay dpy, const char* name) {
  const char* ext = eglQueryString(dpy, EGL_EXTENSIONS);
  if (!ext) return false;
  const std::string all = std::string(" ") + ext + " ";
  return all.find(std::string(" ") + name + " ") != std::string::npos;
}

class EglContext final : public GlContext {
 public:
  EglContext(EGLDisplay dpy, const std::string& platform) : dpy_(dpy) {
    if (!eglBindAPI(EGL_OPENGL_API)) throw RenderError(platform + ": " + eglErrorText("eglBindAPI(OpenGL)"));
    if (!hasExtension(dpy_, "EGL_KHR_surfaceless_context"))
      throw RenderError(platform + ": no EGL_KHR_surfaceless_context");
    EGLConfig config = nullptr;
    if (!hasExtension(dpy_, "EGL_KHR_no_config_context")) {
      const EGLint attribs[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_NONE};
      EGLint n = 0;
      if (!eglChooseConfig(dpy_, attribs, &config, 1, &n) || n < 1)
        throw RenderError(platform + ": no EGL config for OpenGL");
    }
    const EGLint ctxAttribs[] = {EGL_CONTEXT_MAJOR_VERSION, 3, EGL_CONTEXT_MINOR_VERSION, 3,
                                 EGL_CONTEXT_OPENGL_PROFILE_MASK, EGL_CONTEXT_OPENGL_CORE_PROFILE_BIT, EGL_NONE};
    ctx_ = eglCreateContext(dpy_, config, EGL_NO_CONTEXT, ctxAttribs);
    if (ctx_ == EGL_NO_CONTEXT) throw RenderError(platform + ": " + eglErrorText("eglCreateContext(OpenGL 3.3 core)"));
    try {
      makeCurrent();
      loadFunctions([](const char* n) { return reinterpret_cast<void*>(eglGetProcAddress(n)); }, "EGL " + platform);
      releaseCurrent();
    } catch (...) {
      eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
      eglDestroyContext(dpy_, ctx_);
      throw;
    }
  }
  ~EglContext() override {
    if (eglGetCurrentContext() == ctx_) eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    eglDestroyContext(dpy_, ctx_);
  }
  GlBackend backend() const override { return GlBackend::Egl; }
  void makeCurrent() override {
    if (eglGetCurrentContext() == ctx_) return;
    eglBindAPI(EGL_OPENGL_API);  // the bound API is per thread
    if (!eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, ctx_)) throw RenderError(eglErrorText("eglMakeCurrent"));
  }
  void releaseCurrent() override {
    if (eglGetCurrentContext() == ctx_) eglMakeCurrent(dpy_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }

 private:
  EGLDisplay dpy_;
  EGLContext ctx_ = EGL_NO_CONTEXT;
};

// Initialising an initialised display is a no-op, so every context may do it.
bool initialise(EGLDisplay dpy) {
  EGLint major = 0, minor = 0;
  return dpy != EGL_NO_DISPLAY && eglInitialize(dpy, &major, &minor) && (major > 1 || minor >= 5);
}

}  // namespace

std::unique_ptr<GlContext> createEglContext() {
  std::string why;
  const char* clientExt = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  const std::string client = clientExt ? clientExt : "";
  if (client.find("EGL_MESA_platform_surfaceless") != std::string::npos) {
    EGLDisplay dpy = eglGetPlatformDisplay(EGL_PLATFORM_SURFACELESS_MESA, EGL_DEFAULT_DISPLAY, nullptr);
    if (initialise(dpy)) {
      try {
        return std::make_unique<EglContext>(dpy, "surfaceless");
      } catch (const RenderError& e) {
        why = e.what();
      }
    } else {
      why = eglErrorText("surfaceless eglInitialize (EGL 1.5)");
    }
  } else {
    why = "no EGL_MESA_platform_surfaceless";
  }
  auto queryDevices = reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  if (queryDevices && client.find("EGL_EXT_platform_device") != std::string::npos) {
    EGLint n = 0;
    std::vector<EGLDeviceEXT> devices(16);
    if (queryDevices(static_cast<EGLint>(devices.size()), devices.data(), &n)) {
      for (EGLint i = 0; i < n; ++i) {
        EGLDisplay dpy = eglGetPlatformDisplay(EGL_PLATFORM_DEVICE_EXT, devices[i], nullptr);
        if (!initialise(dpy)) continue;
        try {
          return std::make_unique<EglContext>(dpy, "device " + std::to_string(i));
        } catch (const RenderError& e) {
          why += std::string("; ") + e.what();
        }
      }
    }
  }
  throw RenderError("EGL: " + why);
}

}  // namespace at
