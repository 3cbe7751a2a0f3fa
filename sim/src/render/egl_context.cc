#include "egl_context.h"

#include <EGL/egl.h>
#include <EGL/eglext.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sim/base/error.h"

namespace tra::sim {
namespace {

// GL enums and the one GL entry point used here, declared by hand so that no GL header or GL
// library is needed: MuJoCo loads the rest itself.
constexpr unsigned int kGlRenderer = 0x1F01;
constexpr unsigned int kGlVersion = 0x1F02;
using GlGetStringFn = const unsigned char* (*)(unsigned int name);

constexpr const char* kPlatformVariable = "TRA_EGL_PLATFORM";

// whole-token match in a space-separated EGL extension list (null list: none)
bool has_extension(const char* list, std::string_view name) {
  if (list == nullptr) return false;
  std::string_view rest(list);
  while (!rest.empty()) {
    const std::size_t space = rest.find(' ');
    const std::string_view token = rest.substr(0, space);
    if (token == name) return true;
    if (space == std::string_view::npos) break;
    rest.remove_prefix(space + 1);
  }
  return false;
}

std::string last_egl_error() { return egl_error_name(eglGetError()); }

// the EGL extension entry points this file needs, loaded with eglGetProcAddress
struct EglExtensions {
  std::string client_extensions;
  PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display = nullptr;
  PFNEGLQUERYDEVICESEXTPROC query_devices = nullptr;
  PFNEGLQUERYDEVICESTRINGEXTPROC query_device_string = nullptr;
};

EglExtensions load_extensions() {
  EglExtensions ext;
  // null (and EGL_BAD_DISPLAY) when the implementation has no client extensions at all
  const char* client = eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS);
  if (client == nullptr) {
    throw RenderError(
        "EGL: eglQueryString(EGL_NO_DISPLAY, EGL_EXTENSIONS) failed (" + last_egl_error() +
        "): this EGL has no client extensions, so neither the surfaceless nor the device "
        "platform can be selected");
  }
  ext.client_extensions = client;
  if (has_extension(client, "EGL_EXT_platform_base")) {
    ext.get_platform_display = reinterpret_cast<PFNEGLGETPLATFORMDISPLAYEXTPROC>(
        eglGetProcAddress("eglGetPlatformDisplayEXT"));
  }
  if (has_extension(client, "EGL_EXT_device_enumeration") ||
      has_extension(client, "EGL_EXT_device_base")) {
    ext.query_devices =
        reinterpret_cast<PFNEGLQUERYDEVICESEXTPROC>(eglGetProcAddress("eglQueryDevicesEXT"));
  }
  if (has_extension(client, "EGL_EXT_device_query") ||
      has_extension(client, "EGL_EXT_device_base")) {
    ext.query_device_string = reinterpret_cast<PFNEGLQUERYDEVICESTRINGEXTPROC>(
        eglGetProcAddress("eglQueryDeviceStringEXT"));
  }
  if (ext.get_platform_display == nullptr) {
    throw RenderError(
        "EGL: eglGetPlatformDisplayEXT is unavailable (EGL_EXT_platform_base missing from "
        "client extensions '" +
        ext.client_extensions + "')");
  }
  return ext;
}

// process-wide count of EglDisplayRef holders per display
std::mutex& display_mutex() {
  static std::mutex mutex;
  return mutex;
}
std::map<EGLDisplay, int>& display_holders() {
  static std::map<EGLDisplay, int> holders;
  return holders;
}

}  // namespace

std::string egl_error_name(EGLint code) {
  switch (code) {
    case EGL_SUCCESS:
      return "EGL_SUCCESS";
    case EGL_NOT_INITIALIZED:
      return "EGL_NOT_INITIALIZED";
    case EGL_BAD_ACCESS:
      return "EGL_BAD_ACCESS";
    case EGL_BAD_ALLOC:
      return "EGL_BAD_ALLOC";
    case EGL_BAD_ATTRIBUTE:
      return "EGL_BAD_ATTRIBUTE";
    case EGL_BAD_CONFIG:
      return "EGL_BAD_CONFIG";
    case EGL_BAD_CONTEXT:
      return "EGL_BAD_CONTEXT";
    case EGL_BAD_CURRENT_SURFACE:
      return "EGL_BAD_CURRENT_SURFACE";
    case EGL_BAD_DISPLAY:
      return "EGL_BAD_DISPLAY";
    case EGL_BAD_MATCH:
      return "EGL_BAD_MATCH";
    case EGL_BAD_NATIVE_PIXMAP:
      return "EGL_BAD_NATIVE_PIXMAP";
    case EGL_BAD_NATIVE_WINDOW:
      return "EGL_BAD_NATIVE_WINDOW";
    case EGL_BAD_PARAMETER:
      return "EGL_BAD_PARAMETER";
    case EGL_BAD_SURFACE:
      return "EGL_BAD_SURFACE";
    case EGL_CONTEXT_LOST:
      return "EGL_CONTEXT_LOST";
    case EGL_BAD_DEVICE_EXT:
      return "EGL_BAD_DEVICE_EXT";
    default: {
      char hex[16];
      std::snprintf(hex, sizeof hex, "0x%04X", static_cast<unsigned int>(code));
      return hex;
    }
  }
}

std::string_view to_string(EglPlatform platform) {
  switch (platform) {
    case EglPlatform::kAuto:
      return "auto";
    case EglPlatform::kSurfaceless:
      return "surfaceless";
    case EglPlatform::kDevice:
      return "device";
  }
  return "unknown";
}

EglPlatform parse_egl_platform(std::string_view text) {
  if (text == "auto") return EglPlatform::kAuto;
  if (text == "surfaceless") return EglPlatform::kSurfaceless;
  if (text == "device") return EglPlatform::kDevice;
  throw RenderError("invalid EGL platform '" + std::string(text) +
                    "': expected one of auto, surfaceless, device");
}

EglPlatform resolve_egl_platform(EglPlatform requested) {
  const char* value = std::getenv(kPlatformVariable);
  std::optional<EglPlatform> from_environment;
  if (value != nullptr && value[0] != '\0') {
    try {
      from_environment = parse_egl_platform(value);
    } catch (const RenderError& e) {
      throw RenderError(std::string(kPlatformVariable) + "='" + value + "': " + e.what());
    }
  }
  if (requested != EglPlatform::kAuto) return requested;
  return from_environment.value_or(EglPlatform::kAuto);
}

// ---------------------------------------------------------------------------------------------
// EglDisplayRef

EglDisplayRef::EglDisplayRef(EGLDisplay display, const std::string& what) {
  if (display == EGL_NO_DISPLAY) {
    throw RenderError(what + ": no EGL display (" + last_egl_error() + ")");
  }
  const std::lock_guard<std::mutex> lock(display_mutex());
  int& holders = display_holders()[display];
  if (holders == 0) {
    EGLint major = 0;
    EGLint minor = 0;
    if (eglInitialize(display, &major, &minor) != EGL_TRUE) {
      const std::string error = last_egl_error();
      display_holders().erase(display);
      throw RenderError(what + ": eglInitialize failed (" + error + ")");
    }
  }
  ++holders;
  display_ = display;
}

EglDisplayRef::~EglDisplayRef() { reset(); }

EglDisplayRef::EglDisplayRef(EglDisplayRef&& other) noexcept
    : display_(std::exchange(other.display_, EGL_NO_DISPLAY)) {}

EglDisplayRef& EglDisplayRef::operator=(EglDisplayRef&& other) noexcept {
  if (this != &other) {
    reset();
    display_ = std::exchange(other.display_, EGL_NO_DISPLAY);
  }
  return *this;
}

void EglDisplayRef::reset() noexcept {
  if (display_ == EGL_NO_DISPLAY) return;
  const std::lock_guard<std::mutex> lock(display_mutex());
  auto it = display_holders().find(display_);
  if (it != display_holders().end() && --it->second == 0) {
    display_holders().erase(it);
    eglTerminate(display_);
  }
  display_ = EGL_NO_DISPLAY;
}

// ---------------------------------------------------------------------------------------------
// EglContext

struct EglContext::Candidate {
  PFNEGLGETPLATFORMDISPLAYEXTPROC get_platform_display;
  EglPlatform platform;
  EGLenum egl_platform;
  void* native_display;
  std::string what;  // e.g. "EGL device 0 [EGL_MESA_device_software ...]"
};

EglContext::EglContext(EglPlatform requested) {
  const EglPlatform platform = resolve_egl_platform(requested);
  const EglExtensions ext = load_extensions();
  const bool surfaceless_available =
      has_extension(ext.client_extensions.c_str(), "EGL_MESA_platform_surfaceless");
  const bool device_available =
      has_extension(ext.client_extensions.c_str(), "EGL_EXT_platform_device") &&
      ext.query_devices != nullptr && ext.query_device_string != nullptr;

  std::vector<Candidate> hardware_devices;
  std::vector<Candidate> software_devices;
  std::string problems;  // why platforms were not even tried
  if (device_available) {
    EGLint count = 0;
    if (ext.query_devices(0, nullptr, &count) != EGL_TRUE) {
      problems += "; EGL devices: eglQueryDevicesEXT failed (" + last_egl_error() + ")";
    } else {
      std::vector<EGLDeviceEXT> devices(static_cast<std::size_t>(count));
      if (count > 0 && ext.query_devices(count, devices.data(), &count) != EGL_TRUE) {
        problems += "; EGL devices: eglQueryDevicesEXT failed (" + last_egl_error() + ")";
        count = 0;
      }
      if (count == 0) problems += "; EGL devices: none enumerated";
      for (EGLint i = 0; i < count; ++i) {
        const char* extensions = ext.query_device_string(devices[i], EGL_EXTENSIONS);
        const bool software = has_extension(extensions, "EGL_MESA_device_software");
        std::string what = "EGL device " + std::to_string(i) + " [" +
                           (extensions != nullptr ? extensions : "no extensions") + "]";
        Candidate candidate{ext.get_platform_display, EglPlatform::kDevice, EGL_PLATFORM_DEVICE_EXT,
                            devices[i], std::move(what)};
        (software ? software_devices : hardware_devices).push_back(std::move(candidate));
      }
    }
  } else {
    problems += "; EGL devices: EGL_EXT_platform_device / eglQueryDevicesEXT unavailable";
  }
  if (!surfaceless_available) {
    problems += "; surfaceless: EGL_MESA_platform_surfaceless unavailable";
  }
  const Candidate surfaceless{ext.get_platform_display, EglPlatform::kSurfaceless,
                              EGL_PLATFORM_SURFACELESS_MESA, nullptr, "EGL surfaceless platform"};

  std::vector<Candidate> candidates;
  const auto append = [&candidates](const std::vector<Candidate>& more) {
    candidates.insert(candidates.end(), more.begin(), more.end());
  };
  switch (platform) {
    case EglPlatform::kAuto:
      append(hardware_devices);
      if (surfaceless_available) candidates.push_back(surfaceless);
      append(software_devices);
      break;
    case EglPlatform::kSurfaceless:
      if (surfaceless_available) candidates.push_back(surfaceless);
      break;
    case EglPlatform::kDevice:
      append(hardware_devices);
      append(software_devices);
      break;
  }

  std::string failures;
  for (const Candidate& candidate : candidates) {
    try {
      open(candidate);
      return;
    } catch (const RenderError& e) {
      failures += "; ";
      failures += e.what();
    }
  }
  throw RenderError("cannot create an EGL OpenGL context for platform '" +
                    std::string(to_string(platform)) + "'" +
                    (candidates.empty() ? std::string(": no candidate display") : "") + failures +
                    problems);
}

EglContext::~EglContext() { destroy_context(); }

void EglContext::destroy_context() noexcept {
  if (context_ == EGL_NO_CONTEXT) return;
  // a context still current somewhere is only marked for deletion; release it here first
  if (eglGetCurrentContext() == context_) {
    eglMakeCurrent(display_.get(), EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
  }
  eglDestroyContext(display_.get(), context_);
  context_ = EGL_NO_CONTEXT;
}

void EglContext::open(const Candidate& candidate) {
  destroy_context();
  const EGLDisplay raw =
      candidate.get_platform_display(candidate.egl_platform, candidate.native_display, nullptr);
  display_ = EglDisplayRef(raw, candidate.what);
  const EGLDisplay display = display_.get();
  const char* extensions = eglQueryString(display, EGL_EXTENSIONS);

  // no window surface: MuJoCo renders into its own framebuffer object
  if (!has_extension(extensions, "EGL_KHR_surfaceless_context")) {
    throw RenderError(candidate.what +
                      ": EGL_KHR_surfaceless_context unsupported, cannot "
                      "make a context current without a surface");
  }
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    throw RenderError(candidate.what + ": eglBindAPI(EGL_OPENGL_API) failed (" + last_egl_error() +
                      "): no desktop OpenGL");
  }
  EGLConfig config = nullptr;
  if (!has_extension(extensions, "EGL_KHR_no_config_context")) {
    const EGLint attributes[] = {EGL_RENDERABLE_TYPE, EGL_OPENGL_BIT, EGL_SURFACE_TYPE,
                                 EGL_DONT_CARE, EGL_NONE};
    EGLint count = 0;
    if (eglChooseConfig(display, attributes, &config, 1, &count) != EGL_TRUE || count < 1) {
      throw RenderError(candidate.what + ": eglChooseConfig found no OpenGL config (" +
                        last_egl_error() + ")");
    }
  }
  const EGLint context_attributes[] = {EGL_NONE};
  // save the caller's binding: creating must not change what is current in this thread
  const EGLenum previous_api = eglQueryAPI();
  context_ = eglCreateContext(display, config, EGL_NO_CONTEXT, context_attributes);
  if (context_ == EGL_NO_CONTEXT) {
    const std::string error = last_egl_error();
    eglBindAPI(previous_api);
    throw RenderError(candidate.what + ": eglCreateContext(EGL_OPENGL_API) failed (" + error + ")");
  }
  eglBindAPI(previous_api);
  platform_ = candidate.platform;
  {
    const ScopedCurrent current(*this);
    const auto get_string = reinterpret_cast<GlGetStringFn>(eglGetProcAddress("glGetString"));
    if (get_string == nullptr) {
      throw RenderError(candidate.what + ": eglGetProcAddress(\"glGetString\") returned null");
    }
    const unsigned char* renderer = get_string(kGlRenderer);
    const unsigned char* version = get_string(kGlVersion);
    if (renderer == nullptr || version == nullptr) {
      throw RenderError(candidate.what +
                        ": glGetString(GL_RENDERER/GL_VERSION) returned null on a current "
                        "context");
    }
    gl_renderer_ = reinterpret_cast<const char*>(renderer);
    gl_version_ = reinterpret_cast<const char*>(version);
  }
  description_ = std::string(to_string(platform_)) + " (" + candidate.what + "); GL " +
                 gl_version_ + " on " + gl_renderer_;
}

// ---------------------------------------------------------------------------------------------
// ScopedCurrent

ScopedCurrent::ScopedCurrent(const EglContext& context) {
  previous_api_ = eglQueryAPI();
  if (eglBindAPI(EGL_OPENGL_API) != EGL_TRUE) {
    throw RenderError("eglBindAPI(EGL_OPENGL_API) failed (" + last_egl_error() + ")");
  }
  previous_context_ = eglGetCurrentContext();
  if (previous_context_ == context.context()) return;
  previous_display_ = eglGetCurrentDisplay();
  previous_draw_ = eglGetCurrentSurface(EGL_DRAW);
  previous_read_ = eglGetCurrentSurface(EGL_READ);
  if (eglMakeCurrent(context.display(), EGL_NO_SURFACE, EGL_NO_SURFACE, context.context()) !=
      EGL_TRUE) {
    const std::string error = last_egl_error();
    eglBindAPI(previous_api_);
    throw RenderError("eglMakeCurrent on " + context.description() + " failed (" + error + ")" +
                      (error == "EGL_BAD_ACCESS"
                           ? ": the context is current in another thread; a Renderer may "
                             "be used by one thread at a time"
                           : ""));
  }
  switched_ = true;
  display_ = context.display();
}

ScopedCurrent::~ScopedCurrent() {
  if (switched_) {
    if (previous_context_ != EGL_NO_CONTEXT) {
      eglMakeCurrent(previous_display_, previous_draw_, previous_read_, previous_context_);
    } else {
      eglMakeCurrent(display_, EGL_NO_SURFACE, EGL_NO_SURFACE, EGL_NO_CONTEXT);
    }
  }
  eglBindAPI(previous_api_);
}

}  // namespace tra::sim
