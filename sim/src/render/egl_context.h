#pragma once

// Private to sim/: an EGL display + desktop OpenGL context with no surface, for MuJoCo's
// offscreen framebuffer. Nothing outside sim/src includes EGL.

#include <EGL/egl.h>

#include <string>

#include "sim/render/renderer.h"

namespace tra::sim {

/// The name of an EGL error code, e.g. "EGL_BAD_ACCESS"; unknown codes as "0x....".
std::string egl_error_name(EGLint code);

/// The platform to try for a request: an explicit kSurfaceless or kDevice as given; for kAuto,
/// the value of `TRA_EGL_PLATFORM` when set and non-empty, else kAuto. Throws RenderError
/// naming the value when `TRA_EGL_PLATFORM` is set to anything but auto, surfaceless, device
/// (checked whatever `requested` is, so a typo never goes unnoticed).
EglPlatform resolve_egl_platform(EglPlatform requested);

/// One initialised EGLDisplay. EGL keeps one display per platform and native device in a
/// process and eglTerminate is not reference counted, so this counts the holders per display
/// process-wide and terminates the display when the last one goes. Move-only.
class EglDisplayRef final {
 public:
  EglDisplayRef() = default;
  /// Initialises `display` (from eglGetPlatformDisplayEXT); `what` names it in errors. Throws
  /// RenderError with the EGL error name when eglInitialize fails.
  EglDisplayRef(EGLDisplay display, const std::string& what);
  ~EglDisplayRef();
  EglDisplayRef(const EglDisplayRef&) = delete;
  EglDisplayRef& operator=(const EglDisplayRef&) = delete;
  EglDisplayRef(EglDisplayRef&& other) noexcept;
  EglDisplayRef& operator=(EglDisplayRef&& other) noexcept;

  /// The display, or EGL_NO_DISPLAY when empty.
  EGLDisplay get() const { return display_; }

 private:
  void reset() noexcept;
  EGLDisplay display_ = EGL_NO_DISPLAY;
};

/// An EGL desktop OpenGL context (compatibility profile, EGL's default) on a display chosen by
/// platform, made current with EGL_NO_SURFACE. Non-copyable, non-movable (Renderer holds it
/// behind a pointer). Creating it leaves the calling thread's current context as it was.
class EglContext final {
 public:
  /// Opens a display for `requested` (after resolve_egl_platform) and creates a context on it.
  /// kAuto tries a hardware device, then surfaceless, then any device; kDevice tries hardware
  /// devices then software ones. Throws RenderError listing every candidate tried and why it
  /// failed (EGL call and error name) when none works.
  explicit EglContext(EglPlatform requested);
  ~EglContext();
  EglContext(const EglContext&) = delete;
  EglContext& operator=(const EglContext&) = delete;
  EglContext(EglContext&&) = delete;
  EglContext& operator=(EglContext&&) = delete;

  /// The platform in use (never kAuto).
  EglPlatform platform() const { return platform_; }
  /// The `GL_RENDERER` string, e.g. "llvmpipe (LLVM 15.0.6, 256 bits)".
  const std::string& gl_renderer() const { return gl_renderer_; }
  /// The `GL_VERSION` string.
  const std::string& gl_version() const { return gl_version_; }
  /// Platform, device and GL strings in one line, for logs.
  const std::string& description() const { return description_; }

  EGLDisplay display() const { return display_.get(); }
  EGLContext context() const { return context_; }

 private:
  struct Candidate;
  void open(const Candidate& candidate);
  void destroy_context() noexcept;

  EglDisplayRef display_;
  EGLContext context_ = EGL_NO_CONTEXT;
  EglPlatform platform_ = EglPlatform::kAuto;
  std::string gl_renderer_;
  std::string gl_version_;
  std::string description_;
};

/// Makes an EglContext current in the calling thread (desktop OpenGL API, no surface) for the
/// lifetime of this object, then restores the thread's previous OpenGL context and surfaces
/// (or none). Nesting on one context is cheap: nothing is switched. Non-copyable, non-movable.
class ScopedCurrent final {
 public:
  /// Throws RenderError with the EGL error name when eglMakeCurrent fails (for instance
  /// EGL_BAD_ACCESS: the context is current in another thread).
  explicit ScopedCurrent(const EglContext& context);
  ~ScopedCurrent();
  ScopedCurrent(const ScopedCurrent&) = delete;
  ScopedCurrent& operator=(const ScopedCurrent&) = delete;
  ScopedCurrent(ScopedCurrent&&) = delete;
  ScopedCurrent& operator=(ScopedCurrent&&) = delete;

 private:
  bool switched_ = false;
  EGLDisplay display_ = EGL_NO_DISPLAY;
  EGLenum previous_api_ = EGL_NONE;
  EGLDisplay previous_display_ = EGL_NO_DISPLAY;
  EGLSurface previous_draw_ = EGL_NO_SURFACE;
  EGLSurface previous_read_ = EGL_NO_SURFACE;
  EGLContext previous_context_ = EGL_NO_CONTEXT;
};

}  // namespace tra::sim
