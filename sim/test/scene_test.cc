#include "sim/scene/scene.h"

#include <cmath>
#include <fstream>
#include <set>

#include <gtest/gtest.h>

#include "sim/base/error.h"
#include "sim/physics/world.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"

namespace tra::sim {
namespace {

const std::vector<std::string> kScenes = {"drawer", "task_generalization",
                                          "semantic_generalization", "dependency"};

class EveryScene : public ::testing::TestWithParam<std::string> {};

TEST_P(EveryScene, ResetsWithinTheDeclaredRangesWithObjectsApartAndAtRest) {
  World world(load_scene(GetParam()));
  for (std::uint64_t seed : {0, 1, 2, 3}) {
    world.reset(seed);
    std::vector<const SceneObject*> independent;
    for (const auto& o : world.scene().objects) {
      if (!o.movable()) continue;
      const Eigen::Vector3d p = world.object_pose(o.name).position_m;
      EXPECT_GT(p.z(), -0.09) << o.name << " fell off the table, seed " << seed;
      if (o.on || o.in) continue;
      independent.push_back(&o);
      constexpr double kSettleSlack = 0.01;
      EXPECT_GE(p.x(), o.start.x_m.lo - kSettleSlack) << o.name << " seed " << seed;
      EXPECT_LE(p.x(), o.start.x_m.hi + kSettleSlack) << o.name << " seed " << seed;
      EXPECT_GE(p.y(), o.start.y_m.lo - kSettleSlack) << o.name << " seed " << seed;
      EXPECT_LE(p.y(), o.start.y_m.hi + kSettleSlack) << o.name << " seed " << seed;
    }
    for (std::size_t i = 0; i < independent.size(); ++i) {
      for (std::size_t j = i + 1; j < independent.size(); ++j) {
        const auto& a = *independent[i];
        const auto& b = *independent[j];
        const double d = (world.object_pose(a.name).position_m - world.object_pose(b.name).position_m)
                             .head<2>()
                             .norm();
        EXPECT_GE(d, a.radius_m + b.radius_m - 0.01) << a.name << " / " << b.name << " seed " << seed;
      }
    }
    double fastest = 0;
    for (int i = 0; i < world.model()->nv; ++i) fastest = std::max(fastest, std::abs(world.data()->qvel[i]));
    EXPECT_LT(fastest, 0.5) << "still moving after settling, seed " << seed;
  }
}

TEST_P(EveryScene, ObjectsStartOnOrInTheirParents) {
  World world(load_scene(GetParam()));
  for (std::uint64_t seed = 0; seed < 10; ++seed) {
    world.reset(seed);
    for (const auto& o : world.scene().objects) {
      if (!o.on && !o.in) continue;
      Task task;
      task.id = "start";
      task.scene = world.scene().name;
      task.success.type = o.on ? Predicate::Type::kOn : Predicate::Type::kInside;
      task.success.object = o.name;
      task.success.target = o.on ? *o.on : *o.in;
      std::string why;
      EXPECT_TRUE(goal_holds(task.success, world, start_positions(world), &why))
          << task.success.describe() << " does not hold at the start, seed " << seed << ": " << why;
    }
  }
}

TEST_P(EveryScene, GraspPointsAndPlacesAreInsideTheWorkspace) {
  World world(load_scene(GetParam()));
  const Workspace& box = world.options().workspace;
  constexpr double kMargin = 0.01;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    world.reset(seed);
    for (const auto& o : world.scene().objects) {
      if (o.in) continue;  // inside a closed drawer: reachable once it is open
      std::string site;
      if (o.kind == ObjectKind::kRigid) site = o.name + "_grasp";
      if (o.kind == ObjectKind::kContainer || o.kind == ObjectKind::kSurface) site = o.name + "_region";
      if (site.empty()) continue;
      const Eigen::Vector3d p = world.site_position(site);
      EXPECT_TRUE(p.x() >= box.lo.x() + kMargin && p.x() <= box.hi.x() - kMargin &&
                  p.y() >= box.lo.y() + kMargin && p.y() <= box.hi.y() - kMargin)
          << site << " at " << p.transpose() << ", seed " << seed;
    }
  }
}

TEST_P(EveryScene, SampledStartsDoNotInterpenetrate) {
  WorldOptions no_settling;
  no_settling.settle_s = 0.0;
  World world(load_scene(GetParam()), no_settling);
  const mjModel* m = world.model();
  // map the root bodies of every movable object (the object's body, or each element of a
  // cloth: one root for a hinged cloth, one per particle for a particle grid) to the object
  std::map<int, std::string> root_of;
  for (const auto& o : world.scene().objects) {
    if (!o.movable()) continue;
    std::vector<std::string> bodies;
    if (o.kind == ObjectKind::kCloth) {
      for (int r = 0; r < o.cloth_count[0]; ++r) {
        for (int c = 0; c < o.cloth_count[1]; ++c) {
          bodies.push_back(o.name + "B" + std::to_string(r) + "_" + std::to_string(c));
        }
      }
    } else {
      bodies.push_back(o.name);
    }
    for (const std::string& name : bodies) {
      const int body = mj_name2id(m, mjOBJ_BODY, name.c_str());
      ASSERT_GE(body, 0) << name;
      root_of[m->body_rootid[body]] = o.name;
    }
  }
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    world.reset(seed);
    const mjData* d = world.data();
    for (int i = 0; i < d->ncon; ++i) {
      const mjContact& c = d->contact[i];
      const auto a = root_of.find(m->body_rootid[m->geom_bodyid[c.geom1]]);
      const auto b = root_of.find(m->body_rootid[m->geom_bodyid[c.geom2]]);
      if (a == root_of.end() || b == root_of.end() || a->second == b->second) continue;
      const auto& oa = world.scene().object(a->second);
      const auto& ob = world.scene().object(b->second);
      if (oa.on == ob.name || ob.on == oa.name) continue;  // resting on its parent by design
      EXPECT_GT(c.dist, -0.002) << a->second << " and " << b->second
                                << " start inside each other, seed " << seed;
    }
  }
}

TEST_P(EveryScene, DifferentSeedsGiveDifferentStarts) {
  World world(load_scene(GetParam()));
  world.reset(10);
  const WorldState a = world.save_state();
  world.reset(11);
  EXPECT_NE(a, world.save_state());
  world.reset(10);
  EXPECT_EQ(a.values.size(), world.save_state().values.size());
  // the step and seed fields aside, the same seed gives the same start bit for bit
  EXPECT_EQ(a, world.save_state());
}

TEST_P(EveryScene, SameSeedAndActionsGiveBitIdenticalStates) {
  const Scene scene = load_scene(GetParam());
  const Task task = load_tasks(scene).front();
  World first(scene), second(scene);
  first.reset(7, task.start);
  second.reset(7, task.start);
  ScriptedExpert expert(task.expert);
  std::vector<Action> actions;
  for (int i = 0; i < 25 && !expert.finished(); ++i) {
    const Action a = expert.act(first);
    actions.push_back(a);
    first.step(a);
    second.step(a);
    ASSERT_EQ(first.save_state(), second.save_state()) << "diverged at step " << i;
  }
  // replaying the recorded actions from the same start reproduces the trajectory
  const WorldState end = first.save_state();
  first.reset(7, task.start);
  for (const auto& a : actions) first.step(a);
  EXPECT_EQ(first.save_state(), end);
}

INSTANTIATE_TEST_SUITE_P(Scenes, EveryScene, ::testing::ValuesIn(kScenes));

// The fold cloth is a particle grid: it has no root to move, so placing it lays out every element.
TEST(ParticleClothTest, PlacingTheClothLaysOutItsWholeGridTurnedAboutItsCentroid) {
  World world(load_scene("task_generalization"));
  world.reset(0);
  const SceneObject& cloth = world.scene().object("cloth");
  const int last = cloth.cloth_count[0] - 1;
  const Eigen::Vector3d target(0.30, 0.05, -0.07);
  for (const double yaw : {0.0, 0.7, -1.9}) {
    world.place_object("cloth", target,
                       Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ())));
    EXPECT_LT((world.object_pose("cloth").position_m - target).norm(), 1e-9) << "yaw " << yaw;
    // the MJCF lays the grid's first index along x: the first column's ends turn with the yaw
    const Eigen::Vector3d side = world.cloth_point("cloth", last, 0) - world.cloth_point("cloth", 0, 0);
    EXPECT_NEAR(side.norm(), 0.032 * last, 1e-9);
    EXPECT_NEAR(std::atan2(side.y(), side.x()), yaw, 1e-9);
    EXPECT_NEAR(side.z(), 0.0, 1e-12);
  }
  // it lies at rest and stays where it was put
  const Eigen::Vector3d corner = world.cloth_point("cloth", 0, 0);
  for (int i = 0; i < 5; ++i) world.step(Action{0, 0, 0, 0, 0, 0, 1.0});
  EXPECT_LT((world.cloth_point("cloth", 0, 0) - corner).norm(), 0.003);
}

TEST(ParticleClothTest, SampledStartsTurnTheClothWithinItsYawRange) {
  World world(load_scene("task_generalization"));
  const StartRanges& ranges = world.scene().object("cloth").start;
  std::set<long> distinct;
  for (std::uint64_t seed = 0; seed < 8; ++seed) {
    world.reset(seed);
    const Eigen::Vector3d side = world.cloth_point("cloth", 4, 0) - world.cloth_point("cloth", 0, 0);
    const double yaw = std::atan2(side.y(), side.x());
    EXPECT_GE(yaw, ranges.yaw_rad.lo - 0.02) << "seed " << seed;
    EXPECT_LE(yaw, ranges.yaw_rad.hi + 0.02) << "seed " << seed;
    distinct.insert(std::lround(yaw * 100));
  }
  EXPECT_GT(distinct.size(), 4u);
}

// --- bad scene input ---

class BadSceneTest : public ::testing::Test {
 protected:
  std::filesystem::path dir_ = [] {
    auto d = std::filesystem::temp_directory_path() / ("tra_scene_" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  std::filesystem::path write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return dir_ / name;
  }
  std::string error_loading(const std::filesystem::path& manifest) {
    try {
      World world(load_scene(manifest.string()));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
};

TEST_F(BadSceneTest, MalformedManifestIsNamed) {
  const auto path = write("broken.json", R"({"name": "broken", "mjcf": )");
  const std::string e = error_loading(path);
  EXPECT_NE(e.find(path.string()), std::string::npos) << e;
  EXPECT_NE(e.find("malformed JSON"), std::string::npos) << e;
}

TEST_F(BadSceneTest, MissingMjcfFileIsNamed) {
  const auto path = write("nomjcf.json", R"({"name": "nomjcf", "mjcf": "absent.xml", "objects": []})");
  const std::string e = error_loading(path);
  EXPECT_NE(e.find("absent.xml"), std::string::npos) << e;
}

TEST_F(BadSceneTest, MjcfTypoIsReportedWithMujocosMessage) {
  write("typo.xml", "<mujoco>\n<worldbody>\n<geom type=\"box\" szie=\"1 1 1\"/>\n</worldbody>\n</mujoco>\n");
  const auto path = write("typo.json", R"({"name": "typo", "mjcf": "typo.xml", "objects": []})");
  const std::string e = error_loading(path);
  EXPECT_NE(e.find("typo.xml"), std::string::npos) << e;
  EXPECT_NE(e.find("szie"), std::string::npos) << e;
  EXPECT_NE(e.find("line 3"), std::string::npos) << e;
}

TEST_F(BadSceneTest, ObjectMissingFromTheMjcfIsNamed) {
  // MuJoCo resolves includes relative to the model's folder
  std::filesystem::copy(scenes_dir() / "common", dir_ / "common");
  write("arm.xml",
        "<mujoco><include file=\"common/base.xml\"/><worldbody>"
        "<include file=\"common/tabletop.xml\"/></worldbody></mujoco>");
  const auto path = write("ghost.json", R"({"name": "ghost", "mjcf": "arm.xml", "objects": [
      {"name": "ghost", "kind": "rigid", "radius_m": 0.02,
       "start": {"x": [0.2, 0.3], "y": [0, 0.1], "yaw": [0, 0]}}]})");
  const std::string e = error_loading(path);
  EXPECT_NE(e.find("ghost"), std::string::npos) << e;
  EXPECT_NE(e.find("MJCF has no joint"), std::string::npos) << e;
}

TEST_F(BadSceneTest, ClothWithoutARootOrParticleJointsIsNamed) {
  std::filesystem::copy(scenes_dir() / "common", dir_ / "common");
  // a 2x2 grid of bodies welded to the world: neither a hinged cloth nor a particle grid
  std::string bodies;
  for (const char* rc : {"0_0", "0_1", "1_0", "1_1"}) {
    bodies += std::string("<body name=\"rugB") + rc + "\" pos=\"0.3 0 0\"><geom size=\"0.01\"/></body>";
  }
  write("rug.xml", "<mujoco><include file=\"common/base.xml\"/><worldbody>"
                   "<include file=\"common/tabletop.xml\"/>" + bodies + "</worldbody></mujoco>");
  const auto path = write("rug.json", R"({"name": "rug", "mjcf": "rug.xml", "objects": [
      {"name": "rug", "kind": "cloth", "radius_m": 0.05, "count": [2, 2],
       "start": {"x": [0.2, 0.3], "y": [0, 0.1], "yaw": [0, 0]}}]})");
  const std::string e = error_loading(path);
  EXPECT_NE(e.find("object 'rug'"), std::string::npos) << e;
  EXPECT_NE(e.find("neither a free root body nor x, y, z slide joints"), std::string::npos) << e;
}

TEST_F(BadSceneTest, BadObjectEntriesAreNamed) {
  auto manifest = [&](const std::string& object) {
    return write("bad.json", R"({"name": "bad", "mjcf": ")" + (scenes_dir() / "empty.xml").string() +
                                 R"(", "objects": [)" + object + "]}");
  };
  std::string e = error_loading(manifest(R"({"name": "x", "kind": "jelly"})"));
  EXPECT_NE(e.find("unknown kind 'jelly'"), std::string::npos) << e;
  e = error_loading(manifest(R"({"name": "x", "kind": "rigid", "radius_m": 0.02,
      "start": {"x": [0.3, 0.2], "y": [0, 0.1], "yaw": [0, 0]}})"));
  EXPECT_NE(e.find("lo <= hi"), std::string::npos) << e;
  e = error_loading(manifest(R"({"name": "x", "kind": "rigid", "radius_m": "big"})"));
  EXPECT_NE(e.find("'radius_m' has the wrong type"), std::string::npos) << e;
}

}  // namespace
}  // namespace tra::sim
