#pragma once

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

}  // namespace tra::station::eval
