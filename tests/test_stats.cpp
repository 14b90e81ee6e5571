// Statistics for comparing optimisers over seeds. Every expected value is derived by hand, from a
// textbook closed form, or from an independent brute-force enumeration, never from this code.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "optimizers/stats.hpp"

using namespace opt::stats;

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Two-sided normal p-value written out independently of the library: 2·(1 − Φ(|z|)).
double normal_two_sided(double z) { return std::erfc(std::abs(z) / std::sqrt(2.0)); }
}  // namespace

// ---------------------------------------------------------------------------------------------
// Quantiles: type 7, h = (n−1)q, x[⌊h⌋] + (h − ⌊h⌋)(x[⌊h⌋+1] − x[⌊h⌋]).

TEST(StatsQuantile, EvenSizeByHand) {
    const std::vector<double> x = {1, 2, 3, 4};
    EXPECT_NEAR(quantile(x, 0.0), 1.0, 1e-12);
    EXPECT_NEAR(quantile(x, 0.1), 1.3, 1e-12);    // h = 0.3: 1 + 0.3·(2 − 1)
    EXPECT_NEAR(quantile(x, 0.25), 1.75, 1e-12);  // h = 0.75
    EXPECT_NEAR(quantile(x, 0.75), 3.25, 1e-12);  // h = 2.25: 3 + 0.25·(4 − 3)
    EXPECT_NEAR(quantile(x, 1.0), 4.0, 1e-12);
    EXPECT_NEAR(median(x), 2.5, 1e-12);  // h = 1.5
}

TEST(StatsQuantile, OddSizeUnsortedInput) {
    const std::vector<double> x = {3, 1, 5, 2, 4};  // sorted 1..5
    EXPECT_NEAR(median(x), 3.0, 1e-12);             // h = 2, no interpolation
    EXPECT_NEAR(quantile(x, 0.1), 1.4, 1e-12);      // h = 0.4
    EXPECT_NEAR(quantile(x, 0.9), 4.6, 1e-12);      // h = 3.6: 4 + 0.6·(5 − 4)
    EXPECT_NEAR(quantile(x, 0.625), 3.5, 1e-12);    // h = 2.5
    EXPECT_NEAR(median(std::vector<double>{10, -2, 7}), 7.0, 1e-12);
}

TEST(StatsQuantile, SingleElementIsEveryQuantile) {
    for (double q : {0.0, 0.3, 0.5, 1.0}) EXPECT_EQ(quantile({7.5}, q), 7.5);
}

TEST(StatsQuantile, InfiniteValuesAtOrderStatistics) {
    // A failed run's ERT is +inf; the median of {1, inf, inf} must be inf, not NaN.
    EXPECT_EQ(median({1.0, kInf, kInf}), kInf);
    EXPECT_EQ(median({1.0, 2.0, kInf}), 2.0);
}

TEST(StatsQuantile, BadInputThrows) {
    EXPECT_THROW(quantile({}, 0.5), std::invalid_argument);
    EXPECT_THROW(median({}), std::invalid_argument);
    EXPECT_THROW(quantile({1, 2}, -0.01), std::invalid_argument);
    EXPECT_THROW(quantile({1, 2}, 1.01), std::invalid_argument);
    EXPECT_THROW(quantile({1, 2}, kNaN), std::invalid_argument);
    EXPECT_THROW(quantile({1, kNaN}, 0.5), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Average ranks.

TEST(StatsRanks, TiesGetTheMeanRank) {
    const std::vector<double> expected = {1, 2.5, 2.5, 4};  // 20s share ranks 2 and 3
    EXPECT_EQ(average_ranks({10, 20, 20, 30}), expected);
}

TEST(StatsRanks, UnsortedWithATripleTie) {
    // Sorted: 1 → rank 1, 2 → rank 2, the three 3s share ranks 3, 4, 5 → 4.
    const std::vector<double> expected = {4, 1, 4, 4, 2};
    EXPECT_EQ(average_ranks({3, 1, 3, 3, 2}), expected);
    const std::vector<double> all_tied = {2, 2, 2};  // ranks 1, 2, 3 → 2
    EXPECT_EQ(average_ranks({9, 9, 9}), all_tied);
}

TEST(StatsRanks, BadInputThrows) {
    EXPECT_THROW(average_ranks({}), std::invalid_argument);
    EXPECT_THROW(average_ranks({1, kNaN}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Mann-Whitney U.

TEST(StatsMannWhitney, FullySeparatedSamplesExactP) {
    // a entirely below b: no a exceeds any b, so U = 0. Only the arrangements "all a first" and
    // "all b first" are as extreme, out of C(n_a+n_b, n_a): p = 2 / C(n_a+n_b, n_a).
    const MannWhitneyResult r33 = mann_whitney_u({1, 2, 3}, {4, 5, 6});
    EXPECT_EQ(r33.u, 0.0);
    EXPECT_TRUE(r33.exact);
    EXPECT_EQ(r33.z, 0.0);
    EXPECT_NEAR(r33.p_two_sided, 2.0 / 20.0, 1e-15);  // C(6, 3) = 20

    const MannWhitneyResult r55 = mann_whitney_u({1, 2, 3, 4, 5}, {6, 7, 8, 9, 10});
    EXPECT_EQ(r55.u, 0.0);
    EXPECT_TRUE(r55.exact);
    EXPECT_NEAR(r55.p_two_sided, 2.0 / 252.0, 1e-15);  // C(10, 5) = 252

    // a entirely above b: U = n_a·n_b, the other tail, same p.
    const MannWhitneyResult above = mann_whitney_u({6, 7, 8, 9, 10}, {1, 2, 3, 4, 5});
    EXPECT_EQ(above.u, 25.0);
    EXPECT_NEAR(above.p_two_sided, 2.0 / 252.0, 1e-15);

    // Unequal sizes: C(2+4, 2) = 15.
    EXPECT_NEAR(mann_whitney_u({0.1, 0.2}, {1, 2, 3, 4}).p_two_sided, 2.0 / 15.0, 1e-15);
}

TEST(StatsMannWhitney, SmallExactTailsByEnumeration) {
    // n = 3, 3: the orderings (a/b read from smallest) with U <= 2 are
    // aaabbb (U=0), aababb (U=1), aabbab (U=2), abaabb (U=2): P(U <= 1) = 2/20, P(U <= 2) = 4/20.
    const MannWhitneyResult u1 = mann_whitney_u({1, 2, 4}, {3, 5, 6});  // a a b a b b
    EXPECT_EQ(u1.u, 1.0);
    EXPECT_NEAR(u1.p_two_sided, 2.0 * 2.0 / 20.0, 1e-15);
    const MannWhitneyResult u2 = mann_whitney_u({1, 3, 4}, {2, 5, 6});  // a b a a b b
    EXPECT_EQ(u2.u, 2.0);
    EXPECT_NEAR(u2.p_two_sided, 2.0 * 4.0 / 20.0, 1e-15);
    // The centre of the distribution (U = 4 or 5 of 0..9) gives p capped at 1.
    const MannWhitneyResult mid = mann_whitney_u({1, 4, 6}, {2, 3, 5});  // a b b a b a: U = 0+2+3
    EXPECT_EQ(mid.u, 5.0);
    EXPECT_EQ(mid.p_two_sided, 1.0);
}

TEST(StatsMannWhitney, ExactMatchesBruteForceEnumerationFor4And5) {
    // Independent check of the exact distribution: enumerate every choice of which 4 of the 9
    // pooled positions belong to a, tally U, and compare every two-sided p.
    const int n_a = 4, n_b = 5, n = n_a + n_b;
    std::vector<std::uint64_t> count(n_a * n_b + 1, 0);
    std::uint64_t total = 0;
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
        if (__builtin_popcount(mask) != n_a) continue;
        int u = 0, b_seen = 0;
        for (int pos = 0; pos < n; ++pos) {
            if (mask & (1u << pos)) {
                u += b_seen;
            } else {
                ++b_seen;
            }
        }
        ++count[u];
        ++total;
    }
    ASSERT_EQ(total, 126u);  // C(9, 4)
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
        if (__builtin_popcount(mask) != n_a) continue;
        std::vector<double> a, b;
        int u = 0, b_seen = 0;
        for (int pos = 0; pos < n; ++pos) {
            if (mask & (1u << pos)) {
                a.push_back(pos);
                u += b_seen;
            } else {
                b.push_back(pos);
                ++b_seen;
            }
        }
        std::uint64_t below = 0, above = 0;
        for (int k = 0; k <= n_a * n_b; ++k) {
            if (k <= u) below += count[k];
            if (k >= u) above += count[k];
        }
        const double expected = std::min(1.0, 2.0 * std::min(below, above) / 126.0);
        const MannWhitneyResult r = mann_whitney_u(a, b);
        ASSERT_TRUE(r.exact);
        ASSERT_EQ(r.u, u);
        ASSERT_NEAR(r.p_two_sided, expected, 1e-14) << "U = " << u;
    }
}

TEST(StatsMannWhitney, USymmetry) {
    const std::vector<double> a = {1.5, 3.0, 3.0, 7.0, 0.2};
    const std::vector<double> b = {3.0, 2.0, 8.0};
    const MannWhitneyResult ab = mann_whitney_u(a, b);
    const MannWhitneyResult ba = mann_whitney_u(b, a);
    EXPECT_NEAR(ab.u + ba.u, 5.0 * 3.0, 1e-12);
    EXPECT_NEAR(ab.p_two_sided, ba.p_two_sided, 1e-15);
    EXPECT_NEAR(ab.z, -ba.z, 1e-15);
    // U_a by pair counting (ties count 1/2): 1.5 → 0; each 3.0 beats 2 and ties 3 → 1.5;
    // 7.0 beats 3 and 2 → 2; 0.2 → 0.
    EXPECT_NEAR(ab.u, 0.0 + 1.5 + 1.5 + 2.0 + 0.0, 1e-12);
}

// The exact two-sided p of a tied (or untied) pair of samples, by brute force written apart
// from the library: every way to pick which n_a of the pooled values are "a", U by pair counting
// (#{x > y} + #{x == y}/2, no ranks), p = the share of splits with |U − n_a·n_b/2| at least the
// observed one.
double brute_force_p(const std::vector<double>& a, const std::vector<double>& b) {
    std::vector<double> pooled(a);
    pooled.insert(pooled.end(), b.begin(), b.end());
    const int n = static_cast<int>(pooled.size()), n_a = static_cast<int>(a.size());
    const auto pair_u = [](const std::vector<double>& x, const std::vector<double>& y) {
        double u = 0;
        for (double xi : x)
            for (double yj : y) u += xi > yj ? 1.0 : xi == yj ? 0.5 : 0.0;
        return u;
    };
    const double centre = 0.5 * static_cast<double>(a.size() * b.size());
    const double observed = std::abs(pair_u(a, b) - centre);
    std::uint64_t total = 0, extreme = 0;
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
        if (__builtin_popcount(mask) != n_a) continue;
        std::vector<double> x, y;
        for (int i = 0; i < n; ++i) (mask & (1u << i) ? x : y).push_back(pooled[i]);
        ++total;
        if (std::abs(pair_u(x, y) - centre) >= observed - 1e-9) ++extreme;
    }
    return static_cast<double>(extreme) / static_cast<double>(total);
}

TEST(StatsMannWhitney, TiesAreExactAgainstABruteForceEnumeration) {
    // 3 against 3, every a below every b, ties inside a: only the split {1, 1, 2} | {3, 4, 5}
    // and its mirror are as extreme, 2 of C(6, 3) = 20 (the normal approximation said 0.0593).
    const MannWhitneyResult r = mann_whitney_u({1, 1, 2}, {3, 4, 5});
    EXPECT_TRUE(r.exact);
    EXPECT_EQ(r.u, 0.0);
    EXPECT_NEAR(r.p_two_sided, 0.1, 1e-15);
    EXPECT_NEAR(brute_force_p({1, 1, 2}, {3, 4, 5}), 0.1, 1e-15);
    // Ties across the samples, at a floor, everything tied but one: against the enumeration.
    const std::vector<std::pair<std::vector<double>, std::vector<double>>> cases = {
        {{1, 2, 2, 3}, {2, 3, 4, 5}},
        {{5, 5, 5, 1}, {5, 5, 2, 9, 9}},
        {{0, 0, 0}, {0, 0, 1}},
        {{1, 1, 1, 1, 2, 2}, {1, 2, 2, 3, 3, 3, 3}},
        {{0.5, 0.5, 0.7}, {0.5, 0.9, 0.9, 0.9, 1.2, 0.5}},
    };
    for (const auto& [a, b] : cases) {
        const MannWhitneyResult m = mann_whitney_u(a, b);
        ASSERT_TRUE(m.exact);
        EXPECT_NEAR(m.p_two_sided, brute_force_p(a, b), 1e-12) << a.size() << " vs " << b.size();
    }
    // A fixed pseudo-random family of tied samples from {0, 1, 2, 3} (a linear congruential
    // sequence, so the cases never change), sizes 3..8 against 3..8.
    std::uint32_t state = 12345;
    const auto next = [&] {
        state = state * 1664525u + 1013904223u;
        return static_cast<double>((state >> 16) % 4);
    };
    for (int n_a = 3; n_a <= 8; n_a += 1)
        for (int n_b = 3; n_b + n_a <= 15; n_b += 2) {
            std::vector<double> a(n_a), b(n_b);
            for (auto& x : a) x = next();
            for (auto& x : b) x = next() + 0.5 * (n_b % 3 == 0);
            EXPECT_NEAR(mann_whitney_u(a, b).p_two_sided, brute_force_p(a, b), 1e-12)
                << n_a << " vs " << n_b;
        }
}

TEST(StatsMannWhitney, PublishedCriticalValuesOfU) {
    // Tables of the Mann–Whitney U (e.g. Siegel & Castellan, Table J): two-sided α = 0.05,
    // the critical U is 2 for 5 against 5 and 23 for 10 against 10 (U <= critical: reject).
    const auto p_of_u_5 = [](int u) {  // a's k-th value above u_k of b = {1..5}: Σ u_k = u
        std::vector<double> a = {0.5, 0.5, 0.5, 0.5, 0.5};
        for (int k = 0; k < u; ++k) a[4 - k % 5] += 1.0;
        for (double& x : a) x += 0.01 * (&x - &a[0]);  // no ties: distinct values
        return mann_whitney_u(a, {1, 2, 3, 4, 5});
    };
    EXPECT_EQ(p_of_u_5(2).u, 2.0);
    EXPECT_LE(p_of_u_5(2).p_two_sided, 0.05);
    EXPECT_EQ(p_of_u_5(3).u, 3.0);
    EXPECT_GT(p_of_u_5(3).p_two_sided, 0.05);
    const std::vector<double> b = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10};
    // Seven a's below every b, one above 3 b's, two above all 10: U = 23; one more: 24.
    const std::vector<double> a23 = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 3.5, 10.5, 10.6};
    const std::vector<double> a24 = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 4.5, 10.5, 10.6};
    const MannWhitneyResult r23 = mann_whitney_u(a23, b), r24 = mann_whitney_u(a24, b);
    EXPECT_EQ(r23.u, 23.0);
    EXPECT_EQ(r24.u, 24.0);
    EXPECT_LE(r23.p_two_sided, 0.05);
    EXPECT_GT(r24.p_two_sided, 0.05);
}

TEST(StatsMannWhitney, TiesAboveTheExactLimitUseTheNormalApproximationByHand) {
    // 21 against 21 (n_a·n_b = 441 > 400): a = 0 ×11, 1 ×10; b = 1 ×10, 2 ×11. Pooled ranks:
    // the 0s 1..11 (mean 6), the 1s 12..31 (mean 21.5), the 2s 32..42 (mean 37).
    // R_a = 11·6 + 10·21.5 = 281, U = 281 − 231 = 50 (pairs: ten 1s tie ten b's, 0.5 each).
    // Ties: Σ(t³ − t) = 2·(1331 − 11) + (8000 − 20) = 10620; N = 42.
    std::vector<double> a(11, 0.0), b(10, 1.0);
    a.insert(a.end(), 10, 1.0);
    b.insert(b.end(), 11, 2.0);
    const MannWhitneyResult r = mann_whitney_u(a, b);
    EXPECT_FALSE(r.exact);
    EXPECT_NEAR(r.u, 50.0, 1e-12);
    const double var = 441.0 / 12.0 * (43.0 - 10620.0 / (42.0 * 41.0));
    const double z = (50.0 - 220.5 + 0.5) / std::sqrt(var);
    EXPECT_NEAR(r.z, z, 1e-12);
    EXPECT_NEAR(r.p_two_sided, normal_two_sided(z), 1e-15);
}

TEST(StatsRanks, CostsWithinARelativeToleranceAreTied) {
    // The pair: equal to 11 digits, apart in the 12th.
    const std::vector<double> v = {0.0055315800271, 0.0055315800270, 0.006};
    EXPECT_EQ(average_ranks(v), (std::vector<double>{2, 1, 3}));
    EXPECT_EQ(average_ranks(v, 1e-9), (std::vector<double>{1.5, 1.5, 3}));
    // Measured from the group's smallest value: 1, 1 + 0.6e-9, 1 + 1.2e-9 do not chain.
    EXPECT_EQ(average_ranks({1.0 + 1.2e-9, 1.0, 1.0 + 0.6e-9}, 1e-9),
              (std::vector<double>{3, 1.5, 1.5}));
    // Infinite values tie with each other (a failed algorithm's median), not with the finite.
    EXPECT_EQ(average_ranks({kInf, 1.0, kInf}, 1e-9), (std::vector<double>{2.5, 1, 2.5}));
    // The test sees the same ties: {1, 1 + 1e-12} against {1 + 2e-12, 1}: all tied, p = 1.
    EXPECT_EQ(mann_whitney_u({1.0, 1.0 + 1e-12}, {1.0 + 2e-12, 1.0}, 1e-9).p_two_sided, 1.0);
}

TEST(StatsMannWhitney, LargeSamplesUseTheNormalApproximation) {
    // n_a = 26 > 25, fully separated: U = 0, mean = 338, var = 26·26/12 · 53 (no ties).
    std::vector<double> a, b;
    for (int i = 0; i < 26; ++i) {
        a.push_back(i);
        b.push_back(100 + i);
    }
    const MannWhitneyResult r = mann_whitney_u(a, b);
    EXPECT_FALSE(r.exact);
    EXPECT_EQ(r.u, 0.0);
    const double z = (0.0 - 338.0 + 0.5) / std::sqrt(26.0 * 26.0 / 12.0 * 53.0);
    EXPECT_NEAR(r.z, z, 1e-12);
    EXPECT_NEAR(r.p_two_sided, normal_two_sided(z), 1e-15);
    EXPECT_GT(r.p_two_sided, 0.0);
    EXPECT_LT(r.p_two_sided, 1e-8);
}

TEST(StatsMannWhitney, IdenticalSamplesGiveP1) {
    const MannWhitneyResult r = mann_whitney_u({3, 1, 2, 5}, {3, 1, 2, 5});
    EXPECT_NEAR(r.u, 8.0, 1e-12);  // n_a·n_b/2: every a ties one b, exceeds the smaller ones
    EXPECT_EQ(r.z, 0.0);
    EXPECT_EQ(r.p_two_sided, 1.0);
    // Everything tied: the tie-corrected variance is 0, U sits on the mean.
    const MannWhitneyResult flat = mann_whitney_u({5, 5, 5}, {5, 5});
    EXPECT_NEAR(flat.u, 3.0, 1e-12);
    EXPECT_EQ(flat.p_two_sided, 1.0);
}

TEST(StatsMannWhitney, ExactAndNormalAgreeFor20And20) {
    // a = 0..19, b = 3.5..22.5: a_i exceeds b_j iff j <= a_i − 4, i.e. a_i − 3 of the b's for
    // a_i = 4..19, so U = 1 + 2 + ... + 16 = 136. No ties, sizes <= 25: exact.
    std::vector<double> a, b;
    for (int i = 0; i < 20; ++i) {
        a.push_back(i);
        b.push_back(i + 3.5);
    }
    const MannWhitneyResult r = mann_whitney_u(a, b);
    ASSERT_TRUE(r.exact);
    EXPECT_EQ(r.u, 136.0);
    // Normal approximation by hand: mean 200, var = 400/12 · 41, z = (136 − 200 + 0.5)/sd.
    const double z = (136.0 - 200.0 + 0.5) / std::sqrt(400.0 / 12.0 * 41.0);
    EXPECT_NEAR(z, -1.71774, 1e-4);
    EXPECT_NEAR(r.p_two_sided, normal_two_sided(z), 0.02);
    EXPECT_GT(r.p_two_sided, 0.05);  // the approximation's ~0.086 is not significant either
    EXPECT_LT(r.p_two_sided, 0.12);
}

TEST(StatsMannWhitney, BadInputThrows) {
    EXPECT_THROW(mann_whitney_u({}, {1, 2}), std::invalid_argument);
    EXPECT_THROW(mann_whitney_u({1, 2}, {}), std::invalid_argument);
    EXPECT_THROW(mann_whitney_u({1, kNaN}, {1, 2}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Holm-Bonferroni.

TEST(StatsHolm, StepDownByHand) {
    // Sorted: 0.005·4 = 0.02, 0.01·3 = 0.03, 0.03·2 = 0.06, 0.04·1 = 0.04 → running max 0.06.
    const std::vector<double> adj = holm_adjust({0.01, 0.04, 0.03, 0.005});
    ASSERT_EQ(adj.size(), 4u);
    EXPECT_NEAR(adj[0], 0.03, 1e-15);
    EXPECT_NEAR(adj[1], 0.06, 1e-15);
    EXPECT_NEAR(adj[2], 0.06, 1e-15);
    EXPECT_NEAR(adj[3], 0.02, 1e-15);
}

TEST(StatsHolm, CapsAtOne) {
    // Sorted: 0.4·3 = 1.2 → 1, 0.7·2 = 1.4 → 1, 0.9·1 = 0.9 → max 1.
    const std::vector<double> ones = {1.0, 1.0, 1.0};
    EXPECT_EQ(holm_adjust({0.4, 0.9, 0.7}), ones);
    // 0.3·2 = 0.6, 0.8·1 = 0.8.
    const std::vector<double> adj = holm_adjust({0.8, 0.3});
    EXPECT_NEAR(adj[0], 0.8, 1e-15);
    EXPECT_NEAR(adj[1], 0.6, 1e-15);
}

TEST(StatsHolm, SingleAndEmpty) {
    EXPECT_EQ(holm_adjust({0.2}), std::vector<double>{0.2});
    EXPECT_TRUE(holm_adjust({}).empty());
}

TEST(StatsHolm, BadInputThrows) {
    EXPECT_THROW(holm_adjust({0.1, 1.5}), std::invalid_argument);
    EXPECT_THROW(holm_adjust({-0.1}), std::invalid_argument);
    EXPECT_THROW(holm_adjust({kNaN}), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Expected running time and success rate.

TEST(StatsErt, SuccessesAndFailuresByHand) {
    // Successful runs count up to the hit, the failure counts its whole run: (100+1000+300)/2.
    const std::vector<std::optional<double>> hits = {100.0, std::nullopt, 300.0};
    EXPECT_NEAR(expected_running_time(hits, {500, 1000, 300}), 700.0, 1e-12);
    EXPECT_NEAR(success_rate(hits), 2.0 / 3.0, 1e-15);
}

TEST(StatsErt, AllSucceededIsTheMeanHit) {
    const std::vector<std::optional<double>> hits = {100.0, 200.0};
    EXPECT_NEAR(expected_running_time(hits, {100, 200}), 150.0, 1e-12);
    EXPECT_EQ(success_rate(hits), 1.0);
}

TEST(StatsErt, AllFailedIsInfinite) {
    const std::vector<std::optional<double>> hits = {std::nullopt, std::nullopt};
    EXPECT_EQ(expected_running_time(hits, {1000, 1000}), kInf);
    EXPECT_EQ(success_rate(hits), 0.0);
}

TEST(StatsErt, BadInputThrows) {
    EXPECT_THROW(expected_running_time({}, {}), std::invalid_argument);
    EXPECT_THROW(expected_running_time({100.0, std::nullopt}, {500}), std::invalid_argument);
    EXPECT_THROW(expected_running_time({std::nullopt}, {-1}), std::invalid_argument);
    EXPECT_THROW(expected_running_time({std::nullopt}, {kInf}), std::invalid_argument);
    EXPECT_THROW(expected_running_time({600.0}, {500}), std::invalid_argument);  // hit after end
    EXPECT_THROW(success_rate({}), std::invalid_argument);
}
