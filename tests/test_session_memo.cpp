// Problem::memoize (docs/optimisation.md §9a): a session evaluates each distinct point once and
// answers repeats from that evaluation. Checked against runs that evaluate every point: the same
// result, history and stop reason for PSO (with and without early stop), NLopt and `auto`; the
// objective sees exactly the distinct points of the unmemoized run (counted here from that run's
// own record); repeats within one batch with thresholds take the larger threshold.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <set>
#include <string>
#include <vector>

#include "optimizers/optimizer.hpp"

namespace {

constexpr std::size_t kDim = 3;
using Bits = std::vector<std::uint64_t>;

Bits bits_of(std::span<const double> x) {
    Bits b(x.size());
    std::memcpy(b.data(), x.data(), x.size() * sizeof(double));
    return b;
}

// A function whose minimum lies beyond the box's upper corner in every coordinate (the swarm
// piles onto that corner, as PSO on paper-nominal does), with ripples so it is not a bowl.
double value(std::span<const double> x) {
    double s = 0;
    for (std::size_t j = 0; j < kDim; ++j) {
        const double d = x[j] - 3.0 * (j + 1);
        s += d * d + 0.3 * std::sin(5 * x[j]);
    }
    return s;
}

struct MemoRun {
    opt::Result result;
    std::vector<Bits> asked;  // every point the objective was given, in order
};

MemoRun run(const std::string& algo, bool memoize, bool early_stop, std::uint64_t seed = 1) {
    MemoRun r;
    opt::Problem p;
    p.lower = {-1, 0, 2};
    p.upper = {1, 2.5, 4};
    p.names = {"a", "b", "c"};
    p.memoize = memoize;
    p.objective = [&r](std::span<const double> x, std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) {
            const auto xi = x.subspan(i * kDim, kDim);
            r.asked.push_back(bits_of(xi));
            f[i] = value(xi);
        }
    };
    // Abandons (kAbandoned) exactly the rows whose value is ≥ their threshold.
    p.bounded_objective = [&r](std::span<const double> x, std::span<const double> t,
                               std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) {
            const auto xi = x.subspan(i * kDim, kDim);
            r.asked.push_back(bits_of(xi));
            const double v = value(xi);
            f[i] = v >= t[i] ? opt::kAbandoned : v;
        }
    };
    opt::RunOptions o;
    o.seed = seed;
    o.early_stop = early_stop;
    o.budget.max_evals = 1500;
    r.result = opt::make_optimizer(algo)->minimize(p, o);
    return r;
}

void expect_same_run(const opt::Result& a, const opt::Result& b) {
    EXPECT_EQ(a.best_x, b.best_x);
    EXPECT_EQ(a.best_cost, b.best_cost);
    EXPECT_EQ(a.evaluations, b.evaluations);
    EXPECT_EQ(a.stop_reason, b.stop_reason);
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) {
        EXPECT_EQ(a.history[i].evaluations, b.history[i].evaluations) << "row " << i;
        EXPECT_EQ(a.history[i].best_cost, b.history[i].best_cost) << "row " << i;
        EXPECT_EQ(a.history[i].best_x, b.history[i].best_x) << "row " << i;
    }
    ASSERT_EQ(a.improvements.size(), b.improvements.size());
    for (std::size_t i = 0; i < a.improvements.size(); ++i) {
        EXPECT_EQ(a.improvements[i].evaluation, b.improvements[i].evaluation);
        EXPECT_EQ(a.improvements[i].cost, b.improvements[i].cost);
    }
}

std::size_t distinct(const std::vector<Bits>& points) {
    return std::set<Bits>(points.begin(), points.end()).size();
}

}  // namespace

TEST(SessionMemo, PsoGivesTheSameRunAndAsksEachDistinctPointOnce) {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        const MemoRun plain = run("pso", false, false, seed), memo = run("pso", true, false, seed);
        expect_same_run(plain.result, memo.result);
        // The memoized run gives the objective each distinct point of the plain run once.
        EXPECT_EQ(memo.asked.size(), distinct(plain.asked)) << "seed " << seed;
        EXPECT_EQ(distinct(memo.asked), memo.asked.size());
        EXPECT_EQ(memo.result.reused, plain.asked.size() - memo.asked.size());
        EXPECT_EQ(plain.result.reused, 0u);
        // The swarm sits on the corner: most requests are repeats (the case this is for).
        EXPECT_GT(memo.result.reused, memo.result.evaluations / 2) << "seed " << seed;
    }
}

TEST(SessionMemo, WithEarlyStopTheRunIsThatOfEvaluatingEveryPointToItsEnd) {
    const MemoRun exact = run("pso", false, false);
    for (bool memoize : {false, true}) {
        const MemoRun early = run("pso", memoize, true);
        expect_same_run(exact.result, early.result);
        EXPECT_GT(early.result.abandoned, 0u);
    }
}

TEST(SessionMemo, NloptAndAutoGiveTheSameRun) {
    for (const char* algo : {"nlopt:LN_BOBYQA", "nlopt:GN_DIRECT_L", "auto"}) {
        SCOPED_TRACE(algo);
        const MemoRun plain = run(algo, false, true), memo = run(algo, true, true);
        expect_same_run(plain.result, memo.result);
        EXPECT_LE(memo.asked.size(), plain.asked.size());
    }
}

// One batch asks for point P three times with thresholds 1, 5 and 3 (value 4): the objective gets
// P once, with threshold 5, so its exact value answers all three. Point Q (value 10) twice with
// thresholds 1 and 5: asked once with 5, abandoned, both rows abandoned. A later batch: P comes
// from the memo, Q (only a bound known) is asked again.
TEST(SessionMemo, RepeatsInABatchAreAskedOnceWithTheLargerThreshold) {
    std::vector<std::pair<double, double>> asked;  // (first coordinate, threshold)
    opt::Problem p;
    p.lower = {0};
    p.upper = {100};
    p.names = {"x"};
    p.memoize = true;
    p.objective = [](std::span<const double>, std::span<double>) { FAIL() << "exact path"; };
    p.bounded_objective = [&](std::span<const double> x, std::span<const double> t,
                              std::span<double> f) {
        for (std::size_t i = 0; i < f.size(); ++i) {
            asked.emplace_back(x[i], t[i]);
            f[i] = x[i] >= t[i] ? opt::kAbandoned : x[i];  // the value of point x is x
        }
    };
    opt::RunOptions o;
    o.budget.max_evals = 100;
    opt::Session s(p, o, 100);
    const std::vector<double> x = {4, 10, 4, 4, 10}, t = {1, 1, 5, 3, 5};
    std::vector<double> f(5);
    ASSERT_EQ(s.evaluate(x, f, t), 5u);
    EXPECT_EQ(asked, (std::vector<std::pair<double, double>>{{4, 5}, {10, 5}}));
    EXPECT_EQ(f, (std::vector<double>{4, opt::kAbandoned, 4, 4, opt::kAbandoned}));
    EXPECT_EQ(s.abandoned(), 2u);
    EXPECT_EQ(s.reused(), 3u);
    asked.clear();
    std::vector<double> g(2);
    ASSERT_EQ(s.evaluate(std::vector<double>{4, 10}, g, std::vector<double>{2, 20}), 2u);
    EXPECT_EQ(asked, (std::vector<std::pair<double, double>>{{10, 20}}));
    EXPECT_EQ(g, (std::vector<double>{4, 10}));
    EXPECT_EQ(s.evaluations(), 7u);
    EXPECT_EQ(s.reused(), 4u);
}
