#include "eval/stats.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tra::station::eval {

Interval wilson_interval(int successes, int trials, double z) {
  if (trials < 0 || successes < 0 || successes > trials) {
    throw std::invalid_argument("wilson_interval: " + std::to_string(successes) + " successes of " +
                                std::to_string(trials) + " trials");
  }
  if (trials == 0) return {0.0, 1.0};
  const double n = trials;
  const double p = successes / n;
  const double z2 = z * z;
  const double denominator = 1.0 + z2 / n;
  const double centre = (p + z2 / (2.0 * n)) / denominator;
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2 / (4.0 * n * n)) / denominator;
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

namespace {
double log_choose(int n, int k) {
  return std::lgamma(n + 1.0) - std::lgamma(k + 1.0) - std::lgamma(n - k + 1.0);
}
}  // namespace

double fisher_exact_two_sided(int a, int b, int c, int d) {
  if (a < 0 || b < 0 || c < 0 || d < 0) {
    throw std::invalid_argument("fisher_exact_two_sided: negative count in {{" + std::to_string(a) +
                                ", " + std::to_string(b) + "}, {" + std::to_string(c) + ", " +
                                std::to_string(d) + "}}");
  }
  const int row = a + b, column = a + c, n = a + b + c + d;
  // the hypergeometric probability of the table with `x` in the top-left cell
  auto probability = [&](int x) {
    return std::exp(log_choose(row, x) + log_choose(n - row, column - x) - log_choose(n, column));
  };
  const double observed = probability(a);
  // tables as likely as the observed one count too, with a relative tolerance for rounding
  const double bound = observed * (1.0 + 1e-7);
  double p = 0;
  for (int x = std::max(0, column - (n - row)); x <= std::min(row, column); ++x) {
    const double px = probability(x);
    if (px <= bound) p += px;
  }
  return std::min(1.0, p);
}

}  // namespace tra::station::eval
