#include "sim/task.h"

#include <fstream>

#include <gtest/gtest.h>

#include "sim/error.h"
#include "sim/expert.h"
#include "sim/world.h"

namespace tra::sim {
namespace {

Predicate leaf(Predicate::Type type, std::string object, std::string target = "") {
  Predicate p;
  p.type = type;
  p.object = std::move(object);
  p.target = std::move(target);
  return p;
}

Predicate group(Predicate::Type type, std::vector<Predicate> children) {
  Predicate p;
  p.type = type;
  p.children = std::move(children);
  return p;
}

Task task_with(const World& world, Predicate success) {
  Task t;
  t.id = "hand_built";
  t.scene = world.scene().name;
  t.success = std::move(success);
  return t;
}

bool holds(const World& world, const Predicate& p) {
  TaskMonitor monitor(task_with(world, p), world);
  return monitor.update(world).success;
}

// a table spot at least `clearance` from every movable object but `except`
Eigen::Vector3d clear_spot(const World& world, const std::string& except, double z) {
  for (double x = 0.16; x <= 0.42; x += 0.02) {
    for (double y = -0.14; y <= 0.22; y += 0.02) {
      bool clear = true;
      for (const auto& o : world.scene().objects) {
        if (o.name == except || !o.movable()) continue;
        const auto p = world.object_pose(o.name).position_m;
        clear = clear && (p.head<2>() - Eigen::Vector2d(x, y)).norm() > o.radius_m + 0.04;
      }
      if (clear) return {x, y, z};
    }
  }
  ADD_FAILURE() << "no clear spot on the table";
  return {0.2, 0.0, z};
}

class SemanticSceneTest : public ::testing::Test {
 protected:
  World world_{load_scene("semantic_generalization")};
};

TEST_F(SemanticSceneTest, InsideHoldsOnlyWhenTheObjectIsInTheContainer) {
  const Predicate p = leaf(Predicate::Type::kInside, "mushroom", "bowl");
  const World::Box bowl = world_.site_box("bowl_region");
  world_.place_object("mushroom", bowl.center);
  EXPECT_TRUE(holds(world_, p));
  world_.place_object("mushroom", clear_spot(world_, "mushroom", -0.07));
  EXPECT_FALSE(holds(world_, p));
  world_.place_object("mushroom", bowl.center + Eigen::Vector3d(0, 0, 0.15));  // held high above
  EXPECT_FALSE(holds(world_, p));
}

TEST_F(SemanticSceneTest, OnHoldsOnlyOverTheSurface) {
  const Predicate p = leaf(Predicate::Type::kOn, "sushi", "plate");
  const World::Box plate = world_.site_box("plate_region");
  world_.place_object("sushi", plate.center - Eigen::Vector3d(0, 0, plate.half_size.z() - 0.01));
  EXPECT_TRUE(holds(world_, p));
  world_.place_object("sushi", plate.center + Eigen::Vector3d(plate.half_size.x() + 0.03, 0, 0));
  EXPECT_FALSE(holds(world_, p));
}

TEST_F(SemanticSceneTest, InAreaChecksTheBoxIncludingHeight) {
  Predicate p = leaf(Predicate::Type::kInArea, "corn");
  p.area = {{0.10, 0.45}, {-0.20, 0.25}, {-0.1, -0.04}};
  world_.place_object("corn", {0.3, 0.0, -0.06});
  EXPECT_TRUE(holds(world_, p));
  world_.place_object("corn", {0.3, 0.0, 0.05});
  EXPECT_FALSE(holds(world_, p));
  world_.place_object("corn", {0.5, 0.0, -0.06});
  EXPECT_FALSE(holds(world_, p));
}

TEST_F(SemanticSceneTest, DisplacedMeasuresAlongTheDirectionFromTheStart) {
  Predicate p = leaf(Predicate::Type::kDisplaced, "banana");
  p.direction = {0.0, -1.0};
  p.value = 0.06;
  world_.place_object("banana", {0.3, 0.1, -0.065});
  TaskMonitor monitor(task_with(world_, p), world_);
  EXPECT_FALSE(monitor.update(world_).success);
  world_.place_object("banana", {0.3, 0.03, -0.065});  // 7 cm to the right
  EXPECT_TRUE(monitor.update(world_).success);
  world_.place_object("banana", {0.3, 0.17, -0.065});  // 7 cm to the left
  EXPECT_FALSE(monitor.update(world_).success);
}

TEST_F(SemanticSceneTest, AllReportsEachSubGoalAndThePartialFraction) {
  const Predicate p = group(Predicate::Type::kAll, {leaf(Predicate::Type::kInside, "sushi", "bowl"),
                                                    leaf(Predicate::Type::kInside, "corn", "bowl"),
                                                    leaf(Predicate::Type::kOn, "banana", "plate")});
  const World::Box bowl = world_.site_box("bowl_region");
  world_.place_object("sushi", bowl.center);
  world_.place_object("corn", clear_spot(world_, "corn", -0.07));
  world_.place_object("banana", clear_spot(world_, "banana", -0.07));
  TaskMonitor monitor(task_with(world_, p), world_);
  const TaskProgress progress = monitor.update(world_);
  EXPECT_FALSE(progress.success);
  ASSERT_EQ(progress.sub_goals.size(), 3u);
  EXPECT_TRUE(progress.sub_goals[0].met);
  EXPECT_FALSE(progress.sub_goals[1].met);
  EXPECT_FALSE(progress.sub_goals[2].met);
  EXPECT_NEAR(progress.partial, 1.0 / 3.0, 1e-12);
  EXPECT_EQ(progress.sub_goals[0].description, "sushi inside bowl");
}

TEST_F(SemanticSceneTest, AnyAndNotCombine) {
  const Predicate in_bowl = leaf(Predicate::Type::kInside, "sushi", "bowl");
  const Predicate on_plate = leaf(Predicate::Type::kOn, "sushi", "plate");
  world_.place_object("sushi", world_.site_box("bowl_region").center);
  EXPECT_TRUE(holds(world_, group(Predicate::Type::kAny, {in_bowl, on_plate})));
  EXPECT_FALSE(holds(world_, group(Predicate::Type::kNot, {in_bowl})));
  world_.place_object("sushi", clear_spot(world_, "sushi", -0.07));
  EXPECT_FALSE(holds(world_, group(Predicate::Type::kAny, {in_bowl, on_plate})));
  EXPECT_TRUE(holds(world_, group(Predicate::Type::kNot, {in_bowl})));
}

class DrawerSceneTest : public ::testing::Test {
 protected:
  World world_{load_scene("drawer")};
};

TEST_F(DrawerSceneTest, DrawerOpenAndClosedFollowTheSlide) {
  Predicate open = leaf(Predicate::Type::kDrawerOpen, "drawer");
  open.value = 0.8;
  Predicate closed = leaf(Predicate::Type::kDrawerClosed, "drawer");
  closed.value = 0.01;
  world_.set_joint_position("drawer_slide", 0.10);
  EXPECT_TRUE(holds(world_, open));
  EXPECT_FALSE(holds(world_, closed));
  world_.set_joint_position("drawer_slide", 0.04);
  EXPECT_FALSE(holds(world_, open));
  EXPECT_FALSE(holds(world_, closed));
  world_.set_joint_position("drawer_slide", 0.0);
  EXPECT_FALSE(holds(world_, open));
  EXPECT_TRUE(holds(world_, closed));
}

TEST_F(DrawerSceneTest, InsideADrawerMovesWithTheDrawer) {
  world_.set_joint_position("drawer_slide", 0.10);
  const World::Box region = world_.site_box("drawer_region");
  world_.place_object("mushroom", region.center - Eigen::Vector3d(region.half_size.x() - 0.03, 0, 0));
  EXPECT_TRUE(holds(world_, leaf(Predicate::Type::kInside, "mushroom", "drawer")));
  world_.set_joint_position("drawer_slide", 0.0);  // the drawer slides away from the mushroom
  EXPECT_FALSE(holds(world_, leaf(Predicate::Type::kInside, "mushroom", "drawer")));
}

TEST_F(DrawerSceneTest, SequenceCountsSubGoalsOnlyInOrder) {
  Predicate open = leaf(Predicate::Type::kDrawerOpen, "drawer");
  open.value = 0.8;
  const Predicate in = leaf(Predicate::Type::kInside, "mushroom", "drawer");
  const Predicate sequence = group(Predicate::Type::kSequence, {open, in});
  world_.set_joint_position("drawer_slide", 0.10);
  const World::Box region = world_.site_box("drawer_region");
  const Eigen::Vector3d in_drawer = region.center - Eigen::Vector3d(region.half_size.x() - 0.03, 0, 0);

  TaskMonitor monitor(task_with(world_, sequence), world_);
  world_.set_joint_position("drawer_slide", 0.0);
  world_.place_object("mushroom", clear_spot(world_, "mushroom", -0.07));
  TaskProgress p = monitor.update(world_);
  EXPECT_DOUBLE_EQ(p.partial, 0.0);

  world_.set_joint_position("drawer_slide", 0.10);
  p = monitor.update(world_);  // opened: first sub-goal latched
  EXPECT_TRUE(p.sub_goals[0].met);
  EXPECT_FALSE(p.success);
  world_.set_joint_position("drawer_slide", 0.05);  // half closed again: stays counted
  world_.place_object("mushroom", in_drawer - Eigen::Vector3d(0.05, 0, 0) +
                                      Eigen::Vector3d(0.0, 0, 0));
  world_.set_joint_position("drawer_slide", 0.10);
  world_.place_object("mushroom", in_drawer);
  p = monitor.update(world_);
  EXPECT_TRUE(p.success);
  EXPECT_DOUBLE_EQ(p.partial, 1.0);

  // the same states in the other order do not satisfy the sequence's first step afterwards
  TaskMonitor reversed(task_with(world_, group(Predicate::Type::kSequence, {in, open})), world_);
  world_.set_joint_position("drawer_slide", 0.0);
  p = reversed.update(world_);
  EXPECT_FALSE(p.sub_goals[0].met);
}

class ClothSceneTest : public ::testing::Test {
 protected:
  World world_{load_scene("task_generalization")};
};

TEST_F(ClothSceneTest, OnAClothMeansOverItsExtent) {
  const Predicate p = leaf(Predicate::Type::kOn, "spoon_a", "towel_a");
  const Eigen::Vector3d towel = world_.object_pose("towel_a").position_m;
  world_.place_object("spoon_a", towel + Eigen::Vector3d(0, 0, 0.01));
  EXPECT_TRUE(holds(world_, p));
  world_.place_object("spoon_a", towel + Eigen::Vector3d(0, 0, 0.2));
  EXPECT_FALSE(holds(world_, p));
  world_.place_object("spoon_a", clear_spot(world_, "spoon_a", -0.07));
  EXPECT_FALSE(holds(world_, p));
}

TEST_F(ClothSceneTest, FoldedIsFalseForAFlatClothAndTrueAfterTheCornerIsFolded) {
  Predicate p = leaf(Predicate::Type::kFolded, "cloth");
  p.corners = {{0, 0}};
  p.fold_to = "center";
  p.value = 0.045;
  Task task = task_with(world_, p);
  ExpertStep fold;
  fold.kind = ExpertStep::Kind::kFoldCorner;
  fold.object = "cloth";
  fold.corner = {0, 0};
  task.expert = {fold};
  task.step_limit = 60;
  world_.reset(4);
  TaskMonitor monitor(task, world_);
  EXPECT_FALSE(monitor.update(world_).success);
  const Eigen::Vector3d corner = world_.cloth_point("cloth", 0, 0);
  EXPECT_GT((corner - world_.object_pose("cloth").position_m).head<2>().norm(), 0.06);

  ScriptedExpert expert(task.expert);
  EpisodeOptions options;
  options.stop_on_success = false;
  const EpisodeResult result = run_episode(world_, task, expert, 4, options);
  EXPECT_TRUE(result.progress.success) << "corner ended "
                                       << world_.cloth_point("cloth", 0, 0).transpose();
}

// --- task files: good ones load, bad ones are rejected with a message naming the problem ---

class TaskFileTest : public ::testing::Test {
 protected:
  std::filesystem::path write(const std::string& text) {
    const auto path = std::filesystem::temp_directory_path() /
                      ("tra_tasks_" + std::to_string(::getpid()) + "_" + std::to_string(n_++) + ".json");
    std::ofstream(path) << text;
    return path;
  }
  std::string error_of(const std::string& text) {
    try {
      load_tasks(scene_, write(text));
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }
  static std::string task_json(const std::string& success, const std::string& expert,
                               int paraphrases = 5) {
    std::string p;
    for (int i = 0; i < paraphrases; ++i) {
      if (i > 0) p += ",";
      p += "\"p\"";
    }
    return R"({"scene": "drawer", "tasks": [{"id": "t", "set": "training", "compositional": false,
      "instruction": "do it", "paraphrases": [)" + p + R"(], "step_limit": 60, "success": )" +
           success + R"(, "expert": )" + expert + "}]}";
  }
  Scene scene_ = load_scene("drawer");
  int n_ = 0;
};

TEST_F(TaskFileTest, EveryShippedTaskFileLoads) {
  for (const auto& name : list_scenes()) {
    if (name == "empty") continue;
    const auto tasks = load_tasks(load_scene(name));
    EXPECT_FALSE(tasks.empty()) << name;
    for (const auto& t : tasks) {
      EXPECT_GE(t.paraphrases.size(), 5u) << t.id;
      EXPECT_EQ(t.step_limit, t.compositional ? 200 : 60) << t.id;
    }
  }
}

TEST_F(TaskFileTest, ThePapersThirteenEvaluationTasksAreDefined) {
  const std::map<std::string, std::vector<std::string>> expected = {
      {"drawer", {"open the drawer", "put the mushroom in the drawer", "close the drawer"}},
      {"task_generalization",
       {"move the spoons onto the plates.", "move the spoons on the towels",
        "fold the cloth into center", "sweep the towels to the right of the table"}},
      {"semantic_generalization",
       {"put the food items on the plate", "put the food items in the bowl",
        "put everything in the bowl"}},
      {"dependency",
       {"open the drawer and then take the mushroom out of the drawer",
        "move the bell pepper to the bottom right corner of the table, and then sweep the towel "
        "to the top right corner of the table",
        "put the corn on the plate and then put the sushi in the pot"}}};
  int found = 0;
  for (const auto& [scene, instructions] : expected) {
    const auto tasks = load_tasks(load_scene(scene));
    for (const auto& instruction : instructions) {
      const bool present = std::any_of(tasks.begin(), tasks.end(), [&](const Task& t) {
        return t.instruction == instruction && t.set != "training";
      });
      EXPECT_TRUE(present) << scene << ": " << instruction;
      found += present;
    }
  }
  EXPECT_EQ(found, 13);
}

TEST_F(TaskFileTest, UnknownObjectInAPredicateIsNamed) {
  const std::string e = error_of(task_json(R"({"inside": {"object": "mushrom", "container": "drawer"}})",
                                           R"([{"open_drawer": {"drawer": "drawer"}}])"));
  EXPECT_NE(e.find("unknown object 'mushrom'"), std::string::npos) << e;
  EXPECT_NE(e.find("task 't'"), std::string::npos) << e;
}

TEST_F(TaskFileTest, UnknownPredicateAndPrimitiveAreNamed) {
  std::string e = error_of(task_json(R"({"levitating": {"object": "mushroom"}})",
                                     R"([{"open_drawer": {"drawer": "drawer"}}])"));
  EXPECT_NE(e.find("unknown predicate 'levitating'"), std::string::npos) << e;
  e = error_of(task_json(R"({"drawer_closed": {"drawer": "drawer"}})", R"([{"juggle": {}}])"));
  EXPECT_NE(e.find("unknown expert primitive 'juggle'"), std::string::npos) << e;
}

TEST_F(TaskFileTest, WrongKindOfObjectIsRejected) {
  const std::string e = error_of(task_json(R"({"drawer_open": {"drawer": "mushroom", "fraction": 0.8}})",
                                           R"([{"open_drawer": {"drawer": "drawer"}}])"));
  EXPECT_NE(e.find("'mushroom' is not of a kind"), std::string::npos) << e;
}

TEST_F(TaskFileTest, TooFewParaphrasesAreRejected) {
  const std::string e = error_of(task_json(R"({"drawer_closed": {"drawer": "drawer"}})",
                                           R"([{"close_drawer": {"drawer": "drawer"}}])", 3));
  EXPECT_NE(e.find("at least 5 paraphrases"), std::string::npos) << e;
}

TEST_F(TaskFileTest, MalformedAndMissingFilesAreNamed) {
  const auto path = write("{\"scene\": \"drawer\", \"tasks\": [");
  try {
    load_tasks(scene_, path);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("malformed JSON"), std::string::npos) << e.what();
  }
  EXPECT_THROW(load_tasks(scene_, "/nonexistent/tasks.json"), InputError);
  const std::string e = error_of(R"({"scene": "drawer"})");
  EXPECT_NE(e.find("missing key 'tasks'"), std::string::npos) << e;
}

TEST_F(TaskFileTest, UnknownTaskIdListsTheKnownOnes) {
  try {
    find_task(scene_, "open_the_fridge");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("open_the_fridge"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("open_drawer"), std::string::npos);
  }
}

}  // namespace
}  // namespace tra::sim
