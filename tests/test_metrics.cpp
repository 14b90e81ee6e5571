// Metrics (docs/model.md §7) on signals whose values can be computed by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "core/metrics.hpp"

using namespace pendulum;

namespace {
// Feeds e_k, u_k for t_k = k·h, k = 0..N, with θd fixed at `ref` and θ = ref − e.
template <class ErrorFn, class InputFn>
Metrics run(double h, long n, std::optional<double> delta, double ref, ErrorFn e, InputFn u) {
    MetricsAccumulator acc(h, static_cast<double>(n) * h, delta);
    for (long k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) * h;
        acc.add(k, t, ref - e(k), ref, e(k), u(k));
    }
    return acc.finish();
}
}  // namespace

TEST(Metrics, ConstantErrorIntegralsMatchClosedForms) {
    const double E = 0.25, h = 0.01;
    const long n = 500;  // T = 5
    const double T = 5.0;
    const Metrics m = run(
        h, n, std::nullopt, 1.0, [&](long) { return E; }, [](long) { return 2.0; });
    EXPECT_NEAR(m.itae, E * T * T / 2, 1e-12);  // ∫ t·E dt: trapezoid is exact for lines
    EXPECT_NEAR(m.iae, E * T, 1e-12);
    EXPECT_NEAR(m.ise, E * E * T, 1e-12);
    EXPECT_NEAR(m.itse, E * E * T * T / 2, 1e-12);
    EXPECT_NEAR(m.rmse, E, 1e-15);
    EXPECT_NEAR(m.steady_state_error_deg, E * 180 / std::numbers::pi, 1e-12);
    EXPECT_EQ(m.chattering, 0.0);
    EXPECT_NEAR(m.control_energy, 4.0 * h * (n + 1), 1e-12);  // Σ_{k≤N} h·u²
    EXPECT_EQ(m.peak_u, 2.0);
}

TEST(Metrics, TrapezoidOfAQuadraticErrorHasTheKnownBias) {
    // e = t: ITAE = Σ h·(t_k² + t_{k+1}²)/2 = T³/3 + h²T/6 exactly.
    const double h = 0.1, T = 2.0;
    const Metrics m = run(
        h, 20, std::nullopt, 0.0, [&](long k) { return k * h; }, [](long) { return 0.0; });
    EXPECT_NEAR(m.itae, T * T * T / 3 + h * h * T / 6, 1e-12);
    EXPECT_NEAR(m.iae, T * T / 2, 1e-12);
}

TEST(Metrics, ChatteringIsTotalVariationOfU) {
    const Metrics m = run(
        0.001, 100, std::nullopt, 0.0, [](long) { return 0.0; },
        [](long k) { return k % 2 ? 3.0 : -3.0; });
    EXPECT_NEAR(m.chattering, 100 * 6.0, 1e-9);
    EXPECT_EQ(m.peak_u, 3.0);
}

TEST(Metrics, SteadyStateWindowIsTheLastHalfSecond) {
    // e = 1 before t = 4.5 s, 0.5 from then on (T = 5, h = 0.01): mean over the 51 last samples.
    const double h = 0.01;
    const Metrics m = run(
        h, 500, std::nullopt, 0.0, [](long k) { return k >= 450 ? 0.5 : 1.0; },
        [](long) { return 0.0; });
    EXPECT_NEAR(m.steady_state_error_deg, 0.5 * 180 / std::numbers::pi, 1e-12);
}

TEST(Metrics, SettlingTimeIsTheSampleAfterTheLastExcursion) {
    const double h = 0.01, delta = 1.0;  // band = 0.02
    // outside the band up to k = 10, inside after: settles at t_11
    const Metrics m = run(
        h, 100, delta, 1.0, [](long k) { return k <= 10 ? 0.5 : 0.01; }, [](long) { return 0.0; });
    ASSERT_TRUE(m.settling_time.has_value());
    EXPECT_NEAR(*m.settling_time, 11 * h, 1e-15);
}

TEST(Metrics, NeverSettlesIsNullAndNeverLeavesIsZero) {
    const double h = 0.01;
    const Metrics never = run(
        h, 100, 1.0, 1.0, [](long) { return 0.5; }, [](long) { return 0.0; });
    EXPECT_FALSE(never.settling_time.has_value());
    const Metrics always = run(
        h, 100, 1.0, 1.0, [](long) { return 0.019; }, [](long) { return 0.0; });
    ASSERT_TRUE(always.settling_time.has_value());
    EXPECT_EQ(*always.settling_time, 0.0);
    // leaving the band only at the last sample is "never settles" too (k* = N)
    const Metrics last = run(
        h, 100, 1.0, 1.0, [](long k) { return k == 100 ? 0.5 : 0.0; }, [](long) { return 0.0; });
    EXPECT_FALSE(last.settling_time.has_value());
}

TEST(Metrics, OvershootIsSignedByTheStepDirection) {
    const double h = 0.01;
    // upward step Δ = +2: θ passes θd by 0.3 → 15 %
    const Metrics up = run(
        h, 100, 2.0, 2.0, [](long k) { return k == 50 ? -0.3 : 0.1; }, [](long) { return 0.0; });
    EXPECT_NEAR(*up.overshoot_pct, 15.0, 1e-12);
    // downward step Δ = −2: θ going below θd is overshoot; above is not
    const Metrics down = run(
        h, 100, -2.0, -2.0, [](long k) { return k == 50 ? 0.3 : -0.1; }, [](long) { return 0.0; });
    EXPECT_NEAR(*down.overshoot_pct, 15.0, 1e-12);
    const Metrics none = run(
        h, 100, 2.0, 2.0, [](long) { return 0.1; }, [](long) { return 0.0; });
    EXPECT_EQ(*none.overshoot_pct, 0.0);
    // Δ = 0: both step metrics are null
    const Metrics zero = run(
        h, 100, 0.0, 0.0, [](long) { return 0.1; }, [](long) { return 0.0; });
    EXPECT_FALSE(zero.overshoot_pct.has_value());
    EXPECT_FALSE(zero.settling_time.has_value());
}

TEST(Metrics, NamesRoundTrip) {
    for (Metric m : kAllMetrics) EXPECT_EQ(parse_metric(metric_name(m)), m);
    EXPECT_FALSE(parse_metric("itea").has_value());
}
