#pragma once
// Statistics for comparing optimisers over seeds, in the style of COCO/BBOB and IOHprofiler:
// robust location (quantiles), a rank test that assumes nothing about the cost distribution
// (costs of stochastic optimisers are skewed and often tied at a floor), a multiple-comparison
// correction for pairwise tables, and expected running time to a target.
// Every function throws std::invalid_argument on bad input rather than returning NaN, so a broken
// benchmark table fails loudly instead of printing plausible numbers.
#include <optional>
#include <vector>

namespace opt::stats {

// Linear interpolation between order statistics (Hyndman-Fan type 7, as R's default and numpy's
// 'linear'): h = (n-1)q. Throws on empty input, NaN values, or q outside [0, 1].
double quantile(std::vector<double> values, double q);
double median(std::vector<double> values);

// Average ranks (1 = smallest), ties get the mean of their ranks. Throws on empty input or NaN.
// With rel_tol > 0, values within a relative tolerance count as tied: in sorted order a value v
// joins the tie group of the group's smallest value v0 when v − v0 <= rel_tol·max(|v0|, |v|)
// (measured from v0, so a chain of near neighbours does not tie values far apart).
std::vector<double> average_ranks(const std::vector<double>& values, double rel_tol = 0.0);

struct MannWhitneyResult {
    double u;            // U statistic of sample a: R_a - n_a(n_a+1)/2, R_a = sum of a's ranks in
                         // the pooled sample; equals #{a_i > b_j} + #{a_i == b_j}/2
    double z;            // normal approximation z (tie and continuity corrections); 0 if exact
    double p_two_sided;  // in [0, 1]: exact when n_a·n_b <= kExactMaxProduct, else normal
    bool exact;
};

// The exact test runs up to n_a·n_b = 400 (20 against 20, 10 against 40), ties or not.
constexpr std::size_t kExactMaxProduct = 400;

// Two-sided test that a and b come from the same distribution. Identical samples -> p = 1.
// Exact: the permutation distribution of the rank sum with the pooled sample's own mid-ranks
// (every split of the pooled values into n_a and n_b equally likely), p = P(|U − n_a·n_b/2| >=
// |u − n_a·n_b/2|); so ties are exact too. Above kExactMaxProduct: the normal approximation with
// the tie-corrected variance and a continuity correction. rel_tol: as average_ranks.
// Throws if either sample is empty or contains NaN.
MannWhitneyResult mann_whitney_u(const std::vector<double>& a, const std::vector<double>& b,
                                 double rel_tol = 0.0);

// Holm-Bonferroni step-down adjusted p-values, returned in the input order, monotone, capped at 1.
// Empty input gives an empty result (no comparisons to correct); throws on p outside [0, 1].
std::vector<double> holm_adjust(const std::vector<double>& p);

// Expected running time (Hansen et al., COCO): sum over all runs of the evaluations spent (until
// the target was reached for successful runs, the whole run for unsuccessful ones) divided by the
// number of successes; +infinity when no run succeeded. evals_to_target[i] is nullopt when run i
// never reached it. Throws on empty input, size mismatch, negative or non-finite counts, or a run
// that reached the target after more evaluations than it used.
double expected_running_time(const std::vector<std::optional<double>>& evals_to_target,
                             const std::vector<double>& evals_used);

// Fraction of runs that reached the target. Throws on empty input.
double success_rate(const std::vector<std::optional<double>>& evals_to_target);

}  // namespace opt::stats
