#include "eval/leaderboard.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>

namespace tra::station::eval {
namespace {

using Matrix = std::vector<std::vector<double>>;

constexpr int kMaxIterations = 100;
constexpr double kTolerance = 1e-10;
constexpr double kDivergedStrength = 8;

// the comparisons with policies as indices into a sorted list of names
struct Indexed {
  std::vector<std::string> policies;
  struct Game {
    int i = 0, j = 0;
    PairOutcome::Winner winner;
  };
  std::vector<Game> games;
  bool ties = false;
};

Indexed index_outcomes(const std::vector<PairOutcome>& outcomes) {
  Indexed out;
  std::map<std::string, int> index;
  for (const PairOutcome& o : outcomes) index.emplace(o.first, 0), index.emplace(o.second, 0);
  for (auto& [name, i] : index) {
    i = static_cast<int>(out.policies.size());
    out.policies.push_back(name);
  }
  for (const PairOutcome& o : outcomes) {
    if (o.first == o.second) continue;
    out.games.push_back({index[o.first], index[o.second], o.winner});
    out.ties = out.ties || o.winner == PairOutcome::Winner::kTie;
  }
  return out;
}

// the negative log-likelihood's gradient and Hessian over (theta..., log nu when ties)
struct Derivatives {
  double nll = 0;
  std::vector<double> gradient;
  Matrix hessian;
};

Derivatives derivatives(const Indexed& data, const std::vector<double>& x) {
  const int n = static_cast<int>(data.policies.size());
  const int size = static_cast<int>(x.size());
  Derivatives d{0, std::vector<double>(size, 0.0), Matrix(size, std::vector<double>(size, 0.0))};
  const int eta = n;  // the index of log nu, when there are ties
  for (const Indexed::Game& g : data.games) {
    const double wi = std::exp(x[g.i]), wj = std::exp(x[g.j]);
    const double t = data.ties ? std::exp(x[eta] + (x[g.i] + x[g.j]) / 2) : 0.0;
    const double D = wi + wj + t;
    const double qi = (wi + t / 2) / D, qj = (wj + t / 2) / D, qt = t / D;
    // -log P = log D - (the outcome's numerator's log, linear in x)
    double numerator = 0;
    switch (g.winner) {
      case PairOutcome::Winner::kFirst:
        numerator = x[g.i];
        d.gradient[g.i] -= 1;
        break;
      case PairOutcome::Winner::kSecond:
        numerator = x[g.j];
        d.gradient[g.j] -= 1;
        break;
      case PairOutcome::Winner::kTie:
        numerator = x[eta] + (x[g.i] + x[g.j]) / 2;
        d.gradient[eta] -= 1, d.gradient[g.i] -= 0.5, d.gradient[g.j] -= 0.5;
        break;
    }
    d.nll += std::log(D) - numerator;
    d.gradient[g.i] += qi;
    d.gradient[g.j] += qj;
    d.hessian[g.i][g.i] += (wi + t / 4) / D - qi * qi;
    d.hessian[g.j][g.j] += (wj + t / 4) / D - qj * qj;
    d.hessian[g.i][g.j] += (t / 4) / D - qi * qj;
    d.hessian[g.j][g.i] += (t / 4) / D - qi * qj;
    if (data.ties) {
      d.gradient[eta] += qt;
      d.hessian[eta][eta] += qt - qt * qt;
      for (const auto& [k, q] : {std::pair{g.i, qi}, std::pair{g.j, qj}}) {
        d.hessian[k][eta] += t / 2 / D - q * qt;
        d.hessian[eta][k] += t / 2 / D - q * qt;
      }
    }
  }
  return d;
}

// the inverse by Gauss-Jordan with partial pivoting; throws for a singular matrix
Matrix inverse(Matrix a) {
  const std::size_t n = a.size();
  Matrix inv(n, std::vector<double>(n, 0.0));
  for (std::size_t i = 0; i < n; ++i) inv[i][i] = 1;
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t pivot = c;
    for (std::size_t r = c + 1; r < n; ++r) {
      if (std::abs(a[r][c]) > std::abs(a[pivot][c])) pivot = r;
    }
    if (std::abs(a[pivot][c]) < 1e-14) throw std::runtime_error("singular Hessian");
    std::swap(a[c], a[pivot]);
    std::swap(inv[c], inv[pivot]);
    const double scale = a[c][c];
    for (std::size_t k = 0; k < n; ++k) a[c][k] /= scale, inv[c][k] /= scale;
    for (std::size_t r = 0; r < n; ++r) {
      if (r == c || a[r][c] == 0) continue;
      const double f = a[r][c];
      for (std::size_t k = 0; k < n; ++k) a[r][k] -= f * a[c][k], inv[r][k] -= f * inv[c][k];
    }
  }
  return inv;
}

}  // namespace

double davidson_log_likelihood(const std::vector<PairOutcome>& outcomes, const std::vector<std::string>& policies,
                               const std::vector<double>& theta, double log_nu) {
  Indexed data = index_outcomes(outcomes);
  std::vector<double> x(data.policies.size() + (data.ties ? 1 : 0), 0.0);
  for (std::size_t k = 0; k < data.policies.size(); ++k) {
    const auto it = std::find(policies.begin(), policies.end(), data.policies[k]);
    if (it == policies.end()) throw std::invalid_argument("no strength for policy '" + data.policies[k] + "'");
    x[k] = theta.at(static_cast<std::size_t>(it - policies.begin()));
  }
  if (data.ties) x.back() = log_nu;
  return -derivatives(data, x).nll;
}

BradleyTerryFit fit_bradley_terry(const std::vector<PairOutcome>& outcomes, double prior_variance) {
  if (prior_variance < 0) throw std::invalid_argument("prior variance must be >= 0");
  const Indexed data = index_outcomes(outcomes);
  const int n = static_cast<int>(data.policies.size());
  const int size = n + (data.ties ? 1 : 0);
  const double lambda = prior_variance > 0 ? 1.0 / prior_variance : 0.0;
  BradleyTerryFit fit;
  std::vector<double> x(size, 0.0);
  // the unit vector along which the likelihood does not change (every theta moved alike)
  std::vector<double> common(size, 0.0);
  for (int k = 0; k < n; ++k) common[k] = 1.0 / std::sqrt(static_cast<double>(n));

  // the objective's Hessian made invertible along `common` when no prior does it
  const auto objective = [&](const std::vector<double>& at) {
    Derivatives d = derivatives(data, at);
    for (int k = 0; k < size; ++k) {
      d.nll += lambda * at[k] * at[k] / 2;
      d.gradient[k] += lambda * at[k];
      d.hessian[k][k] += lambda;
      if (lambda == 0) {
        for (int m = 0; m < size; ++m) d.hessian[k][m] += common[k] * common[m];
      }
    }
    return d;
  };

  if (n == 0) return fit;
  for (fit.iterations = 0; fit.iterations < kMaxIterations; ++fit.iterations) {
    const Derivatives d = objective(x);
    double norm = 0;
    for (const double g : d.gradient) norm = std::max(norm, std::abs(g));
    if (norm < kTolerance) {
      fit.converged = true;
      break;
    }
    Matrix inv;
    try {
      inv = inverse(d.hessian);
    } catch (const std::runtime_error&) {
      break;
    }
    std::vector<double> step(size, 0.0);
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) step[r] -= inv[r][c] * d.gradient[c];
    }
    // halve the step until the objective does not rise (Newton can overshoot far from the fit)
    double scale = 1;
    std::vector<double> next(size);
    for (int halvings = 0; halvings < 30; ++halvings, scale /= 2) {
      for (int k = 0; k < size; ++k) next[k] = x[k] + scale * step[k];
      if (objective(next).nll <= d.nll + 1e-12) break;
    }
    x = next;
    double mean = 0;
    for (int k = 0; k < n; ++k) mean += x[k] / n;
    if (lambda == 0) {
      for (int k = 0; k < n; ++k) x[k] -= mean;
    }
  }

  // a strength past e^8 (odds of 1e7 between two policies) is a maximum at infinity that Newton has walked towards, not a fit
  for (int k = 0; k < size; ++k) fit.converged = fit.converged && std::abs(x[k]) < kDivergedStrength;

  // covariance: the inverse Hessian with the common direction projected out
  const Derivatives at_fit = objective(x);
  Matrix covariance(size, std::vector<double>(size, 0.0));
  try {
    const Matrix inv = inverse(at_fit.hessian);
    Matrix projector(size, std::vector<double>(size, 0.0));
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) projector[r][c] = (r == c ? 1.0 : 0.0) - common[r] * common[c];
    }
    Matrix left(size, std::vector<double>(size, 0.0));
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) {
        for (int k = 0; k < size; ++k) left[r][c] += projector[r][k] * inv[k][c];
      }
    }
    for (int r = 0; r < size; ++r) {
      for (int c = 0; c < size; ++c) {
        for (int k = 0; k < size; ++k) covariance[r][c] += left[r][k] * projector[k][c];
      }
    }
  } catch (const std::runtime_error&) {
    fit.converged = false;
  }
  fit.log_likelihood = -derivatives(data, x).nll;
  if (data.ties) {
    fit.tie_parameter = std::exp(x[n]);
    fit.log_tie_standard_error = std::sqrt(std::max(0.0, covariance[n][n]));
  }
  for (int k = 0; k < n; ++k) {
    Rating r;
    r.policy = data.policies[k];
    r.strength = x[k];
    r.standard_error = std::sqrt(std::max(0.0, covariance[k][k]));
    fit.ratings.push_back(r);
  }
  for (const Indexed::Game& g : data.games) {
    Rating& a = fit.ratings[g.i];
    Rating& b = fit.ratings[g.j];
    ++a.comparisons, ++b.comparisons;
    switch (g.winner) {
      case PairOutcome::Winner::kFirst: ++a.wins, ++b.losses; break;
      case PairOutcome::Winner::kSecond: ++b.wins, ++a.losses; break;
      case PairOutcome::Winner::kTie: ++a.ties, ++b.ties; break;
    }
  }
  std::stable_sort(fit.ratings.begin(), fit.ratings.end(),
                   [](const Rating& a, const Rating& b) { return a.strength > b.strength; });
  return fit;
}

}  // namespace tra::station::eval
