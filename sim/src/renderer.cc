#include "sim/renderer.h"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "egl_context.h"
#include "sim/error.h"
#include "sim/image.h"

namespace tra::sim {
namespace {

std::string size_text(int width, int height) {
  return std::to_string(width) + "x" + std::to_string(height);
}

std::string camera_list(const mjModel* m) {
  if (m->ncam == 0) return "the model has no cameras";
  std::string list = "the model's cameras are: ";
  for (int i = 0; i < m->ncam; ++i) {
    if (i > 0) list += ", ";
    const char* name = mj_id2name(m, mjOBJ_CAMERA, i);
    list +=
        name != nullptr ? "'" + std::string(name) + "'" : "#" + std::to_string(i) + " (unnamed)";
  }
  return list;
}

// the id of the camera named `camera`; throws naming it and listing the model's cameras
int find_camera(const mjModel* m, std::string_view camera) {
  const int id = mj_name2id(m, mjOBJ_CAMERA, std::string(camera).c_str());
  if (id < 0) {
    throw RenderError("unknown camera '" + std::string(camera) + "': " + camera_list(m));
  }
  return id;
}

void require_positive_size(std::string_view camera, int width, int height) {
  if (width <= 0 || height <= 0) {
    throw RenderError("camera '" + std::string(camera) + "': requested image size " +
                      size_text(width, height) + " is not positive");
  }
}

// mjvScene with its buffers; freed with the holder
class SceneHolder final {
 public:
  SceneHolder(const mjModel* m, int max_geoms) {
    mjv_defaultScene(&scene_);
    mjv_makeScene(m, &scene_, max_geoms);
  }
  ~SceneHolder() { mjv_freeScene(&scene_); }
  SceneHolder(const SceneHolder&) = delete;
  SceneHolder& operator=(const SceneHolder&) = delete;

  mjvScene& get() { return scene_; }

 private:
  mjvScene scene_;
};

// mjrContext (GPU objects of one model) living in one EGL context, which must outlive it
class GpuContextHolder final {
 public:
  GpuContextHolder(const mjModel* m, const EglContext& egl) : egl_(egl) {
    const ScopedCurrent current(egl_);
    mjr_defaultContext(&context_);
    // smallest font: nothing here draws text, and font textures cost start-up time
    mjr_makeContext(m, &context_, mjFONTSCALE_50);
    mjr_setBuffer(mjFB_OFFSCREEN, &context_);
    if (context_.currentBuffer != mjFB_OFFSCREEN || context_.offFBO == 0) {
      mjr_freeContext(&context_);
      throw RenderError("mjr_makeContext on " + egl_.description() +
                        ": no offscreen framebuffer (offwidth x offheight " +
                        size_text(m->vis.global.offwidth, m->vis.global.offheight) + ")");
    }
  }
  ~GpuContextHolder() {
    try {
      const ScopedCurrent current(egl_);
      mjr_freeContext(&context_);
    } catch (const RenderError&) {
      // cannot make the context current: destroying the EGL context next frees its GL objects
    }
  }
  GpuContextHolder(const GpuContextHolder&) = delete;
  GpuContextHolder& operator=(const GpuContextHolder&) = delete;

  mjrContext& get() { return context_; }

 private:
  const EglContext& egl_;
  mjrContext context_;
};

int scene_capacity(const mjModel* m, const RendererOptions& options) {
  if (options.max_geoms < 0) {
    throw RenderError("RendererOptions::max_geoms is " + std::to_string(options.max_geoms) +
                      ": must be positive, or 0 for automatic");
  }
  return options.max_geoms > 0 ? options.max_geoms : 2 * m->ngeom + 1000;
}

}  // namespace

struct Renderer::Impl {
  Impl(const mjModel* m, const RendererOptions& options)
      : model(m), egl(options.egl_platform), scene(m, scene_capacity(m, options)), gpu(m, egl) {
    mjv_defaultOption(&option);
    mjv_defaultCamera(&camera);
  }

  void render_into(const mjData* d, std::string_view camera_name, int width, int height,
                   Image& out);

  const mjModel* model;
  // declared first, destroyed last: the GPU context lives in it
  EglContext egl;
  SceneHolder scene;
  GpuContextHolder gpu;
  mjvOption option;
  mjvCamera camera;
};

void Renderer::Impl::render_into(const mjData* d, std::string_view camera_name, int width,
                                 int height, Image& out) {
  if (d == nullptr) {
    throw RenderError("camera '" + std::string(camera_name) + "': mjData is null");
  }
  const int camera_id = find_camera(model, camera_name);
  require_positive_size(camera_name, width, height);
  mjrContext& context = gpu.get();
  if (width > context.offWidth || height > context.offHeight) {
    throw RenderError("camera '" + std::string(camera_name) + "': requested image size " +
                      size_text(width, height) + " exceeds the offscreen buffer " +
                      size_text(context.offWidth, context.offHeight) +
                      " (raise <visual><global offwidth offheight> in the model)");
  }

  const ScopedCurrent current(egl);
  camera.type = mjCAMERA_FIXED;
  camera.fixedcamid = camera_id;
  mjvScene& scn = scene.get();
  // safe: in MuJoCo 2.2 mjv_updateScene only reads d (it leaves every byte of d, stack
  // included, unchanged; test RenderLeavesDataUnchanged checks this)
  mjv_updateScene(model, const_cast<mjData*>(d), &option, nullptr, &camera, mjCAT_ALL, &scn);
  if (scn.ngeom >= scn.maxgeom) {
    throw RenderError("camera '" + std::string(camera_name) + "': visual scene full at " +
                      std::to_string(scn.maxgeom) + " geoms; raise RendererOptions::max_geoms");
  }
  mjr_setBuffer(mjFB_OFFSCREEN, &context);
  const mjrRect viewport{0, 0, width, height};
  mjr_render(viewport, &scn, &context);

  const std::size_t row_bytes = 3 * static_cast<std::size_t>(width);
  out.rgb.resize(row_bytes * static_cast<std::size_t>(height));
  mjr_readPixels(out.rgb.data(), nullptr, viewport, &context);
  // OpenGL reads rows bottom-up; Image rows run top to bottom
  for (int top = 0, bottom = height - 1; top < bottom; ++top, --bottom) {
    const auto top_row = out.rgb.begin() + static_cast<std::ptrdiff_t>(top * row_bytes);
    const auto bottom_row = out.rgb.begin() + static_cast<std::ptrdiff_t>(bottom * row_bytes);
    std::swap_ranges(top_row, top_row + static_cast<std::ptrdiff_t>(row_bytes), bottom_row);
  }
  out.width = width;
  out.height = height;
}

Renderer::Renderer(const mjModel* model, RendererOptions options) {
  if (model == nullptr) throw RenderError("Renderer: mjModel is null");
  impl_ = std::make_unique<Impl>(model, options);
}

Renderer::~Renderer() = default;
Renderer::Renderer(Renderer&& other) noexcept = default;
Renderer& Renderer::operator=(Renderer&& other) noexcept = default;

namespace {
[[noreturn]] void throw_moved_from() { throw RenderError("Renderer used after it was moved from"); }
}  // namespace

Image Renderer::render(const mjData* data, std::string_view camera, int width, int height) {
  Image image;
  render_into(data, camera, width, height, image);
  return image;
}

void Renderer::render_into(const mjData* data, std::string_view camera, int width, int height,
                           Image& out) {
  if (!impl_) throw_moved_from();
  impl_->render_into(data, camera, width, height, out);
}

EglPlatform Renderer::egl_platform() const {
  if (!impl_) throw_moved_from();
  return impl_->egl.platform();
}

const std::string& Renderer::description() const {
  if (!impl_) throw_moved_from();
  return impl_->egl.description();
}

const std::string& Renderer::gl_renderer() const {
  if (!impl_) throw_moved_from();
  return impl_->egl.gl_renderer();
}

int Renderer::max_width() const {
  if (!impl_) throw_moved_from();
  return impl_->gpu.get().offWidth;
}

int Renderer::max_height() const {
  if (!impl_) throw_moved_from();
  return impl_->gpu.get().offHeight;
}

std::optional<PixelPoint> project_to_pixel(const mjModel* m, const mjData* d,
                                           std::string_view camera, int width, int height,
                                           const double world_point[3]) {
  if (m == nullptr || d == nullptr || world_point == nullptr) {
    throw RenderError("project_to_pixel: camera '" + std::string(camera) +
                      "': mjModel, mjData or world point is null");
  }
  const int id = find_camera(m, camera);
  require_positive_size(camera, width, height);
  const mjtNum* position = d->cam_xpos + 3 * id;
  const mjtNum* axes = d->cam_xmat + 9 * id;  // row-major; columns are the camera's x, y, z
  const double offset[3] = {world_point[0] - position[0], world_point[1] - position[1],
                            world_point[2] - position[2]};
  double local[3];
  for (int axis = 0; axis < 3; ++axis) {
    local[axis] = axes[axis] * offset[0] + axes[3 + axis] * offset[1] + axes[6 + axis] * offset[2];
  }
  // the camera looks along its -z; mjv_updateCamera clips at znear and zfar times the extent
  const double depth = -local[2];
  const double znear = m->vis.map.znear * m->stat.extent;
  const double zfar = m->vis.map.zfar * m->stat.extent;
  if (!(depth >= znear && depth <= zfar)) return std::nullopt;
  // vertical fov fixes the focal length in pixels; square pixels give the horizontal one
  const double focal_px = 0.5 * height / std::tan(m->cam_fovy[id] * mjPI / 360.0);
  const PixelPoint pixel{0.5 * width + focal_px * local[0] / depth,
                         0.5 * height - focal_px * local[1] / depth};
  if (!(pixel.column >= 0 && pixel.column < width && pixel.row >= 0 && pixel.row < height)) {
    return std::nullopt;
  }
  return pixel;
}

}  // namespace tra::sim
