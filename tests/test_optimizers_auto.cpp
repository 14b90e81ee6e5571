// The auto method (README "The auto method") on functions whose minima are known in closed form:
// an optimum on a face of the box with a gain four decades below its upper bound, Rosenbrock's
// valley, a narrow deep basin beside a broad shallow one; its batches keep the engine busy, and
// bad settings are refused.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "optimizers/auto_optimizer.hpp"
#include "optimizers/optimizer.hpp"

namespace {

opt::Problem problem(std::vector<double> lower, std::vector<double> upper,
                     double (*fn)(const double*), std::vector<std::size_t>* batches = nullptr) {
    opt::Problem p;
    const std::size_t d = lower.size();
    p.lower = std::move(lower);
    p.upper = std::move(upper);
    static const char* const kNames[] = {"g1", "g2", "g3"};
    for (std::size_t i = 0; i < d; ++i) p.names.emplace_back(kNames[i]);
    p.objective = [fn, d, batches](std::span<const double> x, std::span<double> f) {
        if (batches) batches->push_back(f.size());
        for (std::size_t i = 0; i < f.size(); ++i) f[i] = fn(x.data() + i * d);
    };
    return p;
}

opt::Result run(const opt::Problem& p, std::uint64_t seed, std::uint64_t evals = 3000) {
    opt::RunOptions o;
    o.seed = seed;
    o.budget.max_evals = evals;
    return opt::make_optimizer("auto")->minimize(p, o);
}

// In a tuning box (c in [0.1, 20], k in [0.1, 50], n in [0, 0.1]): the unconstrained minimum has
// c = 25, outside the box, so the constrained one is on the face c = 20 with the value
// ((25 − 20)/20)² = 0.0625; k* = 0.6 is at 1 % of its range and n* = 5e-5 at 0.05 % of its.
double face_and_tiny(const double* x) {
    const double a = (x[0] - 25.0) / 20.0, b = (x[1] - 0.6) / 0.6, c = (x[2] - 5e-5) / 5e-5;
    return a * a + b * b + c * c;
}

double rosenbrock(const double* x) {
    return 100 * (x[1] - x[0] * x[0]) * (x[1] - x[0] * x[0]) + (1 - x[0]) * (1 - x[0]);
}

// A broad basin of depth 0.5 around (0.3, 0.6) covering most of the unit square, and a narrow
// one of depth 0 around (0.85, 0.1) (radius about 0.1 where it is below the broad one).
double two_basins(const double* x) {
    const double b0 = x[0] - 0.3, b1 = x[1] - 0.6, n0 = x[0] - 0.85, n1 = x[1] - 0.1;
    return std::min(0.5 + (b0 * b0 + b1 * b1), 50.0 * (n0 * n0 + n1 * n1));
}

TEST(OptAuto, ReachesAnOptimumOnAFaceWithATinyGain) {
    for (std::uint64_t seed : {1, 2, 3}) {
        SCOPED_TRACE(seed);
        const auto r = run(problem({0.1, 0.1, 0}, {20, 50, 0.1}, face_and_tiny), seed);
        EXPECT_EQ(r.best_x[0], 20.0);  // on the face, exactly
        EXPECT_NEAR(r.best_x[1], 0.6, 1e-4);
        EXPECT_NEAR(r.best_x[2], 5e-5, 1e-8);
        EXPECT_LE(r.best_cost - 0.0625, 1e-8);
        EXPECT_GE(r.best_cost, 0.0625);
    }
}

TEST(OptAuto, FollowsRosenbrocksValley) {
    for (std::uint64_t seed : {1, 2, 3}) {
        SCOPED_TRACE(seed);
        const auto r = run(problem({-2, -1}, {2, 3}, rosenbrock), seed);
        EXPECT_LE(r.best_cost, 1e-8) << r.best_x[0] << ", " << r.best_x[1];
        EXPECT_NEAR(r.best_x[0], 1.0, 1e-3);
    }
}

TEST(OptAuto, FindsTheNarrowDeepBasinBesideTheBroadShallowOne) {
    for (std::uint64_t seed : {1, 2, 3, 4, 5}) {
        SCOPED_TRACE(seed);
        const auto r = run(problem({0, 0}, {1, 1}, two_basins), seed);
        EXPECT_LE(r.best_cost, 1e-8) << r.best_x[0] << ", " << r.best_x[1];
    }
}

// A PID-like box, (kp, ki, kd) in [0, 100] × [0, 200] × [0, 20]: in ki a broad basin at 0
// (0.115 + 0.001·ki) and a deeper one at ki = 190 (0.047 + 2·((ki − 190)/200)², below the other
// for ki > 127.5), which is 36 % of ki's linear range but 5 % of its log scale. Minimum 0.047 at
// (85, 190, 5).
double large_gain_optimum(const double* x) {
    const double a = (x[0] - 85.0) / 100.0, c = (x[2] - 5.0) / 20.0, b = (x[1] - 190.0) / 200.0;
    return (a * a + c * c) + std::min(0.115 + 0.001 * x[1], 0.047 + 2.0 * (b * b));
}

opt::Result run_with(const opt::AutoOptions& options, const opt::Problem& p, std::uint64_t seed) {
    opt::RunOptions o;
    o.seed = seed;
    o.budget.max_evals = 3000;
    return opt::AutoOptimizer(options).minimize(p, o);
}

TEST(OptAuto, TheLinearViewFindsALargeOptimumTheLogViewAloneMisses) {
    const auto p = problem({0, 0, 0}, {100, 200, 20}, large_gain_optimum);
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
        SCOPED_TRACE(seed);
        const auto r = run_with(opt::AutoOptions{}, p, seed);
        EXPECT_LE(r.best_cost - 0.047, 1e-8) << r.best_x[0] << ", " << r.best_x[1];
    }
    // The test can fail: in the log view alone some seeds end in the broad basin at ki = 0
    // (6 of seeds 1-30 when measured).
    opt::AutoOptions log_only;
    log_only.restart_views = false;
    std::size_t missed = 0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed)
        if (run_with(log_only, p, seed).best_cost > 0.1) ++missed;
    EXPECT_GT(missed, 0u);
}

TEST(OptAuto, KeepsTheEngineBusyAndSpendsTheWholeBudget) {
    // Batches of at least 8 points (the cost engine's lane width), but for those cut short at
    // the end of a phase or of the budget (at most one per phase: four phases).
    std::vector<std::size_t> batches;
    const auto r = run(problem({0.1, 0.1, 0}, {20, 50, 0.1}, face_and_tiny, &batches), 7);
    EXPECT_EQ(r.evaluations, 3000u);
    std::size_t total = 0, small = 0;
    for (std::size_t b : batches) {
        total += b;
        if (b < 8) ++small;
    }
    EXPECT_EQ(total, 3000u);
    EXPECT_LE(small, 4u);
}

TEST(OptAuto, RefusesBadSettings) {
    auto bad = [](auto change) {
        opt::AutoOptions o;
        change(o);
        EXPECT_THROW(opt::AutoOptimizer{o}, opt::AlgorithmError);
    };
    bad([](opt::AutoOptions& o) { o.screen_fraction = 1.0; });
    bad([](opt::AutoOptions& o) { o.polish_fraction = -0.1; });
    bad([](opt::AutoOptions& o) { o.screen_fraction = 0.6, o.polish_fraction = 0.5; });
    bad([](opt::AutoOptions& o) { o.sample_fraction = 0.5, o.polish_fraction = 0.4; });
    bad([](opt::AutoOptions& o) { o.screen_face_share = 1.5; });
    bad([](opt::AutoOptions& o) { o.screen_linear_share = -0.5; });
    bad([](opt::AutoOptions& o) { o.sample_min_step = 0; });
    bad([](opt::AutoOptions& o) { o.sample_min_step = 0.2, o.sample_max_step = 0.1; });
    bad([](opt::AutoOptions& o) { o.log_floor = 0; });
    bad([](opt::AutoOptions& o) { o.min_population = 3; });
    EXPECT_NO_THROW(opt::AutoOptimizer{opt::AutoOptions{}});
}

}  // namespace
