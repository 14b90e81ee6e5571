// PSO rules of docs/optimisation.md §4, checked on the positions the objective is given: the box,
// the velocity clamp ±0.2·(ub − lb), the bound rule (onto the bound, that velocity component set to
// 0), uniform initial positions and velocities, and the presets' constants.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <vector>

#include "optimizers/optimizer.hpp"
#include "optimizers/pso.hpp"

namespace {

// An asymmetric box with different widths per component, so a clamp computed from the wrong
// component or from the wrong width shows.
const std::vector<double> kLower = {-1, 10, -100};
const std::vector<double> kUpper = {3, 20, -50};
constexpr std::size_t kDim = 3;

double width(std::size_t j) { return kUpper[j] - kLower[j]; }

using Point = std::vector<double>;
using Batch = std::vector<Point>;

struct Recording {
    std::vector<Batch> batches;  // every call of the objective, rows in the order given
    std::vector<std::vector<double>> values;
    opt::Result result;
};

// Runs `optimizer` on sum (x − c)^2, recording every batch.
Recording record(const opt::Optimizer& optimizer, const Point& c, opt::RunOptions options = {}) {
    Recording run;
    opt::Problem p;
    p.lower = kLower;
    p.upper = kUpper;
    p.names = {"a", "b", "c"};
    p.objective = [&](std::span<const double> x, std::span<double> f) {
        Batch b;
        std::vector<double> v;
        for (std::size_t i = 0; i < f.size(); ++i) {
            Point pt(x.begin() + static_cast<std::ptrdiff_t>(i * kDim),
                     x.begin() + static_cast<std::ptrdiff_t>((i + 1) * kDim));
            double s = 0;
            for (std::size_t j = 0; j < kDim; ++j) s += (pt[j] - c[j]) * (pt[j] - c[j]);
            f[i] = s;
            v.push_back(s);
            b.push_back(std::move(pt));
        }
        run.batches.push_back(std::move(b));
        run.values.push_back(std::move(v));
    };
    run.result = optimizer.minimize(p, options);
    return run;
}

opt::Pso pso_with(const std::string& preset, auto&& tweak) {
    opt::PsoOptions o = opt::PsoOptions::preset_named(preset);
    tweak(o);
    return opt::Pso(o);
}

const Point kInside = {0.2, 17.0, -60.0};  // optimum inside the box
const Point kOutside = {
    5.0, 25.0, -120.0};  // optimum outside: the box's best point is the corner (3, 20, -100)

// ---------------------------------------------------------------------------------------------
// Presets

TEST(OptPso, PaperPresetIsTable1) {
    const opt::PsoOptions o = opt::PsoOptions::preset_named("paper");
    EXPECT_EQ(o.swarm, 30u);
    EXPECT_EQ(o.iterations.value_or(o.default_iterations), 100u);
    EXPECT_EQ(o.c1, 2.0);
    EXPECT_EQ(o.c2, 2.0);
    EXPECT_EQ(o.w_start, 1.4);
    EXPECT_EQ(o.w_end, 1.4);
    EXPECT_EQ(o.vmax_fraction, 0.2);
    const opt::Pso pso(o);
    EXPECT_EQ(pso.name(), "pso:paper");
    EXPECT_EQ(pso.default_max_evals(3), 3000u);
}

TEST(OptPso, ClercAndLinearPresets) {
    const opt::PsoOptions clerc = opt::PsoOptions::preset_named("clerc");
    EXPECT_EQ(clerc.w_start, 0.7298);
    EXPECT_EQ(clerc.w_end, 0.7298);
    EXPECT_EQ(clerc.c1, 1.49618);
    EXPECT_EQ(clerc.c2, 1.49618);
    EXPECT_EQ(clerc.swarm, 30u);
    EXPECT_EQ(clerc.vmax_fraction, 0.2);
    const opt::PsoOptions linear = opt::PsoOptions::preset_named("linear");
    EXPECT_EQ(linear.w_start, 0.9);
    EXPECT_EQ(linear.w_end, 0.4);
    EXPECT_EQ(linear.c1, 2.0);
    EXPECT_EQ(linear.c2, 2.0);
    EXPECT_THROW(opt::PsoOptions::preset_named("bar"), opt::AlgorithmError);
    EXPECT_THROW(opt::PsoOptions::preset_named(""), opt::AlgorithmError);
}

TEST(OptPso, RegistryBuildsThePresetsAndAppliesSettings) {
    for (const auto& [name, preset] :
         std::vector<std::pair<std::string, std::string>>{{"pso", "paper"},
                                                          {"pso:paper", "paper"},
                                                          {"pso:clerc", "clerc"},
                                                          {"pso:linear", "linear"}}) {
        const auto o = opt::make_optimizer(name);
        const auto* pso = dynamic_cast<const opt::Pso*>(o.get());
        ASSERT_NE(pso, nullptr) << name;
        const opt::PsoOptions expected = opt::PsoOptions::preset_named(preset);
        EXPECT_EQ(pso->options().w_start, expected.w_start) << name;
        EXPECT_EQ(pso->options().w_end, expected.w_end) << name;
        EXPECT_EQ(pso->options().c1, expected.c1) << name;
        EXPECT_EQ(o->name(), "pso:" + preset);
    }
    // --swarm 7 with 50 evaluations: seven swarms of 7 and one of 1.
    {
        const auto o = opt::make_optimizer("pso:clerc", {.swarm = 7, .iterations = std::nullopt});
        opt::RunOptions ro;
        ro.budget.max_evals = 50;
        const Recording r = record(*o, kInside, ro);
        std::vector<std::size_t> sizes;
        for (const auto& b : r.batches) sizes.push_back(b.size());
        EXPECT_EQ(sizes, (std::vector<std::size_t>{7, 7, 7, 7, 7, 7, 7, 1}));
    }
    // --iterations 4: the default budget is 4 swarms of 30; a larger budget is not spent.
    {
        const auto o = opt::make_optimizer("pso:paper", {.swarm = std::nullopt, .iterations = 4});
        EXPECT_EQ(o->default_max_evals(3), 120u);
        const Recording a = record(*o, kInside);
        EXPECT_EQ(a.result.evaluations, 120u);
        EXPECT_EQ(a.batches.size(), 4u);
        opt::RunOptions ro;
        ro.budget.max_evals = 1000;
        const Recording b = record(*o, kInside, ro);
        EXPECT_EQ(b.result.evaluations, 120u);
        EXPECT_EQ(b.result.stop_reason, opt::StopReason::converged);
    }
    EXPECT_THROW(opt::make_optimizer("pso", {.swarm = 0, .iterations = std::nullopt}),
                 opt::AlgorithmError);
    EXPECT_THROW(opt::make_optimizer("pso", {.swarm = std::nullopt, .iterations = 0}),
                 opt::AlgorithmError);
}

// ---------------------------------------------------------------------------------------------
// Box and velocity clamp

TEST(OptPso, PositionsStayInTheBoxAndStepsRespectTheVelocityClamp) {
    for (const std::string algo : {"pso:paper", "pso:clerc", "pso:linear"}) {
        for (const Point& c : {kInside, kOutside}) {
            SCOPED_TRACE(algo + (c == kInside ? " optimum inside" : " optimum outside"));
            const Recording r = record(*opt::make_optimizer(algo), c);
            ASSERT_EQ(r.batches.size(), 100u);
            std::vector<double> max_step(kDim, 0.0);
            for (std::size_t t = 0; t < r.batches.size(); ++t) {
                ASSERT_EQ(r.batches[t].size(), 30u);
                for (std::size_t i = 0; i < 30; ++i) {
                    for (std::size_t j = 0; j < kDim; ++j) {
                        const double x = r.batches[t][i][j];
                        ASSERT_GE(x, kLower[j]) << "batch " << t << " particle " << i;
                        ASSERT_LE(x, kUpper[j]) << "batch " << t << " particle " << i;
                        if (t == 0) continue;
                        // particle i is row i of every batch: its step is its velocity (or less,
                        // when the bound stopped it)
                        const double step = std::abs(x - r.batches[t - 1][i][j]);
                        ASSERT_LE(step, 0.2 * width(j) * (1 + 1e-12))
                            << "batch " << t << " particle " << i;
                        max_step[j] = std::max(max_step[j], step);
                    }
                }
            }
            // With w = 1.4 the clamp is reached all the time: it is what keeps the swarm together.
            if (algo == "pso:paper") {
                for (std::size_t j = 0; j < kDim; ++j)
                    EXPECT_GT(max_step[j], 0.99 * 0.2 * width(j)) << "component " << j;
            }
        }
    }
}

TEST(OptPso, InertiaOnlyMotionIsClampedToVmax) {
    // c1 = c2 = 0, w = 1.4: v_t = clamp(1.4·v_{t−1}, ±vmax) exactly, so every step of a particle
    // that has not touched a bound is 1.4 times its previous step or ±vmax. Once on a bound a
    // particle's velocity component is 0 and, with nothing pulling it, it stays on the bound.
    const opt::Pso pso = pso_with("paper", [](opt::PsoOptions& o) {
        o.c1 = o.c2 = 0.0;
        o.swarm = 50;
        o.iterations = 30;
    });
    const Recording r = record(pso, kInside);
    ASSERT_EQ(r.batches.size(), 30u);
    std::size_t grew = 0, clamped = 0, parked = 0;
    for (std::size_t i = 0; i < 50; ++i) {
        for (std::size_t j = 0; j < kDim; ++j) {
            const double vmax = 0.2 * width(j), tol = 1e-9 * width(j);
            bool on_bound = false;
            for (std::size_t t = 1; t < r.batches.size(); ++t) {
                const double x = r.batches[t][i][j], prev = r.batches[t - 1][i][j];
                if (on_bound) {
                    ASSERT_EQ(x, prev)
                        << "left the bound: particle " << i << " component " << j << " batch " << t;
                    ++parked;
                    continue;
                }
                if (x == kLower[j] || x == kUpper[j]) {
                    on_bound = true;
                    continue;
                }
                if (t < 2) continue;
                const double d = x - prev, d_prev = prev - r.batches[t - 2][i][j];
                if (std::abs(1.4 * d_prev) <= vmax - tol) {
                    EXPECT_NEAR(d, 1.4 * d_prev, tol)
                        << "particle " << i << " component " << j << " batch " << t;
                    ++grew;
                } else if (std::abs(1.4 * d_prev) >= vmax + tol) {
                    EXPECT_NEAR(std::abs(d), vmax, tol)
                        << "particle " << i << " component " << j << " batch " << t;
                    EXPECT_EQ(d > 0, d_prev > 0);
                    ++clamped;
                }
            }
        }
    }
    EXPECT_GT(grew, 20u);
    EXPECT_GT(clamped, 100u);
    EXPECT_GT(parked, 100u);
}

// ---------------------------------------------------------------------------------------------
// Bound rule

TEST(OptPso, ParticlePushedOutStaysExactlyOnTheBound) {
    // The box's best point is its corner (3, 20, −100); particles flying out are put on the
    // bound value itself, so the corner is found exactly, not approximately.
    const Point corner = {3, 20, -100};
    for (const std::string algo : {"pso:paper", "pso:clerc", "pso:linear"}) {
        SCOPED_TRACE(algo);
        const Recording r = record(*opt::make_optimizer(algo), kOutside);
        EXPECT_EQ(r.result.best_x, corner);
        double expected = 0;
        for (std::size_t j = 0; j < kDim; ++j)
            expected += (corner[j] - kOutside[j]) * (corner[j] - kOutside[j]);
        EXPECT_EQ(r.result.best_cost, expected);
        // In the second half of the run most components sit exactly on the upper bound.
        std::size_t on = 0, total = 0;
        for (std::size_t t = 50; t < r.batches.size(); ++t)
            for (const auto& pt : r.batches[t])
                for (std::size_t j = 0; j < kDim; ++j, ++total)
                    on += pt[j] == kUpper[j] || pt[j] == kLower[j];
        EXPECT_GT(static_cast<double>(on), 0.3 * static_cast<double>(total));
    }
}

TEST(OptPso, VelocityComponentIsZeroedOnTheBound) {
    // A particle on the upper bound has that velocity component reset to 0, so its next
    // velocity is c1·r1·(pbest − ub) + c2·r2·(gbest − ub) < 0 whenever gbest is inside: it
    // must leave the bound at the next iteration. Keeping the outward velocity (w·v with w = 1.4)
    // would often hold it on the bound. Symmetrically for the lower bound.
    // Only particles that were stopped by the bound count: a step shorter than vmax onto the
    // bound. A particle landing exactly on the bound with a full step ±vmax has not left the box
    // and keeps its velocity (this happens: saturated steps of exactly vmax = width/5 here put
    // positions on a grid that contains the bounds).
    for (const std::string algo : {"pso:paper", "pso:linear"}) {
        SCOPED_TRACE(algo);
        const Point c = {2.6, 11.0, -95.0};  // near the bounds, so particles press against them
        const Recording r = record(*opt::make_optimizer(algo), c);
        // gbest after batch t: the best point of batches 0..t (computed here, independently)
        Point gbest;
        double gbest_f = HUGE_VAL;
        std::size_t checked = 0;
        for (std::size_t t = 0; t + 1 < r.batches.size(); ++t) {
            const bool first = t == 0;
            for (std::size_t i = 0; i < r.batches[t].size(); ++i)
                if (r.values[t][i] < gbest_f) {
                    gbest_f = r.values[t][i];
                    gbest = r.batches[t][i];
                }
            for (std::size_t i = 0; i < r.batches[t].size(); ++i) {
                for (std::size_t j = 0; j < kDim; ++j) {
                    if (first) continue;
                    const double x = r.batches[t][i][j], next = r.batches[t + 1][i][j];
                    const double margin = 1e-6 * width(j), vmax = 0.2 * width(j);
                    if (!(std::abs(x - r.batches[t - 1][i][j]) < vmax * (1 - 1e-9)))
                        continue;  // not stopped by the bound
                    if (x == kUpper[j] && gbest[j] < kUpper[j] - margin) {
                        EXPECT_LT(next, kUpper[j]) << "stuck on the upper bound: batch " << t
                                                   << " particle " << i << " component " << j;
                        ++checked;
                    } else if (x == kLower[j] && gbest[j] > kLower[j] + margin) {
                        EXPECT_GT(next, kLower[j]) << "stuck on the lower bound: batch " << t
                                                   << " particle " << i << " component " << j;
                        ++checked;
                    }
                }
            }
        }
        EXPECT_GT(checked, 50u);  // the rule was exercised
    }
}

// ---------------------------------------------------------------------------------------------
// Initialisation

TEST(OptPso, InitialPositionsAreUniformInTheBox) {
    constexpr std::size_t n = 4000;
    const opt::Pso pso = pso_with("paper", [](opt::PsoOptions& o) {
        o.swarm = n;
        o.iterations = 1;
    });
    const Recording r = record(pso, kInside);
    ASSERT_EQ(r.batches.size(), 1u);
    ASSERT_EQ(r.batches[0].size(), n);
    for (std::size_t j = 0; j < kDim; ++j) {
        SCOPED_TRACE("component " + std::to_string(j));
        const double lo = kLower[j], w = width(j);
        double sum = 0, sum2 = 0, mn = HUGE_VAL, mx = -HUGE_VAL;
        std::vector<std::size_t> quarter(4, 0);
        for (const auto& pt : r.batches[0]) {
            const double u = (pt[j] - lo) / w;  // U(0, 1) if the rule holds
            ASSERT_GE(u, 0.0);
            ASSERT_LE(u, 1.0);
            sum += u;
            sum2 += u * u;
            mn = std::min(mn, u);
            mx = std::max(mx, u);
            ++quarter[std::min<std::size_t>(3, static_cast<std::size_t>(u * 4))];
        }
        const double mean = sum / n, var = sum2 / n - mean * mean;
        EXPECT_NEAR(mean, 0.5, 5 * std::sqrt(1.0 / 12 / n));  // the box centre
        EXPECT_NEAR(var, 1.0 / 12, 0.1 / 12);
        EXPECT_LT(mn, 0.005);
        EXPECT_GT(mx, 0.995);
        for (std::size_t q = 0; q < 4; ++q)
            EXPECT_NEAR(static_cast<double>(quarter[q]) / n, 0.25, 0.04) << "quarter " << q;
    }
}

TEST(OptPso, InitialVelocitiesAreUniformWithinVmax) {
    // c1 = c2 = 0, w = 1: the first step of a particle is its initial velocity (unless the
    // bound stopped it; those steps are left out).
    constexpr std::size_t n = 4000;
    const opt::Pso pso = pso_with("paper", [](opt::PsoOptions& o) {
        o.swarm = n;
        o.iterations = 2;
        o.c1 = o.c2 = 0.0;
        o.w_start = o.w_end = 1.0;
    });
    const Recording r = record(pso, kInside);
    ASSERT_EQ(r.batches.size(), 2u);
    for (std::size_t j = 0; j < kDim; ++j) {
        SCOPED_TRACE("component " + std::to_string(j));
        const double vmax = 0.2 * width(j);
        double sum = 0, sum_abs = 0, max_abs = 0;
        std::size_t kept = 0, positive = 0;
        for (std::size_t i = 0; i < n; ++i) {
            const double x1 = r.batches[1][i][j];
            if (x1 == kLower[j] || x1 == kUpper[j]) continue;
            const double u = (x1 - r.batches[0][i][j]) / vmax;  // U(−1, 1) if the rule holds
            ASSERT_LE(std::abs(u), 1 + 1e-9);
            sum += u;
            sum_abs += std::abs(u);
            max_abs = std::max(max_abs, std::abs(u));
            positive += u > 0;
            ++kept;
        }
        ASSERT_GT(kept, n * 8 / 10);
        EXPECT_NEAR(sum / kept, 0.0, 5 * std::sqrt(1.0 / 3 / kept));
        // E|u| = 1/2 for U(−1, 1); dropping the steps stopped by a bound (more likely for large
        // |u|) lowers it to ≈ 0.48.
        EXPECT_NEAR(sum_abs / kept, 0.48, 0.03);
        EXPECT_GT(max_abs, 0.99);
        EXPECT_NEAR(static_cast<double>(positive) / kept, 0.5, 0.04);
    }
}

TEST(OptPso, LinearInertiaFallsFrom09To04) {
    // c1 = c2 = 0: v_t = w_t·v_{t−1}; with 6 iterations there are 5 updates, w = 0.9, 0.775,
    // 0.65, 0.525, 0.4. Steps shrink, so the clamp never acts; particles touching a bound are left
    // out.
    const opt::Pso pso = pso_with("linear", [](opt::PsoOptions& o) {
        o.c1 = o.c2 = 0.0;
        o.swarm = 300;
        o.iterations = 6;
    });
    const Recording r = record(pso, kInside);
    ASSERT_EQ(r.batches.size(), 6u);
    const double w[] = {0.9, 0.775, 0.65, 0.525, 0.4};
    std::size_t used = 0;
    for (std::size_t i = 0; i < 300; ++i) {
        bool touched = false;
        for (const auto& b : r.batches)
            for (std::size_t j = 0; j < kDim; ++j)
                touched |= b[i][j] == kLower[j] || b[i][j] == kUpper[j];
        if (touched) continue;
        ++used;
        for (std::size_t j = 0; j < kDim; ++j) {
            const double d1 = r.batches[1][i][j] - r.batches[0][i][j];
            EXPECT_LE(std::abs(d1), 0.9 * 0.2 * width(j) * (1 + 1e-12));  // 0.9·v0, |v0| ≤ vmax
            if (std::abs(d1) < 1e-3 * width(j)) continue;                 // too small for a ratio
            for (std::size_t t = 2; t < 6; ++t) {
                const double d = r.batches[t][i][j] - r.batches[t - 1][i][j];
                const double d_prev = r.batches[t - 1][i][j] - r.batches[t - 2][i][j];
                EXPECT_NEAR(d / d_prev, w[t - 1], 1e-6)
                    << "particle " << i << " component " << j << " update " << t;
            }
        }
    }
    EXPECT_GT(used, 100u);
}

TEST(OptPso, StartPointReplacesParticleZero) {
    const auto pso = opt::make_optimizer("pso:clerc");
    opt::RunOptions o;
    o.budget.max_evals = 60;
    o.x0 = Point{2.5, 11.0, -99.0};
    const Recording a = record(*pso, kInside, o);
    EXPECT_EQ(a.batches[0][0], *o.x0);
    o.x0 = Point{10.0, 0.0, -75.0};  // outside: put on the box
    const Recording b = record(*pso, kInside, o);
    EXPECT_EQ(b.batches[0][0], (Point{3.0, 10.0, -75.0}));
    // the other particles are the seed's own draws, the same with or without a start point
    const Recording c = record(*pso, kInside, [] {
        opt::RunOptions ro;
        ro.budget.max_evals = 60;
        return ro;
    }());
    for (std::size_t i = 1; i < 30; ++i) EXPECT_EQ(a.batches[0][i], c.batches[0][i]) << i;
}

TEST(OptPso, DifferentSeedsGiveDifferentSwarms) {
    const auto pso = opt::make_optimizer("pso:paper");
    opt::RunOptions o;
    o.budget.max_evals = 30;
    o.seed = 1;
    const Recording a = record(*pso, kInside, o);
    o.seed = 2;
    const Recording b = record(*pso, kInside, o);
    std::size_t same = 0;
    for (std::size_t i = 0; i < 30; ++i) same += a.batches[0][i] == b.batches[0][i];
    EXPECT_EQ(same, 0u);
}

}  // namespace
