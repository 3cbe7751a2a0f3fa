#pragma once

#include <string>
#include <vector>

namespace tra::station::eval {

/// One pairwise comparison's outcome, as an evaluator judged it.
struct PairOutcome {
  std::string first, second;
  enum class Winner { kFirst, kSecond, kTie } winner = Winner::kTie;
};

/// A policy's place in a Bradley-Terry fit.
struct Rating {
  std::string policy;
  /// log-strength theta, the strengths centred (they sum to 0): P(i beats j) grows with
  /// theta_i - theta_j.
  double strength = 0;
  /// Its standard error, from the inverse Hessian of the negative log-likelihood (plus prior)
  /// at the fit, the centring's direction projected out.
  double standard_error = 0;
  int comparisons = 0, wins = 0, losses = 0, ties = 0;
};

struct BradleyTerryFit {
  std::vector<Rating> ratings;  ///< strongest first
  /// Davidson's tie parameter nu (0 when no comparison was a tie, which is then plain
  /// Bradley-Terry), and the standard error of log nu.
  double tie_parameter = 0;
  double log_tie_standard_error = 0;
  double log_likelihood = 0;  ///< of the data at the fit (without the prior)
  int iterations = 0;
  bool converged = false;
};

/// Bradley-Terry with ties after Davidson (1970): for policies i and j with strengths
/// w = exp(theta) and D = w_i + w_j + nu sqrt(w_i w_j),
///   P(i wins) = w_i / D,  P(j wins) = w_j / D,  P(tie) = nu sqrt(w_i w_j) / D,
/// fitted by Newton's method on theta and log nu. `prior_variance` > 0 adds a Gaussian prior
/// N(0, prior_variance) on every theta and on log nu, so that a policy that has won all its
/// comparisons, or data of ties only, still has a finite strength; 0 fits the plain maximum
/// likelihood (which then may not exist: `converged` says whether it was found). A comparison
/// of a policy with itself is ignored.
BradleyTerryFit fit_bradley_terry(const std::vector<PairOutcome>& outcomes, double prior_variance = 4.0);

/// The log-likelihood of the data for strengths `theta` (in the order of `policies`) and
/// log nu (ignored when no outcome is a tie); for tests and diagnostics.
double davidson_log_likelihood(const std::vector<PairOutcome>& outcomes, const std::vector<std::string>& policies,
                               const std::vector<double>& theta, double log_nu);

}  // namespace tra::station::eval
