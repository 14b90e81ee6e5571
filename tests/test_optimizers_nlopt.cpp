// NLopt behind the Optimizer interface, and what every algorithm must do with a failing or
// non-finite objective: an exception reaches the caller with its own type and message, and a
// non-finite value is replaced by Problem::non_finite_value before any algorithm sees it.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "optimizers/nlopt_optimizer.hpp"
#include "optimizers/optimizer.hpp"

namespace {

constexpr std::size_t kDim = 3;
const std::vector<double> kLower = {-5, -5, -5}, kUpper = {5, 5, 5};
const std::vector<double> kOpt = {1.25, -2.5, 0.5};

double sphere(const double* x) {
    double s = 0;
    for (std::size_t i = 0; i < kDim; ++i) s += (x[i] - kOpt[i]) * (x[i] - kOpt[i]);
    return s;
}

opt::Problem problem(std::function<double(const double*)> fn,
                     std::vector<std::vector<double>>* points = nullptr) {
    opt::Problem p;
    p.lower = kLower;
    p.upper = kUpper;
    p.names = {"a", "b", "c"};
    p.objective = [fn = std::move(fn), points](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) {
            if (points)
                points->emplace_back(x.begin() + static_cast<std::ptrdiff_t>(i * kDim),
                                     x.begin() + static_cast<std::ptrdiff_t>((i + 1) * kDim));
            f[i] = fn(x.data() + i * kDim);
        }
    };
    return p;
}

std::vector<std::string> listed_algorithms() {
    std::vector<std::string> out;
    for (const auto& a : opt::list_algorithms())
        if (a.name != "A>B") out.push_back(a.name);
    return out;
}

// The main families, local and global, and the two-stage form.
const std::vector<std::string> kFamilies = {"pso:paper",
                                            "pso:clerc",
                                            "pso:linear",
                                            "nlopt:GN_DIRECT_L",
                                            "nlopt:GN_DIRECT",
                                            "nlopt:GN_CRS2_LM",
                                            "nlopt:GN_ISRES",
                                            "nlopt:GN_ESCH",
                                            "nlopt:GN_MLSL_LDS",
                                            "nlopt:GN_MLSL_LDS+LN_SBPLX",
                                            "nlopt:LN_BOBYQA",
                                            "nlopt:LN_NELDERMEAD",
                                            "nlopt:LN_SBPLX",
                                            "nlopt:LN_COBYLA",
                                            "nlopt:LN_NEWUOA_BOUND",
                                            "nlopt:LN_PRAXIS",
                                            "pso:clerc>nlopt:LN_BOBYQA"};

// ---------------------------------------------------------------------------------------------
// OptNlopt

TEST(OptNlopt, EveryListedAlgorithmRuns) {
    // Found while writing these tests: nlopt:GN_AGS was listed, but this NLopt build (Debian
    // 2.7.1) rejects it with "invalid argument" for any problem. Fixed in nlopt_optimizer.cpp.
    for (const auto& algo : listed_algorithms()) {
        SCOPED_TRACE(algo);
        opt::RunOptions o;
        o.budget.max_evals = 50;
        EXPECT_NO_THROW(opt::make_optimizer(algo)->minimize(problem(sphere), o));
    }
}

// Runs `algo` with the optimum outside the box (beyond two upper bounds and one lower bound),
// so the methods press against the bounds, and checks every point the objective is given.
void expect_points_in_the_box(const std::string& algo, std::uint64_t seed) {
    SCOPED_TRACE(algo + " seed " + std::to_string(seed));
    std::vector<std::vector<double>> points;
    opt::RunOptions o;
    o.budget.max_evals = 300;
    o.seed = seed;
    const auto r = opt::make_optimizer(algo)->minimize(
        problem(
            [](const double* x) {
                return (x[0] - 6) * (x[0] - 6) + (x[1] - 6) * (x[1] - 6) + (x[2] + 7) * (x[2] + 7);
            },
            &points),
        o);
    ASSERT_FALSE(points.empty());
    for (std::size_t k = 0; k < points.size(); ++k)
        for (std::size_t j = 0; j < kDim; ++j) {
            // written so that NaN fails too
            ASSERT_TRUE(points[k][j] >= kLower[j] && points[k][j] <= kUpper[j])
                << "evaluation " << k + 1 << " component " << j << " = " << points[k][j];
        }
    for (std::size_t j = 0; j < kDim; ++j)
        EXPECT_TRUE(r.best_x[j] >= kLower[j] && r.best_x[j] <= kUpper[j]);
}

bool uses_praxis(const std::string& algo) { return algo.find("LN_PRAXIS") != std::string::npos; }

TEST(OptNlopt, EveryAlgorithmStaysInTheBox) {
    // Found while writing these tests: nlopt:LN_NEWUOA (NLopt's unconstrained NEWUOA) was listed
    // and evaluated points outside the box, returning a best_x outside it. Fixed in
    // nlopt_optimizer.cpp; OptRegistry.RejectsNloptMethodsThatCannotHonourTheContract checks the
    // name. LN_PRAXIS is left out here: see OptNlopt.PraxisIsNeverGivenNanPoints.
    std::vector<std::string> algos = listed_algorithms();
    algos.push_back("nlopt:GN_MLSL_LDS+LN_SBPLX");
    algos.push_back("nlopt:GN_MLSL+LN_COBYLA");
    algos.push_back("nlopt:GN_MLSL_LDS+LN_NELDERMEAD");
    algos.push_back("nlopt:GN_MLSL_LDS+LN_NEWUOA_BOUND");
    algos.push_back("pso:paper>nlopt:LN_NELDERMEAD");
    for (const auto& algo : algos) {
        if (uses_praxis(algo)) continue;
        for (std::uint64_t seed = 1; seed <= 10; ++seed) expect_points_in_the_box(algo, seed);
    }
}

TEST(OptNlopt, PraxisIsNeverGivenNanPoints) {
    // With LN_PRAXIS (alone or as the MLSL local method) NLopt proposes all-NaN points for
    // about 1 seed in 6 when the optimum is outside the box (these seeds did): PRAXIS's
    // arithmetic on NLopt's HUGE_VAL for out-of-box points. The wrapper must answer them with
    // the penalty and never hand them to the objective.
    expect_points_in_the_box("nlopt:LN_PRAXIS", 6);
    expect_points_in_the_box("nlopt:LN_PRAXIS", 7);
    expect_points_in_the_box("nlopt:GN_MLSL_LDS+LN_PRAXIS", 2);
    expect_points_in_the_box("nlopt:GN_MLSL+LN_PRAXIS", 9);
    for (std::uint64_t seed = 1; seed <= 20; ++seed)
        expect_points_in_the_box("nlopt:LN_PRAXIS", seed);
}

TEST(OptNlopt, LocalMethodsStartAtTheBoxCentreOrAtX0) {
    for (const std::string algo : {"nlopt:LN_BOBYQA", "nlopt:LN_NELDERMEAD", "nlopt:LN_SBPLX",
                                   "nlopt:LN_COBYLA", "nlopt:LN_NEWUOA_BOUND", "nlopt:LN_PRAXIS"}) {
        SCOPED_TRACE(algo);
        std::vector<std::vector<double>> points;
        opt::Problem p = problem(sphere, &points);
        p.lower = {-4, 0, 10};
        p.upper = {2, 8, 11};
        opt::RunOptions o;
        o.budget.max_evals = 20;
        opt::make_optimizer(algo)->minimize(p, o);
        ASSERT_FALSE(points.empty());
        EXPECT_EQ(points.front(), (std::vector<double>{-1, 4, 10.5}));
        points.clear();
        // well inside: BOBYQA itself moves a start closer than one initial step to a bound
        o.x0 = std::vector<double>{0.0, 5.5, 10.6};
        opt::make_optimizer(algo)->minimize(p, o);
        ASSERT_FALSE(points.empty());
        EXPECT_EQ(points.front(), *o.x0);
        points.clear();
        o.x0 = std::vector<double>{9.0, -1.0, 10.25};  // outside: clamped onto the box
        opt::make_optimizer(algo)->minimize(p, o);
        ASSERT_FALSE(points.empty());
        EXPECT_EQ(points.front(), (std::vector<double>{2.0, 0.0, 10.25}));
    }
}

TEST(OptNlopt, OneHistoryRowPerEvaluation) {
    for (const std::string algo :
         {"nlopt:LN_BOBYQA", "nlopt:GN_DIRECT_L", "nlopt:GN_MLSL_LDS", "nlopt:GN_ISRES"}) {
        SCOPED_TRACE(algo);
        opt::RunOptions o;
        o.budget.max_evals = 500;
        const auto r = opt::make_optimizer(algo)->minimize(problem(sphere), o);
        ASSERT_EQ(r.history.size(), r.evaluations);
        for (std::size_t k = 0; k < r.history.size(); ++k)
            EXPECT_EQ(r.history[k].evaluations, k + 1);
    }
}

TEST(OptNlopt, MlslTakesALocalMethod) {
    EXPECT_EQ(opt::make_optimizer("nlopt:GN_MLSL_LDS")->name(), "nlopt:GN_MLSL_LDS+LN_BOBYQA");
    EXPECT_EQ(opt::make_optimizer("nlopt:GN_MLSL_LDS+LN_SBPLX")->name(),
              "nlopt:GN_MLSL_LDS+LN_SBPLX");
    EXPECT_EQ(opt::make_optimizer("nlopt:GN_MLSL+LN_COBYLA")->name(), "nlopt:GN_MLSL+LN_COBYLA");
    EXPECT_THROW(opt::make_optimizer("nlopt:GN_MLSL_LDS+LD_MMA"), opt::AlgorithmError);
    EXPECT_THROW(opt::make_optimizer("nlopt:GN_MLSL_LDS+GN_DIRECT"), opt::AlgorithmError);
    EXPECT_THROW(opt::make_optimizer("nlopt:GN_MLSL_LDS+"), opt::AlgorithmError);
    EXPECT_THROW(opt::make_optimizer("nlopt:GN_MLSL_LDS+LN_NOSUCH"), opt::AlgorithmError);
    const auto keep = opt::make_optimizer("nlopt:LN_SBPLX");
    const auto* nl = dynamic_cast<const opt::NloptOptimizer*>(keep.get());
    ASSERT_NE(nl, nullptr);
    EXPECT_TRUE(nl->is_local());
    const auto keep2 = opt::make_optimizer("nlopt:GN_MLSL_LDS");
    ASSERT_NE(dynamic_cast<const opt::NloptOptimizer*>(keep2.get()), nullptr);
    EXPECT_FALSE(dynamic_cast<const opt::NloptOptimizer*>(keep2.get())->is_local());
}

// ---------------------------------------------------------------------------------------------
// OptErrors: a failing objective

struct ObjectiveFailure : std::runtime_error {
    using std::runtime_error::runtime_error;
};

TEST(OptErrors, ObjectiveExceptionPropagatesWithItsTypeAndMessage) {
    std::vector<std::string> algos = kFamilies;
    algos.push_back("nlopt:GN_MLSL");
    for (const auto& algo : algos) {
        // Call 1: before anything is known; call 40: inside a run (for MLSL, in a local search;
        // for PSO, the second batch); call 2410: in the second stage of the two-stage method.
        std::vector<std::uint64_t> fail_at = {1, 40};
        if (algo.find('>') != std::string::npos) fail_at.push_back(2410);
        for (std::uint64_t k : fail_at) {
            SCOPED_TRACE(algo + " failing at point " + std::to_string(k));
            std::uint64_t points = 0, calls_after = 0;
            bool failed = false;
            opt::Problem p = problem(sphere);
            p.objective = [&](std::span<const double>, std::span<double> f) {
                if (failed) ++calls_after;
                for (double& v : f) {
                    if (++points == k) {
                        failed = true;
                        throw ObjectiveFailure("cost engine failed at point " + std::to_string(k));
                    }
                    v = 1.0 + static_cast<double>(points % 7);
                }
            };
            opt::RunOptions o;
            o.budget.max_evals = 3000;
            try {
                opt::make_optimizer(algo)->minimize(p, o);
                ADD_FAILURE() << "no exception";
            } catch (const ObjectiveFailure& e) {
                EXPECT_EQ(std::string(e.what()),
                          "cost engine failed at point " + std::to_string(k));
            } catch (const std::exception& e) {
                ADD_FAILURE() << "wrong exception type, what(): " << e.what();
            }
            EXPECT_TRUE(failed);
            EXPECT_EQ(calls_after, 0u) << "the objective was called again after it threw";
        }
    }
}

TEST(OptErrors, NonStandardExceptionPropagates) {
    for (const std::string algo :
         {"pso:clerc", "nlopt:LN_BOBYQA", "nlopt:GN_DIRECT_L", "nlopt:GN_MLSL_LDS"}) {
        SCOPED_TRACE(algo);
        int calls = 0;
        opt::Problem p = problem(sphere);
        p.objective = [&](std::span<const double>, std::span<double> f) {
            if (++calls == 3) throw 42;
            for (double& v : f) v = 1.0;
        };
        opt::RunOptions o;
        o.budget.max_evals = 500;
        try {
            opt::make_optimizer(algo)->minimize(p, o);
            ADD_FAILURE() << "no exception";
        } catch (int v) {
            EXPECT_EQ(v, 42);
        } catch (...) {
            ADD_FAILURE() << "wrong exception type";
        }
    }
}

// ---------------------------------------------------------------------------------------------
// OptErrors: non-finite values

TEST(OptErrors, NonFiniteValuesNeverBecomeBest) {
    // NaN in one part of the box, −inf and +inf in others, far from the optimum: every method
    // still reaches the optimum, and the best cost is finite. A NaN or −inf that reached an
    // algorithm unreplaced would become its best point (or derail NLopt's models).
    const auto fn = [](const double* x) {
        if (x[0] > 3.5) return std::numeric_limits<double>::quiet_NaN();
        if (x[1] > 3.5) return -std::numeric_limits<double>::infinity();
        if (x[2] < -3.5) return std::numeric_limits<double>::infinity();
        return sphere(x);
    };
    struct Case {
        std::string algo;
        std::uint64_t budget;
        double tol;
    };
    for (const Case& c :
         {Case{"pso:clerc", 3000, 1e-2}, Case{"pso:paper", 3000, 0.5},
          Case{"pso:linear", 3000, 1e-2}, Case{"nlopt:GN_DIRECT_L", 3000, 1e-3},
          Case{"nlopt:GN_DIRECT", 3000, 1e-3}, Case{"nlopt:GN_CRS2_LM", 3000, 1e-3},
          Case{"nlopt:GN_ISRES", 10000, 0.05}, Case{"nlopt:GN_ESCH", 10000, 0.2},
          Case{"nlopt:GN_MLSL_LDS", 3000, 1e-3}, Case{"nlopt:GN_MLSL_LDS+LN_SBPLX", 3000, 1e-3},
          Case{"nlopt:LN_BOBYQA", 3000, 1e-3}, Case{"nlopt:LN_NELDERMEAD", 3000, 1e-3},
          Case{"nlopt:LN_SBPLX", 3000, 1e-3}, Case{"nlopt:LN_COBYLA", 3000, 1e-3},
          Case{"nlopt:LN_NEWUOA_BOUND", 600, 1e-3}, Case{"nlopt:LN_PRAXIS", 3000, 1e-3},
          Case{"pso:clerc>nlopt:LN_BOBYQA", 3000, 1e-6}}) {
        SCOPED_TRACE(c.algo);
        std::vector<std::vector<double>> points;
        opt::RunOptions o;
        o.budget.max_evals = c.budget;
        o.seed = 3;
        const auto r = opt::make_optimizer(c.algo)->minimize(problem(fn, &points), o);
        EXPECT_TRUE(std::isfinite(r.best_cost));
        EXPECT_GE(r.best_cost, 0.0);
        for (std::size_t j = 0; j < kDim; ++j)
            EXPECT_NEAR(r.best_x[j], kOpt[j], c.tol) << "component " << j;
        for (const auto& row : r.history)
            ASSERT_TRUE(std::isfinite(row.best_cost) && row.best_cost >= 0);
        // the region was actually visited, so the substitution was exercised
        std::size_t non_finite = 0;
        for (const auto& pt : points) non_finite += !std::isfinite(fn(pt.data()));
        if (c.algo.find("LN_") == std::string::npos || c.algo.find("GN_") != std::string::npos ||
            c.algo.find("pso") != std::string::npos) {
            EXPECT_GT(non_finite, 0u);
        }
    }
}

TEST(OptErrors, NonFiniteValuesAreReplacedByTheProblemsValue) {
    // Every value non-finite: the only cost an algorithm can ever see is non_finite_value.
    for (const auto& algo : kFamilies) {
        SCOPED_TRACE(algo);
        int k = 0;
        opt::Problem p = problem([&](const double*) {
            const double v[] = {std::numeric_limits<double>::quiet_NaN(),
                                -std::numeric_limits<double>::infinity(),
                                std::numeric_limits<double>::infinity()};
            return v[k++ % 3];
        });
        p.non_finite_value = 12345.5;
        opt::RunOptions o;
        o.budget.max_evals = 200;
        const auto r = opt::make_optimizer(algo)->minimize(p, o);
        EXPECT_EQ(r.best_cost, 12345.5);
        ASSERT_FALSE(r.history.empty());
        for (const auto& row : r.history) EXPECT_EQ(row.best_cost, 12345.5);
        ASSERT_EQ(r.best_x.size(), kDim);
        // strict improvement only: the first point evaluated stays best
        EXPECT_GT(k, 0);
    }
}

TEST(OptErrors, NonFiniteValueSubstitutionIsSeenByTheAlgorithm) {
    // Values beyond 4 in the first component are NaN, replaced by 0.5 which is better than
    // anything finite elsewhere (≥ 1): the substituted value, not NaN, drives the search, so
    // the best point lies in the NaN region with best_cost exactly 0.5.
    for (const std::string algo :
         {"pso:clerc", "nlopt:GN_DIRECT_L", "nlopt:LN_BOBYQA", "nlopt:GN_CRS2_LM"}) {
        SCOPED_TRACE(algo);
        opt::Problem p =
            problem([](const double* x) { return x[0] > 4 ? std::nan("") : 1.0 + sphere(x); });
        p.non_finite_value = 0.5;
        opt::RunOptions o;
        o.budget.max_evals = 2000;
        const auto r = opt::make_optimizer(algo)->minimize(p, o);
        EXPECT_EQ(r.best_cost, 0.5);
        EXPECT_GT(r.best_x[0], 4.0);
    }
}

TEST(OptErrors, NanSubstituteIsRejected) {
    // A NaN substitute would defeat "NaN never reaches NLopt and never becomes a best point":
    // NaN would replace NaN, become best and stay best. validate() must refuse it.
    for (const auto& algo : {"pso:clerc", "nlopt:LN_BOBYQA", "nlopt:GN_DIRECT_L"}) {
        SCOPED_TRACE(algo);
        opt::Problem p = problem(sphere);
        p.non_finite_value = std::numeric_limits<double>::quiet_NaN();
        opt::RunOptions o;
        o.budget.max_evals = 100;
        EXPECT_THROW(opt::make_optimizer(algo)->minimize(p, o), std::invalid_argument);
    }
}

}  // namespace
