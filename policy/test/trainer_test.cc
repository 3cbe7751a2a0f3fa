// Training for real on a few expert demonstrations of the drawer scene: the loss falls, the
// checkpoint round-trips, bad checkpoints are named, runs resume, and the representations
// align on held-out episodes.

#include "policy/trainer.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include <gtest/gtest.h>

#include "demo_data.h"
#include "models/model.h"
#include "policy/observation.h"
#include "policy/policy.h"
#include "sim/render/renderer.h"
#include "trainer/checkpoint_file.h"

namespace tra::policy {
namespace {

namespace fs = std::filesystem;

class TrainerTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tra_trainer_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    test::record_demos(dir_ / "demos", "drawer", {"open_drawer", "close_drawer", "put_mushroom_in_drawer"}, 6);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }

  static TrainConfig small(Method method, long long steps) {
    TrainConfig c;
    c.method = method;
    c.latent = 32;
    c.hidden = 64;
    c.batch = 32;
    c.steps = steps;
    c.warmup_steps = 0;
    c.learning_rate = 1e-3;
    c.log_every = 10;
    c.checkpoint_every = 1000000;
    return c;
  }

  static fs::path dir_;
};
fs::path TrainerTest::dir_;

TEST_F(TrainerTest, LoadsEveryDemoWithObservationsOfTheScenesLayout) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  EXPECT_EQ(data.scene(), "drawer");
  EXPECT_EQ(data.episodes().size() + static_cast<std::size_t>(data.report().failed), 18u);
  EXPECT_EQ(data.tasks(), (std::vector<std::string>{"close_drawer", "open_drawer", "put_mushroom_in_drawer"}));
  EXPECT_EQ(data.observation_size(), StateObservation(sim::load_scene("drawer")).size());
  for (const auto& e : data.episodes()) {
    EXPECT_EQ(e.observations.size(), static_cast<std::size_t>((e.steps + 1) * data.observation_size()));
    EXPECT_GE(e.instructions.size(), 6u) << e.task << ": the instruction and five paraphrases";
  }
  DatasetFilter only_open;
  only_open.tasks = {"open_drawer"};
  EXPECT_EQ(Dataset::load({dir_ / "demos"}, only_open).tasks(), (std::vector<std::string>{"open_drawer"}));
  DatasetFilter nothing;
  nothing.kind = "eval";
  try {
    Dataset::load({dir_ / "demos"}, nothing);
    FAIL() << "an empty selection loads";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no episodes to learn from"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("18 not matching the filter"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Dataset::load({dir_ / "nowhere"}), std::invalid_argument);
}

// The head as the paper has it; with FiLM conditioning and the observation's features; and
// reading what is left of z.
std::vector<TrainConfig> head_variants(TrainConfig plain) {
  TrainConfig conditioned = plain;
  conditioned.film = true;
  conditioned.head_features = true;
  TrainConfig remaining = plain;
  remaining.head_remaining = true;
  return {plain, conditioned, remaining};
}

std::string head_name(const TrainConfig& config) {
  if (config.head_remaining) return "head reading z - psi(s)";
  return config.film ? "film + head features" : "plain head";
}

TEST_F(TrainerTest, OverfitsATinyDatasetTenfold) {
  DatasetFilter filter;
  filter.tasks = {"close_drawer"};
  const Dataset all = Dataset::load({dir_ / "demos"}, filter);
  const Dataset tiny = all.split(0.5, 1).second;  // three episodes
  for (const TrainConfig& config : head_variants(small(Method::kTra, 1000))) {
    SCOPED_TRACE(head_name(config));
    std::vector<double> bc;
    TrainOptions options;
    options.checkpoint = dir_ / "overfit.pt";
    fs::remove(options.checkpoint);
    options.on_log = [&](const TrainStatus& s) { bc.push_back(s.bc_goal + s.bc_language); };
    train(config, tiny, options);
    ASSERT_GE(bc.size(), 10u);
    EXPECT_LT(bc.back(), bc.front() / 10) << "first " << bc.front() << ", last " << bc.back();
  }
}

TEST_F(TrainerTest, ASavedModelLoadsWithIdenticalOutputs) {
  for (const TrainConfig& config : head_variants(small(Method::kTra, 0))) {
    SCOPED_TRACE(head_name(config));
    PolicyModel model(config, 9, 12);
    model->set_normalisation(std::vector<float>(9, 0.5f), std::vector<float>(9, 2.0f),
                             std::vector<float>(6, 0.1f), std::vector<float>(6, 3.0f));
    {
      // FiLM's modulations start at zero: move every weight so that a lost one shows
      torch::NoGradGuard no_grad;
      for (auto& p : model->parameters()) p.add_(torch::randn_like(p) * 0.1);
    }
    CheckpointInfo info;
    info.config = config;
    info.scene = "drawer";
    info.observation_size = 9;
    info.vocabulary = {"a", "b", "c", "d", "e", "f", "g", "h", "i", "j"};
    save_checkpoint(dir_ / "round.pt", model, info);
    LoadedCheckpoint loaded = load_checkpoint(dir_ / "round.pt");
    model->eval();
    const torch::Tensor s = torch::randn({4, 9}), g = torch::randn({4, 9});
    const torch::Tensor tokens = torch::tensor({{2, 3, 0}, {4, 0, 0}, {5, 6, 7}, {1, 0, 0}}, torch::kLong);
    auto outputs = [&](PolicyModel& m) {
      const EncodedState state = m->encode_state(m->observe(s));
      return torch::cat({m->denormalise_action(m->act(state, m->encode_goal(m->observe(g)))),
                         m->act(state, m->encode_instruction(tokens))}, 1);
    };
    EXPECT_TRUE(torch::equal(outputs(model), outputs(loaded.model)));
    EXPECT_EQ(loaded.info.config.film, config.film);
    EXPECT_EQ(loaded.info.config.head_features, config.head_features);
    EXPECT_EQ(loaded.info.config.head_remaining, config.head_remaining);
    EXPECT_EQ(loaded.info.vocabulary, info.vocabulary);
    EXPECT_EQ(loaded.info.id, "round");
  }
}

TEST_F(TrainerTest, EveryLoadingErrorNamesTheFileAndTheProblem) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  TrainOptions options;
  options.checkpoint = dir_ / "good.pt";
  train(small(Method::kTra, 5), data, options);
  auto error_of = [](const fs::path& path, const std::string& scene = "") {
    try {
      Policy::load(path, scene);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(loaded)");
  };
  EXPECT_EQ(error_of(dir_ / "good.pt"), "(loaded)");
  EXPECT_EQ(error_of(dir_ / "missing.pt"), "checkpoint '" + (dir_ / "missing.pt").string() + "': no such file");

  const auto bytes = fs::file_size(dir_ / "good.pt");
  {
    std::ifstream in(dir_ / "good.pt", std::ios::binary);
    std::string half(bytes / 2, '\0');
    in.read(half.data(), static_cast<std::streamsize>(half.size()));
    std::ofstream(dir_ / "truncated.pt", std::ios::binary) << half;
    std::ofstream(dir_ / "foreign.pt") << "this is a shopping list\n";
  }
  EXPECT_NE(error_of(dir_ / "truncated.pt").find("truncated.pt': not a readable checkpoint"), std::string::npos)
      << error_of(dir_ / "truncated.pt");
  EXPECT_NE(error_of(dir_ / "foreign.pt").find("foreign.pt': not a readable checkpoint"), std::string::npos);

  torch::nn::Linear plain(3, 3);
  torch::save(plain, (dir_ / "plain.pt").string());
  EXPECT_NE(error_of(dir_ / "plain.pt").find("without TRA Station metadata"), std::string::npos)
      << error_of(dir_ / "plain.pt");

  EXPECT_NE(error_of(dir_ / "good.pt", "dependency").find("trained on scene 'drawer', not 'dependency'"),
            std::string::npos);

  LoadedCheckpoint good = load_checkpoint(dir_ / "good.pt");
  CheckpointInfo pixels = good.info;
  pixels.config.mode = ObservationMode::kPixels;
  save_checkpoint(dir_ / "pixels.pt", good.model, pixels);
  // a pixels network has image trunks that a state checkpoint's weights do not hold
  EXPECT_NE(error_of(dir_ / "pixels.pt").find("pixels.pt': its weights do not fit"), std::string::npos)
      << error_of(dir_ / "pixels.pt");

  CheckpointInfo wider = good.info;
  wider.config.hidden = 128;  // metadata that does not describe the weights
  save_checkpoint(dir_ / "mismatch.pt", good.model, wider);
  EXPECT_NE(error_of(dir_ / "mismatch.pt").find("weights do not fit"), std::string::npos)
      << error_of(dir_ / "mismatch.pt");
}

TEST_F(TrainerTest, AnInterruptedRunResumesAndAMismatchedOneIsRefused) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  TrainOptions options;
  options.checkpoint = dir_ / "resumed.pt";
  train(small(Method::kGrif, 20), data, options);
  EXPECT_EQ(read_checkpoint_info(options.checkpoint).step, 20);
  EXPECT_TRUE(fs::exists(optimizer_state_path(options.checkpoint)))
      << "Adam's moments are kept beside the checkpoint for the resumed run";
  EXPECT_THROW(train(small(Method::kGrif, 40), data, options), std::invalid_argument)
      << "an existing checkpoint is not overwritten without resume";
  options.resume = true;
  const TrainStatus s = train(small(Method::kGrif, 40), data, options);
  EXPECT_EQ(s.step, 40);
  EXPECT_EQ(read_checkpoint_info(options.checkpoint).step, 40);
  TrainConfig other = small(Method::kGrif, 60);
  other.latent = 16;
  try {
    train(other, data, options);
    FAIL() << "resumed with another latent size";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trained with another config"), std::string::npos) << e.what();
  }
}

TEST_F(TrainerTest, ACheckpointKeepsTheStatesItsDemonstrationsEndedInForWaypoints) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  TrainOptions options;
  options.checkpoint = dir_ / "ends.pt";
  train(small(Method::kTra, 10), data, options);
  const LoadedCheckpoint loaded = load_checkpoint(options.checkpoint);
  // 6 demos a task, all kept (up to 8 a task), each its episode's last observation
  ASSERT_EQ(loaded.end_states.tasks.size(), data.episodes().size());
  ASSERT_EQ(loaded.end_states.observations.sizes(),
            (std::vector<std::int64_t>{static_cast<long>(data.episodes().size()), data.observation_size()}));
  for (std::size_t i = 0; i < loaded.end_states.tasks.size(); ++i) {
    const torch::Tensor row = loaded.end_states.observations[static_cast<long>(i)];
    const bool an_episodes_last = std::any_of(data.episodes().begin(), data.episodes().end(), [&](const DatasetEpisode& e) {
      if (e.task != loaded.end_states.tasks[i]) return false;
      const torch::Tensor last = torch::tensor(std::vector<float>(e.observations.end() - data.observation_size(), e.observations.end()));
      return torch::equal(row, last);
    });
    EXPECT_TRUE(an_episodes_last) << "end state " << i << " (" << loaded.end_states.tasks[i] << ")";
  }
  // at most 8 a task
  const EndStates capped = end_states_of(data, 2);
  EXPECT_EQ(capped.tasks.size(), 2 * data.tasks().size());
}

TEST_F(TrainerTest, ABadConfigIsRefusedNamingTheField) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  TrainOptions options;
  options.checkpoint = dir_ / "never.pt";
  auto error_of = [&](auto&& change) {
    TrainConfig c = small(Method::kTra, 1);
    change(c);
    try {
      train(c, data, options);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("(trained)");
  };
  EXPECT_NE(error_of([](TrainConfig& c) { c.lr_schedule = "linear"; }).find("lr_schedule 'linear'"),
            std::string::npos);
  EXPECT_NE(error_of([](TrainConfig& c) { c.batch = 1; }).find("batch must be at least 2"),
            std::string::npos);
  EXPECT_NE(error_of([](TrainConfig& c) { c.mode = ObservationMode::kPixels; })
                .find("mode 'pixels' (image size 64) but the dataset was loaded in mode 'state'"),
            std::string::npos);
  EXPECT_NE(error_of([](TrainConfig& c) {
              c.mode = ObservationMode::kPixels;
              c.image_size = 24;
            }).find("image_size 24 must be a positive multiple of 16"),
            std::string::npos);
  EXPECT_NE(error_of([](TrainConfig& c) {
              c.method = Method::kGcbc;
              c.head_remaining = true;
            }).find("head_remaining needs a method with a goal encoder psi (tra, grif or awr), not gcbc"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(options.checkpoint));
}

TEST_F(TrainerTest, ACosineScheduleWarmsUpThenDecaysToZero) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  TrainConfig c = small(Method::kGcbc, 100);
  c.lr_schedule = "cosine";
  c.warmup_steps = 20;
  c.log_every = 1;
  std::vector<double> rates;
  TrainOptions options;
  options.checkpoint = dir_ / "cosine.pt";
  options.on_log = [&](const TrainStatus& s) { rates.push_back(s.learning_rate); };
  train(c, data, options);
  ASSERT_EQ(rates.size(), 100u);
  EXPECT_NEAR(rates[0], c.learning_rate / 20 * std::cos(0.0), 1e-12);
  EXPECT_LT(rates[10], rates[19]);
  EXPECT_GT(rates[19], 0.9 * c.learning_rate);
  EXPECT_LT(rates[99], 0.001 * c.learning_rate);
}

TEST_F(TrainerTest, EveryMethodTrainsAndDrivesTheArm) {
  const Dataset data = Dataset::load({dir_ / "demos"});
  const sim::Scene scene = sim::load_scene("drawer");
  sim::World world(scene);
  for (const Method m : {Method::kTra, Method::kGrif, Method::kGcbc, Method::kLcbc, Method::kAwr}) {
    TrainOptions options;
    options.checkpoint = dir_ / (to_string(m) + ".pt");
    const TrainStatus s = train(small(m, 30), data, options);
    EXPECT_TRUE(std::isfinite(s.loss)) << to_string(m);
    auto policy = Policy::load(options.checkpoint, "drawer");
    world.reset(100);
    if (takes_language(m)) {
      policy->condition_on_instruction("open the drawer");
    } else {
      policy->condition_on_goal(world);
    }
    const sim::Action a = policy->act(world);
    world.step(a);  // within the world's limits, or step() would throw
    EXPECT_TRUE(a[6] == 0.0 || a[6] == 1.0) << to_string(m);
    EXPECT_EQ(policy->name(), "policy:" + to_string(m));
  }
}

TEST_F(TrainerTest, HeldOutEpisodesAreRetrievedAboveChanceAndImitatedBetterThanUntrained) {
  const auto [train_data, held_out] = Dataset::load({dir_ / "demos"}).split(0.34, 2);
  TrainOptions options;
  options.checkpoint = dir_ / "untrained.pt";
  train(small(Method::kTra, 0), train_data, options);
  const HeldOutScores untrained = held_out_scores(options.checkpoint, held_out, 16, 8);
  options.checkpoint = dir_ / "aligned.pt";
  train(small(Method::kTra, 600), train_data, options);
  const HeldOutScores scores = held_out_scores(options.checkpoint, held_out, 16, 8);
  EXPECT_GT(scores.temporal, 3.0 / 16) << "chance is 1/16";
  EXPECT_GT(scores.task, 1.0 / 3 + 0.2) << "chance is 1/3";
  EXPECT_LT(scores.bc_language, untrained.bc_language / 2);
  EXPECT_LT(scores.bc_goal, untrained.bc_goal / 2);
  std::printf("held out: bc %.3f/%.3f (untrained %.3f/%.3f), temporal retrieval %.2f (chance "
              "0.06), task retrieval %.2f (chance 0.33)\n",
              scores.bc_language, scores.bc_goal, untrained.bc_language, untrained.bc_goal,
              scores.temporal, scores.task);

  options.checkpoint = dir_ / "held_out_lcbc.pt";
  train(small(Method::kLcbc, 5), train_data, options);  // aligns nothing, takes no goals
  const HeldOutScores lcbc = held_out_scores(options.checkpoint, held_out, 16, 2);
  EXPECT_TRUE(std::isfinite(lcbc.bc_language));
  EXPECT_TRUE(std::isnan(lcbc.bc_goal));
  EXPECT_EQ(lcbc.temporal, 0.0);
}


// Pixels mode end to end on a few demonstrations with 32 x 32 over_shoulder frames: images
// averaged to 16 x 16, a short run with augmentation, and a policy that renders what it sees.
class PixelsTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = fs::temp_directory_path() / ("tra_pixels_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    test::record_demos(dir_ / "frames", "drawer", {"open_drawer", "close_drawer"}, 3, 32);
    test::record_demos(dir_ / "no_frames", "drawer", {"open_drawer"}, 1);
  }
  static void TearDownTestSuite() { fs::remove_all(dir_); }
  static fs::path dir_;
};
fs::path PixelsTest::dir_;

TEST_F(PixelsTest, EpisodesLoadAsProprioAndAveragedImages) {
  const Dataset data = Dataset::load({dir_ / "frames"}, {}, {ObservationMode::kPixels, 16});
  EXPECT_EQ(data.mode(), ObservationMode::kPixels);
  EXPECT_EQ(data.observation_size(), 7);
  EXPECT_EQ(data.image_size(), 16);
  EXPECT_EQ(data.frame_size(), 32);
  ASSERT_FALSE(data.episodes().empty());
  for (const auto& e : data.episodes()) {
    EXPECT_EQ(e.images.size(), static_cast<std::size_t>((e.steps + 1) * 16 * 16 * 3));
  }
  // a rendered table is not one flat colour
  const auto& images = data.episodes().front().images;
  EXPECT_GT(*std::max_element(images.begin(), images.end()) - *std::min_element(images.begin(), images.end()), 50);

  try {
    Dataset::load({dir_ / "no_frames"}, {}, {ObservationMode::kPixels, 16});
    FAIL() << "an episode without frames loads in pixels mode";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no over_shoulder frames"), std::string::npos) << e.what();
  }
}

TEST_F(PixelsTest, ATrainedPixelsPolicyRendersWhatItSeesAndDrivesTheArm) {
  const Dataset data = Dataset::load({dir_ / "frames"}, {}, {ObservationMode::kPixels, 16});
  TrainConfig c;
  c.mode = ObservationMode::kPixels;
  c.image_size = 16;
  c.latent = 16;
  c.hidden = 32;
  c.batch = 16;
  c.steps = 200;
  c.warmup_steps = 0;
  c.learning_rate = 1e-3;
  c.log_every = 10;
  c.checkpoint_every = 1000000;
  std::vector<double> bc;
  TrainOptions options;
  options.checkpoint = dir_ / "pixels.pt";
  options.on_log = [&](const TrainStatus& s) { bc.push_back(s.bc_goal + s.bc_language); };
  train(c, data, options);
  ASSERT_GE(bc.size(), 10u);
  EXPECT_LT(bc.back(), bc.front() / 2) << "first " << bc.front() << ", last " << bc.back();

  auto policy = Policy::load(options.checkpoint, "drawer");
  EXPECT_EQ(policy->info().frame_size, 32);
  const sim::Scene scene = sim::load_scene("drawer");
  sim::World world(scene), goal(scene);
  world.reset(100);
  goal.reset(101);
  EXPECT_THROW(policy->condition_on_goal(goal.proprio(), sim::object_state(goal)), std::invalid_argument);
  policy->condition_on_goal(goal);
  const sim::Action a = policy->act(world);
  world.step(a);

  // the same goal given as its picture conditions the policy alike; a picture of another size
  // or a state policy's goal image is refused
  sim::Renderer renderer(goal.model());
  const sim::Image picture = renderer.render(goal.data(), kPolicyCamera, 32, 32);
  sim::World probe(scene);
  probe.reset(100);
  policy->condition_on_goal(goal);
  const sim::Action from_world = policy->act(probe);
  policy->condition_on_goal_image(picture, goal.proprio());
  EXPECT_EQ(policy->act(probe), from_world);
  EXPECT_EQ(policy->conditioning(), "goal");
  policy->condition_on_goal_image(renderer.render(world.data(), kPolicyCamera, 32, 32), goal.proprio());
  EXPECT_NE(policy->act(probe), from_world) << "another picture is another goal";
  try {
    policy->condition_on_goal_image(renderer.render(goal.data(), kPolicyCamera, 64, 64), goal.proprio());
    ADD_FAILURE() << "a 64x64 goal image was taken by a policy of 32x32 frames";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("the goal image is 64x64, and it sees 32x32"), std::string::npos)
        << e.what();
  }
  // what the policy sees is rendered from the world it is given: two starts with the arm in the
  // same pose differ only in the picture, and so in phi
  sim::World other(scene);
  other.reset(102);
  goal.reset(101);
  ASSERT_EQ(other.proprio(), goal.proprio());
  const std::vector<float> here = policy->state_representation(goal);
  const std::vector<float> there = policy->state_representation(other);
  ASSERT_EQ(here.size(), 16u);
  EXPECT_NE(here, there);
  policy->condition_on_instruction("open the drawer");
  EXPECT_TRUE(std::isfinite(policy->alignment(world)));
}

}  // namespace
}  // namespace tra::policy
