#include "sim/render/renderer.h"

#include <gtest/gtest.h>

#include "image_test_util.h"
#include <mujoco/mujoco.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <optional>
#include <ostream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "sim/base/error.h"
#include "sim/render/image.h"

namespace tra::sim {
namespace {

using test::grey_variance;
using test::pixel_at;

struct ModelDeleter {
  void operator()(mjModel* m) const { mj_deleteModel(m); }
};
struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using ModelPtr = std::unique_ptr<mjModel, ModelDeleter>;
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

// loads an inline MJCF string through a virtual file system
ModelPtr load_model(const std::string& xml) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "scene.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(xml.size())) != 0) {
    throw std::runtime_error("cannot make VFS file");
  }
  std::memcpy(vfs->filedata[mj_findFileVFS(vfs.get(), name)], xml.data(), xml.size());
  char error[1000] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), error, sizeof error);
  mj_deleteVFS(vfs.get());
  if (m == nullptr) throw std::runtime_error(std::string("mj_loadXML: ") + error);
  return ModelPtr(m);
}

// a model with its data, positions computed
struct World {
  explicit World(const std::string& xml) : model(load_model(xml)), data(mj_makeData(model.get())) {
    mj_forward(model.get(), data.get());
  }
  ModelPtr model;
  DataPtr data;
};

struct Box {
  const char* name;
  double position[3];  // centre, metres
  double rgb[3];       // colour, 0..1
};

// four distinctly coloured boxes around the origin on a grey floor
const Box kBoxes[] = {
    {"red", {0.3, 0.0, 0.06}, {0.9, 0.1, 0.1}},
    {"green", {0.0, 0.3, 0.06}, {0.1, 0.8, 0.1}},
    {"blue", {-0.3, 0.0, 0.06}, {0.1, 0.2, 0.9}},
    {"yellow", {0.0, -0.3, 0.06}, {0.9, 0.8, 0.1}},
};
constexpr double kFloorGrey = 0.5;

// `flat`: no light reaches anything and every material is fully emissive, so each pixel shows
// its material colour exactly; otherwise a lit scene with a shadow-casting light
std::string boxes_xml(bool flat) {
  const std::string emission = flat ? "1" : "0";
  std::string xml = R"(
<mujoco>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="1024" offsamples="0"/>
)";
  if (flat) xml += R"(    <headlight ambient="0 0 0" diffuse="0 0 0" specular="0 0 0"/>)";
  xml += "\n  </visual>\n  <asset>\n";
  auto material = [&](const std::string& name, const double rgb[3]) {
    xml += "    <material name=\"" + name + "\" rgba=\"" + std::to_string(rgb[0]) + " " +
           std::to_string(rgb[1]) + " " + std::to_string(rgb[2]) + " 1\" emission=\"" + emission +
           "\" specular=\"0\"/>\n";
  };
  const double grey[3] = {kFloorGrey, kFloorGrey, kFloorGrey};
  material("floor", grey);
  for (const Box& box : kBoxes) material(box.name, box.rgb);
  xml += "  </asset>\n  <worldbody>\n";
  if (!flat) xml += R"(    <light pos="0.4 -0.4 2" dir="-0.2 0.2 -1" castshadow="true"/>)";
  xml += R"(
    <geom name="floor" type="plane" size="2 2 0.1" material="floor"/>
    <camera name="top" pos="0 0 1.6"/>
    <camera name="side" pos="1.2 -1.2 0.9" xyaxes="1 1 0 -0.9 0.9 2.4"/>
    <camera name="down" pos="0 0 1" fovy="90"/>
)";
  for (const Box& box : kBoxes) {
    xml += "    <geom name=\"" + std::string(box.name) + "\" type=\"box\" size=\"0.06 0.06 0.06\"" +
           " pos=\"" + std::to_string(box.position[0]) + " " + std::to_string(box.position[1]) +
           " " + std::to_string(box.position[2]) + "\" material=\"" + box.name + "\"/>\n";
  }
  xml += "  </worldbody>\n</mujoco>\n";
  return xml;
}



double mean_abs_difference(const Image& a, const Image& b) {
  double total = 0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) total += std::abs(a.rgb[i] - b.rgb[i]);
  return total / a.rgb.size();
}

// sets an environment variable for a scope, restoring the previous value after
class ScopedEnvironment final {
 public:
  ScopedEnvironment(const char* name, const char* value) : name_(name) {
    if (const char* old = std::getenv(name)) previous_ = old;
    if (value != nullptr) {
      setenv(name, value, 1);
    } else {
      unsetenv(name);
    }
  }
  ~ScopedEnvironment() {
    if (previous_) {
      setenv(name_, previous_->c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }
  ScopedEnvironment(const ScopedEnvironment&) = delete;
  ScopedEnvironment& operator=(const ScopedEnvironment&) = delete;

 private:
  const char* name_;
  std::optional<std::string> previous_;
};

std::string temp_path(const std::string& name) {
  return (std::filesystem::temp_directory_path() /
          ("tra_renderer_test_" + std::to_string(getpid()) + "_" + name))
      .string();
}

struct Size {
  int width;
  int height;
};

void PrintTo(const Size& size, std::ostream* os) { *os << size.width << "x" << size.height; }

std::string size_name(const testing::TestParamInfo<Size>& info) {
  return std::to_string(info.param.width) + "x" + std::to_string(info.param.height);
}

// ---------------------------------------------------------------------------------------------

class RendererAtSizeTest : public testing::TestWithParam<Size> {};

TEST_P(RendererAtSizeTest, FrameOfColouredBoxesOnGreyFloorIsNotBlank) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  const Size size = GetParam();
  const Image image = renderer.render(world.data.get(), "side", size.width, size.height);
  ASSERT_EQ(image.width, size.width);
  ASSERT_EQ(image.height, size.height);
  ASSERT_EQ(image.rgb.size(), 3u * size.width * size.height);
  EXPECT_GT(grey_variance(image), 100.0) << renderer.description();
}

TEST_P(RendererAtSizeTest, ProjectedBoxCentresShowTheBoxColours) {
  const World world(boxes_xml(/*flat=*/true));
  Renderer renderer(world.model.get());
  const Size size = GetParam();
  for (const char* camera : {"top", "side"}) {
    const Image image = renderer.render(world.data.get(), camera, size.width, size.height);
    for (const Box& box : kBoxes) {
      const std::optional<PixelPoint> pixel = project_to_pixel(
          world.model.get(), world.data.get(), camera, size.width, size.height, box.position);
      ASSERT_TRUE(pixel.has_value()) << camera << " " << box.name;
      const std::uint8_t* rgb = pixel_at(image, static_cast<int>(std::floor(pixel->column)),
                                         static_cast<int>(std::floor(pixel->row)));
      for (int channel = 0; channel < 3; ++channel) {
        EXPECT_NEAR(rgb[channel], 255.0 * box.rgb[channel], 12.0)
            << "camera " << camera << ", box " << box.name << " at pixel (" << pixel->column << ", "
            << pixel->row << "), channel " << channel;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Sizes, RendererAtSizeTest,
                         testing::Values(Size{128, 128}, Size{256, 256}, Size{640, 480},
                                         Size{101, 75}),
                         size_name);

TEST(RendererTest, ImageRowsRunTopToBottomAndColumnsLeftToRight) {
  // the "top" camera looks down with its y (image up) along world +y and x along world +x
  const World world(boxes_xml(/*flat=*/true));
  Renderer renderer(world.model.get());
  const Image image = renderer.render(world.data.get(), "top", 256, 256);
  const auto centroid = [&image](const double rgb[3]) {
    double columns = 0, rows = 0, count = 0;
    for (int row = 0; row < image.height; ++row) {
      for (int column = 0; column < image.width; ++column) {
        const std::uint8_t* p = pixel_at(image, column, row);
        if (std::abs(p[0] - 255 * rgb[0]) < 12 && std::abs(p[1] - 255 * rgb[1]) < 12 &&
            std::abs(p[2] - 255 * rgb[2]) < 12) {
          columns += column;
          rows += row;
          ++count;
        }
      }
    }
    return PixelPoint{columns / count, rows / count};
  };
  const PixelPoint red = centroid(kBoxes[0].rgb);     // world +x
  const PixelPoint green = centroid(kBoxes[1].rgb);   // world +y
  const PixelPoint blue = centroid(kBoxes[2].rgb);    // world -x
  const PixelPoint yellow = centroid(kBoxes[3].rgb);  // world -y
  EXPECT_GT(red.column, 160);
  EXPECT_LT(blue.column, 96);
  EXPECT_LT(green.row, 96);
  EXPECT_GT(yellow.row, 160);
}

TEST(RendererTest, RenderLeavesDataUnchanged) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  const mjData* d = world.data.get();
  const auto* buffer = static_cast<const std::uint8_t*>(d->buffer);
  const auto* stack = reinterpret_cast<const std::uint8_t*>(d->stack);
  const std::vector<std::uint8_t> buffer_before(buffer, buffer + d->nbuffer);
  const std::vector<std::uint8_t> stack_before(stack, stack + sizeof(mjtNum) * d->nstack);
  const int pstack_before = d->pstack;
  const int maxuse_stack_before = d->maxuse_stack;
  renderer.render(d, "side", 128, 128);
  EXPECT_EQ(std::memcmp(buffer_before.data(), d->buffer, buffer_before.size()), 0);
  EXPECT_EQ(std::memcmp(stack_before.data(), d->stack, stack_before.size()), 0);
  EXPECT_EQ(d->pstack, pstack_before);
  EXPECT_EQ(d->maxuse_stack, maxuse_stack_before);
}

TEST(RendererTest, RenderIntoReusesTheImageBuffer) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  Image image;
  renderer.render_into(world.data.get(), "side", 256, 256, image);
  const std::uint8_t* first = image.rgb.data();
  renderer.render_into(world.data.get(), "top", 256, 256, image);
  EXPECT_EQ(image.rgb.data(), first);
  renderer.render_into(world.data.get(), "top", 128, 64, image);
  EXPECT_EQ(image.rgb.data(), first);
  EXPECT_EQ(image.width, 128);
  EXPECT_EQ(image.height, 64);
  EXPECT_EQ(image.rgb.size(), 3u * 128 * 64);
}

TEST(RendererTest, UnknownCameraThrowsNamingItAndListingTheCameras) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  try {
    renderer.render(world.data.get(), "front", 128, 128);
    FAIL() << "no exception";
  } catch (const RenderError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'front'"), std::string::npos) << message;
    EXPECT_NE(message.find("'top'"), std::string::npos) << message;
    EXPECT_NE(message.find("'side'"), std::string::npos) << message;
  }
  const double origin[3] = {0, 0, 0};
  EXPECT_THROW(project_to_pixel(world.model.get(), world.data.get(), "front", 128, 128, origin),
               RenderError);
}

TEST(RendererTest, RequestAboveTheOffscreenBufferThrowsNamingBothSizes) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  EXPECT_EQ(renderer.max_width(), 640);
  EXPECT_EQ(renderer.max_height(), 480);
  try {
    renderer.render(world.data.get(), "top", 800, 600);
    FAIL() << "no exception";
  } catch (const RenderError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("800x600"), std::string::npos) << message;
    EXPECT_NE(message.find("640x480"), std::string::npos) << message;
    EXPECT_NE(message.find("'top'"), std::string::npos) << message;
  }
  EXPECT_THROW(renderer.render(world.data.get(), "top", 640, 481), RenderError);
  EXPECT_THROW(renderer.render(world.data.get(), "top", 0, 100), RenderError);
}

class RendererAskedSizeTest : public testing::TestWithParam<Size> {};

TEST_P(RendererAskedSizeTest, AskedSizeAboveTheModelsBufferRendersTheBoxesAtThatSize) {
  // the model's buffer is 640x480; the options ask for more, and the model is left as it was
  const World world(boxes_xml(/*flat=*/true));
  const Size size = GetParam();
  Renderer renderer(world.model.get(), RendererOptions{}.fit_image(size.width, size.height));
  EXPECT_EQ(renderer.max_width(), std::max(640, size.width));
  EXPECT_EQ(renderer.max_height(), std::max(480, size.height));
  EXPECT_EQ(world.model->vis.global.offwidth, 640);
  EXPECT_EQ(world.model->vis.global.offheight, 480);
  const Image image = renderer.render(world.data.get(), "side", size.width, size.height);
  ASSERT_EQ(image.width, size.width);
  ASSERT_EQ(image.height, size.height);
  ASSERT_EQ(image.rgb.size(), 3u * size.width * size.height);
  for (const Box& box : kBoxes) {
    const std::optional<PixelPoint> pixel = project_to_pixel(
        world.model.get(), world.data.get(), "side", size.width, size.height, box.position);
    ASSERT_TRUE(pixel.has_value()) << box.name;
    const std::uint8_t* rgb = pixel_at(image, static_cast<int>(std::floor(pixel->column)),
                                       static_cast<int>(std::floor(pixel->row)));
    for (int channel = 0; channel < 3; ++channel) {
      EXPECT_NEAR(rgb[channel], 255.0 * box.rgb[channel], 12.0)
          << "box " << box.name << " at pixel (" << pixel->column << ", " << pixel->row
          << "), channel " << channel;
    }
  }
  // the floor reaches the bottom row: the picture fills the whole image, not a 640x480 corner
  EXPECT_NEAR(pixel_at(image, size.width / 2, size.height - 1)[0], 255.0 * kFloorGrey, 12.0);
  EXPECT_GT(grey_variance(image), 100.0) << renderer.description();
}

INSTANTIATE_TEST_SUITE_P(Sizes, RendererAskedSizeTest,
                         testing::Values(Size{1280, 720}, Size{1920, 1080}, Size{800, 400}),
                         size_name);

TEST(RendererTest, AskingLessThanTheModelsBufferKeepsIt) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get(), RendererOptions{}.fit_image(320, 240));
  EXPECT_EQ(renderer.max_width(), 640);
  EXPECT_EQ(renderer.max_height(), 480);
  EXPECT_THROW(renderer.render(world.data.get(), "top", 641, 480), RenderError);
}

TEST(RendererTest, RenderAboveTheAskedSizeStillThrowsNamingBothSizes) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get(), RendererOptions{}.fit_image(1280, 720));
  try {
    renderer.render(world.data.get(), "top", 1281, 720);
    FAIL() << "no exception";
  } catch (const RenderError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("1281x720"), std::string::npos) << message;
    EXPECT_NE(message.find("1280x720"), std::string::npos) << message;
  }
}

TEST(RendererTest, AskedSizeTheContextCannotGiveOrNegativeThrowsNamingTheOption) {
  const World world(boxes_xml(/*flat=*/false));
  for (const RendererOptions& options :
       {RendererOptions{.max_image_width = 100000, .max_image_height = 720},
        RendererOptions{.max_image_width = -1}, RendererOptions{.max_image_height = -5}}) {
    try {
      Renderer renderer(world.model.get(), options);
      FAIL() << "no exception for " << options.max_image_width << "x" << options.max_image_height;
    } catch (const RenderError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("RendererOptions::max_image_"), std::string::npos) << message;
    }
  }
  EXPECT_EQ(world.model->vis.global.offwidth, 640);
}

TEST(RendererTest, FitImageOnlyRaisesTheAskedSize) {
  RendererOptions options;
  options.fit_image(1280, 360).fit_image(640, 720);
  EXPECT_EQ(options.max_image_width, 1280);
  EXPECT_EQ(options.max_image_height, 720);
}

TEST(RendererTest, RendererCreatedInOneThreadRendersInAnother) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  const Image here = renderer.render(world.data.get(), "side", 128, 128);
  Image there;
  std::thread worker([&] { there = renderer.render(world.data.get(), "side", 128, 128); });
  worker.join();
  ASSERT_EQ(there.rgb.size(), here.rgb.size());
  EXPECT_EQ(there.rgb, here.rgb);
}

TEST(RendererTest, MovedRendererKeepsRenderingAndMovedFromOneThrows) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer first(world.model.get());
  const Image before = first.render(world.data.get(), "side", 128, 128);
  Renderer second(std::move(first));
  EXPECT_EQ(second.render(world.data.get(), "side", 128, 128).rgb, before.rgb);
  EXPECT_THROW(first.render(world.data.get(), "side", 128, 128), RenderError);  // NOLINT
}

TEST(RendererTest, TwoRenderersInOneThreadDoNotDisturbEachOther) {
  // both share one EGL display: destroying the second must not terminate it under the first
  const World world(boxes_xml(/*flat=*/false));
  Renderer a(world.model.get());
  const Image alone = a.render(world.data.get(), "side", 128, 128);
  {
    Renderer b(world.model.get());
    b.render(world.data.get(), "top", 256, 256);
    EXPECT_EQ(a.render(world.data.get(), "side", 128, 128).rgb, alone.rgb);
  }
  EXPECT_EQ(a.render(world.data.get(), "side", 128, 128).rgb, alone.rgb);
}

// ---------------------------------------------------------------------------------------------

TEST(RendererProjectionTest, FollowsThePinholeModelOfTheCamera) {
  // "down": at (0, 0, 1) looking along world -z, image up = world +y, fovy 90 degrees, so a
  // point at depth 1 and offset 0.5 lands a quarter of the image height from the centre
  const World world(boxes_xml(/*flat=*/true));
  const mjModel* m = world.model.get();
  const mjData* d = world.data.get();
  const double centre[3] = {0, 0, 0};
  const double up[3] = {0, 0.5, 0};
  const double right[3] = {0.5, 0, 0};
  const std::optional<PixelPoint> c = project_to_pixel(m, d, "down", 640, 480, centre);
  const std::optional<PixelPoint> u = project_to_pixel(m, d, "down", 640, 480, up);
  const std::optional<PixelPoint> r = project_to_pixel(m, d, "down", 640, 480, right);
  ASSERT_TRUE(c && u && r);
  EXPECT_NEAR(c->column, 320, 1e-9);
  EXPECT_NEAR(c->row, 240, 1e-9);
  EXPECT_NEAR(u->column, 320, 1e-9);
  EXPECT_NEAR(u->row, 120, 1e-9);
  EXPECT_NEAR(r->column, 440, 1e-9);
  EXPECT_NEAR(r->row, 240, 1e-9);
}

TEST(RendererProjectionTest, PointsBehindTheCameraOrOutsideTheImageHaveNoPixel) {
  const World world(boxes_xml(/*flat=*/true));
  const mjModel* m = world.model.get();
  const mjData* d = world.data.get();
  const double behind[3] = {0, 0, 2};
  const double beside[3] = {1.5, 0, 0};  // 56 degrees off axis, the half-fov is 45
  EXPECT_FALSE(project_to_pixel(m, d, "down", 640, 480, behind).has_value());
  EXPECT_FALSE(project_to_pixel(m, d, "down", 480, 480, beside).has_value());
}

// ---------------------------------------------------------------------------------------------

// the four boxes, each in its own body, on a floor of the world body; an invisible (alpha 0)
// body "ghost" hangs between the "top" camera and the red box; `offsamples` sets multisampling
std::string bodies_xml(int offsamples) {
  std::string xml = R"(
<mujoco>
  <visual>
    <global offwidth="640" offheight="480"/>
    <quality shadowsize="1024" offsamples=")" +
                    std::to_string(offsamples) + R"("/>
  </visual>
  <worldbody>
    <light pos="0.4 -0.4 2" dir="-0.2 0.2 -1" castshadow="true"/>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.5 0.5 0.5 1"/>
    <camera name="top" pos="0 0 1.6"/>
    <camera name="side" pos="1.2 -1.2 0.9" xyaxes="1 1 0 -0.9 0.9 2.4"/>
    <body name="ghost" pos="0.2 0 0.6">
      <geom type="box" size="0.15 0.15 0.01" rgba="1 1 1 0"/>
    </body>
)";
  for (const Box& box : kBoxes) {
    xml += "    <body name=\"" + std::string(box.name) + "\" pos=\"" +
           std::to_string(box.position[0]) + " " + std::to_string(box.position[1]) + " " +
           std::to_string(box.position[2]) +
           "\">\n      <geom type=\"box\" size=\"0.06 0.06 0.06\"" + " rgba=\"" +
           std::to_string(box.rgb[0]) + " " + std::to_string(box.rgb[1]) + " " +
           std::to_string(box.rgb[2]) + " 1\"/>\n    </body>\n";
  }
  xml += "  </worldbody>\n</mujoco>\n";
  return xml;
}

class RendererSegmentationAtSizeTest : public testing::TestWithParam<Size> {};

TEST_P(RendererSegmentationAtSizeTest, ProjectedBoxCentresShowTheBoxBodies) {
  const World world(bodies_xml(/*offsamples=*/0));
  const mjModel* m = world.model.get();
  Renderer renderer(m);
  const Size size = GetParam();
  for (const char* camera : {"top", "side"}) {
    const BodySegmentation segmentation =
        renderer.render_segmentation(world.data.get(), camera, size.width, size.height);
    ASSERT_EQ(segmentation.width, size.width);
    ASSERT_EQ(segmentation.height, size.height);
    ASSERT_EQ(segmentation.body_ids.size(), static_cast<std::size_t>(size.width) * size.height);
    for (const Box& box : kBoxes) {
      const std::optional<PixelPoint> pixel =
          project_to_pixel(m, world.data.get(), camera, size.width, size.height, box.position);
      ASSERT_TRUE(pixel.has_value()) << camera << " " << box.name;
      EXPECT_EQ(segmentation.at(static_cast<int>(pixel->column), static_cast<int>(pixel->row)),
                mj_name2id(m, mjOBJ_BODY, box.name))
          << "camera " << camera << ", box " << box.name << " at pixel (" << pixel->column << ", "
          << pixel->row << ")";
    }
    // the floor between the boxes belongs to the world body
    const double between[3] = {0.15, -0.15, 0};
    const std::optional<PixelPoint> floor =
        project_to_pixel(m, world.data.get(), camera, size.width, size.height, between);
    ASSERT_TRUE(floor.has_value());
    EXPECT_EQ(segmentation.at(static_cast<int>(floor->column), static_cast<int>(floor->row)), 0)
        << camera;
  }
  // the side camera sees past the floor's far edge at the top of the image
  const BodySegmentation side =
      renderer.render_segmentation(world.data.get(), "side", size.width, size.height);
  EXPECT_EQ(side.at(0, 0), kNoBody);
  EXPECT_EQ(side.at(size.width / 2, size.height - 1), 0);
}

INSTANTIATE_TEST_SUITE_P(Sizes, RendererSegmentationAtSizeTest,
                         testing::Values(Size{128, 128}, Size{640, 480}, Size{101, 75}), size_name);

TEST(RendererSegmentationTest, InvisibleGeomsAreSeenThrough) {
  // from "top" the alpha-0 ghost covers the red box; render() does not show it, nor may this
  const World world(bodies_xml(/*offsamples=*/0));
  const mjModel* m = world.model.get();
  Renderer renderer(m);
  const BodySegmentation segmentation =
      renderer.render_segmentation(world.data.get(), "top", 256, 256);
  const int ghost = mj_name2id(m, mjOBJ_BODY, "ghost");
  for (int id : segmentation.body_ids) ASSERT_NE(id, ghost);
}

TEST(RendererSegmentationTest, EdgesAreExactUnderMultisampling) {
  // with 4x multisampling a blended edge colour would decode to a wrong body or throw
  const World plain(bodies_xml(/*offsamples=*/0));
  const World multisampled(bodies_xml(/*offsamples=*/4));
  Renderer plain_renderer(plain.model.get());
  Renderer multisampled_renderer(multisampled.model.get());
  const BodySegmentation expected =
      plain_renderer.render_segmentation(plain.data.get(), "side", 256, 256);
  const BodySegmentation actual =
      multisampled_renderer.render_segmentation(multisampled.data.get(), "side", 256, 256);
  EXPECT_EQ(actual.body_ids, expected.body_ids);
  // and the colour image is still antialiased afterwards: multisampling was restored
  const Image smooth = multisampled_renderer.render(multisampled.data.get(), "side", 256, 256);
  const Image sharp = plain_renderer.render(plain.data.get(), "side", 256, 256);
  EXPECT_GT(mean_abs_difference(smooth, sharp), 0.0);
}

TEST(RendererSegmentationTest, NormalRenderIsTheSameBeforeAndAfter) {
  for (int offsamples : {0, 4}) {
    const World world(bodies_xml(offsamples));
    Renderer renderer(world.model.get());
    const Image before = renderer.render(world.data.get(), "side", 320, 240);
    renderer.render_segmentation(world.data.get(), "side", 320, 240);
    renderer.render_segmentation(world.data.get(), "top", 640, 480);
    const Image after = renderer.render(world.data.get(), "side", 320, 240);
    EXPECT_EQ(after.rgb, before.rgb) << "offsamples " << offsamples;
  }
}

TEST(RendererSegmentationTest, ThrowsLikeRenderAndLeavesTheOutputUnchanged) {
  const World world(bodies_xml(/*offsamples=*/0));
  Renderer renderer(world.model.get());
  BodySegmentation out = renderer.render_segmentation(world.data.get(), "top", 64, 48);
  const BodySegmentation before = out;
  EXPECT_THROW(renderer.render_segmentation_into(world.data.get(), "front", 64, 48, out),
               RenderError);
  EXPECT_THROW(renderer.render_segmentation_into(world.data.get(), "top", 800, 600, out),
               RenderError);
  EXPECT_THROW(renderer.render_segmentation_into(nullptr, "top", 64, 48, out), RenderError);
  EXPECT_EQ(out.body_ids, before.body_ids);
  EXPECT_EQ(out.width, 64);
  EXPECT_THROW(out.at(64, 0), RenderError);
  EXPECT_THROW(out.at(0, -1), RenderError);
}

TEST(RendererSegmentationTest, ClothSkinPixelsBelongToTheNearestBone) {
  // a 5x5 cloth composite (rendered as a skin; its capsules are in hidden group 3) flat on the
  // floor, seen at a slant: the pixel of each bone's body shows that body
  const World world(R"(
<mujoco>
  <visual><global offwidth="640" offheight="480"/><quality offsamples="0"/></visual>
  <worldbody>
    <geom name="floor" type="plane" size="2 2 0.1" rgba="0.5 0.5 0.5 1"/>
    <camera name="slant" pos="0 -0.5 0.5" xyaxes="1 0 0 0 0.7 0.7"/>
    <body name="clothB2_2" pos="0 0 0.01">
      <freejoint/>
      <composite type="cloth" count="5 5 1" spacing="0.05" prefix="cloth">
        <geom type="capsule" size="0.01 0.003" group="3"/>
        <skin rgba="0.5 0.78 1 1" inflate="0.003" subgrid="2"/>
      </composite>
    </body>
  </worldbody>
</mujoco>)");
  const mjModel* m = world.model.get();
  ASSERT_EQ(m->nskin, 1);
  Renderer renderer(m);
  for (const Size size : {Size{640, 480}, Size{256, 256}}) {
    const BodySegmentation segmentation =
        renderer.render_segmentation(world.data.get(), "slant", size.width, size.height);
    // the corner bones' pixels lie on the skin's edge; the inner 3x3 must match exactly
    for (int i = 1; i <= 3; ++i) {
      for (int j = 1; j <= 3; ++j) {
        const std::string name = "clothB" + std::to_string(i) + "_" + std::to_string(j);
        const int body = mj_name2id(m, mjOBJ_BODY, name.c_str());
        ASSERT_GE(body, 0) << name;
        const std::optional<PixelPoint> pixel = project_to_pixel(
            m, world.data.get(), "slant", size.width, size.height, world.data->xpos + 3 * body);
        ASSERT_TRUE(pixel.has_value()) << name;
        EXPECT_EQ(segmentation.at(static_cast<int>(pixel->column), static_cast<int>(pixel->row)),
                  body)
            << name << " at pixel (" << pixel->column << ", " << pixel->row << ") of " << size.width
            << "x" << size.height;
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------

TEST(RendererEglPlatformTest, SurfacelessAndDeviceEachWorkAndRenderTheSameImage) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer surfaceless(world.model.get(), {.egl_platform = EglPlatform::kSurfaceless});
  Renderer device(world.model.get(), {.egl_platform = EglPlatform::kDevice});
  EXPECT_EQ(surfaceless.egl_platform(), EglPlatform::kSurfaceless);
  EXPECT_EQ(device.egl_platform(), EglPlatform::kDevice);
  EXPECT_FALSE(surfaceless.gl_renderer().empty());
  EXPECT_FALSE(device.gl_renderer().empty());
  const Image a = surfaceless.render(world.data.get(), "side", 256, 256);
  const Image b = device.render(world.data.get(), "side", 256, 256);
  EXPECT_GT(grey_variance(b), 100.0);
  EXPECT_LT(mean_abs_difference(a, b), 1.0)
      << surfaceless.description() << " vs " << device.description();
}

TEST(RendererEglPlatformTest, AutoPicksAConcretePlatform) {
  const ScopedEnvironment unset("TRA_EGL_PLATFORM", nullptr);
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  EXPECT_NE(renderer.egl_platform(), EglPlatform::kAuto);
  EXPECT_FALSE(renderer.gl_renderer().empty());
  RecordProperty("egl", renderer.description());
}

TEST(RendererEglPlatformTest, EnvironmentChoosesThePlatformWhenTheOptionIsAuto) {
  const World world(boxes_xml(/*flat=*/false));
  {
    const ScopedEnvironment env("TRA_EGL_PLATFORM", "device");
    EXPECT_EQ(Renderer(world.model.get()).egl_platform(), EglPlatform::kDevice);
  }
  {
    const ScopedEnvironment env("TRA_EGL_PLATFORM", "surfaceless");
    EXPECT_EQ(Renderer(world.model.get()).egl_platform(), EglPlatform::kSurfaceless);
  }
}

TEST(RendererEglPlatformTest, ExplicitOptionBeatsTheEnvironment) {
  const ScopedEnvironment env("TRA_EGL_PLATFORM", "device");
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get(), {.egl_platform = EglPlatform::kSurfaceless});
  EXPECT_EQ(renderer.egl_platform(), EglPlatform::kSurfaceless);
}

TEST(RendererEglPlatformTest, InvalidEnvironmentValueThrowsNamingTheValue) {
  const ScopedEnvironment env("TRA_EGL_PLATFORM", "vulkan");
  const World world(boxes_xml(/*flat=*/false));
  try {
    Renderer renderer(world.model.get());
    FAIL() << "no exception";
  } catch (const RenderError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'vulkan'"), std::string::npos) << message;
    EXPECT_NE(message.find("TRA_EGL_PLATFORM"), std::string::npos) << message;
  }
}

TEST(RendererEglPlatformTest, NamesParseBackToTheirPlatform) {
  for (EglPlatform p : {EglPlatform::kAuto, EglPlatform::kSurfaceless, EglPlatform::kDevice}) {
    EXPECT_EQ(parse_egl_platform(to_string(p)), p);
  }
  EXPECT_THROW(parse_egl_platform("Surfaceless"), RenderError);
}

// ---------------------------------------------------------------------------------------------

TEST(RendererPngTest, RenderedFrameSurvivesARoundTrip) {
  const World world(boxes_xml(/*flat=*/false));
  Renderer renderer(world.model.get());
  const Image image = renderer.render(world.data.get(), "side", 640, 480);
  const std::string path = temp_path("side.png");
  write_png(image, path);
  const Image back = read_png(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.width, 640);
  EXPECT_EQ(back.height, 480);
  EXPECT_EQ(back.rgb, image.rgb);
}

TEST(RendererPngTest, PixelOrderIsPreserved) {
  // a 2x1 image: red on the left, blue on the right
  const Image image{2, 1, {255, 0, 0, 0, 0, 255}};
  const std::string path = temp_path("order.png");
  write_png(image, path);
  const Image back = read_png(path);
  std::filesystem::remove(path);
  EXPECT_EQ(back.rgb, image.rgb);
}

TEST(RendererPngTest, FailuresThrowNamingThePath) {
  const std::string missing_dir = temp_path("no_such_dir") + "/frame.png";
  const Image image{1, 1, {1, 2, 3}};
  try {
    write_png(image, missing_dir);
    FAIL() << "no exception";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  try {
    read_png(missing_dir);
    FAIL() << "no exception";
  } catch (const RenderError& e) {
    EXPECT_NE(std::string(e.what()).find(missing_dir), std::string::npos) << e.what();
  }
  const Image malformed{2, 2, {1, 2, 3}};
  EXPECT_THROW(write_png(malformed, temp_path("malformed.png")), RenderError);
}

}  // namespace
}  // namespace tra::sim
