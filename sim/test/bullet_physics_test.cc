// The Bullet backend against MuJoCo on the same scene: objects that MuJoCo has brought to rest
// stay at rest under Bullet, and an object dropped from above lands where MuJoCo had it resting
// (the shapes, frames, masses and contacts carried over correctly); the cloth composites as soft
// bodies; replays bit-exact within the engine.

#include "sim/physics/bullet_physics.h"

#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "physics/bullet_cloth.h"

#include "sim/base/error.h"
#include "sim/episodes/episode.h"
#include "sim/physics/world.h"
#include "sim/scene/scene.h"
#include "sim/tasks/expert.h"
#include "sim/tasks/task.h"

namespace tra::sim {
namespace {

namespace fs = std::filesystem;

// Bullet time steps of the model's own length (2 ms), mjData following each
void run_bullet(BulletPhysics& bullet, World& world, double seconds) {
  mjData* d = const_cast<mjData*>(world.data());
  const int steps = static_cast<int>(seconds / world.model()->opt.timestep);
  for (int i = 0; i < steps; ++i) {
    bullet.step(d);
    bullet.push(d);
  }
}

std::map<std::string, Eigen::Vector3d> rigid_positions(const World& world) {
  std::map<std::string, Eigen::Vector3d> out;
  for (const SceneObject& o : world.scene().objects) {
    if (o.kind == ObjectKind::kRigid || o.kind == ObjectKind::kContainer) out[o.name] = world.object_pose(o.name).position_m;
  }
  return out;
}

TEST(BulletPhysicsTest, EveryFreeBodyIsSimulatedAndTheRestFollowsMuJoCo) {
  World world(load_scene("semantic_generalization"));
  BulletPhysics bullet(world.model());
  EXPECT_EQ(bullet.dynamic_bodies(), 6) << "bowl, plate, banana, corn, sushi, mushroom";
  EXPECT_EQ(bullet.kinematic_bodies(), 1) << "the world body: table and pedestal";
  EXPECT_EQ(bullet.arm_links(), 8) << "six arm joints and two fingers";
}

constexpr std::array<const char*, 8> kArmBodies = {"shoulder_link", "upper_arm_link", "upper_forearm_link",
                                                   "lower_forearm_link", "wrist_link", "gripper_link",
                                                   "left_finger_link", "right_finger_link"};

TEST(BulletPhysicsTest, TheArmsLinksSitWhereMuJoCoHasThem) {
  World world(load_scene("semantic_generalization"));
  world.reset(5, StartConditions{});
  BulletPhysics bullet(world.model());
  bullet.pull(world.data());
  for (int i = 0; i < 8; ++i) {
    const int body = mj_name2id(world.model(), mjOBJ_BODY, kArmBodies[static_cast<std::size_t>(i)]);
    const Eigen::Vector3d mujoco(world.data()->xipos + 3 * body);
    const std::array<double, 3> p = bullet.link_position(i);
    EXPECT_LT((Eigen::Vector3d(p[0], p[1], p[2]) - mujoco).norm(), 0.001)
        << kArmBodies[static_cast<std::size_t>(i)] << ": Bullet " << p[0] << " " << p[1] << " " << p[2]
        << ", MuJoCo " << mujoco.transpose();
  }
}

TEST(BulletPhysicsTest, TheArmHoldsAgainstGravityAndFollowsItsServoTargets) {
  World world(load_scene("semantic_generalization"));
  world.reset(6);
  mjData* d = const_cast<mjData*>(world.data());
  const mjModel* m = world.model();
  std::vector<double> targets;
  for (int a = 0; a < 6; ++a) targets.push_back(d->qpos[m->jnt_qposadr[m->actuator_trnid[2 * a]]]);
  targets[0] += 0.3;  // the waist turns, the rest holds
  targets[2] -= 0.2;  // the elbow lifts
  for (int a = 0; a < 6; ++a) d->ctrl[a] = targets[static_cast<std::size_t>(a)];
  BulletPhysics bullet(m);
  bullet.pull(d);
  run_bullet(bullet, world, 1.0);
  for (int a = 0; a < 6; ++a) {
    const double q = d->qpos[m->jnt_qposadr[m->actuator_trnid[2 * a]]];
    EXPECT_NEAR(q, targets[static_cast<std::size_t>(a)], 0.02) << mj_id2name(m, mjOBJ_ACTUATOR, a);
  }
}

TEST(BulletPhysicsTest, TheFingersCloseAsMuJoCosDoWithItsActuatorForce) {
  // pushed with MuJoCo's kp (ctrl - q) and their joint damping, the fingers close on MuJoCo's
  // trajectory (a servo at its force limit was 2.4 and 4.2 mm ahead of it after 10 and 20 ms)
  // until the joint's closed limit, which MuJoCo's soft limit lets them overshoot by up to a
  // centimetre and Bullet's holds
  World mujoco(load_scene("drawer")), bullet_side(load_scene("drawer"));
  mujoco.reset(3);
  bullet_side.reset(3);
  const mjModel* m = mujoco.model();
  mjData* dm = const_cast<mjData*>(mujoco.data());
  mjData* db = const_cast<mjData*>(bullet_side.data());
  const int joint = mj_name2id(m, mjOBJ_JOINT, "left_finger");
  const int finger = m->jnt_qposadr[joint];
  ASSERT_NEAR(dm->qpos[finger], m->jnt_range[2 * joint + 1], 1e-3) << "the fingers start open";
  for (mjData* d : {dm, db}) {
    d->ctrl[mj_name2id(m, mjOBJ_ACTUATOR, "left_finger")] = 0.005;
    d->ctrl[mj_name2id(m, mjOBJ_ACTUATOR, "right_finger")] = 0.005;
  }
  BulletPhysics bullet(m);
  bullet.pull(db);
  for (int ms = 10; ms <= 20; ms += 10) {
    for (int k = 0; k < 5; ++k) mj_step(m, dm);
    run_bullet(bullet, bullet_side, 0.010);
    EXPECT_NEAR(db->qpos[finger], dm->qpos[finger], 2e-3) << "after " << ms << " ms";
  }
  run_bullet(bullet, bullet_side, 0.040);
  EXPECT_NEAR(db->qpos[finger], m->jnt_range[2 * joint], 5e-4) << "closed, at the joint's limit";
}

TEST(BulletPhysicsTest, ObjectsMuJoCoBroughtToRestStayAtRest) {
  for (std::uint64_t seed : {1, 2, 3}) {
    World world(load_scene("semantic_generalization"));
    world.reset(seed);
    const auto before = rigid_positions(world);
    BulletPhysics bullet(world.model());
    bullet.pull(world.data());
    run_bullet(bullet, world, 1.0);
    for (const auto& [name, p] : rigid_positions(world)) {
      EXPECT_LT((p - before.at(name)).norm(), 0.005) << name << ", seed " << seed << ": moved from "
                                                     << before.at(name).transpose() << " to " << p.transpose();
    }
  }
}

TEST(BulletPhysicsTest, ADroppedObjectLandsWhereMuJoCoHadItResting) {
  World world(load_scene("semantic_generalization"));
  world.reset(4);
  const auto rest = rigid_positions(world);
  for (const std::string name : {"corn", "sushi", "mushroom", "banana"}) {
    const ObjectPose pose = world.object_pose(name);
    world.place_object(name, pose.position_m + Eigen::Vector3d(0, 0, 0.03), pose.orientation);
  }
  BulletPhysics bullet(world.model());
  bullet.pull(world.data());
  run_bullet(bullet, world, 1.5);
  for (const std::string name : {"corn", "sushi", "mushroom", "banana"}) {
    const Eigen::Vector3d landed = world.object_pose(name).position_m;
    const Eigen::Vector3d was = rest.at(name);
    EXPECT_LT((landed - was).head<2>().norm(), 0.01) << name << ": landed at " << landed.transpose() << ", rested at "
                                                     << was.transpose();
    EXPECT_NEAR(landed.z(), was.z(), 0.003) << name;
  }
}

WorldOptions bullet_options() {
  WorldOptions options;
  options.physics = Physics::kBullet;
  return options;
}

TEST(BulletWorldTest, AScenesStartIsTheSameUnderBothEngines) {
  for (const char* scene : {"semantic_generalization", "task_generalization"}) {
    World mujoco(load_scene(scene));
    World bullet(load_scene(scene), bullet_options());
    for (std::uint64_t seed : {7, 8}) {
      mujoco.reset(seed);
      bullet.reset(seed);
      EXPECT_EQ(mujoco.save_state().values, bullet.save_state().values) << scene << " seed " << seed;
    }
  }
}

TEST(BulletWorldTest, TheScriptedExpertPicksAndPlacesUnderBullet) {
  World world(load_scene("semantic_generalization"), bullet_options());
  for (const std::string id : {"put_corn_on_plate", "put_sushi_in_bowl"}) {
    const Task task = find_task(world.scene(), id);
    const EpisodeResult e = run_expert_episode(world, task, 3, /*record=*/false);
    EXPECT_TRUE(e.progress.success) << id << " after " << e.steps << " steps";
  }
}

TEST(BulletWorldTest, AReplayFromTheStartStateIsBitExact) {
  World world(load_scene("semantic_generalization"), bullet_options());
  const Task task = find_task(world.scene(), "put_corn_in_bowl");
  const EpisodeResult e = run_expert_episode(world, task, 4, /*record=*/true);
  ASSERT_GT(e.actions.size(), 10u);
  world.restore_state(e.states.front());
  for (std::size_t i = 0; i < e.actions.size(); ++i) {
    world.step(e.actions[i]);
    ASSERT_EQ(world.save_state().values, e.states[i + 1].values) << "after step " << i;
  }
}

TEST(BulletWorldTest, TheExpertFoldsACornerAcrossTheCellsDiagonalsAndTheReplayIsBitExact) {
  // corner (0, 4) folds across the diagonal a cell's two triangles would not share: with a node
  // at each cell's centre it folds rather than collapsing the triangles (which made NaN)
  World world(load_scene("task_generalization"), bullet_options());
  const Task task = find_task(world.scene(), "fold_cloth_corner_0_4");
  const EpisodeResult e = run_expert_episode(world, task, 0, /*record=*/true);
  ASSERT_FALSE(e.error) << *e.error;
  EXPECT_TRUE(e.progress.success) << "after " << e.steps << " steps";
  world.restore_state(e.states.front());
  for (std::size_t i = 0; i < e.actions.size(); ++i) {
    world.step(e.actions[i]);
    ASSERT_EQ(world.save_state().values, e.states[i + 1].values) << "after step " << i;
  }
}

// a model of one composite-named cloth from MJCF `bodies`, on a plane
std::unique_ptr<mjModel, void (*)(mjModel*)> cloth_model(const std::string& bodies) {
  const fs::path file = fs::temp_directory_path() / ("tra-cloth-" + std::to_string(::getpid()) + ".xml");
  std::ofstream(file) << "<mujoco><worldbody><geom type='plane' size='1 1 0.1'/>" << bodies
                      << "</worldbody></mujoco>";
  char error[1000] = "";
  mjModel* m = mj_loadXML(file.c_str(), nullptr, error, sizeof error);
  fs::remove(file);
  EXPECT_NE(m, nullptr) << error;
  return {m, mj_deleteModel};
}

std::string particle(const std::string& name, double x, double y) {
  return "<body name='" + name + "' pos='" + std::to_string(x) + " " + std::to_string(y) +
         " 0.01'><joint type='slide' axis='1 0 0'/><joint type='slide' axis='0 1 0'/>"
         "<joint type='slide' axis='0 0 1'/><geom type='sphere' size='0.005'/></body>";
}

TEST(BulletClothTest, ACompositeItCannotReadIsRefusedNamingIt) {
  const auto full = cloth_model(particle("ragB0_0", 0, 0) + particle("ragB0_1", 0, 0.02) +
                                particle("ragB1_0", 0.02, 0) + particle("ragB1_1", 0.02, 0.02));
  const std::vector<ClothGrid> grids = find_cloth_grids(full.get());
  ASSERT_EQ(grids.size(), 1u);
  EXPECT_EQ(grids[0].prefix, "rag");
  EXPECT_EQ(grids[0].rows, 2);
  EXPECT_FALSE(grids[0].hinged);
  EXPECT_EQ(grids[0].dofs, 12);

  const auto holed = cloth_model(particle("ragB0_0", 0, 0) + particle("ragB0_1", 0, 0.02) +
                                 particle("ragB1_0", 0.02, 0));
  try {
    find_cloth_grids(holed.get());
    FAIL() << "a grid with an element missing was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cloth 'rag': its elements ragB<i>_<j> do not fill a grid"), std::string::npos)
        << e.what();
  }
  std::string free_elements;
  for (const char* name : {"ragB0_0", "ragB0_1", "ragB1_0", "ragB1_1"}) {
    free_elements += std::string("<body name='") + name + "'><freejoint/><geom type='sphere' size='0.005'/></body>";
  }
  const auto loose = cloth_model(free_elements);
  try {
    find_cloth_grids(loose.get());
    FAIL() << "free elements were read as a cloth";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cloth 'rag': its elements are neither particles"), std::string::npos) << e.what();
  }
}

TEST(BulletWorldTest, AnEngineIsNamedMujocoOrBullet) {
  EXPECT_THROW(parse_physics("physx"), InputError);
  EXPECT_EQ(parse_physics("bullet"), Physics::kBullet);
}

double drawer_opening(const World& world) {
  const mjModel* m = world.model();
  return world.data()->qpos[m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "drawer_slide")]];
}

// the drawer's slide set moving at `speed` (m/s, outwards), then left to itself for `seconds`:
// where each engine brings it to rest
double coast_drawer(World& world, double speed, double seconds, BulletPhysics* bullet) {
  const mjModel* m = world.model();
  mjData* d = const_cast<mjData*>(world.data());
  const int joint = mj_name2id(m, mjOBJ_JOINT, "drawer_slide");
  d->qpos[m->jnt_qposadr[joint]] = 0.02;
  d->qvel[m->jnt_dofadr[joint]] = speed;
  mj_forward(m, d);
  if (bullet) {
    bullet->pull(d);
    run_bullet(*bullet, world, seconds);
  } else {
    for (int i = 0; i < static_cast<int>(seconds / m->opt.timestep); ++i) mj_step(m, d);
  }
  return drawer_opening(world);
}

TEST(BulletPhysicsTest, TheDrawerSlidesOnItsPrismaticJointAsUnderMuJoCo) {
  World world(load_scene("drawer"));
  {
    BulletPhysics bullet(world.model());
    EXPECT_EQ(bullet.articulations(), 2) << "the arm and the drawer";
    EXPECT_EQ(bullet.kinematic_bodies(), 2) << "the world body and the cabinet";
  }
  // a push: damping (15 N s/m) and friction loss (0.5 N) stop it within millimetres, alike
  for (const double speed : {0.2, 0.5}) {
    world.reset(3);
    const double mujoco = coast_drawer(world, speed, 0.5, nullptr);
    world.reset(3);
    BulletPhysics bullet(world.model());
    const double in_bullet = coast_drawer(world, speed, 0.5, &bullet);
    EXPECT_GT(in_bullet, 0.02 + 0.001) << "it moved at " << speed << " m/s";
    EXPECT_NEAR(in_bullet, mujoco, 0.0015) << "pushed at " << speed << " m/s";
  }
  // the scene excludes the cabinet's contacts with the drawer sliding in it: Bullet too
  world.reset(3);
  {
    BulletPhysics bullet(world.model());
    bullet.pull(world.data());
    const int cabinet = mj_name2id(world.model(), mjOBJ_BODY, "cabinet");
    const int drawer = mj_name2id(world.model(), mjOBJ_BODY, "drawer");
    const int table = 0;
    int touching = 0;
    for (int i = 0; i < 50; ++i) {
      run_bullet(bullet, world, 0.002);
      touching += bullet.contacts(cabinet, drawer);
    }
    EXPECT_EQ(touching, 0) << "contacts of the cabinet with the drawer in it";
    const int mushroom = mj_name2id(world.model(), mjOBJ_BODY, "mushroom");
    EXPECT_GT(bullet.contacts(mushroom, table), 0) << "while the mushroom rests on the table";
  }
  // a shove far past its travel: the joint's range (0 to 0.10 m) stops it in both
  world.reset(3);
  BulletPhysics bullet(world.model());
  EXPECT_LT(coast_drawer(world, 20.0, 0.5, &bullet), 0.101);
  world.reset(3);
  EXPECT_LT(coast_drawer(world, 20.0, 0.5, nullptr), 0.101);
}

TEST(BulletWorldTest, TheScriptedExpertOpensAndClosesTheDrawerUnderBullet) {
  World world(load_scene("drawer"), bullet_options());
  for (const std::string id : {"open_drawer", "close_drawer"}) {
    const Task task = find_task(world.scene(), id);
    const EpisodeResult e = run_expert_episode(world, task, 5, /*record=*/false);
    EXPECT_TRUE(e.progress.success) << id << " after " << e.steps << " steps; the drawer is open "
                                    << drawer_opening(world) << " m";
  }
}

}  // namespace
}  // namespace tra::sim

namespace tra::sim {
namespace {

// --- cloth: soft bodies whose composite elements follow them ---

TEST(BulletClothTest, TheClothAndTowelsLieWhereMuJoCoBroughtThemToRestAndTheirJointsFollow) {
  World world(load_scene("task_generalization"));
  world.reset(3, StartConditions{});
  std::map<std::string, std::vector<Eigen::Vector3d>> at_rest;
  for (const auto& name : {"cloth", "towel_a", "towel_b"}) at_rest[name] = world.cloth_points(name);
  BulletPhysics bullet(world.model());
  EXPECT_EQ(bullet.cloth_nodes(), 3 * (25 + 16)) << "three 5 x 5 composites, a node at each cell's centre";
  EXPECT_EQ(bullet.dynamic_bodies(), 4) << "spoons and plates; the towels' free joints are cloth";
  bullet.pull(world.data());
  // MuJoCo's side moved away (towel_a lifted and turned, the cloth's particles shifted): only
  // what Bullet writes back brings the elements to the nodes again
  const mjModel* m = world.model();
  mjData* d = const_cast<mjData*>(world.data());
  const int towel = mj_name2id(m, mjOBJ_JOINT, "towel_a");
  d->qpos[m->jnt_qposadr[towel] + 2] += 0.05;
  d->qpos[m->jnt_qposadr[towel] + 6] += 0.3;
  for (int j = 0; j < m->njnt; ++j) {
    const char* name = mj_id2name(m, mjOBJ_JOINT, j);
    if (name && std::string(name).rfind("clothJ", 0) == 0) d->qpos[m->jnt_qposadr[j]] += 0.01;
  }
  mj_normalizeQuat(m, d->qpos);
  mj_kinematics(m, d);
  ASSERT_GT((world.cloth_points("towel_a")[0] - at_rest["towel_a"][0]).norm(), 0.02);
  run_bullet(bullet, world, 0.5);
  for (const auto& [name, points] : at_rest) {
    const std::vector<Eigen::Vector3d> now = world.cloth_points(name);
    ASSERT_EQ(now.size(), points.size());
    for (std::size_t k = 0; k < now.size(); ++k) {
      // the particles' slide joints and the towels' free joint and hinges put each element
      // within a few millimetres of where MuJoCo had it: nothing fell, floated or crumpled
      EXPECT_LT((now[k] - points[k]).norm(), 0.004) << name << " element " << k;
    }
  }
  EXPECT_EQ(bullet.pinched_nodes(), 0) << "the open gripper holds nothing";
  // at rest: the velocities written back are a resting cloth's, not Bullet's contact jitter
  for (const auto& prefix : {"clothB", "towel_aB"}) {
    for (int b = 0; b < m->nbody; ++b) {
      const char* name = mj_id2name(m, mjOBJ_BODY, b);
      if (!name || std::string(name).rfind(prefix, 0) != 0) continue;
      mjtNum velocity[6];
      mj_objectVelocity(m, world.data(), mjOBJ_BODY, b, velocity, 0);
      EXPECT_LT(Eigen::Vector3d(velocity[3], velocity[4], velocity[5]).norm(), 0.01) << name;
    }
  }
}

}  // namespace
}  // namespace tra::sim
