// The registry of control laws (core/controllers/registry.hpp) walked law by law, and one
// analytic property of each law the paper does not have:
// - every law has names, a box, a stable example point, and a batched path that gives the scalar
//   path's bits on random gains in both modes (and with a sensor);
// - pid with ki = 0 settles at the steady-state error the final-value theorem gives on the
//   linearised plant, and its clamp holds the integral exactly when the rule says;
// - backstepping's V = (e² + s²)/2 decays between the rates its derivative
//   V̇ = −c1·e² − c2·s² bounds, along the nominal closed loop;
// - adrc's ẑ3 converges to the total disturbance (φ − m·d·g·sin θd)/J: a step load moves it by
//   load/J, with the load's sign.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>
#include <set>
#include <string>

#include "core/batch_rollout.hpp"
#include "core/errors.hpp"
#include "core/simulator.hpp"
#include "unit_fixtures.hpp"

using namespace pendulum;

namespace {

using unit::load;
Scenario step_scenario(double reference, double horizon, double dt, SimulationMode mode) {
    Scenario s;
    s.name = "test";
    s.reference.kind = Reference::Kind::step;
    s.reference.value = reference;
    s.horizon = horizon;
    s.dt = dt;
    s.steps = static_cast<std::int64_t>(std::floor(horizon / dt + 0.5));
    s.mode = mode;
    s.cost = {{Metric::itae, 1.0}};
    return s;
}

void add_step_load(Scenario& s, double start, double value) {
    Disturbance d;
    d.kind = Disturbance::Kind::step;
    d.start = start;
    d.value = value;
    s.disturbances.push_back(d);
}

using unit::random_gains;
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

bool same_bits(const std::optional<double>& a, const std::optional<double>& b) {
    return a.has_value() == b.has_value() && (!a || same_bits(*a, *b));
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

double signal(const TrajectorySample& x, ControllerKind kind, const std::string& name) {
    const auto& names = controller_info(kind).trace_names;
    const auto i = std::find(names.begin(), names.end(), name) - names.begin();
    EXPECT_LT(static_cast<std::size_t>(i), names.size()) << name;
    return x.trace[i];
}

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr std::size_t kVectors = 6;  // memory errors need a batch and a partial one, not bits
#else
constexpr std::size_t kVectors = 19;  // one full 16-lane group, a partial one; 8-lane: 2 + 3
#endif

}  // namespace

TEST(ControllerRegistry, EveryLawHasNamesABoxAndAStableExamplePoint) {
    const auto all = all_controllers();
    ASSERT_GE(all.size(), 6u);
    std::set<std::string_view> names;
    for (std::size_t i = 0; i < all.size(); ++i) {
        const ControllerInfo& c = all[i];
        SCOPED_TRACE(std::string(c.name));
        EXPECT_EQ(static_cast<std::size_t>(c.kind), i);
        EXPECT_FALSE(c.name.empty());
        EXPECT_TRUE(names.insert(c.name).second) << "duplicate name";
        EXPECT_FALSE(c.description.empty());
        EXPECT_EQ(parse_controller(c.name), c.kind);
        EXPECT_EQ(controller_kind(c.name), c.kind);
        EXPECT_NE(controller_names_text().find(c.name), std::string::npos);
        ASSERT_GE(c.dimension(), 1u);
        ASSERT_LE(c.dimension(), static_cast<std::size_t>(kMaxGains));
        ASSERT_EQ(c.lower.size(), c.dimension());
        ASSERT_EQ(c.upper.size(), c.dimension());
        ASSERT_EQ(c.example_gains.size(), c.dimension());
        EXPECT_TRUE(c.paper_gains.empty() || c.paper_gains.size() == c.dimension());
        std::set<std::string> gain_names(c.gain_names.begin(), c.gain_names.end());
        EXPECT_EQ(gain_names.size(), c.dimension()) << "gain names must differ";
        for (std::size_t j = 0; j < c.dimension(); ++j) {
            EXPECT_FALSE(c.gain_names[j].empty());
            EXPECT_TRUE(std::isfinite(c.lower[j]) && std::isfinite(c.upper[j]));
            EXPECT_LT(c.lower[j], c.upper[j]) << c.gain_names[j];
            EXPECT_GE(c.example_gains[j], c.lower[j]) << c.gain_names[j];
            EXPECT_LE(c.example_gains[j], c.upper[j]) << c.gain_names[j];
        }
        EXPECT_GE(c.trace_names.size(), 1u);
        EXPECT_LE(c.trace_names.size(), static_cast<std::size_t>(kMaxTrace));
        // The example point is stable: it brings the pendulum to π/4 in both modes (within smc's
        // zoh chattering, a few mrad).
        for (SimulationMode mode : {SimulationMode::zoh, SimulationMode::continuous}) {
            Scenario s = load("paper-nominal");
            s.mode = mode;
            std::vector<TrajectorySample> traj;
            const RolloutResult r = rollout(s, c.kind, c.example_gains, s.plant, &traj);
            ASSERT_FALSE(r.diverged) << mode_name(mode);
            EXPECT_NEAR(traj.back().theta, std::numbers::pi / 4, 1e-2) << mode_name(mode);
        }
    }
    EXPECT_THROW(parse_controller("nope", "f.json", "controller"), InputError);
    EXPECT_THROW(controller_kind("nope"), std::invalid_argument);
}

TEST(ControllerRegistry, EveryLawBatchedGivesTheScalarBitsInBothModes) {
    // paper-load (a load step), hardware-robust (u_max, 8 plant variants, a sine load) and
    // tracking (a sine reference), each in zoh and in continuous mode; random gains in the box.
    for (const char* name : {"paper-load", "hardware-robust", "tracking"}) {
        for (SimulationMode mode : {SimulationMode::zoh, SimulationMode::continuous}) {
            Scenario s = load(name);
            s.mode = mode;
            const auto plants = simulated_plants(s);
            for (const ControllerInfo& c : all_controllers()) {
                const auto gains =
                    random_gains(c, kVectors, 31 + static_cast<unsigned>(c.kind) * 7);
                std::vector<RolloutJob> jobs;
                for (std::size_t i = 0; i < kVectors; ++i)
                    for (const auto& p : plants)
                        jobs.push_back(
                            {std::span(gains).subspan(i * c.dimension(), c.dimension()), &p});
                std::vector<RolloutResult> scalar;
                for (const auto& j : jobs) scalar.push_back(rollout(s, c.kind, j.gains, *j.plant));
                for (SimdTarget target : available_simd_targets()) {
                    std::vector<RolloutResult> batched(jobs.size());
                    rollout_batch(s, c.kind, jobs, batched, target);
                    int bad = 0;
                    for (std::size_t i = 0; i < jobs.size(); ++i) {
                        const std::string d = difference(scalar[i], batched[i]);
                        if (!d.empty() && ++bad <= 2)
                            ADD_FAILURE() << c.name << " " << name << " " << mode_name(mode) << " "
                                          << simd_target_name(target) << " job " << i << ": " << d;
                    }
                    EXPECT_EQ(bad, 0) << c.name << " " << name << " " << mode_name(mode);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// pid

TEST(PidLaw, PdSettlesAtTheFinalValueTheoremError) {
    // Linearised at θ = 0 (sin θ ≈ θ), the plant J θ̈ + C θ̇ + m d g θ = km u + φ under
    // u = kp e + kd ė with a step R and a constant load φ has, by the final-value theorem,
    // e_ss = (m d g R − φ)/(m d g + km kp). R = 0.01 rad keeps sin θ within 2e-5 of θ.
    const PlantParams p;
    const double mdg = p.m * p.d * p.g;
    const double kp = 5.0, kd = 1.0, R = 0.01;
    const ControllerKind pid = controller_kind("pid");
    for (SimulationMode mode : {SimulationMode::zoh, SimulationMode::continuous}) {
        for (double load : {0.0, 0.002, -0.002}) {
            Scenario s = step_scenario(R, 20.0, 0.001, mode);
            if (load != 0.0) add_step_load(s, 0.0, load);
            std::vector<TrajectorySample> traj;
            const std::vector<double> gains{kp, 0.0, kd};
            ASSERT_FALSE(rollout(s, pid, gains, s.plant, &traj).diverged);
            const double expected = (mdg * R - load) / (mdg + p.km * kp);
            EXPECT_NEAR(traj.back().error, expected, 1e-4 * std::abs(expected))
                << mode_name(mode) << " load " << load;
            EXPECT_NEAR(traj.back().omega, 0.0, 1e-9);
        }
    }
}

TEST(PidLaw, IntegralActionRemovesTheSteadyStateErrorUnderALoad) {
    // With ki > 0 the only equilibrium has e = 0, whatever the constant load.
    const ControllerKind pid = controller_kind("pid");
    for (SimulationMode mode : {SimulationMode::zoh, SimulationMode::continuous}) {
        Scenario s = step_scenario(std::numbers::pi / 4, 20.0, 0.001, mode);
        add_step_load(s, 1.0, 0.1);
        std::vector<TrajectorySample> traj;
        const std::vector<double> gains{65.0, 183.0, 8.3};
        ASSERT_FALSE(rollout(s, pid, gains, s.plant, &traj).diverged);
        EXPECT_NEAR(traj.back().error, 0.0, 1e-8) << mode_name(mode);
    }
}

TEST(PidLaw, TheClampHoldsTheIntegralExactlyWhenTheRuleSays) {
    // zoh, u_max = 2 V and a step that saturates: q_{k+1} = q_k while |u| > u_max and e·u > 0
    // (u unclipped, recomputed here from the recorded e, q, θ̇ as u = (kp·e + ki·q) + kd·ė),
    // else q_{k+1} = q_k + h·e_k. Both branches must occur.
    const ControllerKind pid = controller_kind("pid");
    Scenario s = step_scenario(std::numbers::pi / 4, 5.0, 0.001, SimulationMode::zoh);
    s.u_max = 2.0;
    const double kp = 20.0, ki = 50.0, kd = 2.0, h = s.dt;
    std::vector<TrajectorySample> traj;
    ASSERT_FALSE(rollout(s, pid, std::vector<double>{kp, ki, kd}, s.plant, &traj).diverged);
    int held = 0, integrated = 0;
    for (std::size_t k = 0; k + 1 < traj.size(); ++k) {
        const double e = traj[k].error, q = signal(traj[k], pid, "q");
        const double u = kp * e + ki * q + kd * (0.0 - traj[k].omega);
        const double q_next = signal(traj[k + 1], pid, "q");
        EXPECT_EQ(traj[k].u, std::min(std::max(u, -2.0), 2.0)) << "k = " << k;
        if (std::abs(u) > 2.0 && e * u > 0) {
            ASSERT_EQ(q_next, q) << "k = " << k;
            ++held;
        } else {
            ASSERT_EQ(q_next, q + h * e) << "k = " << k;
            ++integrated;
        }
    }
    EXPECT_GT(held, 10);
    EXPECT_GT(integrated, 10);
    // Without u_max the integral is never held.
    s.u_max.reset();
    ASSERT_FALSE(rollout(s, pid, std::vector<double>{kp, ki, kd}, s.plant, &traj).diverged);
    for (std::size_t k = 0; k + 1 < traj.size(); ++k)
        ASSERT_EQ(signal(traj[k + 1], pid, "q"), signal(traj[k], pid, "q") + h * traj[k].error);
}

// ---------------------------------------------------------------------------------------------
// backstepping

TEST(BacksteppingLaw, LyapunovFunctionDecaysBetweenItsAnalyticRates) {
    // On the nominal plant without load, u = (J/km)(a + e + c2 s) makes ṡ = −e − c2 s, so
    // V = (e² + s²)/2 has V̇ = −c1 e² − c2 s², hence
    //   V(0)·exp(−2·max(c1, c2)·t) ≤ V(t) ≤ V(0)·exp(−2·min(c1, c2)·t).
    // Continuous mode (the law inside RK4) follows the ODE to ~1e-12.
    const ControllerKind bs = controller_kind("backstepping");
    const double c1 = 3.0, c2 = 5.0;
    Scenario s = step_scenario(std::numbers::pi / 4, 3.0, 0.001, SimulationMode::continuous);
    std::vector<TrajectorySample> traj;
    ASSERT_FALSE(rollout(s, bs, std::vector<double>{c1, c2}, s.plant, &traj).diverged);
    auto V = [&](const TrajectorySample& x) {
        const double e = x.error, sv = signal(x, bs, "s");
        return (e * e + sv * sv) / 2;
    };
    const double V0 = V(traj.front());
    ASSERT_GT(V0, 0.1);
    for (std::size_t k = 1; k < traj.size(); ++k) {
        const double v = V(traj[k]), t = traj[k].t;
        ASSERT_LT(v, V(traj[k - 1])) << "t = " << t;
        ASSERT_LE(v, V0 * std::exp(-2 * std::min(c1, c2) * t) * (1 + 1e-9)) << "t = " << t;
        ASSERT_GE(v, V0 * std::exp(-2 * std::max(c1, c2) * t) * (1 - 1e-9)) << "t = " << t;
    }
    // zoh at 1 kHz: the same decay, within the sampling's O(h) perturbation.
    s.mode = SimulationMode::zoh;
    ASSERT_FALSE(rollout(s, bs, std::vector<double>{c1, c2}, s.plant, &traj).diverged);
    for (std::size_t k = 1; k < traj.size(); ++k) {
        const double t = traj[k].t;
        ASSERT_LE(V(traj[k]), V0 * std::exp(-2 * std::min(c1, c2) * t) * 1.05 + 1e-20)
            << "t = " << t;
    }
}

// ---------------------------------------------------------------------------------------------
// adrc

TEST(AdrcLaw, ExtendedStateConvergesToTheLoadOverJ) {
    // θ̈ = b0·u + f with b0 = km/J and f = (φ − C θ̇ − m d g sin θ)/J. At the closed loop's
    // equilibrium ε = 0, ẑ2 = 0, θ = θd, so ẑ3 = f = (φ − m d g sin θd)/J: a load step φ moves ẑ3
    // by φ/J, with φ's sign. Both modes, loads of either sign.
    const ControllerKind adrc = controller_kind("adrc");
    const PlantParams p;
    const double mdg = p.m * p.d * p.g, R = std::numbers::pi / 4;
    for (SimulationMode mode : {SimulationMode::zoh, SimulationMode::continuous}) {
        for (double load : {0.1, -0.1}) {
            Scenario s = step_scenario(R, 5.0, 0.001, mode);
            add_step_load(s, 2.0, load);
            std::vector<TrajectorySample> traj;
            ASSERT_FALSE(
                rollout(s, adrc, std::vector<double>{10.0, 50.0}, s.plant, &traj).diverged);
            const auto& before = traj[1999];  // t = 1.999 s, the load starts at 2 s
            const auto& end = traj.back();
            const double f_before = -mdg * std::sin(R) / p.J;
            const double f_after = (load - mdg * std::sin(R)) / p.J;
            EXPECT_NEAR(signal(before, adrc, "z3"), f_before, 1e-6 * std::abs(f_before))
                << mode_name(mode);
            EXPECT_NEAR(signal(end, adrc, "z3"), f_after, 1e-6 * std::abs(f_after))
                << mode_name(mode) << " load " << load;
            const double moved = signal(end, adrc, "z3") - signal(before, adrc, "z3");
            EXPECT_GT(moved * load, 0.0) << "wrong sign";
            EXPECT_NEAR(moved, load / p.J, 1e-5 * std::abs(load / p.J));
            // ẑ1, ẑ2 track θ and θ̇, and the error is gone.
            EXPECT_NEAR(signal(end, adrc, "z1"), end.theta, 1e-9);
            EXPECT_NEAR(signal(end, adrc, "z2"), end.omega, 1e-7);
            EXPECT_NEAR(end.error, 0.0, 1e-9);
        }
    }
}

TEST(AdrcLaw, ObserverStartsAtTheTrueInitialState) {
    const ControllerKind adrc = controller_kind("adrc");
    Scenario s = step_scenario(0.5, 0.1, 0.001, SimulationMode::zoh);
    s.initial.theta = 0.2;
    s.initial.omega = -0.3;
    std::vector<TrajectorySample> traj;
    rollout(s, adrc, std::vector<double>{10.0, 50.0}, s.plant, &traj);
    EXPECT_EQ(signal(traj.front(), adrc, "z1"), 0.2);
    EXPECT_EQ(signal(traj.front(), adrc, "z2"), -0.3);
    EXPECT_EQ(signal(traj.front(), adrc, "z3"), 0.0);
    // u(0) = ((wc²·(θd − ẑ1) + 2wc·(θ̇d − ẑ2)) + θ̈d − ẑ3)/b0, by hand.
    const double b0 = s.plant.km / s.plant.J;
    EXPECT_DOUBLE_EQ(traj.front().u, (100.0 * (0.5 - 0.2) + 20.0 * (0.0 + 0.3)) / b0);
}
