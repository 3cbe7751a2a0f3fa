#pragma once

#include <vector>

namespace tra::station::eval {

/// A two-sided confidence interval for a success rate, both ends in [0, 1].
struct Interval {
  double low = 0;
  double high = 1;
};

/// The Wilson score interval for `successes` of `trials` at normal quantile `z` (1.96 for 95%):
/// unlike the normal approximation it stays inside [0, 1] and is not empty at 0 or n successes.
/// No trials give [0, 1]. Throws std::invalid_argument unless 0 <= successes <= trials.
Interval wilson_interval(int successes, int trials, double z = 1.959963984540054);

/// Fisher's exact test, two-sided, for the 2 x 2 table {{a, b}, {c, d}} (for an evaluation: a of
/// a + b episodes of one method succeed, c of c + d of another): the probability, given the
/// margins, of a table at most as likely as the one observed. In [0, 1]. Throws
/// std::invalid_argument for a negative count.
double fisher_exact_two_sided(int a, int b, int c, int d);

/// The exact two-sided Wilcoxon-Mann-Whitney rank-sum test of two small samples (for an
/// evaluation: one method's success rates over its training seeds against another's). Tied values
/// share their mean rank, and the null distribution is enumerated over every split of the pooled
/// ranks, so the p-value is exact with ties too: the share of splits whose rank sum for `x` lies at
/// least as far from its mean as the observed one. In (0, 1]. Throws std::invalid_argument for an
/// empty sample or for more than kMannWhitneyMaxValues values in all.
double mann_whitney_exact_two_sided(const std::vector<double>& x, const std::vector<double>& y);
inline constexpr int kMannWhitneyMaxValues = 24;  ///< 2^24 splits to enumerate at most

/// The smallest p-value the test above can give for samples of `n` and `m` values (those without
/// ties): 2 / C(n + m, n), at most 1. Below 0.05 only from 4 and 4, or 3 and 5, values on.
double mann_whitney_smallest_p(int n, int m);

}  // namespace tra::station::eval
