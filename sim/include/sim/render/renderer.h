#pragma once

#include <mujoco/mujoco.h>

#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sim/render/image.h"

namespace tra::sim {

/// The EGL platform an off-screen Renderer draws through. None needs a display server.
enum class EglPlatform {
  /// A hardware EGL device if there is one, else Mesa's surfaceless platform, else any EGL
  /// device (such as Mesa's software device).
  kAuto,
  /// `EGL_PLATFORM_SURFACELESS_MESA`: Mesa's default GPU or llvmpipe, no window system.
  kSurfaceless,
  /// `EGL_PLATFORM_DEVICE_EXT` on a device from `eglQueryDevicesEXT` (the NVIDIA headless path);
  /// a hardware device is preferred over a software one (`EGL_MESA_device_software`).
  kDevice,
};

/// The lower-case name of `platform`: "auto", "surfaceless" or "device".
std::string_view to_string(EglPlatform platform);

/// Parses "auto", "surfaceless" or "device" (exact, lower case). Throws RenderError naming
/// `text` for anything else.
EglPlatform parse_egl_platform(std::string_view text);

/// Settings for a Renderer. Image quality (multisampling, shadow map size) comes from the
/// model's `<visual>` element, not from here; so does the offscreen buffer's size, unless
/// max_image_width / max_image_height ask for more.
struct RendererOptions {
  /// The EGL platform to use. An explicit kSurfaceless or kDevice is always honoured. kAuto
  /// defers to the environment variable `TRA_EGL_PLATFORM` (`auto`, `surfaceless` or `device`)
  /// when it is set and non-empty, and otherwise probes as described for EglPlatform::kAuto.
  /// An invalid `TRA_EGL_PLATFORM` is a RenderError whatever this option says.
  EglPlatform egl_platform = EglPlatform::kAuto;
  /// Capacity of the visual scene in geoms (model geoms plus decorations); 0 picks
  /// `2 * ngeom + 1000`. Overflowing it makes render() throw rather than drop geoms.
  int max_geoms = 0;
  /// Draw shadows (the model's shadow map). Off roughly halves the cost of a software-rendered
  /// frame; the live stream may trade them for frame rate, recorded frames keep them.
  bool shadows = true;
  /// The largest image the Renderer must draw, pixels: the offscreen buffer is made at least
  /// this wide and high, and at least the model's `<visual><global offwidth offheight>` (the
  /// model itself is not changed). 0 asks nothing beyond the model's size. A negative value,
  /// or one beyond what the GL context can allocate (`GL_MAX_RENDERBUFFER_SIZE`,
  /// `GL_MAX_VIEWPORT_DIMS`), makes the Renderer's constructor throw RenderError naming it.
  int max_image_width = 0;
  int max_image_height = 0;

  /// Raises max_image_width and max_image_height to at least `width` x `height` pixels (never
  /// lowers them), so that render() at that size fits; returns *this.
  RendererOptions& fit_image(int width, int height);
};

/// A position in an image, in pixels: `column` grows to the right from the left edge and `row`
/// grows downwards from the top edge. The pixel with index (c, r) covers [c, c+1) x [r, r+1),
/// so its centre is (c + 0.5, r + 0.5) and the pixel containing a point is
/// (floor(column), floor(row)).
struct PixelPoint {
  /// Horizontal position from the left edge of the image, pixels.
  double column = 0;
  /// Vertical position from the top edge of the image, pixels (downwards).
  double row = 0;
};

/// The value of a BodySegmentation pixel that shows no body: background (the clear colour where a
/// skybox would be drawn) or nothing but decorations.
inline constexpr int kNoBody = -1;

/// Which MuJoCo body is seen at each pixel of a camera image. Pixels are stored like Image's:
/// row by row from the top of the picture, each row left to right, one `int` per pixel, so the
/// pixel at (column, row) is `body_ids[row * width + column]`. A well-formed segmentation has
/// `body_ids.size() == width * height`. Copyable and movable like any value type.
struct BodySegmentation {
  /// Width in pixels.
  int width = 0;
  /// Height in pixels.
  int height = 0;
  /// Per pixel: a body id (an index into the model's body arrays; 0 is the world body, which
  /// owns the floor, the table and other fixed geoms of `<worldbody>`) or kNoBody.
  std::vector<int> body_ids;

  /// The body id at (column, row); throws RenderError naming the pixel and the size when it is
  /// outside the image.
  int at(int column, int row) const;
};

/// Renders a MuJoCo model's fixed cameras into RGB images off screen through EGL with desktop
/// OpenGL (no display, no window surface; MuJoCo draws into its own offscreen framebuffer).
///
/// Threads: a Renderer may be used from one thread at a time, any thread. Each render call
/// makes the Renderer's GL context current in the calling thread and, before returning,
/// restores whatever EGL context that thread had current before (usually none), so a Renderer
/// may be created in one thread and used in another, and several Renderers may share a thread.
/// Concurrent calls on one Renderer are not allowed.
///
/// Ownership: the Renderer keeps `model` (not a copy): the model must outlive it and must not be
/// changed in ways that alter sizes (ngeom, textures, meshes) while it lives.
///
/// Non-copyable; movable. A moved-from Renderer may only be destroyed or assigned to; any other
/// call on it throws RenderError.
class Renderer final {
 public:
  /// Creates the EGL display and context (see RendererOptions::egl_platform), the MuJoCo visual
  /// scene and GPU context (`mjv_makeScene`, `mjr_makeContext`) and selects the offscreen
  /// buffer, whose size is the model's `<visual><global offwidth offheight>` or, where larger,
  /// RendererOptions::max_image_width / max_image_height. Takes 0.1-0.3 s with software
  /// rendering. Throws RenderError naming the EGL call and error code when no context can be
  /// made, and naming the option when the asked size is negative or beyond the GL context's
  /// limits. `model` must not be null.
  explicit Renderer(const mjModel* model, RendererOptions options = {});
  ~Renderer();

  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  Renderer(Renderer&& other) noexcept;
  Renderer& operator=(Renderer&& other) noexcept;

  /// Renders the model camera named `camera` in the state `data` (positions as left by
  /// mj_forward or mj_step) into a new `width` x `height` RGB image, rows top to bottom.
  /// `data` is not modified. Throws RenderError when the camera is unknown (the message lists
  /// the model's cameras), when the size is not positive or exceeds the offscreen buffer (the
  /// message names both sizes), or when the scene overflows RendererOptions::max_geoms.
  Image render(const mjData* data, std::string_view camera, int width, int height);

  /// As render(), but writes into `out`, reusing its pixel buffer: when `out.rgb` already has
  /// capacity for `3 * width * height` bytes no memory is allocated. On a throw `out` is left
  /// unchanged.
  void render_into(const mjData* data, std::string_view camera, int width, int height, Image& out);

  /// Renders the same view as render() (same camera, size, geom and site groups, same state
  /// `data`) as a body segmentation: each pixel holds the body that owns the nearest opaque
  /// thing drawn there, or kNoBody. A geom's pixels belong to `m->geom_bodyid`, a site's to
  /// `m->site_bodyid`; a skin's (a cloth composite's surface) to that skin's bone body nearest in
  /// space to the surface point seen at the pixel (recovered from the depth buffer). Geoms with
  /// alpha 0 are left out (they are invisible in render()), partly transparent ones count as
  /// opaque, and decorations and other non-body visuals (tendons, contact markers) are left
  /// out, so whatever lies behind them shows. Antialiasing is off for this pass, so edges are
  /// exact to the pixel (no blended ids). `data` is not modified and later render() calls are
  /// unaffected: the visual scene's flags are restored. Throws as render() does, and
  /// RenderError if MuJoCo's segmentation colours cannot be decoded.
  BodySegmentation render_segmentation(const mjData* data, std::string_view camera, int width,
                                       int height);

  /// As render_segmentation(), but writes into `out`, reusing its buffer. On a throw `out` is
  /// left unchanged.
  void render_segmentation_into(const mjData* data, std::string_view camera, int width, int height,
                                BodySegmentation& out);

  /// The EGL platform actually in use (never kAuto).
  EglPlatform egl_platform() const;

  /// What the EGL context runs on, for logs: the platform, the EGL display (for a device, its
  /// index and extensions) and the GL version and renderer, e.g. `surfaceless (EGL surfaceless
  /// platform); GL 4.5 (Compatibility Profile) Mesa 22.3.6 on llvmpipe (LLVM 15.0.6, 256 bits)`.
  const std::string& description() const;

  /// The `GL_RENDERER` string of the context, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
  const std::string& gl_renderer() const;

  /// Largest width a render may ask for, pixels: the offscreen buffer's (the model's
  /// `offwidth`, or RendererOptions::max_image_width where larger).
  int max_width() const;

  /// Largest height a render may ask for, pixels: the offscreen buffer's (the model's
  /// `offheight`, or RendererOptions::max_image_height where larger).
  int max_height() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Where the world point `world_point` (x, y, z in metres, world frame) appears in a
/// `width` x `height` image of the model camera named `camera` rendered in state `data`: the
/// camera's pose is `d->cam_xpos`/`d->cam_xmat` (it looks along its own -z axis with +y up) and
/// its vertical field of view is `m->cam_fovy` (degrees); the horizontal field of view follows
/// from the aspect ratio width / height with square pixels, as MuJoCo renders it. Occlusion is
/// not considered. Returns nullopt when the point is not within the camera's view frustum:
/// behind the camera, nearer than the near clip plane (`m->vis.map.znear * m->stat.extent`)
/// or farther than the far one (`zfar * extent`), or outside the image. Throws RenderError when
/// the camera is unknown (the message lists the model's cameras) or the size is not positive.
std::optional<PixelPoint> project_to_pixel(const mjModel* m, const mjData* d,
                                           std::string_view camera, int width, int height,
                                           const double world_point[3]);

}  // namespace tra::sim
