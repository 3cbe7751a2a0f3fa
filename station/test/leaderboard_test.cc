// Bradley-Terry with ties (Davidson): the fit against a case worked out by hand, and its standard
// errors against finite differences of the likelihood.

#include "eval/leaderboard.h"

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

namespace tra::station::eval {
namespace {

using Winner = PairOutcome::Winner;

void add(std::vector<PairOutcome>& out, const std::string& a, const std::string& b, int wins, int losses, int ties) {
  for (int k = 0; k < wins; ++k) out.push_back({a, b, Winner::kFirst});
  for (int k = 0; k < losses; ++k) out.push_back({a, b, Winner::kSecond});
  for (int k = 0; k < ties; ++k) out.push_back({b, a, Winner::kTie});
}

const Rating& rating_of(const BradleyTerryFit& fit, const std::string& policy) {
  for (const Rating& r : fit.ratings) {
    if (r.policy == policy) return r;
  }
  throw std::runtime_error("no rating for " + policy);
}

// Strengths w = (4, 1, 1/4) and nu = 1 give, per pair, win : loss : tie as w_i : w_j : sqrt(w_i w_j):
// A-B 4 : 1 : 2, B-C 4 : 1 : 2, A-C 16 : 1 : 4. Counts in exactly those proportions are each
// pair's own multinomial maximum, so the joint maximum is theta = log w, centred, and nu = 1.
std::vector<PairOutcome> hand_case() {
  std::vector<PairOutcome> out;
  add(out, "A", "B", 4, 1, 2);
  add(out, "B", "C", 4, 1, 2);
  add(out, "A", "C", 16, 1, 4);
  return out;
}

TEST(BradleyTerryTest, FitsTheCaseWorkedOutByHand) {
  const BradleyTerryFit fit = fit_bradley_terry(hand_case(), 0);
  ASSERT_TRUE(fit.converged);
  EXPECT_NEAR(rating_of(fit, "A").strength, std::log(4.0), 1e-7);
  EXPECT_NEAR(rating_of(fit, "B").strength, 0.0, 1e-7);
  EXPECT_NEAR(rating_of(fit, "C").strength, -std::log(4.0), 1e-7);
  EXPECT_NEAR(fit.tie_parameter, 1.0, 1e-7);
  EXPECT_EQ(fit.ratings.front().policy, "A");
  EXPECT_EQ(fit.ratings.back().policy, "C");
  const Rating& a = rating_of(fit, "A");
  EXPECT_EQ(a.comparisons, 28);
  EXPECT_EQ(a.wins, 20);
  EXPECT_EQ(a.losses, 2);
  EXPECT_EQ(a.ties, 6);
}

TEST(BradleyTerryTest, StandardErrorsMatchFiniteDifferencesOfTheLikelihood) {
  const std::vector<PairOutcome> data = hand_case();
  const BradleyTerryFit fit = fit_bradley_terry(data, 0);
  ASSERT_TRUE(fit.converged);
  const std::vector<std::string> names = {"A", "B", "C"};
  Eigen::VectorXd x(4);
  for (int k = 0; k < 3; ++k) x[k] = rating_of(fit, names[k]).strength;
  x[3] = std::log(fit.tie_parameter);
  const auto nll = [&](const Eigen::VectorXd& at) {
    return -davidson_log_likelihood(data, names, {at[0], at[1], at[2]}, at[3]);
  };
  // the Hessian by central differences
  const double h = 1e-4;
  Eigen::MatrixXd hessian(4, 4);
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) {
      Eigen::VectorXd pp = x, pm = x, mp = x, mm = x;
      pp[r] += h, pp[c] += h;
      pm[r] += h, pm[c] -= h;
      mp[r] -= h, mp[c] += h;
      mm[r] -= h, mm[c] -= h;
      hessian(r, c) = (nll(pp) - nll(pm) - nll(mp) + nll(mm)) / (4 * h * h);
    }
  }
  // the centring's direction (every theta alike) carries no information: its pseudo-inverse
  Eigen::VectorXd common = Eigen::VectorXd::Zero(4);
  common.head(3).setConstant(1 / std::sqrt(3.0));
  const Eigen::MatrixXd projector = Eigen::MatrixXd::Identity(4, 4) - common * common.transpose();
  const Eigen::MatrixXd covariance =
      projector * (hessian + common * common.transpose()).inverse() * projector;
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(rating_of(fit, names[k]).standard_error, std::sqrt(covariance(k, k)), 1e-4) << names[k];
  }
  EXPECT_NEAR(fit.log_tie_standard_error, std::sqrt(covariance(3, 3)), 1e-4);
  // and they are of the size the counts give: tens of comparisons, errors of a few tenths
  EXPECT_GT(rating_of(fit, "B").standard_error, 0.1);
  EXPECT_LT(rating_of(fit, "B").standard_error, 1.0);
}

TEST(BradleyTerryTest, WithoutTiesItIsPlainBradleyTerry) {
  // two policies, 3 wins to 1: the maximum has w_A / w_B = 3
  std::vector<PairOutcome> data;
  add(data, "A", "B", 3, 1, 0);
  const BradleyTerryFit fit = fit_bradley_terry(data, 0);
  ASSERT_TRUE(fit.converged);
  EXPECT_NEAR(rating_of(fit, "A").strength - rating_of(fit, "B").strength, std::log(3.0), 1e-7);
  EXPECT_EQ(fit.tie_parameter, 0.0);
  // the Fisher information of the difference is n p (1 - p) = 4 * 3/4 * 1/4, of each half of it 4x that
  EXPECT_NEAR(rating_of(fit, "A").standard_error, std::sqrt(1 / (4 * 0.75 * 0.25)) / 2, 1e-6);
}

TEST(BradleyTerryTest, ThePriorKeepsAnUnbeatenPolicyFinite) {
  std::vector<PairOutcome> data;
  add(data, "A", "B", 2, 0, 0);
  EXPECT_FALSE(fit_bradley_terry(data, 0).converged);  // the maximum is at infinity
  const BradleyTerryFit fit = fit_bradley_terry(data, 4.0);
  ASSERT_TRUE(fit.converged);
  EXPECT_GT(rating_of(fit, "A").strength, 0.3);
  EXPECT_LT(rating_of(fit, "A").strength, 5.0);
  EXPECT_NEAR(rating_of(fit, "A").strength, -rating_of(fit, "B").strength, 1e-9);
}

TEST(BradleyTerryTest, IgnoresAPolicyComparedWithItselfAndFitsNothingFromNothing) {
  EXPECT_TRUE(fit_bradley_terry({}).ratings.empty());
  const BradleyTerryFit fit = fit_bradley_terry({{"A", "A", Winner::kFirst}, {"A", "B", Winner::kTie}});
  EXPECT_EQ(rating_of(fit, "A").comparisons, 1);
}

}  // namespace
}  // namespace tra::station::eval
