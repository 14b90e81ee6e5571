// The parallel cost engine: determinism over thread counts, penalties, aggregation, counting.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "core/cost_engine.hpp"
#include "core/simulator.hpp"
#include "unit_fixtures.hpp"

using namespace pendulum;

namespace {
using unit::load;
using unit::random_gains;
}  // namespace

TEST(CostEngine, BitIdenticalForOneAndTwoThreads) {
    for (const char* name : {"paper-nominal", "hardware-robust"}) {
        const auto gains = random_gains(controller_kind("astsmc"), 12, 7);
        std::vector<double> c1(12), c2(12);
        CostEngine e1(load(name), controller_kind("astsmc"), 1),
            e2(load(name), controller_kind("astsmc"), 2);
        e1.evaluate(gains, c1);
        e2.evaluate(gains, c2);
        EXPECT_EQ(std::memcmp(c1.data(), c2.data(), sizeof(double) * 12), 0) << name;
    }
}

TEST(CostEngine, MatchesTheSerialScenarioEvaluation) {
    const Scenario s = load("hardware-robust");
    const auto gains = random_gains(controller_kind("stsmc"), 4, 3);
    CostEngine engine(s, controller_kind("stsmc"), 2);
    std::vector<double> costs(4);
    engine.evaluate(gains, costs);
    for (std::size_t i = 0; i < 4; ++i) {
        const auto g = std::span<const double>(gains).subspan(i * 3, 3);
        // mean over the 8 variants of itae + 0.001·chattering, computed here from the rollouts
        double sum = 0;
        bool diverged = false;
        for (const auto& p : simulated_plants(s)) {
            const auto r = rollout(s, controller_kind("stsmc"), g, p);
            diverged = diverged || r.diverged;
            sum += r.metrics.itae + 0.001 * r.metrics.chattering;
        }
        if (diverged)
            EXPECT_EQ(costs[i], CostEngine::kDivergencePenalty);
        else
            EXPECT_NEAR(costs[i], sum / 8, 1e-12 * std::abs(sum));
    }
    EXPECT_EQ(engine.evaluations(), 4u);
}

TEST(CostEngine, MaxAggregateTakesTheWorstVariant) {
    Scenario s = load("hardware-robust");
    s.aggregate = Aggregate::max;
    const std::vector<double> g{6.8089, 4.9999, 3.7992};
    CostEngine engine(s, controller_kind("stsmc"), 2);
    double worst = 0;
    for (const auto& p : simulated_plants(s)) {
        const auto r = rollout(s, controller_kind("stsmc"), g, p);
        ASSERT_FALSE(r.diverged);
        worst = std::max(worst, r.metrics.itae + 0.001 * r.metrics.chattering);
    }
    EXPECT_NEAR(engine.evaluate_one(g), worst, 1e-12 * worst);
}

TEST(CostEngine, DivergedAndNonFiniteGainsArePenalised) {
    CostEngine engine(load("paper-nominal"), controller_kind("stsmc"), 2);
    const std::vector<double> gains{-20, -50, -50, 1, std::nan(""), 1, 6.8089, 4.9999, 3.7992};
    std::vector<double> costs(3);
    engine.evaluate(gains, costs);
    EXPECT_EQ(costs[0], CostEngine::kDivergencePenalty);
    EXPECT_EQ(costs[1], CostEngine::kDivergencePenalty);
    EXPECT_LT(costs[2], 1.0);
    const auto raw = engine.evaluate_raw(gains, 3);
    EXPECT_FALSE(raw[0].has_value());
    EXPECT_TRUE(raw[2].has_value());
}

TEST(CostEngine, RejectsAMisshapenBatch) {
    CostEngine engine(load("paper-nominal"), controller_kind("stsmc"), 1);
    const std::vector<double> gains{1, 2, 3, 4};
    std::vector<double> costs(1);
    EXPECT_THROW(engine.evaluate(gains, costs), std::invalid_argument);
}
