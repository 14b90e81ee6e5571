// Optimisers on textbook functions with known optima (docs/optimisation.md: every algorithm behind
// one interface). Each optimum is shifted away from the box centre, so an algorithm that merely
// starts at the centre (NLopt's local methods do) does not pass for free.
//
// Budgets and tolerances were chosen from a sweep over seeds 1..20 (every case passed for all
// 20); the tests run seeds 1, 2 and 3. Tolerances state what each method honestly achieves:
//  - pso:paper (w = 1.4 throughout) never contracts: with the velocity clamp it keeps sampling
//    at ±0.2 of the box, so it finds the right region but not a precise optimum.
//  - GN_ISRES and GN_ESCH are evolution strategies that converge slowly; ISRES stagnates on
//    Rastrigin for some seeds a few hundredths away from the optimum (still in its basin).
//  - GN_ESCH cannot follow Rosenbrock's curved valley: even with 100 000 evaluations it stays
//    at f ≈ 0.02-0.08, |x − 1| ≈ 0.3-0.5 for most seeds (also with a milder valley, b = 5).
//    For ESCH the Rosenbrock case only checks that it gets into the valley near the optimum.
//  - Rastrigin "reached" means: in the global minimum's basin (neighbouring minima sit ≈ 1
//    away with f ≈ 1), with a method-specific precision.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "optimizers/optimizer.hpp"

namespace {

struct TestFunction {
    std::string name;
    std::vector<double> lower, upper, x_star;  // x_star: the known minimiser
    double f_star;                             // the known minimum
    double (*f)(const double*);
};

// Sphere in 3-D, minimum 0 at (1.5, -2.25, 0.75) in [-5, 5]^3.
double sphere3(const double* x) {
    const double c[3] = {1.5, -2.25, 0.75};
    double s = 0;
    for (int i = 0; i < 3; ++i) s += (x[i] - c[i]) * (x[i] - c[i]);
    return s;
}
// Rosenbrock in 2-D, minimum 0 at (1, 1); the box [-2, 3]^2 has its centre at (0.5, 0.5).
double rosenbrock2(const double* x) {
    const double a = x[1] - x[0] * x[0], b = 1 - x[0];
    return 100 * a * a + b * b;
}
// Rastrigin in 2-D on [-5.12, 5.12]^2, shifted: minimum 0 at (1.3, -0.7). About 100 local minima.
double rastrigin2(const double* x) {
    const double c[2] = {1.3, -0.7};
    double s = 20;
    for (int i = 0; i < 2; ++i) {
        const double z = x[i] - c[i];
        s += z * z - 10 * std::cos(2 * std::numbers::pi * z);
    }
    return s;
}

const TestFunction kSphere{"sphere", {-5, -5, -5}, {5, 5, 5}, {1.5, -2.25, 0.75}, 0.0, sphere3};
const TestFunction kRosenbrock{"rosenbrock", {-2, -2}, {3, 3}, {1, 1}, 0.0, rosenbrock2};
const TestFunction kRastrigin{"rastrigin", {-5.12, -5.12}, {5.12, 5.12}, {1.3, -0.7},
                              0.0,         rastrigin2};

struct Case {
    std::string algorithm;
    const TestFunction* fn;
    std::uint64_t budget;
    double tol_x;  // max |x_i − x*_i|
    double tol_f;  // f − f*
};

std::ostream& operator<<(std::ostream& os, const Case& c) {
    return os << c.algorithm << " on " << c.fn->name << " (" << c.budget << " evaluations)";
}

std::vector<Case> cases() {
    const TestFunction *S = &kSphere, *R = &kRosenbrock, *Q = &kRastrigin;
    return {
        // PSO presets. pso:paper at its own default budget (3000) on sphere and Rosenbrock's
        // surroundings; 10 000 to find Rastrigin's global basin reliably (3000: 13/20 seeds).
        {"pso:paper", S, 3000, 0.3, 0.15},
        {"pso:paper", R, 10000, 0.15, 0.02},
        {"pso:paper", Q, 10000, 0.08, 0.5},
        {"pso:clerc", S, 3000, 1e-3, 1e-6},
        {"pso:clerc", R, 3000, 0.03, 1e-3},
        {"pso:clerc", Q, 3000, 1e-3, 1e-5},
        {"pso:linear", S, 3000, 2e-3, 1e-5},
        {"pso:linear", R, 10000, 3e-3, 1e-6},
        {"pso:linear", Q, 3000, 1e-3, 1e-5},
        // Global NLopt methods.
        {"nlopt:GN_DIRECT_L", S, 3000, 1e-6, 1e-10},
        {"nlopt:GN_DIRECT_L", R, 3000, 1e-6, 1e-10},
        {"nlopt:GN_DIRECT_L", Q, 3000, 1e-6, 1e-10},
        {"nlopt:GN_DIRECT", S, 3000, 1e-6, 1e-10},
        {"nlopt:GN_DIRECT", R, 3000, 2e-3, 1e-6},
        {"nlopt:GN_DIRECT", Q, 3000, 1e-6, 1e-10},
        {"nlopt:GN_CRS2_LM", S, 3000, 1e-6, 1e-10},
        {"nlopt:GN_CRS2_LM", R, 3000, 1e-6, 1e-10},
        {"nlopt:GN_CRS2_LM", Q, 3000, 1e-6, 1e-10},
        {"nlopt:GN_ISRES", S, 10000, 0.01, 1e-4},
        {"nlopt:GN_ISRES", R, 10000, 0.01, 1e-4},
        {"nlopt:GN_ISRES", Q, 10000, 0.08, 0.8},
        {"nlopt:GN_ESCH", S, 30000, 0.03, 1e-3},
        {"nlopt:GN_ESCH", R, 30000, 0.7, 0.15},  // valley only: see the note at the top
        {"nlopt:GN_ESCH", Q, 100000, 0.05, 0.1},
        {"nlopt:GN_MLSL_LDS", S, 1000, 1e-6, 1e-10},
        {"nlopt:GN_MLSL_LDS", R, 1000, 1e-6, 1e-10},
        {"nlopt:GN_MLSL_LDS", Q, 1000, 1e-6, 1e-10},
        {"nlopt:GN_MLSL_LDS+LN_SBPLX", S, 1000, 1e-5, 1e-9},
        {"nlopt:GN_MLSL_LDS+LN_SBPLX", R, 1000, 1e-5, 1e-9},
        {"nlopt:GN_MLSL_LDS+LN_SBPLX", Q, 1000, 1e-5, 1e-9},
        // Local NLopt methods, restarted from seeded random points until the budget is spent:
        // on Rastrigin the restarts are what finds the global basin.
        {"nlopt:LN_BOBYQA", S, 1000, 1e-6, 1e-10},
        {"nlopt:LN_BOBYQA", R, 1000, 1e-6, 1e-10},
        {"nlopt:LN_BOBYQA", Q, 3000, 1e-6, 1e-10},
        {"nlopt:LN_NELDERMEAD", S, 3000, 1e-6, 1e-10},
        {"nlopt:LN_NELDERMEAD", R, 3000, 1e-6, 1e-10},
        {"nlopt:LN_NELDERMEAD", Q, 3000, 1e-6, 1e-10},
        {"nlopt:LN_SBPLX", S, 3000, 1e-6, 1e-10},
        {"nlopt:LN_SBPLX", R, 3000, 1e-6, 1e-10},
        {"nlopt:LN_SBPLX", Q, 3000, 1e-6, 1e-10},
        {"nlopt:LN_COBYLA", S, 3000, 1e-6, 1e-10},
        {"nlopt:LN_COBYLA", R, 10000, 0.02, 1e-4},  // COBYLA's linear models crawl along the valley
        {"nlopt:LN_COBYLA", Q, 10000, 1e-6, 1e-10},
        // NEWUOA_BOUND is slow per evaluation (NLopt solves its bounded sub-problems by MMA).
        {"nlopt:LN_NEWUOA_BOUND", S, 1000, 1e-6, 1e-10},
        {"nlopt:LN_NEWUOA_BOUND", R, 1000, 1e-3, 1e-8},
        {"nlopt:LN_NEWUOA_BOUND", Q, 1000, 1e-4, 1e-8},
        {"nlopt:LN_PRAXIS", S, 3000, 1e-6, 1e-10},
        {"nlopt:LN_PRAXIS", R, 3000, 1e-6, 1e-10},
        {"nlopt:LN_PRAXIS", Q, 30000, 1e-6, 1e-10},  // 20 000: 19/20 seeds
        // Two stages.
        {"pso:clerc>nlopt:LN_BOBYQA", S, 3000, 1e-7, 1e-12},
        {"pso:clerc>nlopt:LN_BOBYQA", R, 3000, 1e-6, 1e-10},
        {"pso:clerc>nlopt:LN_BOBYQA", Q, 3000, 1e-6, 1e-10},
    };
}

class OptFunctions : public ::testing::TestWithParam<Case> {};

TEST_P(OptFunctions, ReachesTheKnownOptimumWithinBudget) {
    const Case& c = GetParam();
    const TestFunction& fn = *c.fn;
    const std::size_t dim = fn.lower.size();
    opt::Problem p;
    p.lower = fn.lower;
    p.upper = fn.upper;
    static const char* const kNames[] = {"x1", "x2", "x3", "x4"};
    for (std::size_t i = 0; i < dim; ++i) p.names.emplace_back(kNames[i]);
    std::uint64_t calls = 0;
    p.objective = [&](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) f[i] = fn.f(x.data() + i * dim);
        calls += f.size();
    };
    const auto optimizer = opt::make_optimizer(c.algorithm);
    for (std::uint64_t seed : {1, 2, 3}) {
        SCOPED_TRACE("seed " + std::to_string(seed));
        calls = 0;
        opt::RunOptions o;
        o.seed = seed;
        o.budget.max_evals = c.budget;
        const opt::Result r = optimizer->minimize(p, o);
        EXPECT_LE(calls, c.budget);
        EXPECT_EQ(r.evaluations, calls);
        ASSERT_EQ(r.best_x.size(), dim);
        double dx = 0;
        for (std::size_t i = 0; i < dim; ++i)
            dx = std::max(dx, std::abs(r.best_x[i] - fn.x_star[i]));
        EXPECT_LE(dx, c.tol_x) << "best_x[0] = " << r.best_x[0] << ", best_x[1] = " << r.best_x[1];
        EXPECT_LE(r.best_cost - fn.f_star, c.tol_f);
        EXPECT_GE(r.best_cost, fn.f_star - 1e-12);  // nothing beats the known minimum
        // The reported cost is the function's value at the reported point.
        EXPECT_EQ(r.best_cost, fn.f(r.best_x.data()));
    }
}

std::string case_name(const ::testing::TestParamInfo<Case>& info) {
    std::string s = info.param.algorithm + "_" + info.param.fn->name;
    for (char& ch : s)
        if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
    return s;
}

INSTANTIATE_TEST_SUITE_P(OptKnownOptima, OptFunctions, ::testing::ValuesIn(cases()), case_name);

}  // namespace
