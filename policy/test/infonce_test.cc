// The contrastive objective and the future offset, against values worked out by hand.

#include "objectives/infonce.h"

#include <array>
#include <cmath>
#include <random>
#include <string>

#include <gtest/gtest.h>

#include "models/model.h"
#include "objectives/losses.h"
#include "policy/dataset.h"

namespace tra::policy {
namespace {

TEST(SymmetricInfoNce, EqualsTheHandComputedValueOnATwoByTwoBatch) {
  // unit vectors at 0 and 90 degrees, and their partners at 0 and 60 degrees
  const torch::Tensor u = torch::tensor({{1.0f, 0.0f}, {0.0f, 1.0f}});
  const torch::Tensor v = torch::tensor({{1.0f, 0.0f}, {0.5f, std::sqrt(3.0f) / 2}});
  const torch::Tensor scale = torch::tensor({2.0f});
  // logits = 2 * cosines: [[2, 1], [0, sqrt 3]]
  const double m00 = 2, m01 = 1, m10 = 0, m11 = std::sqrt(3.0);
  const double row0 = -m00 + std::log(std::exp(m00) + std::exp(m01));
  const double row1 = -m11 + std::log(std::exp(m10) + std::exp(m11));
  const double column0 = -m00 + std::log(std::exp(m00) + std::exp(m10));
  const double column1 = -m11 + std::log(std::exp(m01) + std::exp(m11));
  const double expected = 0.5 * ((row0 + row1) / 2 + (column0 + column1) / 2);

  const InfoNceResult r = symmetric_infonce(u, v, scale);
  EXPECT_NEAR(r.loss.item<double>(), expected, 1e-6);
  EXPECT_NEAR(r.row_loss[0].item<double>(), row0, 1e-6);
  EXPECT_NEAR(r.row_loss[1].item<double>(), row1, 1e-6);
  EXPECT_DOUBLE_EQ(r.accuracy.item<double>(), 1.0);
}

TEST(SymmetricInfoNce, IsLowestForAlignedPairs) {
  torch::manual_seed(3);
  const torch::Tensor u = torch::randn({16, 8});
  const torch::Tensor scale = torch::tensor({10.0f});
  const double aligned = symmetric_infonce(u, u, scale).loss.item<double>();
  const double shuffled =
      symmetric_infonce(u, u.index({torch::randperm(16)}), scale).loss.item<double>();
  const double random = symmetric_infonce(u, torch::randn({16, 8}), scale).loss.item<double>();
  EXPECT_LT(aligned, shuffled);
  EXPECT_LT(aligned, random);
  EXPECT_LT(aligned, 0.1);
  // at a small scale every pair looks alike: about log K
  const double flat =
      symmetric_infonce(u, torch::randn({16, 8}), torch::tensor({0.01f})).loss.item<double>();
  EXPECT_NEAR(flat, std::log(16.0), 0.05);
}

TEST(SymmetricInfoNce, ExcludedPairsLeaveBothSoftmaxes) {
  // two identical rows are each other's false negatives: masked, the loss is as if alone
  const torch::Tensor u = torch::tensor({{1.0f, 0.0f}, {1.0f, 0.0f}, {0.0f, 1.0f}});
  const torch::Tensor scale = torch::tensor({5.0f});
  const torch::Tensor labels = torch::tensor({7, 7, 8}, torch::kLong);
  const InfoNceResult masked = symmetric_infonce(u, u, scale, same_label_pairs(labels));
  const InfoNceResult unmasked = symmetric_infonce(u, u, scale);
  EXPECT_LT(masked.loss.item<double>(), unmasked.loss.item<double>());
  // rows 0 and 1 see only themselves and the orthogonal row 2; row 2 sees all three (the
  // columns likewise, by symmetry)
  const double expected = (2 * std::log(1 + std::exp(-5.0)) + std::log(1 + 2 * std::exp(-5.0))) / 3;
  EXPECT_NEAR(masked.loss.item<double>(), expected, 1e-6);
  EXPECT_TRUE(same_label_pairs(labels)[0][1].item<bool>());
  EXPECT_FALSE(same_label_pairs(labels)[0][0].item<bool>());
}

TEST(SymmetricInfoNce, ItsGradientReachesBothEncoders) {
  TrainConfig config;
  config.latent = 8;
  config.hidden = 16;
  PolicyModel model(config, 5, 10);
  const torch::Tensor s = torch::randn({6, 5}), future = torch::randn({6, 5});
  symmetric_infonce(model->encode_state(model->observe(s)).code, model->encode_goal(model->observe(future)),
                    model->temporal_scale())
      .loss.backward();
  for (const char* encoder : {"phi", "psi"}) {
    double gradient = 0;
    for (const auto& p : model->named_parameters()) {
      if (p.key().rfind(encoder, 0) == 0 && p.value().grad().defined()) {
        gradient += p.value().grad().abs().sum().item<double>();
      }
    }
    EXPECT_GT(gradient, 0.0) << encoder;
  }
}

TEST(SymmetricInfoNce, InPixelsModeItsGradientReachesBothImageTrunks) {
  TrainConfig config;
  config.mode = ObservationMode::kPixels;
  config.image_size = 16;
  config.latent = 8;
  config.hidden = 16;
  PolicyModel model(config, 7, 10);
  auto images = [] { return torch::randint(0, 256, {6, 16, 16, 3}, torch::kLong).to(torch::kUInt8); };
  const Observations s = augment(model->observe(torch::randn({6, 7}), images()), 0.0);
  const Observations future = augment(model->observe(torch::randn({6, 7}), images()), 0.0);
  symmetric_infonce(model->encode_state(s).code, model->encode_goal(future), model->temporal_scale())
      .loss.backward();
  for (const char* trunk : {"state_images", "goal_images"}) {
    double gradient = 0;
    for (const auto& p : model->named_parameters()) {
      if (p.key().rfind(trunk, 0) == 0 && p.value().grad().defined()) {
        gradient += p.value().grad().abs().sum().item<double>();
      }
    }
    EXPECT_GT(gradient, 0.0) << trunk;
  }
}

TEST(Augment, StateNoiseHasTheAskedStandardDeviationAndZeroLeavesTheStateAlone) {
  const Observations o{torch::randn({4096, 16}), {}};
  EXPECT_TRUE(torch::equal(augment(o, 0.0).vector, o.vector));
  const torch::Tensor noise = augment(o, 0.1).vector - o.vector;
  EXPECT_NEAR(noise.std().item<double>(), 0.1, 0.005);
  EXPECT_NEAR(noise.mean().item<double>(), 0.0, 0.005);
}

TEST(GeometricOffset, HasTheMeanOneOverOneMinusGamma) {
  std::mt19937_64 rng(11);
  for (const double gamma : {0.5, 0.95}) {
    double sum = 0;
    int smallest = 1 << 30;
    constexpr int kDraws = 200000;
    for (int i = 0; i < kDraws; ++i) {
      const int k = BatchSampler::geometric_offset(rng, gamma);
      sum += k;
      smallest = std::min(smallest, k);
    }
    EXPECT_NEAR(sum / kDraws, 1.0 / (1.0 - gamma), 0.02 / (1.0 - gamma)) << gamma;
    EXPECT_EQ(smallest, 1);
  }
}


// Each episode's share, worked by hand: T = 1 makes every positive the last state; T = 4 with
// gamma 0.5 gives (1 + 0.5 + 0.25 + 0.125) / 4 = 0.46875. The sampler's draws agree.
TEST(PositivesAtLastState, TheSamplerDrawsTheExpectedShare) {
  auto episode = [](int steps) {
    DatasetEpisode e;
    e.id = "e" + std::to_string(steps);
    e.task = "t";
    e.steps = steps;
    e.observations.assign(static_cast<std::size_t>(steps + 1) * 2, 0.0f);
    e.actions.assign(static_cast<std::size_t>(steps) * 7, 0.0f);
    e.instructions = {0};
    return e;
  };
  const Dataset one("s", 2, {episode(1)}, {"t"}, {"do it"});
  EXPECT_DOUBLE_EQ(expected_share_of_positives_at_last_state(one, 0.5), 1.0);
  const Dataset four("s", 2, {episode(4)}, {"t"}, {"do it"});
  EXPECT_DOUBLE_EQ(expected_share_of_positives_at_last_state(four, 0.5), 0.46875);
  const Dataset both("s", 2, {episode(1), episode(4), episode(0)}, {"t"}, {"do it"});
  const double expected = (1.0 + 0.46875) / 2;  // the empty episode is never drawn
  EXPECT_DOUBLE_EQ(expected_share_of_positives_at_last_state(both, 0.5), expected);

  BatchSampler sampler(both, {/*batch_size=*/256, /*gamma=*/0.5, /*per_episode=*/1, /*seed=*/3});
  long long at_last = 0, rows = 0;
  for (int i = 0; i < 200; ++i) {
    const Batch b = sampler.next();
    at_last += b.positives_at_last_state;
    rows += b.size;
  }
  EXPECT_NEAR(static_cast<double>(at_last) / static_cast<double>(rows), expected, 0.01);
}

// demonstrations whose observations are the end-effector position alone, from `from` to `to`
DatasetEpisode arm_path(const std::string& id, int task, std::array<float, 3> from,
                        std::array<float, 3> to) {
  DatasetEpisode e;
  e.id = id;
  e.task = task == 0 ? "a" : "b";
  e.task_index = task;
  e.steps = 1;
  e.observations = {from[0], from[1], from[2], to[0], to[1], to[2]};
  e.actions.assign(7, 0.0f);
  e.instructions = {task};
  return e;
}

TEST(StageGap, IsZeroWhereOneTasksDemonstrationsEndWhereTheOthersStart) {
  const std::vector<std::string> tasks = {"a", "b"}, instructions = {"do a", "do b"};
  // both start at home and end elsewhere: a clause after the other begins 0.3 or 0.4 m away
  const Dataset from_home("s", 3,
                          {arm_path("a0", 0, {0, 0, 0}, {0.3f, 0, 0}),
                           arm_path("b0", 1, {0, 0, 0}, {0, 0.4f, 0})},
                          tasks, instructions);
  const StageGap apart = stage_gap(from_home);
  EXPECT_NEAR(apart.arm_end_to_next_start_m, 0.35, 1e-6);
  EXPECT_NEAR(apart.arm_start_spread_m, 0.0, 1e-9);
  // each ends where the other starts
  const Dataset meeting("s", 3,
                        {arm_path("a0", 0, {0, 0, 0}, {1, 0, 0}),
                         arm_path("b0", 1, {1, 0, 0}, {0, 0, 0})},
                        tasks, instructions);
  EXPECT_NEAR(stage_gap(meeting).arm_end_to_next_start_m, 0.0, 1e-9);
  // starts that vary: two of a's, 0.2 m apart, lie 0.1 m from their mean
  const Dataset varied("s", 3,
                       {arm_path("a0", 0, {0, 0, 0}, {0, 0, 0}),
                        arm_path("a1", 0, {0.2f, 0, 0}, {0.2f, 0, 0}),
                        arm_path("b0", 1, {0, 0, 0}, {0, 0, 0})},
                       tasks, instructions);
  EXPECT_NEAR(stage_gap(varied).arm_start_spread_m, 0.2 / 3, 1e-6);
  const Dataset one_task("s", 3, {arm_path("a0", 0, {0, 0, 0}, {1, 0, 0})}, {"a"}, {"do a"});
  EXPECT_EQ(stage_gap(one_task).tasks, 1);
  EXPECT_EQ(stage_gap(one_task).arm_end_to_next_start_m, 0.0);
}

}  // namespace
}  // namespace tra::policy

namespace tra::policy {
namespace {

// the trunk keeps the 64-pixel layers for every size up to 64, and halves larger images first
TEST(ImageEncoderTrunk, HalvesImagesOver64PixelsWithNarrowLayersFirst) {
  auto convolutions = [](ImageEncoder& trunk) {
    std::vector<std::int64_t> widths;
    for (const auto& p : trunk->named_parameters()) {
      if (p.value().dim() == 4) widths.push_back(p.value().size(0));
    }
    return widths;
  };
  ImageEncoder small(16), standard(64), large(128);
  EXPECT_EQ(convolutions(small), (std::vector<std::int64_t>{16, 32, 32, 32}));
  EXPECT_EQ(convolutions(standard), (std::vector<std::int64_t>{16, 32, 32, 32}));
  EXPECT_EQ(convolutions(large), (std::vector<std::int64_t>{8, 16, 32, 32, 32}));
  EXPECT_EQ(small->output_size(), 32);
  EXPECT_EQ(standard->output_size(), 32 * 4 * 4);
  EXPECT_EQ(large->output_size(), 32 * 4 * 4);
  const torch::Tensor out = large->forward(torch::rand({2, 3, 128, 128}));
  EXPECT_EQ(out.sizes(), (std::vector<std::int64_t>{2, 32 * 4 * 4}));
}

}  // namespace
}  // namespace tra::policy
