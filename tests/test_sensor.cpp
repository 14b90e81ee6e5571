// The sensor model (scenario key `sensor`, zoh only): the law sees θ and θ̇ of sample k − delay
// (the initial state before that), θ then quantised to q·nearbyint(θ/q), ties to even; the plant,
// the metrics and the divergence test keep the true state. Checked against std::nearbyint and the
// recorded true trajectory, by a property (a law that sees only the initial state cannot tell two
// plants apart), and the batched path against the scalar one, bit for bit. No sensor, or a zero
// one, changes no bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <string>

#include "core/batch_rollout.hpp"
#include "core/lanes_simd.hpp"
#include "core/rollout_kernel.hpp"
#include "core/rollout_setup.hpp"
#include "core/simulator.hpp"
#include "unit_fixtures.hpp"

using namespace pendulum;

namespace {

using unit::load;
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const std::optional<double>& a, const std::optional<double>& b) {
    return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
}

bool same_bits(const MetricSums& a, const MetricSums& b) {
    return std::memcmp(&a, &b, sizeof a) == 0;
}

std::string difference(const RolloutResult& a, const RolloutResult& b) {
    if (a.diverged != b.diverged || a.diverged_at != b.diverged_at)
        return "diverged " + std::to_string(a.diverged) + "@" + std::to_string(a.diverged_at) +
               " vs " + std::to_string(b.diverged) + "@" + std::to_string(b.diverged_at);
    if (a.diverged) return "";
    for (Metric m : kAllMetrics)
        if (!same_bits(a.metrics.get(m), b.metrics.get(m)))
            return std::string(metric_name(m)) + " differs";
    return "";
}

Scenario with_sensor(Scenario s, double q, std::int64_t delay) {
    s.sensor.present = true;
    s.sensor.quantization = q;
    s.sensor.delay = delay;
    return s;
}

using S = simd::Lanes<1>;
using S8 = simd::Lanes<8>;

}  // namespace

TEST(SensorRounding, RoundHalfEvenIsNearbyintOnEveryPack) {
    std::vector<double> xs = {0.0,
                              -0.0,
                              0.5,
                              -0.5,
                              1.5,
                              -1.5,
                              2.5,
                              -2.5,
                              0.49999999999999994,
                              0.5000000000000001,
                              -0.3,
                              4503599627370495.5,
                              4503599627370496.0,
                              4503599627370497.0,
                              9007199254740993.0,
                              1e300,
                              -1e300,
                              5e-324,
                              std::numeric_limits<double>::infinity(),
                              -std::numeric_limits<double>::infinity()};
    for (int k = -2000; k <= 2000; ++k) xs.push_back(k + 0.5);  // every tie, both parities
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> exponent(-20.0, 20.0);
    for (int i = 0; i < 100'000; ++i)
        xs.push_back((i % 2 ? -1.0 : 1.0) * std::pow(2.0, exponent(rng)));
    for (double x : xs) {
        const double expected = std::nearbyint(x);
        ASSERT_TRUE(same_bits(simd::round_half_even<S>(x), expected)) << x;
    }
    for (std::size_t i = 0; i + 8 <= xs.size(); i += 8) {
        S8::D v = S8::splat(0);
        for (int j = 0; j < 8; ++j) S8::set_lane(v, j, xs[i + j]);
        const S8::D r = simd::round_half_even<S8>(v);
        for (int j = 0; j < 8; ++j)
            ASSERT_TRUE(same_bits(S8::lane(r, j), std::nearbyint(xs[i + j]))) << xs[i + j];
    }
    EXPECT_TRUE(std::isnan(simd::round_half_even<S>(std::nan(""))));
}

TEST(SensorModel, AZeroSensorIsTheTrueStateBitForBit) {
    // With q = 0 and delay = 0 the scenario takes the unsensed path; the sensed kernel, forced
    // onto the same setup, must give the same sums too.
    for (const char* name : {"paper-load", "hardware-robust"}) {
        const Scenario plain = load(name);
        const Scenario zero = with_sensor(plain, 0.0, 0);
        for (const ControllerInfo& c : all_controllers()) {
            for (const PlantParams& p : simulated_plants(plain)) {
                EXPECT_EQ(difference(rollout(plain, c.kind, c.example_gains, p),
                                     rollout(zero, c.kind, c.example_gains, p)),
                          "")
                    << c.name << " " << name;
                const RolloutProblem problem(plain);
                RolloutSetup sensed = problem.setup();
                sensed.sensed = true;
                const LaneSpec lane = lane_spec(plain, c.example_gains, p);
                LaneOutcome a{}, b{};
                simd::visit_law(c.kind, [&]<class Law>() {
                    simd::rollout_zoh<S, Law, false>(problem.setup(), &lane, &a);
                    simd::rollout_zoh<S, Law, true>(sensed, &lane, &b);
                });
                EXPECT_EQ(a.diverged, b.diverged);
                EXPECT_TRUE(same_bits(a.sums, b.sums)) << c.name << " " << name;
            }
        }
    }
}

TEST(SensorModel, TheLawSeesTheDelayedQuantisedState) {
    // The trajectory's theta_meas and omega_meas are what the law saw; rebuilt here from the true
    // samples with std::nearbyint.
    const double q = 0.01;
    const std::int64_t d = 3;
    Scenario s = with_sensor(load("paper-load"), q, d);
    s.initial.theta = 0.123;
    s.initial.omega = -0.2;
    for (const ControllerInfo& c : all_controllers()) {
        std::vector<TrajectorySample> traj;
        ASSERT_FALSE(rollout(s, c.kind, c.example_gains, s.plant, &traj).diverged) << c.name;
        for (std::size_t k = 0; k < traj.size(); ++k) {
            const bool early = k < static_cast<std::size_t>(d);
            const double theta = early ? s.initial.theta : traj[k - d].theta;
            const double omega = early ? s.initial.omega : traj[k - d].omega;
            ASSERT_TRUE(same_bits(traj[k].theta_meas, q * std::nearbyint(theta / q)))
                << c.name << " k = " << k;
            ASSERT_TRUE(same_bits(traj[k].omega_meas, omega)) << c.name << " k = " << k;
        }
    }
}

TEST(SensorModel, ALawThatOnlySeesTheInitialStateCannotTellPlantsApart) {
    // delay = N: every law sees (θ(0), θ̇(0)) throughout, so u_k does not depend on the plant.
    // Without the sensor it does. This fails if any law reads the true state anywhere.
    const Scenario base = load("paper-load");
    const Scenario blind = with_sensor(base, 0.0, base.steps);
    PlantFactors f;
    f.J = 1.3;
    f.km = 0.7;
    f.C = 1.5;
    const PlantParams other = apply_factors(base.plant, f);
    for (const ControllerInfo& c : all_controllers()) {
        std::vector<TrajectorySample> a, b;
        rollout(blind, c.kind, c.example_gains, base.plant, &a);
        rollout(blind, c.kind, c.example_gains, other, &b);
        // Blind, some laws wind the pendulum up until it leaves the finite box, at a time that
        // depends on the plant: compare the samples both have.
        const std::size_t n = std::min(a.size(), b.size());
        ASSERT_GE(n, 100u) << c.name;
        for (std::size_t k = 0; k < n; ++k)
            ASSERT_TRUE(same_bits(a[k].u, b[k].u)) << c.name << " k = " << k;
        EXPECT_NE(a[n - 1].theta, b[n - 1].theta) << c.name << ": the plants do differ";
        rollout(base, c.kind, c.example_gains, base.plant, &a);
        rollout(base, c.kind, c.example_gains, other, &b);
        EXPECT_NE(a[10].u, b[10].u) << c.name;
    }
}

TEST(SensorModel, BatchedGivesTheScalarBitsWithASensor) {
    // Random gains, some of them diverging (a diverged lane is parked, its delay line refilled);
    // hardware-robust has u_max and 8 plant variants.
    Scenario s = with_sensor(load("hardware-robust"), 0.002, 2);
    const auto plants = simulated_plants(s);
    for (const ControllerInfo& c : all_controllers()) {
        std::mt19937_64 rng(17 + static_cast<unsigned>(c.kind));
        std::vector<double> gains;
        const std::size_t vectors = 5;
        for (std::size_t i = 0; i < vectors; ++i)
            for (std::size_t j = 0; j < c.dimension(); ++j) {
                const double u = std::generate_canonical<double, 53>(rng);
                const double g = c.lower[j] + (c.upper[j] - c.lower[j]) * u;
                gains.push_back(i == 2 ? -10 * g - 5 : g);  // vector 2 pushes the wrong way
            }
        std::vector<RolloutJob> jobs;
        for (std::size_t i = 0; i < vectors; ++i)
            for (const auto& p : plants)
                jobs.push_back({std::span(gains).subspan(i * c.dimension(), c.dimension()), &p});
        for (SimdTarget target : available_simd_targets()) {
            std::vector<RolloutResult> batched(jobs.size());
            rollout_batch(s, c.kind, jobs, batched, target);
            for (std::size_t i = 0; i < jobs.size(); ++i)
                ASSERT_EQ(difference(batched[i], rollout(s, c.kind, jobs[i].gains, *jobs[i].plant)),
                          "")
                    << c.name << " " << simd_target_name(target) << " job " << i;
        }
    }
}
