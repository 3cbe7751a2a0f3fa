#include "sim/render/renderer.h"

#include <EGL/egl.h>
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
#include <vector>

#include "egl_context.h"
#include "sim/base/error.h"
#include "sim/render/image.h"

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

constexpr unsigned int kGlMaxViewportDims = 0x0D3A;
constexpr unsigned int kGlMaxRenderbufferSize = 0x84E8;
using GlGetIntegervFn = void (*)(unsigned int name, int* values);

// the largest offscreen buffer the current GL context can make, pixels (width, height): MuJoCo
// aborts the process on a framebuffer it cannot complete, so a size is checked against this first
std::pair<int, int> gl_buffer_limit(const EglContext& egl) {
  const auto get_integer = reinterpret_cast<GlGetIntegervFn>(eglGetProcAddress("glGetIntegerv"));
  if (get_integer == nullptr) {
    throw RenderError(egl.description() + ": eglGetProcAddress(\"glGetIntegerv\") returned null");
  }
  int renderbuffer = 0;
  int viewport[2] = {0, 0};
  get_integer(kGlMaxRenderbufferSize, &renderbuffer);
  get_integer(kGlMaxViewportDims, viewport);
  return {std::min(renderbuffer, viewport[0]), std::min(renderbuffer, viewport[1])};
}

// mjrContext (GPU objects of one model) living in one EGL context, which must outlive it; its
// offscreen buffer is at least `min_width` x `min_height` pixels
class GpuContextHolder final {
 public:
  GpuContextHolder(const mjModel* m, const EglContext& egl, int min_width, int min_height)
      : egl_(egl) {
    const ScopedCurrent current(egl_);
    // mjr_makeContext sizes the buffer from m->vis.global; a shallow copy (sharing the model's
    // arrays) carries a larger size, so the caller's model stays as it is
    mjModel sized = *m;
    if (min_width > sized.vis.global.offwidth || min_height > sized.vis.global.offheight) {
      const auto [limit_width, limit_height] = gl_buffer_limit(egl_);
      if (min_width > limit_width || min_height > limit_height) {
        throw RenderError("RendererOptions::max_image_width x max_image_height " +
                          size_text(min_width, min_height) + " exceeds the largest offscreen " +
                          "buffer of " + egl_.description() + ": " +
                          size_text(limit_width, limit_height));
      }
      sized.vis.global.offwidth = std::max(sized.vis.global.offwidth, min_width);
      sized.vis.global.offheight = std::max(sized.vis.global.offheight, min_height);
    }
    mjr_defaultContext(&context_);
    // smallest font: nothing here draws text, and font textures cost start-up time
    mjr_makeContext(&sized, &context_, mjFONTSCALE_50);
    mjr_setBuffer(mjFB_OFFSCREEN, &context_);
    if (context_.currentBuffer != mjFB_OFFSCREEN || context_.offFBO == 0) {
      mjr_freeContext(&context_);
      throw RenderError("mjr_makeContext on " + egl_.description() +
                        ": no offscreen framebuffer (offwidth x offheight " +
                        size_text(sized.vis.global.offwidth, sized.vis.global.offheight) + ")");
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

// RendererOptions::max_image_width or max_image_height, checked
int asked_image_size(const char* name, int value) {
  if (value < 0) {
    throw RenderError(std::string("RendererOptions::") + name + " is " + std::to_string(value) +
                      ": must be 0 (the model's offscreen buffer) or more");
  }
  return value;
}

// sets one of a visual scene's rendering flags for a scope, restoring its previous value after
class ScopedSceneFlag final {
 public:
  ScopedSceneFlag(mjvScene& scene, int flag, mjtByte value)
      : scene_(scene), flag_(flag), previous_(scene.flags[flag]) {
    scene_.flags[flag_] = value;
  }
  ~ScopedSceneFlag() { scene_.flags[flag_] = previous_; }
  ScopedSceneFlag(const ScopedSceneFlag&) = delete;
  ScopedSceneFlag& operator=(const ScopedSceneFlag&) = delete;

 private:
  mjvScene& scene_;
  int flag_;
  mjtByte previous_;
};

// the pixel (column, row from the top) of index `index` in an OpenGL bottom-up buffer
std::string gl_pixel_text(std::size_t index, int width, int height) {
  const int column = static_cast<int>(index % static_cast<std::size_t>(width));
  const int row = height - 1 - static_cast<int>(index / static_cast<std::size_t>(width));
  return "(" + std::to_string(column) + ", " + std::to_string(row) + ")";
}

}  // namespace

struct Renderer::Impl {
  Impl(const mjModel* m, const RendererOptions& options)
      : model(m),
        egl(options.egl_platform),
        scene(m, scene_capacity(m, options)),
        gpu(m, egl, asked_image_size("max_image_width", options.max_image_width),
            asked_image_size("max_image_height", options.max_image_height)) {
    mjv_defaultOption(&option);
    mjv_defaultCamera(&camera);
    scene.get().flags[mjRND_SHADOW] = options.shadows ? 1 : 0;
  }

  // checks the request and returns the camera's id; throws RenderError naming what is wrong
  int check_request(const mjData* d, std::string_view camera_name, int width, int height);
  // fills the visual scene for the camera; the GL context must be current
  void update_scene(const mjData* d, std::string_view camera_name, int camera_id);

  void render_into(const mjData* d, std::string_view camera_name, int width, int height,
                   Image& out);
  void render_segmentation_into(const mjData* d, std::string_view camera_name, int width,
                                int height, BodySegmentation& out);

  const mjModel* model;
  // declared first, destroyed last: the GPU context lives in it
  EglContext egl;
  SceneHolder scene;
  GpuContextHolder gpu;
  mjvOption option;
  mjvCamera camera;
  // scratch for segmentation reads, kept to avoid reallocating per frame
  std::vector<std::uint8_t> id_rgb;
  std::vector<float> depth;
};

int Renderer::Impl::check_request(const mjData* d, std::string_view camera_name, int width,
                                  int height) {
  if (d == nullptr) {
    throw RenderError("camera '" + std::string(camera_name) + "': mjData is null");
  }
  const int camera_id = find_camera(model, camera_name);
  require_positive_size(camera_name, width, height);
  const mjrContext& context = gpu.get();
  if (width > context.offWidth || height > context.offHeight) {
    throw RenderError("camera '" + std::string(camera_name) + "': requested image size " +
                      size_text(width, height) + " exceeds the offscreen buffer " +
                      size_text(context.offWidth, context.offHeight) +
                      " (raise RendererOptions::max_image_width and max_image_height, or "
                      "<visual><global offwidth offheight> in the model)");
  }
  return camera_id;
}

void Renderer::Impl::update_scene(const mjData* d, std::string_view camera_name, int camera_id) {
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
}

void Renderer::Impl::render_into(const mjData* d, std::string_view camera_name, int width,
                                 int height, Image& out) {
  const int camera_id = check_request(d, camera_name, width, height);
  const ScopedCurrent current(egl);
  update_scene(d, camera_name, camera_id);
  mjrContext& context = gpu.get();
  mjr_setBuffer(mjFB_OFFSCREEN, &context);
  const mjrRect viewport{0, 0, width, height};
  mjr_render(viewport, &scene.get(), &context);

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

void Renderer::Impl::render_segmentation_into(const mjData* d, std::string_view camera_name,
                                              int width, int height, BodySegmentation& out) {
  const int camera_id = check_request(d, camera_name, width, height);
  const ScopedCurrent current(egl);
  update_scene(d, camera_name, camera_id);
  mjvScene& scn = scene.get();

  // keep what belongs to a body and is not invisible (MuJoCo 2.2 already leaves alpha-0 geoms
  // out of the scene); the pass colours each kept geom by its segid, which we make its index,
  // so a colour decodes straight to scn.geoms
  int kept = 0;
  bool has_skin = false;
  for (int i = 0; i < scn.ngeom; ++i) {
    const mjvGeom& geom = scn.geoms[i];
    const bool of_body =
        geom.objtype == mjOBJ_GEOM || geom.objtype == mjOBJ_SITE || geom.objtype == mjOBJ_SKIN;
    if (!of_body || geom.objid < 0 || geom.rgba[3] <= 0) continue;
    if (kept != i) scn.geoms[kept] = geom;
    scn.geoms[kept].segid = kept;
    has_skin = has_skin || geom.objtype == mjOBJ_SKIN;
    ++kept;
  }
  scn.ngeom = kept;

  mjrContext& context = gpu.get();
  const mjrRect viewport{0, 0, width, height};
  const std::size_t pixels = static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  id_rgb.resize(3 * pixels);
  depth.resize(has_skin ? pixels : 0);
  {
    // segid + 1 as a flat 24-bit colour, r the low byte (mjRND_IDCOLOR); 0 = cleared background.
    // MuJoCo 2.2 draws this pass unlit, untextured, without skybox and without multisample
    // blending (test EdgesAreExactUnderMultisampling checks the last)
    const ScopedSceneFlag segment(scn, mjRND_SEGMENT, 1);
    const ScopedSceneFlag id_colour(scn, mjRND_IDCOLOR, 1);
    mjr_setBuffer(mjFB_OFFSCREEN, &context);
    mjr_render(viewport, &scn, &context);
    mjr_readPixels(id_rgb.data(), has_skin ? depth.data() : nullptr, viewport, &context);
  }

  // a skin pixel's surface point in the world: unproject through the frustum mjr_render used,
  // which for a mono image is the average of the two stereo eyes (each ipd / 2 to the side)
  const mjvGLCamera eye = mjv_averageCamera(&scn.camera[0], &scn.camera[1]);
  const double near_m = eye.frustum_near;
  const double far_m = eye.frustum_far;
  const double frustum_height = eye.frustum_top - eye.frustum_bottom;
  const double right[3] = {eye.forward[1] * eye.up[2] - eye.forward[2] * eye.up[1],
                           eye.forward[2] * eye.up[0] - eye.forward[0] * eye.up[2],
                           eye.forward[0] * eye.up[1] - eye.forward[1] * eye.up[0]};
  const auto nearest_bone_body = [&](int skin, std::size_t index) {
    const double column = static_cast<double>(index % static_cast<std::size_t>(width)) + 0.5;
    const double row_up = static_cast<double>(index / static_cast<std::size_t>(width)) + 0.5;
    // the pixel centre on the near plane, in the camera's right/up/forward axes
    const double x = eye.frustum_center + (column / width - 0.5) * frustum_height * width / height;
    const double y = eye.frustum_bottom + row_up / height * frustum_height;
    const double z_m = near_m * far_m / (far_m - depth[index] * (far_m - near_m));
    double point[3];
    for (int axis = 0; axis < 3; ++axis) {
      point[axis] =
          eye.pos[axis] +
          z_m / near_m * (eye.forward[axis] * near_m + right[axis] * x + eye.up[axis] * y);
    }
    int best_body = kNoBody;
    double best_distance = 0;
    const int first = model->skin_boneadr[skin];
    for (int bone = first; bone < first + model->skin_bonenum[skin]; ++bone) {
      const int body = model->skin_bonebodyid[bone];
      const mjtNum* position = d->xpos + 3 * body;
      const double dx = point[0] - position[0];
      const double dy = point[1] - position[1];
      const double dz = point[2] - position[2];
      const double distance = dx * dx + dy * dy + dz * dz;
      if (best_body == kNoBody || distance < best_distance) {
        best_body = body;
        best_distance = distance;
      }
    }
    return best_body;
  };

  std::vector<int> ids(pixels);
  for (std::size_t index = 0; index < pixels; ++index) {
    const std::uint8_t* rgb = id_rgb.data() + 3 * index;
    const int code = rgb[0] + 256 * rgb[1] + 65536 * rgb[2];
    int body = kNoBody;
    if (code > 0) {
      const int segid = code - 1;
      if (segid >= scn.ngeom) {
        throw RenderError(
            "camera '" + std::string(camera_name) + "': segmentation colour (" +
            std::to_string(rgb[0]) + ", " + std::to_string(rgb[1]) + ", " + std::to_string(rgb[2]) +
            ") at pixel " + gl_pixel_text(index, width, height) + " decodes to geom " +
            std::to_string(segid) + " but the scene has " + std::to_string(scn.ngeom));
      }
      const mjvGeom& geom = scn.geoms[segid];
      if (geom.objtype == mjOBJ_GEOM) {
        body = model->geom_bodyid[geom.objid];
      } else if (geom.objtype == mjOBJ_SITE) {
        body = model->site_bodyid[geom.objid];
      } else {
        body = nearest_bone_body(geom.objid, index);
      }
    }
    // OpenGL reads rows bottom-up; segmentation rows run top to bottom
    const std::size_t row =
        static_cast<std::size_t>(height - 1) - index / static_cast<std::size_t>(width);
    ids[row * static_cast<std::size_t>(width) + index % static_cast<std::size_t>(width)] = body;
  }
  out.body_ids = std::move(ids);
  out.width = width;
  out.height = height;
}

RendererOptions& RendererOptions::fit_image(int width, int height) {
  max_image_width = std::max(max_image_width, width);
  max_image_height = std::max(max_image_height, height);
  return *this;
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

int BodySegmentation::at(int column, int row) const {
  if (column < 0 || column >= width || row < 0 || row >= height) {
    throw RenderError("BodySegmentation::at: pixel (" + std::to_string(column) + ", " +
                      std::to_string(row) + ") is outside the " + size_text(width, height) +
                      " image");
  }
  return body_ids[static_cast<std::size_t>(row) * static_cast<std::size_t>(width) +
                  static_cast<std::size_t>(column)];
}

BodySegmentation Renderer::render_segmentation(const mjData* data, std::string_view camera,
                                               int width, int height) {
  BodySegmentation segmentation;
  render_segmentation_into(data, camera, width, height, segmentation);
  return segmentation;
}

void Renderer::render_segmentation_into(const mjData* data, std::string_view camera, int width,
                                        int height, BodySegmentation& out) {
  if (!impl_) throw_moved_from();
  impl_->render_segmentation_into(data, camera, width, height, out);
}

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
