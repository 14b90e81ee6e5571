// Tuning end to end through the library: the real cost engine under the optimisers.
#include <gtest/gtest.h>

#include <cstring>

#include "apps/tuning/tuning.hpp"

using namespace pendulum;
using namespace pendulum::app;

namespace {
TuneRequest request(const std::string& scenario, ControllerKind kind, const std::string& algo,
                    int threads) {
    TuneRequest r;
    r.controller = kind;
    r.scenario =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/" + scenario + ".json");
    r.algo = algo;
    r.threads = threads;
    return r;
}
}  // namespace

TEST(Tuning, PaperPsoBeatsThePapersOwnGainsOnPaperNominal) {
    const TuneRequest r = request("paper-nominal", ControllerKind::stsmc, "pso:paper", 0);
    const TuneOutcome out = run_tuning(r, {}, nullptr, false);
    const auto paper = evaluate_scenario(r.scenario, ControllerKind::stsmc,
                                         controller_info(ControllerKind::stsmc).paper_gains);
    ASSERT_TRUE(paper.cost.has_value());
    EXPECT_EQ(out.result.evaluations, 3000u);
    EXPECT_LE(out.result.best_cost, *paper.cost);
    // the reported best cost is what a fresh simulation of the best gains gives
    ASSERT_TRUE(out.best.cost.has_value());
    EXPECT_EQ(*out.best.cost, out.result.best_cost);
}

TEST(Tuning, SameSeedSameHistoryForOneAndTwoThreads) {
    TuneRequest r1 = request("hardware-robust", ControllerKind::astsmc, "pso:clerc", 1);
    TuneRequest r2 = request("hardware-robust", ControllerKind::astsmc, "pso:clerc", 2);
    r1.budget.max_evals = r2.budget.max_evals = 300;
    r1.seed = r2.seed = 42;
    const auto a = run_tuning(r1, {}, nullptr, false).result;
    const auto b = run_tuning(r2, {}, nullptr, false).result;
    ASSERT_EQ(a.history.size(), b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) {
        EXPECT_EQ(a.history[i].evaluations, b.history[i].evaluations);
        EXPECT_EQ(std::memcmp(&a.history[i].best_cost, &b.history[i].best_cost, sizeof(double)), 0);
        EXPECT_EQ(a.history[i].best_x, b.history[i].best_x);
    }
    // and a different seed explores differently
    r2.seed = 43;
    const auto c = run_tuning(r2, {}, nullptr, false).result;
    EXPECT_NE(a.best_x, c.best_x);
}

TEST(Tuning, BoundsFlagOverridesPartOfTheBox) {
    std::vector<double> lo, hi;
    apply_bounds_flag("--bounds", "k1=1:10,c=2:3", ControllerKind::stsmc, lo, hi);
    EXPECT_EQ(lo, (std::vector<double>{2, 1, 0.1}));
    EXPECT_EQ(hi, (std::vector<double>{3, 10, 50}));
    TuneRequest r = request("paper-nominal", ControllerKind::stsmc, "pso:paper", 0);
    r.lower = lo;
    r.upper = hi;
    r.budget.max_evals = 120;
    const auto out = run_tuning(r, {}, nullptr, false).result;
    for (const auto& row : out.history)
        for (std::size_t j = 0; j < 3; ++j) {
            EXPECT_GE(row.best_x[j], lo[j]);
            EXPECT_LE(row.best_x[j], hi[j]);
        }
}

TEST(Tuning, SensitivityFlagsTheChaoticRidge) {
    // docs/model.md §9.3: the paper's ASTSMC gains on paper-nominal sit where a one-ulp change
    // moves the cost (the independent reference check classifies that case as sensitive), while
    // STSMC's paper gains do not.
    const Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    const auto st = cost_sensitivity(s, ControllerKind::stsmc,
                                     controller_info(ControllerKind::stsmc).paper_gains);
    EXPECT_LT(st.gain_nudge_rel, 1e-6);
    ASSERT_TRUE(st.half_dt_rel.has_value());
    EXPECT_LT(*st.half_dt_rel, 0.05);
    const auto ast = cost_sensitivity(s, ControllerKind::astsmc,
                                      controller_info(ControllerKind::astsmc).paper_gains);
    EXPECT_GT(ast.gain_nudge_rel, 1e-9);
}
