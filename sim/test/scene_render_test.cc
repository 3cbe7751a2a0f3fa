// Renders every scene through the over-shoulder and wrist cameras and checks that what the
// images show agrees with where the simulator puts things.

#include <gtest/gtest.h>

#include "image_test_util.h"
#include <mujoco/mujoco.h>

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <ostream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "sim/physics/world.h"
#include "sim/render/image.h"
#include "sim/render/renderer.h"
#include "sim/scene/scene.h"

namespace tra::sim {
namespace {

using test::grey_variance;
using test::pixel_at;

const std::string kScenes[] = {"empty", "drawer", "task_generalization", "semantic_generalization",
                               "dependency"};
const std::uint64_t kSeeds[] = {0, 1, 2};

struct Size {
  int width;
  int height;
};
const Size kSizes[] = {{256, 256}, {640, 480}};

constexpr const char* kCamera = "over_shoulder";
// half the side of the window searched around a projected point, pixels (5x5)
constexpr int kWindowHalf = 2;

struct DataDeleter {
  void operator()(mjData* d) const { mj_deleteData(d); }
};
using DataPtr = std::unique_ptr<mjData, DataDeleter>;

using Rgb = std::array<double, 3>;

std::string body_name(const mjModel* m, int body) {
  if (body == kNoBody) return "(none)";
  const char* name = mj_id2name(m, mjOBJ_BODY, body);
  if (name != nullptr) return name;
  return body == 0 ? std::string("world") : std::string("#").append(std::to_string(body));
}

int body_id(const mjModel* m, const std::string& name) {
  const int id = mj_name2id(m, mjOBJ_BODY, name.c_str());
  EXPECT_GE(id, 0) << "no body '" << name << "'";
  return id;
}

// the bodies that make up an object: NAME, or every NAMEB<r>_<c> of a cloth
std::set<int> object_bodies(const mjModel* m, const SceneObject& object) {
  if (object.kind != ObjectKind::kCloth) return {body_id(m, object.name)};
  std::set<int> bodies;
  const std::string prefix = object.name + "B";
  for (int b = 0; b < m->nbody; ++b) {
    if (body_name(m, b).rfind(prefix, 0) == 0) bodies.insert(b);
  }
  EXPECT_EQ(static_cast<int>(bodies.size()), object.cloth_count[0] * object.cloth_count[1])
      << object.name;
  return bodies;
}

// Moves an object's bodies by dx along the world x through the joints that attach them to the
// world: a free joint (a rigid object, a hinged cloth's root) or an x slide (each particle of a
// particle cloth).
void shift_along_world_x(const mjModel* m, mjData* d, const std::set<int>& bodies, double dx) {
  int shifted = 0;
  for (int body : bodies) {
    if (m->body_parentid[body] != 0) continue;
    for (int k = 0; k < m->body_jntnum[body]; ++k) {
      const int j = m->body_jntadr[body] + k;
      const bool along_x = m->jnt_type[j] == mjJNT_SLIDE && m->jnt_axis[3 * j] == 1.0;
      if (m->jnt_type[j] == mjJNT_FREE || along_x) {
        d->qpos[m->jnt_qposadr[j]] += dx;
        ++shifted;
      }
    }
  }
  EXPECT_GT(shifted, 0) << "no free joint or x slide attaches these bodies to the world";
}

// the body whose position stands for a cloth: its centre element
std::string cloth_centre(const SceneObject& object) {
  return object.name + "B" + std::to_string((object.cloth_count[0] - 1) / 2) + "_" +
         std::to_string((object.cloth_count[1] - 1) / 2);
}

// a point on the object's visible surface, or whose ray from above meets the object first: the
// grasp site of a rigid object, the centre element of a cloth, else the body's origin (the
// centre of a plate's or bowl's underside, which its own top or rim hides)
std::array<double, 3> object_point(const mjModel* m, const mjData* d, const SceneObject& object) {
  const mjtNum* p = nullptr;
  const int site = mj_name2id(m, mjOBJ_SITE, (object.name + "_grasp").c_str());
  if (object.kind == ObjectKind::kRigid && site >= 0) {
    p = d->site_xpos + 3 * site;
  } else if (object.kind == ObjectKind::kCloth) {
    p = d->xpos + 3 * body_id(m, cloth_centre(object));
  } else {
    p = d->xpos + 3 * body_id(m, object.name);
  }
  return {p[0], p[1], p[2]};
}

struct Hit {
  bool found = false;
  int column = 0;
  int row = 0;
};

// the pixel of `bodies` in the window around `pixel` nearest its centre
Hit find_in_window(const BodySegmentation& seg, const PixelPoint& pixel,
                   const std::set<int>& bodies) {
  const int c0 = static_cast<int>(std::floor(pixel.column));
  const int r0 = static_cast<int>(std::floor(pixel.row));
  Hit best;
  int best_distance = 0;
  for (int r = std::max(0, r0 - kWindowHalf); r <= std::min(seg.height - 1, r0 + kWindowHalf);
       ++r) {
    for (int c = std::max(0, c0 - kWindowHalf); c <= std::min(seg.width - 1, c0 + kWindowHalf);
         ++c) {
      const int distance = (c - c0) * (c - c0) + (r - r0) * (r - r0);
      if (bodies.count(seg.at(c, r)) > 0 && (!best.found || distance < best_distance)) {
        best = {true, c, r};
        best_distance = distance;
      }
    }
  }
  return best;
}

// the bodies seen in the window, for failure messages
std::string window_text(const mjModel* m, const BodySegmentation& seg, const PixelPoint& pixel) {
  const int c0 = static_cast<int>(std::floor(pixel.column));
  const int r0 = static_cast<int>(std::floor(pixel.row));
  std::set<int> seen;
  for (int r = std::max(0, r0 - kWindowHalf); r <= std::min(seg.height - 1, r0 + kWindowHalf);
       ++r) {
    for (int c = std::max(0, c0 - kWindowHalf); c <= std::min(seg.width - 1, c0 + kWindowHalf);
         ++c) {
      seen.insert(seg.at(c, r));
    }
  }
  std::ostringstream text;
  text << "pixel (" << pixel.column << ", " << pixel.row << ") of " << seg.width << "x"
       << seg.height << " shows:";
  for (int body : seen) text << " " << body_name(m, body);
  return text.str();
}

// the mean colour of a texture, 0..1
Rgb texture_mean(const mjModel* m, int texture) {
  const int texels = m->tex_width[texture] * m->tex_height[texture];
  const std::uint8_t* rgb = m->tex_rgb + m->tex_adr[texture];
  Rgb sum{0, 0, 0};
  for (int i = 0; i < texels; ++i) {
    for (int k = 0; k < 3; ++k) sum[k] += rgb[3 * i + k];
  }
  for (double& v : sum) v /= 255.0 * texels;
  return sum;
}

// what colour a material shows: its rgba times its texture's mean colour
Rgb material_colour(const mjModel* m, int material) {
  Rgb colour{m->mat_rgba[4 * material], m->mat_rgba[4 * material + 1],
             m->mat_rgba[4 * material + 2]};
  if (m->mat_texid[material] >= 0) {
    const Rgb texture = texture_mean(m, m->mat_texid[material]);
    for (int k = 0; k < 3; ++k) colour[k] *= texture[k];
  }
  return colour;
}

// a geom's colour as MuJoCo draws it: a material overrides the default geom rgba
Rgb geom_colour(const mjModel* m, int geom) {
  const float* rgba = m->geom_rgba + 4 * geom;
  const bool default_rgba = rgba[0] == 0.5f && rgba[1] == 0.5f && rgba[2] == 0.5f;
  if (m->geom_matid[geom] >= 0 && default_rgba) return material_colour(m, m->geom_matid[geom]);
  return {rgba[0], rgba[1], rgba[2]};
}

// the colours an object can show: its visible geoms (groups 0-2, as rendered by default), or
// its skin for a cloth
std::vector<Rgb> object_colours(const mjModel* m, const SceneObject& object) {
  std::vector<Rgb> colours;
  if (object.kind == ObjectKind::kCloth) {
    const int skin = mj_name2id(m, mjOBJ_SKIN, (object.name + "Skin").c_str());
    EXPECT_GE(skin, 0) << "no skin '" << object.name << "Skin'";
    if (skin < 0) return colours;
    if (m->skin_matid[skin] >= 0) return {material_colour(m, m->skin_matid[skin])};
    return {{m->skin_rgba[4 * skin], m->skin_rgba[4 * skin + 1], m->skin_rgba[4 * skin + 2]}};
  }
  const int body = body_id(m, object.name);
  for (int g = 0; g < m->ngeom; ++g) {
    if (m->geom_bodyid[g] == body && m->geom_group[g] < 3 && m->geom_rgba[4 * g + 3] > 0) {
      colours.push_back(geom_colour(m, g));
    }
  }
  return colours;
}

// colour with its brightness divided out: (r, g, b) / (r + g + b)
Rgb chromaticity(const Rgb& rgb) {
  const double sum = rgb[0] + rgb[1] + rgb[2];
  if (sum <= 0) return {1.0 / 3, 1.0 / 3, 1.0 / 3};
  return {rgb[0] / sum, rgb[1] / sum, rgb[2] / sum};
}

double chroma_distance(const Rgb& a, const Rgb& b) {
  const Rgb ca = chromaticity(a);
  const Rgb cb = chromaticity(b);
  return std::sqrt((ca[0] - cb[0]) * (ca[0] - cb[0]) + (ca[1] - cb[1]) * (ca[1] - cb[1]) +
                   (ca[2] - cb[2]) * (ca[2] - cb[2]));
}

// the most light a surface can get, as a factor on its colour: every light's ambient and
// diffuse (red channel; the scenes' lights are white) shining on it head on
double max_light_gain(const mjModel* m) {
  double gain = m->vis.headlight.ambient[0] + m->vis.headlight.diffuse[0];
  for (int i = 0; i < m->nlight; ++i) gain += m->light_ambient[3 * i] + m->light_diffuse[3 * i];
  return gain;
}

// how far `seen` is from `colour` drawn at some brightness up to `max_gain`: shading scales all
// three channels, and a bright light clips them at 1 (the banana's tip renders (1, 1, 0.69))
double shaded_distance(const Rgb& seen, const Rgb& colour, double max_gain) {
  double best = 1;
  for (double gain = 0.1; gain <= max_gain + 1e-9; gain += 0.05) {
    const Rgb shaded{std::min(1.0, gain * colour[0]), std::min(1.0, gain * colour[1]),
                     std::min(1.0, gain * colour[2])};
    best = std::min(best, chroma_distance(seen, shaded));
  }
  return best;
}

Rgb pixel_colour(const Image& image, int column, int row) {
  const std::uint8_t* p = test::pixel_at(image, column, row);
  return {p[0] / 255.0, p[1] / 255.0, p[2] / 255.0};
}


std::size_t distinct_colours(const Image& image) {
  std::set<std::uint32_t> colours;
  for (std::size_t i = 0; i + 2 < image.rgb.size(); i += 3) {
    colours.insert(image.rgb[i] | image.rgb[i + 1] << 8 | image.rgb[i + 2] << 16);
  }
  return colours.size();
}

// the arm's bodies: base_link and everything below it
std::set<int> arm_bodies(const mjModel* m) {
  const int base = body_id(m, "base_link");
  std::set<int> arm;
  for (int b = 0; b < m->nbody; ++b) {
    for (int a = b; a > 0; a = m->body_parentid[a]) {
      if (a == base) {
        arm.insert(b);
        break;
      }
    }
  }
  return arm;
}

// objects that should be seen from above: movable and not shut in a drawer
std::vector<SceneObject> visible_objects(const Scene& scene) {
  std::vector<SceneObject> objects;
  for (const SceneObject& o : scene.objects) {
    if (o.movable() && !o.in) objects.push_back(o);
  }
  return objects;
}

class SceneRenderTest : public testing::TestWithParam<std::string> {
 protected:
  SceneRenderTest() : world_(load_scene(GetParam())), renderer_(world_.model()) {}

  const mjModel* model() const { return world_.model(); }

  World world_;
  Renderer renderer_;
};

TEST_P(SceneRenderTest, OverShoulderFrameIsNotBlank) {
  for (const std::uint64_t seed : kSeeds) {
    world_.reset(seed);
    for (const Size size : kSizes) {
      const Image image = renderer_.render(world_.data(), kCamera, size.width, size.height);
      EXPECT_GT(grey_variance(image), 200.0)
          << "seed " << seed << ", " << size.width << "x" << size.height;
      EXPECT_GT(distinct_colours(image), 100u)
          << "seed " << seed << ", " << size.width << "x" << size.height;
    }
  }
}

TEST_P(SceneRenderTest, EveryObjectIsSeenWhereTheSimulatorPutsIt) {
  const mjModel* m = model();
  for (const std::uint64_t seed : kSeeds) {
    world_.reset(seed);
    for (const Size size : kSizes) {
      const BodySegmentation seg =
          renderer_.render_segmentation(world_.data(), kCamera, size.width, size.height);
      for (const SceneObject& object : world_.scene().objects) {
        if (!object.movable()) continue;
        const std::array<double, 3> point = object_point(m, world_.data(), object);
        const std::optional<PixelPoint> pixel =
            project_to_pixel(m, world_.data(), kCamera, size.width, size.height, point.data());
        ASSERT_TRUE(pixel.has_value())
            << object.name << " is out of the camera's view, seed " << seed;
        const Hit hit = find_in_window(seg, *pixel, object_bodies(m, object));
        if (object.in) {
          // shut in a closed drawer: the cabinet or the drawer's front hides it
          EXPECT_FALSE(hit.found) << object.name << " in " << *object.in << ", seed " << seed
                                  << ": " << window_text(m, seg, *pixel);
        } else {
          EXPECT_TRUE(hit.found) << object.name << ", seed " << seed << ": "
                                 << window_text(m, seg, *pixel);
        }
      }
    }
  }
}

TEST_P(SceneRenderTest, ColourAtEachObjectIsTheObjectsNotTheTables) {
  const mjModel* m = model();
  const int table = mj_name2id(m, mjOBJ_GEOM, "table");
  ASSERT_GE(table, 0);
  const Rgb table_colour = geom_colour(m, table);
  const double max_gain = max_light_gain(m);
  for (const std::uint64_t seed : kSeeds) {
    world_.reset(seed);
    for (const Size size : kSizes) {
      const Image image = renderer_.render(world_.data(), kCamera, size.width, size.height);
      const BodySegmentation seg =
          renderer_.render_segmentation(world_.data(), kCamera, size.width, size.height);
      for (const SceneObject& object : visible_objects(world_.scene())) {
        const std::vector<Rgb> colours = object_colours(m, object);
        ASSERT_FALSE(colours.empty()) << object.name << " has no visible geom";
        // an object the table's hue (none today, the nearest are the grey spoon and white plate
        // tops, ~0.09 away) cannot be told from it by colour
        double nearest_to_table = 1;
        for (const Rgb& c : colours) {
          nearest_to_table = std::min(nearest_to_table, chroma_distance(c, table_colour));
        }
        if (nearest_to_table < 0.04) continue;
        const std::array<double, 3> point = object_point(m, world_.data(), object);
        const std::optional<PixelPoint> pixel =
            project_to_pixel(m, world_.data(), kCamera, size.width, size.height, point.data());
        ASSERT_TRUE(pixel.has_value()) << object.name;
        const Hit hit = find_in_window(seg, *pixel, object_bodies(m, object));
        ASSERT_TRUE(hit.found) << object.name << ", seed " << seed;
        const Rgb seen = pixel_colour(image, hit.column, hit.row);
        double to_object = 1;
        for (const Rgb& c : colours) {
          to_object = std::min(to_object, shaded_distance(seen, c, max_gain));
        }
        EXPECT_LT(to_object, shaded_distance(seen, table_colour, max_gain))
            << object.name << ", seed " << seed << ", " << size.width << "x" << size.height
            << ": pixel (" << hit.column << ", " << hit.row << ") is rgb (" << seen[0] << ", "
            << seen[1] << ", " << seen[2] << ")";
      }
    }
  }
}

TEST_P(SceneRenderTest, ObjectMovedAlongWorldXMovesInTheImage) {
  const mjModel* m = model();
  world_.reset(0);
  const DataPtr moved(mj_makeData(m));
  for (const Size size : kSizes) {
    const BodySegmentation before =
        renderer_.render_segmentation(world_.data(), kCamera, size.width, size.height);
    for (const SceneObject& object : visible_objects(world_.scene())) {
      mj_copyData(moved.get(), m, world_.data());
      shift_along_world_x(m, moved.get(), object_bodies(m, object), 0.05);
      mj_forward(m, moved.get());
      const BodySegmentation after =
          renderer_.render_segmentation(moved.get(), kCamera, size.width, size.height);

      const std::array<double, 3> p0 = object_point(m, world_.data(), object);
      const std::array<double, 3> p1 = object_point(m, moved.get(), object);
      // 1e-6: after mj_step the positions lag the integrated qpos by one substep
      ASSERT_NEAR(p1[0] - p0[0], 0.05, 1e-6) << object.name;
      const std::optional<PixelPoint> q0 =
          project_to_pixel(m, world_.data(), kCamera, size.width, size.height, p0.data());
      const std::optional<PixelPoint> q1 =
          project_to_pixel(m, moved.get(), kCamera, size.width, size.height, p1.data());
      ASSERT_TRUE(q0 && q1) << object.name;
      const double shift_column = q1->column - q0->column;
      const double shift_row = q1->row - q0->row;
      EXPECT_GT(std::hypot(shift_column, shift_row), 0.02 * size.width) << object.name;
      const std::set<int> bodies = object_bodies(m, object);
      EXPECT_TRUE(find_in_window(after, *q1, bodies).found)
          << object.name << " moved: " << window_text(m, after, *q1);

      // the object's pixels move with it: their centroid shifts as its point does
      const auto centroid = [&bodies](const BodySegmentation& seg) {
        double columns = 0, rows = 0, count = 0;
        for (int r = 0; r < seg.height; ++r) {
          for (int c = 0; c < seg.width; ++c) {
            if (bodies.count(seg.at(c, r)) > 0) {
              columns += c;
              rows += r;
              ++count;
            }
          }
        }
        return PixelPoint{columns / count, rows / count};
      };
      const PixelPoint c0 = centroid(before);
      const PixelPoint c1 = centroid(after);
      const double error =
          std::hypot(c1.column - c0.column - shift_column, c1.row - c0.row - shift_row);
      EXPECT_LT(error, 0.35 * std::hypot(shift_column, shift_row) + 2.0)
          << object.name << ", " << size.width << "x" << size.height << ": pixels moved ("
          << c1.column - c0.column << ", " << c1.row - c0.row << "), its point (" << shift_column
          << ", " << shift_row << ")";
    }
  }
}

TEST_P(SceneRenderTest, WristFrameIsNotBlankAndSeesBeyondTheArm) {
  const mjModel* m = model();
  const std::set<int> arm = arm_bodies(m);
  world_.reset(0);
  const Image image = renderer_.render(world_.data(), "wrist", 320, 240);
  EXPECT_GT(grey_variance(image), 200.0);
  EXPECT_GT(distinct_colours(image), 100u);
  const BodySegmentation seg = renderer_.render_segmentation(world_.data(), "wrist", 320, 240);
  const auto not_arm = std::count_if(seg.body_ids.begin(), seg.body_ids.end(),
                                     [&](int b) { return b != kNoBody && arm.count(b) == 0; });
  EXPECT_GT(not_arm, static_cast<long>(seg.body_ids.size() / 4));
}

// the scenes with a rigid object on the table (all but `empty`)
class SceneWithObjectsRenderTest : public SceneRenderTest {};

TEST_P(SceneWithObjectsRenderTest, ObjectJustBelowTheOpenGripperFillsTheWristImageCentre) {
  const mjModel* m = model();
  const Scene& scene = world_.scene();
  const auto rigid = std::find_if(scene.objects.begin(), scene.objects.end(), [](const auto& o) {
    return o.kind == ObjectKind::kRigid && !o.in;
  });
  ASSERT_NE(rigid, scene.objects.end()) << "no rigid object on the table";
  world_.reset(0);
  // bring the end-effector 4 cm above the grasp point, gripper open and pointing down
  Eigen::Vector3d target = world_.site_position(rigid->name + "_grasp");
  target.z() += 0.04;
  for (int step = 0; step < 20 && (target - world_.ee_position()).norm() > 0.005; ++step) {
    const Eigen::Vector3d delta = target - world_.ee_position();
    Action action{};
    for (int k = 0; k < 3; ++k) action[k] = std::clamp(delta[k], -0.05, 0.05);
    action[6] = 1.0;
    world_.step(action);
  }
  ASSERT_LT((target - world_.ee_position()).norm(), 0.01);

  // the wrist camera looks past the fingertips, so the grasp point shows in the image's upper
  // middle: within its central half, and the object is what the central half shows most,
  // besides the arm and the table
  const int width = 320;
  const int height = 240;
  const mjData* d = world_.data();
  const BodySegmentation seg = renderer_.render_segmentation(d, "wrist", width, height);
  const int object = body_id(m, rigid->name);
  const Eigen::Vector3d grasp = world_.site_position(rigid->name + "_grasp");
  const std::optional<PixelPoint> pixel =
      project_to_pixel(m, d, "wrist", width, height, grasp.data());
  ASSERT_TRUE(pixel.has_value()) << rigid->name << " is out of the wrist camera's view";
  EXPECT_LT(std::abs(pixel->column - width / 2.0), width / 4.0) << rigid->name;
  EXPECT_LT(std::abs(pixel->row - height / 2.0), height / 4.0) << rigid->name;
  EXPECT_TRUE(find_in_window(seg, *pixel, {object}).found) << window_text(m, seg, *pixel);

  const std::set<int> arm = arm_bodies(m);
  std::map<int, int> counts;
  for (int r = height / 4; r < 3 * height / 4; ++r) {
    for (int c = width / 4; c < 3 * width / 4; ++c) {
      const int body = seg.at(c, r);
      if (body > 0 && arm.count(body) == 0) ++counts[body];
    }
  }
  const auto most =
      std::max_element(counts.begin(), counts.end(),
                       [](const auto& a, const auto& b) { return a.second < b.second; });
  ASSERT_NE(most, counts.end()) << "the wrist camera's centre shows only the arm and the table";
  EXPECT_EQ(most->first, object) << "the centre shows mostly " << body_name(m, most->first);
  EXPECT_GT(most->second, width * height / 4 / 50)
      << rigid->name << " covers " << most->second << " pixels of the central half";
}

std::string scene_name(const testing::TestParamInfo<std::string>& info) { return info.param; }

INSTANTIATE_TEST_SUITE_P(Scenes, SceneRenderTest, testing::ValuesIn(kScenes), scene_name);
INSTANTIATE_TEST_SUITE_P(Scenes, SceneWithObjectsRenderTest,
                         testing::Values("drawer", "task_generalization", "semantic_generalization",
                                         "dependency"),
                         scene_name);

}  // namespace
}  // namespace tra::sim
