#pragma once
// Statistics of the bench summary (definitions in docs/bench.md "Statistics"): success rates with
// Wilson intervals, pairwise Mann-Whitney U tests on final values with failures ranked worst and
// ties within a tolerance, Holm's step-down correction, the Vargha-Delaney A12 effect size, and
// COCO's expected running time with bootstrapped percentile intervals.
#include <cstdint>
#include <vector>

namespace receptune::bench {

struct Interval {
  double lo = 0, hi = 0;
};

/// Wilson score interval of a binomial proportion (successes of n), two-sided at normal quantile
/// z (1.959963984540054 for 95%); [0, 1] for n = 0.
Interval wilson_interval(long successes, long n, double z = 1.959963984540054);

/// Values made comparable with ties: sorted, every value within `tol` of the first value of its
/// run (|a - b| <= tol) is replaced by that first value; +inf (a failure) stays +inf and ties
/// with every other failure. Lower is better.
std::vector<double> tie_within(const std::vector<double>& x, const std::vector<double>& all, double tol);

struct MannWhitney {
  double u = 0;      ///< U of the first sample: #(x > y) + 0.5 #(x == y)  (scipy's U1)
  double p = 1;      ///< two-sided p-value
  bool exact = false;  ///< exact (conditional on the ties) distribution, else normal approximation
};
/// Mann-Whitney U test of x against y (two-sided). Exact - the permutation distribution of the
/// rank sum given the tied mid-ranks, p = min(1, 2 min(P(U <= u), P(U >= u))) - when
/// min(nx, ny) <= 20 and nx + ny <= 60; otherwise the normal approximation with the tie
/// correction and a continuity correction of 0.5 (scipy.stats.mannwhitneyu's "asymptotic").
MannWhitney mann_whitney_u(const std::vector<double>& x, const std::vector<double>& y);

/// Vargha-Delaney A12 = P(X < Y) + 0.5 P(X = Y) for lower-is-better values: the probability that
/// a run of x beats a run of y (0.5 = no effect).
double vargha_delaney_a12(const std::vector<double>& x, const std::vector<double>& y);

/// Holm's step-down adjusted p-values (same order as p; monotone; at most 1).
std::vector<double> holm_adjust(const std::vector<double>& p);

/// COCO's expected running time: the evaluations of all runs (a run that reached the target
/// counts its evaluations to the target, one that did not all its evaluations) over the number
/// of runs that reached it; +inf when none did. `to_target[i]` is +inf for a run that did not
/// reach it, `evaluations[i]` what the run used in all.
double expected_running_time(const std::vector<double>& to_target, const std::vector<double>& evaluations);

/// 10th and 90th percentiles of the ERT over `resamples` bootstrap resamples of the runs (with
/// replacement, the same number of runs), with a fixed seed so a summary is reproducible;
/// percentiles by linear interpolation between order statistics; +inf where a resample has no
/// success.
Interval bootstrap_ert(const std::vector<double>& to_target, const std::vector<double>& evaluations,
                       int resamples = 1000, std::uint64_t seed = 1);

}  // namespace receptune::bench
