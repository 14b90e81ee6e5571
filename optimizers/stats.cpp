#include "optimizers/stats.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

namespace opt::stats {

namespace {

// NaN has no place in an ordering: std::sort with NaN is undefined behaviour and a rank of NaN
// is meaningless, so reject it up front instead of returning garbage.
void require_no_nan(const std::vector<double>& values, const char* what) {
    for (double v : values) {
        if (std::isnan(v)) throw std::invalid_argument(std::string(what) + ": NaN in sample");
    }
}

struct Ranking {
    std::vector<double> ranks;
    std::vector<std::int64_t> doubled;  // 2 × each rank: integers, for the exact distribution
    double tie_sum = 0.0;  // Σ (t³ − t) over tie groups, for the variance correction
    bool has_ties = false;
};

// v >= v0 (sorted order); infinite values tie only with themselves.
bool tied(double v0, double v, double rel_tol) {
    if (v == v0) return true;
    if (!std::isfinite(v0) || !std::isfinite(v)) return false;
    return v - v0 <= rel_tol * std::max(std::abs(v0), std::abs(v));
}

Ranking rank_with_ties(const std::vector<double>& values, double rel_tol) {
    const std::size_t n = values.size();
    std::vector<std::size_t> order(n);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t i, std::size_t j) { return values[i] < values[j]; });
    Ranking r;
    r.ranks.resize(n);
    r.doubled.resize(n);
    for (std::size_t start = 0; start < n;) {
        std::size_t end = start + 1;
        while (end < n && tied(values[order[start]], values[order[end]], rel_tol)) ++end;
        // Positions start..end-1 hold ranks start+1..end; their mean is (start+1+end)/2.
        const double mean_rank = 0.5 * static_cast<double>(start + 1 + end);
        for (std::size_t k = start; k < end; ++k) {
            r.ranks[order[k]] = mean_rank;
            r.doubled[order[k]] = static_cast<std::int64_t>(start + 1 + end);
        }
        const double t = static_cast<double>(end - start);
        if (end - start > 1) {
            r.has_ties = true;
            r.tie_sum += t * t * t - t;
        }
        start = end;
    }
    return r;
}

// The exact two-sided p of a rank-sum: the fraction of the C(N, m) subsets of m of the pooled
// doubled ranks whose sum lies at least as far from its mean m·(N + 1) as `observed` does.
// ways[k][s] counts the k-subsets of the ranks seen so far with doubled sum s (exact in uint64:
// C(N, m) <= C(40, 20) ≈ 1.4e11 within kExactMaxProduct).
double exact_rank_sum_p(const std::vector<std::int64_t>& doubled, std::size_t m,
                        std::int64_t observed) {
    const auto total_sum =
        static_cast<std::size_t>(std::accumulate(doubled.begin(), doubled.end(), std::int64_t{0}));
    std::vector<std::vector<std::uint64_t>> ways(m + 1,
                                                 std::vector<std::uint64_t>(total_sum + 1, 0));
    ways[0][0] = 1;
    std::size_t seen = 0;
    for (const std::int64_t d : doubled) {
        seen += static_cast<std::size_t>(d);
        for (std::size_t k = m; k >= 1; --k)
            for (std::size_t s = seen; s >= static_cast<std::size_t>(d); --s)
                ways[k][s] += ways[k - 1][s - static_cast<std::size_t>(d)];
    }
    const auto n = static_cast<std::int64_t>(doubled.size());
    const std::int64_t mean = static_cast<std::int64_t>(m) * (n + 1);
    const std::int64_t distance = std::abs(observed - mean);
    std::uint64_t total = 0, extreme = 0;
    for (std::size_t s = 0; s <= total_sum; ++s) {
        total += ways[m][s];
        if (std::abs(static_cast<std::int64_t>(s) - mean) >= distance) extreme += ways[m][s];
    }
    return std::min(1.0, static_cast<double>(extreme) / static_cast<double>(total));
}

}  // namespace

double quantile(std::vector<double> values, double q) {
    if (values.empty()) throw std::invalid_argument("quantile: empty sample");
    if (!(q >= 0.0 && q <= 1.0)) throw std::invalid_argument("quantile: q outside [0, 1]");
    require_no_nan(values, "quantile");
    std::sort(values.begin(), values.end());
    const double h = static_cast<double>(values.size() - 1) * q;
    const auto lo = static_cast<std::size_t>(std::floor(h));
    const std::size_t hi = std::min(lo + 1, values.size() - 1);
    const double frac = h - static_cast<double>(lo);
    // Returning the order statistic itself when no interpolation is needed keeps infinite values
    // (e.g. ERT of an algorithm that never succeeds) from turning into inf − inf = NaN.
    if (frac == 0.0 || values[lo] == values[hi]) return values[lo];
    return values[lo] + frac * (values[hi] - values[lo]);
}

double median(std::vector<double> values) { return quantile(std::move(values), 0.5); }

std::vector<double> average_ranks(const std::vector<double>& values, double rel_tol) {
    if (values.empty()) throw std::invalid_argument("average_ranks: empty sample");
    require_no_nan(values, "average_ranks");
    return rank_with_ties(values, rel_tol).ranks;
}

MannWhitneyResult mann_whitney_u(const std::vector<double>& a, const std::vector<double>& b,
                                 double rel_tol) {
    if (a.empty() || b.empty()) throw std::invalid_argument("mann_whitney_u: empty sample");
    require_no_nan(a, "mann_whitney_u");
    require_no_nan(b, "mann_whitney_u");
    const std::size_t n_a = a.size(), n_b = b.size();
    std::vector<double> pooled(a);
    pooled.insert(pooled.end(), b.begin(), b.end());
    const Ranking ranking = rank_with_ties(pooled, rel_tol);
    double r_a = 0.0;
    for (std::size_t i = 0; i < n_a; ++i) r_a += ranking.ranks[i];
    const double na = static_cast<double>(n_a), nb = static_cast<double>(n_b);
    const double u = r_a - na * (na + 1.0) / 2.0;

    MannWhitneyResult result{u, 0.0, 1.0, false};
    if (n_a * n_b <= kExactMaxProduct) {
        // Under H0 every split of the pooled values (with their mid-ranks) into n_a and n_b is
        // equally likely; the smaller sample's rank sum is enumerated.
        const bool a_small = n_a <= n_b;
        std::int64_t observed = 0;
        for (std::size_t i = 0; i < pooled.size(); ++i)
            if ((i < n_a) == a_small) observed += ranking.doubled[i];
        result.p_two_sided = exact_rank_sum_p(ranking.doubled, a_small ? n_a : n_b, observed);
        result.exact = true;
        return result;
    }

    const double n = na + nb;
    const double mean = na * nb / 2.0;
    const double variance = na * nb / 12.0 * ((n + 1.0) - ranking.tie_sum / (n * (n - 1.0)));
    const double diff = u - mean;
    // |U − mean| <= 0.5 is indistinguishable from the centre after the continuity correction;
    // this also covers the all-tied case, where the variance is 0 and U equals the mean.
    if (std::abs(diff) <= 0.5 || !(variance > 0.0)) return result;
    const double corrected = diff > 0.0 ? diff - 0.5 : diff + 0.5;
    result.z = corrected / std::sqrt(variance);
    // 2·(1 − Φ(|z|)) = erfc(|z|/√2), without the cancellation of 1 − Φ in the far tail.
    result.p_two_sided = std::clamp(std::erfc(std::abs(result.z) / std::sqrt(2.0)), 0.0, 1.0);
    return result;
}

std::vector<double> holm_adjust(const std::vector<double>& p) {
    for (double v : p) {
        if (!(v >= 0.0 && v <= 1.0)) throw std::invalid_argument("holm_adjust: p outside [0, 1]");
    }
    const std::size_t m = p.size();
    std::vector<std::size_t> order(m);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t i, std::size_t j) { return p[i] < p[j]; });
    std::vector<double> adjusted(m);
    double running_max = 0.0;
    for (std::size_t k = 0; k < m; ++k) {
        // The running maximum enforces step-down monotonicity: a hypothesis is rejected only if
        // every smaller p-value was rejected too.
        const double scaled = static_cast<double>(m - k) * p[order[k]];
        running_max = std::max(running_max, std::min(1.0, scaled));
        adjusted[order[k]] = running_max;
    }
    return adjusted;
}

double expected_running_time(const std::vector<std::optional<double>>& evals_to_target,
                             const std::vector<double>& evals_used) {
    if (evals_to_target.empty()) throw std::invalid_argument("expected_running_time: no runs");
    if (evals_to_target.size() != evals_used.size()) {
        throw std::invalid_argument("expected_running_time: size mismatch");
    }
    double spent = 0.0;
    std::size_t successes = 0;
    for (std::size_t i = 0; i < evals_used.size(); ++i) {
        const double used = evals_used[i];
        if (!std::isfinite(used) || used < 0.0) {
            throw std::invalid_argument("expected_running_time: bad evaluation count");
        }
        if (evals_to_target[i]) {
            const double hit = *evals_to_target[i];
            // A hit after the run ended means the two vectors describe different runs.
            if (!std::isfinite(hit) || hit < 0.0 || hit > used) {
                throw std::invalid_argument("expected_running_time: bad evaluations to target");
            }
            spent += hit;
            ++successes;
        } else {
            spent += used;
        }
    }
    if (successes == 0) return std::numeric_limits<double>::infinity();
    return spent / static_cast<double>(successes);
}

double success_rate(const std::vector<std::optional<double>>& evals_to_target) {
    if (evals_to_target.empty()) throw std::invalid_argument("success_rate: no runs");
    const auto successes =
        std::count_if(evals_to_target.begin(), evals_to_target.end(),
                      [](const std::optional<double>& e) { return e.has_value(); });
    return static_cast<double>(successes) / static_cast<double>(evals_to_target.size());
}

}  // namespace opt::stats
