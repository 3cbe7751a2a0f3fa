#include "eval/stats.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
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

double mann_whitney_exact_two_sided(const std::vector<double>& x, const std::vector<double>& y) {
  const int n = static_cast<int>(x.size()), total = n + static_cast<int>(y.size());
  if (x.empty() || y.empty() || total > kMannWhitneyMaxValues) {
    throw std::invalid_argument("mann_whitney_exact_two_sided: samples of " + std::to_string(n) +
                                " and " + std::to_string(total - n) +
                                " values (each needs one, both at most " +
                                std::to_string(kMannWhitneyMaxValues) + " together)");
  }
  std::vector<double> pooled = x;
  pooled.insert(pooled.end(), y.begin(), y.end());
  // mean ranks, 1-based; doubled so that every rank sum is an integer
  std::vector<int> doubled_rank(static_cast<std::size_t>(total));
  for (int i = 0; i < total; ++i) {
    int below = 0, equal = 0;
    for (const double v : pooled) {
      below += v < pooled[static_cast<std::size_t>(i)] ? 1 : 0;
      equal += v == pooled[static_cast<std::size_t>(i)] ? 1 : 0;
    }
    doubled_rank[static_cast<std::size_t>(i)] = 2 * below + equal + 1;
  }
  const auto doubled_rank_sum = [&](std::uint32_t members) {
    int sum = 0;
    for (int i = 0; i < total; ++i) {
      if (members >> i & 1u) sum += doubled_rank[static_cast<std::size_t>(i)];
    }
    return sum;
  };
  // x's rank sum has the null mean n (total + 1) / 2
  const int doubled_mean = n * (total + 1);
  const int observed = std::abs(doubled_rank_sum((1u << n) - 1) - doubled_mean);
  long splits = 0, as_extreme = 0;
  for (std::uint32_t members = 0; members < (1u << total); ++members) {
    if (std::popcount(members) != n) continue;
    ++splits;
    as_extreme += std::abs(doubled_rank_sum(members) - doubled_mean) >= observed ? 1 : 0;
  }
  return static_cast<double>(as_extreme) / static_cast<double>(splits);
}

double mann_whitney_smallest_p(int n, int m) {
  if (n < 1 || m < 1) return 1.0;
  return std::min(1.0, 2.0 * std::exp(-log_choose(n + m, n)));
}

}  // namespace tra::station::eval
