// Tuning end to end through the library: the real cost engine under the optimisers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>

#include "apps/common/app_common.hpp"
#include "apps/tuning/tuning.hpp"
#include "core/errors.hpp"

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
    const TuneRequest r = request("paper-nominal", controller_kind("stsmc"), "pso:paper", 0);
    const TuneOutcome out = run_tuning(r, {}, nullptr, false);
    const auto paper = evaluate_scenario(r.scenario, controller_kind("stsmc"),
                                         controller_info(controller_kind("stsmc")).paper_gains);
    ASSERT_TRUE(paper.cost.has_value());
    EXPECT_EQ(out.result.evaluations, 3000u);
    EXPECT_LE(out.result.best_cost, *paper.cost);
    // the reported best cost is what a fresh simulation of the best gains gives
    ASSERT_TRUE(out.best.cost.has_value());
    EXPECT_EQ(*out.best.cost, out.result.best_cost);
}

TEST(Tuning, SameSeedSameHistoryForOneAndTwoThreads) {
    TuneRequest r1 = request("hardware-robust", controller_kind("astsmc"), "pso:clerc", 1);
    TuneRequest r2 = request("hardware-robust", controller_kind("astsmc"), "pso:clerc", 2);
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
    apply_bounds_flag("--bounds", "k1=1:10,c=2:3", controller_kind("stsmc"), lo, hi);
    EXPECT_EQ(lo, (std::vector<double>{2, 1, 0.1}));
    EXPECT_EQ(hi, (std::vector<double>{3, 10, 50}));
    TuneRequest r = request("paper-nominal", controller_kind("stsmc"), "pso:paper", 0);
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

TEST(Tuning, BoundsObjectFormMovesTheSameGainsAsTheTextForm) {
    std::vector<double> lo_text, hi_text, lo_json, hi_json;
    apply_bounds_flag("--bounds", "k1=1:10,c=2:3", controller_kind("stsmc"), lo_text, hi_text);
    apply_bounds_json(nlohmann::ordered_json::parse(R"({"k1": [1, 10], "c": [2, 3]})"), "s.json",
                      "problems[0].bounds", controller_kind("stsmc"), lo_json, hi_json);
    EXPECT_EQ(lo_json, (std::vector<double>{2, 1, 0.1}));  // k2 keeps the default box
    EXPECT_EQ(hi_json, (std::vector<double>{3, 10, 50}));
    EXPECT_EQ(lo_json, lo_text);
    EXPECT_EQ(hi_json, hi_text);

    // The same rules, each error naming the field (the JSON form) or the flag (the text form).
    const auto json_error = [](const char* text) -> std::string {
        std::vector<double> lo, hi;
        try {
            apply_bounds_json(nlohmann::ordered_json::parse(text), "s.json", "bounds",
                              controller_kind("stsmc"), lo, hi);
        } catch (const InputError& e) {
            return e.what();
        }
        return "accepted";
    };
    EXPECT_EQ(json_error(R"({"zz": [1, 2]})"),
              "s.json: bounds.zz: 'zz' is not a gain of stsmc (c,k1,k2)");
    EXPECT_EQ(json_error(R"({"k1": [5, 1]})"),
              "s.json: bounds.k1: k1: need finite lower < upper, got [5,1]");
    EXPECT_EQ(json_error(R"({"k1": [1]})"),
              "s.json: bounds.k1: must be [lower, upper] with lower < upper");
    EXPECT_EQ(json_error(R"({"k1": "1:2"})"),
              "s.json: bounds.k1: must be [lower, upper] with lower < upper");
    EXPECT_EQ(json_error(R"("k1=1:2")"),
              "s.json: bounds: must be an object {\"GAIN\": [lower, upper], ...}");
    std::vector<double> lo, hi;
    EXPECT_THROW(apply_bounds_flag("--bounds", "k1=5:1", controller_kind("stsmc"), lo, hi),
                 UsageError);
}

TEST(Tuning, SensitivityFlagsTheChaoticRidge) {
    // docs/model.md §9.3: the paper's ASTSMC gains on paper-nominal sit where a one-ulp change
    // moves the cost (the independent reference check classifies that case as sensitive), while
    // STSMC's paper gains do not.
    const Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    const auto st = cost_sensitivity(s, controller_kind("stsmc"),
                                     controller_info(controller_kind("stsmc")).paper_gains);
    ASSERT_TRUE(st.has_value());
    EXPECT_LT(st->gain_nudge_rel, 1e-6);
    ASSERT_TRUE(st->half_dt_rel.has_value());
    EXPECT_LT(*st->half_dt_rel, 0.05);
    const auto ast = cost_sensitivity(s, controller_kind("astsmc"),
                                      controller_info(controller_kind("astsmc")).paper_gains);
    ASSERT_TRUE(ast.has_value());
    EXPECT_GT(ast->gain_nudge_rel, 1e-9);
}

// The reliability issue, item 10: every phase of a tuning run stops on a cancel.
TEST(Tuning, ACancelledSensitivityCheckGivesNoAnswer) {
    const Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    std::atomic<bool> cancel{true};
    EXPECT_FALSE(cost_sensitivity(s, controller_kind("stsmc"),
                                  controller_info(controller_kind("stsmc")).paper_gains, &cancel)
                     .has_value());
}

TEST(Tuning, ACancelStopsABatchBetweenRolloutsAndCountsNoneOfIt) {
    // The observer sets the cancel flag after the first batch (30 evaluations), the engine
    // then refuses the second batch at its first rollout group: the run ends with exactly one
    // batch counted, as interrupted, and no sensitivity check.
    Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    TuneRequest req;
    req.controller = controller_kind("stsmc");
    req.scenario = s;
    req.threads = 1;
    req.budget.max_evals = 300;
    std::atomic<bool> cancel{false};
    std::size_t rows = 0;
    const auto out = run_tuning(
        req, [&](const opt::HistoryRow&) { ++rows, cancel = true; }, &cancel);
    EXPECT_EQ(rows, 1u);
    EXPECT_EQ(out.result.evaluations, 30u);
    EXPECT_EQ(out.result.stop_reason, opt::StopReason::interrupted);
    EXPECT_FALSE(out.sensitivity.has_value());
    EXPECT_EQ(out.result.best_x.size(), 3u);
}

TEST(Tuning, AnEngineWithItsCancelSetThrowsBatchCancelled) {
    const Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    CostEngine engine(s, controller_kind("stsmc"), 1);
    std::atomic<bool> cancel{true};
    engine.set_cancel(&cancel);
    const auto g = controller_info(controller_kind("stsmc")).paper_gains;
    double cost = 0;
    EXPECT_THROW(engine.evaluate(g, std::span(&cost, 1)), BatchCancelled);
    cancel = false;
    EXPECT_NO_THROW(engine.evaluate(g, std::span(&cost, 1)));
    EXPECT_GT(cost, 0);
}

TEST(Tuning, BoundsWithAnInfiniteWidthAreRefused) {
    std::vector<double> lo, hi;
    EXPECT_THROW(apply_bounds_flag("--bounds", "c=-1e308:1e308", controller_kind("stsmc"), lo, hi),
                 UsageError);
    EXPECT_NO_THROW(
        apply_bounds_flag("--bounds", "c=-1e307:1e307", controller_kind("stsmc"), lo, hi));
}

// docs/optimisation.md §8: a perturbation of size 0 leaves every gain as it is, so its cost is
// the nominal cost bit for bit (against the serial evaluate_scenario, not the engine); at 1e-3
// every direction is one of the 2^3 sign patterns g_i·(1 ± 1e-3), each evaluated here directly,
// so the worst change is one of theirs and the median lies between their extremes.
TEST(Tuning, FragilityOfSizeZeroIsTheNominalCostAndEachDirectionIsASignPattern) {
    const Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json");
    const auto kind = controller_kind("stsmc");
    const auto gains = controller_info(kind).paper_gains;
    const auto base = evaluate_scenario(s, kind, gains).cost;
    ASSERT_TRUE(base.has_value());
    CostEngine engine(s, kind, 2);
    const double sizes[] = {0.0, 1e-3};
    const auto curve = fragility_curve(engine, gains, *base, sizes, 7);
    ASSERT_EQ(curve.size(), 2u);
    ASSERT_TRUE(curve[0].worst_rel && curve[0].median_rel);
    EXPECT_EQ(*curve[0].worst_rel, 0.0);
    EXPECT_EQ(*curve[0].median_rel, 0.0);
    EXPECT_EQ(curve[0].diverged, 0);
    std::vector<double> rel;
    for (int pattern = 0; pattern < 8; ++pattern) {
        auto g = gains;
        for (int i = 0; i < 3; ++i) g[i] = g[i] * (1 + 1e-3 * ((pattern >> i & 1) ? 1.0 : -1.0));
        const auto c = evaluate_scenario(s, kind, g).cost;
        ASSERT_TRUE(c.has_value());
        rel.push_back(std::abs(*c - *base) / std::abs(*base));
    }
    ASSERT_TRUE(curve[1].worst_rel && curve[1].median_rel);
    EXPECT_NE(std::find(rel.begin(), rel.end(), *curve[1].worst_rel), rel.end());
    EXPECT_GE(*curve[1].median_rel, *std::min_element(rel.begin(), rel.end()));
    EXPECT_LE(*curve[1].median_rel, *curve[1].worst_rel);
}

// The verdict reads the worst change at 1e-3 and the change at dt/2 against the threshold: a
// threshold of 0 makes any change fragile, an infinite one nothing.
TEST(Tuning, TheFragilityVerdictComparesAgainstTheThreshold) {
    const Scenario s =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    const auto kind = controller_kind("stsmc");
    const auto gains = controller_info(kind).paper_gains;
    const auto strict = cost_sensitivity(s, kind, gains, nullptr, 1, 1, 0.0);
    const auto lax = cost_sensitivity(s, kind, gains, nullptr, 1, 1, HUGE_VAL);
    ASSERT_TRUE(strict && lax);
    EXPECT_TRUE(strict->fragile);
    EXPECT_EQ(strict->verdict.rfind("FRAGILE", 0), 0u) << strict->verdict;
    EXPECT_FALSE(lax->fragile);
    EXPECT_EQ(lax->verdict.rfind("robust", 0), 0u) << lax->verdict;
    ASSERT_EQ(strict->fragility.size(), std::size(kFragilitySizes));
    EXPECT_TRUE(strict->double_dt_possible);  // N = 5000 (paper-nominal: 5 s at 1 ms)
}

// A cost found in a narrow dip (hardware-robust/stsmc's best known point, data/best_known.json):
// checked here with simulate's own evaluation at gains moved by 1e-6 (relative) in four sign
// patterns of this test's choosing, every one of them over 1 % dearer. The sensitivity check
// must say so, whatever its verdict; the paper's STSMC gains on paper-nominal, whose neighbours
// at 1e-6 differ by far less, must not be called a dip.
TEST(Tuning, ANarrowDipIsSaidWhateverTheVerdict) {
    const auto kind = controller_kind("stsmc");
    const auto dear_neighbours = [&](const Scenario& s, const std::vector<double>& g) {
        const double base = *evaluate_scenario(s, kind, g).cost;
        double cheapest = HUGE_VAL;
        for (const auto& sign :
             std::vector<std::vector<double>>{{1, 1, 1}, {-1, -1, -1}, {1, -1, 1}, {-1, 1, -1}}) {
            auto moved = g;
            for (std::size_t i = 0; i < g.size(); ++i) moved[i] *= 1 + 1e-6 * sign[i];
            cheapest = std::min(cheapest, *evaluate_scenario(s, kind, moved).cost);
        }
        return cheapest / base - 1;
    };
    const Scenario rig =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json");
    const std::vector<double> dip = {19.999892547970788, 23.43053739449087, 0.5134953664282119};
    ASSERT_GT(dear_neighbours(rig, dip), 0.01);  // the premise, checked without the code under test
    const auto at_dip = cost_sensitivity(rig, kind, dip);
    ASSERT_TRUE(at_dip.has_value());
    EXPECT_TRUE(at_dip->narrow_dip);
    EXPECT_NE(at_dip->verdict.find("narrow dip"), std::string::npos) << at_dip->verdict;

    const Scenario paper =
        load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/paper-nominal.json");
    const auto gains = controller_info(kind).paper_gains;
    ASSERT_LT(std::abs(dear_neighbours(paper, gains)), 1e-4);
    const auto smooth = cost_sensitivity(paper, kind, gains);
    ASSERT_TRUE(smooth.has_value());
    EXPECT_FALSE(smooth->narrow_dip);
    EXPECT_EQ(smooth->verdict.find("narrow dip"), std::string::npos) << smooth->verdict;
}

// The cost in words that the dashboard's axes and the service's /v1/scenarios show, written
// here by hand from the scenario files' "cost", "plant_variants" and "aggregate".
TEST(CostExpression, NamesTheTermsTheWeightsAndTheAggregate) {
    Scenario s;
    s.cost = {{Metric::itae, 1}};
    EXPECT_EQ(cost_expression(s), "itae");
    s.cost = {{Metric::itae, 1}, {Metric::chattering, 0.001}};
    EXPECT_EQ(cost_expression(s), "itae + 0.001·chattering");
    s.plant_variants.resize(8);
    EXPECT_EQ(cost_expression(s), "mean over 8 plant variants of (itae + 0.001·chattering)");
    s.aggregate = Aggregate::max;
    s.cost = {{Metric::rmse, 2}};
    s.plant_variants.resize(1);
    EXPECT_EQ(cost_expression(s), "max over 1 plant variant of 2·rmse");
    s.limits.resize(1);
    EXPECT_EQ(cost_expression(s), "max over 1 plant variant of (2·rmse + limits penalty)");
}
