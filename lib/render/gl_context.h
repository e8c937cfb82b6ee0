// One OpenGL context interface with its drivers behind it (Filament's backend idea): EGL on Mesa's
// surfaceless or device platform, or OSMesa. The renderer only sees GlContext and its GlFunctions.
// A context belongs to the thread that uses it: make it current, draw, release it (DESIGN.md
// "Rendering": created, used and released on the streaming thread).
#pragma once

#include <memory>
#include <stdexcept>
#include <string>

#include "render/gl_functions.h"

namespace at {

enum class GlBackend { Auto, Egl, OSMesa };
const char* glBackendName(GlBackend b);

struct RenderError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class GlContext {
 public:
  virtual ~GlContext() = default;
  virtual GlBackend backend() const = 0;
  // Binds the context to the calling thread (cheap when it already is).
  virtual void makeCurrent() = 0;
  // Unbinds it, so another thread (or another element's context) can be bound here.
  virtual void releaseCurrent() = 0;
  const GlFunctions& gl() const { return gl_; }
  // "EGL surfaceless: llvmpipe (LLVM 15.0.6, 256 bits), OpenGL 4.5 (Core Profile) Mesa 22.3.6"
  const std::string& description() const { return description_; }

 protected:
  // Loads every entry point and reads the renderer strings; the context must be current.
  void loadFunctions(void* (*getProcAddress)(const char*), const std::string& platform);
  GlFunctions gl_;
  std::string description_;
};

// Creates an OpenGL 3.3 core context. Auto tries EGL, then OSMesa; the error names what each said.
std::unique_ptr<GlContext> createGlContext(GlBackend backend);
// Each driver on its own (gl_context_egl.cpp, gl_context_osmesa.cpp); they throw RenderError.
std::unique_ptr<GlContext> createEglContext();
std::unique_ptr<GlContext> createOSMesaContext();

// Binds a context for a scope and releases it at the end, also when an exception leaves.
class CurrentContext {
 public:
  explicit CurrentContext(GlContext& c) : c_(c) { c_.makeCurrent(); }
  ~CurrentContext() { c_.releaseCurrent(); }
  CurrentContext(const CurrentContext&) = delete;
  CurrentContext& operator=(const CurrentContext&) = delete;

 private:
  GlContext& c_;
};

}  // namespace at
