// The suite's statistics (apps/suite/statistics.hpp) on a hand-made run whose numbers are worked
// out here by hand, and their two renderings of a hand-made SuiteStats.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "apps/suite/statistics.hpp"
#include "apps/suite/suite.hpp"

namespace pendulum::app {
namespace {

RunRecord record(std::size_t algorithm, std::uint64_t seed, double cost,
                 std::optional<std::uint64_t> hit) {
    RunRecord r;
    r.problem = 0;
    r.algorithm = algorithm;
    r.seed = seed;
    r.status = RunStatus::finished;
    r.result.best_cost = cost;
    r.result.evaluations = 1000;
    r.result.wall_time_s = 0.001;  // 1 µs per evaluation
    r.result.history.push_back({1, 1000, 0.001, cost, {cost}});
    r.evals_to_target = {hit};
    return r;
}

// A is the reference with final costs 1..5, B has 6..10, C made no evaluation (interrupted).
SuiteRun hand_made_run() {
    SuiteRun run;
    run.suite.name = "hand";
    run.suite.algorithms = {"A", "B", "C"};
    run.suite.reference = "A";
    run.suite.seeds = {1, 2, 3, 4, 5};
    run.suite.target_offsets = {0.1};
    run.suite.max_evals = 1000;
    SuiteProblem p;
    p.id = "paper-nominal/stsmc";
    p.scenario_path = "data/scenarios/paper-nominal.json";
    run.suite.problems.push_back(p);
    for (std::uint64_t s = 1; s <= 5; ++s) {
        // A reaches the target in its first two runs, at 100 and 200 evaluations
        const std::optional<std::uint64_t> hit =
            s == 1 ? std::optional<std::uint64_t>(100)
                   : (s == 2 ? std::optional<std::uint64_t>(200) : std::nullopt);
        run.runs.push_back(record(0, s, static_cast<double>(s), hit));
    }
    for (std::uint64_t s = 1; s <= 5; ++s)
        run.runs.push_back(record(1, s, static_cast<double>(s + 5), std::nullopt));
    for (std::uint64_t s = 1; s <= 5; ++s) {
        RunRecord r;
        r.algorithm = 2;
        r.seed = s;
        r.status = RunStatus::interrupted;
        r.evals_to_target = {std::nullopt};
        run.runs.push_back(r);
    }
    run.best_found = {1.0};
    run.target_base = {1.0};
    run.targets = {{1.1}};
    run.wall_time_s = 2.5;
    run.interrupted = true;
    return run;
}

TEST(SuiteStatistics, HandMadeRunGivesTheHandWorkedNumbers) {
    const SuiteStats st = suite_statistics(hand_made_run());
    EXPECT_EQ(st.runs, 15u);
    EXPECT_EQ(st.unfinished_runs, 5u);
    ASSERT_EQ(st.problems.size(), 1u);
    const auto& algos = st.problems[0].algorithms;
    ASSERT_EQ(algos.size(), 3u);

    const AlgorithmStats& a = algos[0];
    EXPECT_TRUE(a.reference);
    EXPECT_EQ(a.runs, 5u);
    EXPECT_EQ(a.finished_runs, 5u);
    ASSERT_TRUE(a.median);
    EXPECT_DOUBLE_EQ(*a.median, 3.0);
    EXPECT_DOUBLE_EQ(a.p10, 1.4);  // type 7: h = 0.4 between 1 and 2
    EXPECT_DOUBLE_EQ(a.p90, 4.6);  // h = 3.6 between 4 and 5
    EXPECT_DOUBLE_EQ(a.best, 1.0);
    EXPECT_DOUBLE_EQ(a.worst, 5.0);
    ASSERT_EQ(a.targets.size(), 1u);
    EXPECT_DOUBLE_EQ(a.targets[0].success_rate, 0.4);
    EXPECT_DOUBLE_EQ(a.targets[0].ert, (100.0 + 200.0 + 3 * 1000.0) / 2);  // COCO's ERT
    EXPECT_DOUBLE_EQ(a.median_us_per_eval, 1.0);
    EXPECT_FALSE(a.test);  // the reference is not tested against itself
    EXPECT_DOUBLE_EQ(a.rank, 1.0);

    const AlgorithmStats& b = algos[1];
    ASSERT_TRUE(b.test);
    EXPECT_DOUBLE_EQ(b.test->u, 25.0);  // every one of B's 5 costs above all 5 of A's
    // exact two-sided p: 2 of the C(10, 5) = 252 splits are as extreme
    EXPECT_NEAR(b.test->p_two_sided, 2.0 / 252.0, 1e-12);
    EXPECT_NEAR(b.p_holm, 2.0 / 252.0, 1e-12);  // one test: Holm changes nothing
    EXPECT_DOUBLE_EQ(b.targets[0].success_rate, 0.0);
    EXPECT_TRUE(std::isinf(b.targets[0].ert));
    EXPECT_DOUBLE_EQ(b.rank, 2.0);

    const AlgorithmStats& c = algos[2];
    EXPECT_EQ(c.runs, 0u);
    EXPECT_FALSE(c.median);
    EXPECT_FALSE(c.test);
    EXPECT_DOUBLE_EQ(c.rank, 3.0);  // no cost ranks last

    ASSERT_EQ(st.ranking.size(), 3u);
    EXPECT_EQ(st.ranking[0].algorithm, "A");
    EXPECT_EQ(st.ranking[2].algorithm, "C");
}

TEST(SuiteStatistics, RankingIsTheMeanRankOverProblemsTiesInSuiteOrder) {
    SuiteRun run = hand_made_run();
    // A second problem on which B beats A: both get mean rank 1.5 and keep the suite's order.
    run.suite.problems.push_back(run.suite.problems[0]);
    run.suite.problems[1].id = "paper-load/stsmc";
    for (std::uint64_t s = 1; s <= 5; ++s) {
        auto a = record(0, s, static_cast<double>(s + 5), std::nullopt);
        auto b = record(1, s, static_cast<double>(s), std::nullopt);
        a.problem = b.problem = 1;
        run.runs.push_back(a);
        run.runs.push_back(b);
    }
    run.best_found.push_back(1.0);
    run.targets.push_back({1.1});
    const SuiteStats st = suite_statistics(run);
    ASSERT_EQ(st.ranking.size(), 3u);
    EXPECT_EQ(st.ranking[0].algorithm, "A");
    EXPECT_DOUBLE_EQ(st.ranking[0].mean_rank, 1.5);
    EXPECT_EQ(st.ranking[1].algorithm, "B");
    EXPECT_DOUBLE_EQ(st.ranking[1].mean_rank, 1.5);
    EXPECT_DOUBLE_EQ(st.ranking[2].mean_rank, 3.0);
}

TEST(SuiteStatistics, RanksAreSignificanceGroupsWithTiesWithinTheTolerance) {
    // 3 seeds against 3: the smallest exact two-sided p is 2/20 = 0.1, so nothing separates.
    EXPECT_EQ(significance_ranks({{4, 5, 6}, {1, 2, 3}, {1.5, 2.5, 3.5}}, 1e-9),
              (std::vector<double>{2, 2, 2}));
    // 5 seeds: B equals A but for the 13th digit (tied, p = 1), C is above both (p = 2/252);
    // D has no run: last, alone.
    const std::vector<double> a = {1, 2, 3, 4, 5};
    std::vector<double> b;
    for (double x : a) b.push_back(x * (1 + 1e-13));
    EXPECT_EQ(significance_ranks({{6, 7, 8, 9, 10}, b, {}, a}, 1e-9),
              (std::vector<double>{3, 1.5, 4, 1.5}));
    // Medians apart in the 12th digit share a place; with no tolerance they are a test apart
    // (5 against 5 all tied within each sample: p = 2/252, separate places).
    const std::vector<double> low(5, 0.0055315800270), high(5, 0.0055315800271);
    EXPECT_EQ(significance_ranks({high, low}, 1e-9), (std::vector<double>{1.5, 1.5}));
    EXPECT_EQ(significance_ranks({high, low}, 0.0), (std::vector<double>{2, 1}));
    // A group is led by its best: B joins A (p > 0.05), C is apart from A (leader) and leads
    // its own group, though it overlaps B.
    EXPECT_EQ(
        significance_ranks({{1, 2, 3, 4, 5}, {2.5, 3.5, 4.5, 5.5, 6.5}, {5.1, 6, 7, 8, 9}}, 1e-9),
        (std::vector<double>{1.5, 1.5, 3}));
}

TEST(SuiteStatistics, TheSuiteKeyTieToleranceIsReadAndChecked) {
    const std::string path = ::testing::TempDir() + "/tie_tolerance_suite.json";
    const auto suite_with = [&](const std::string& tol) {
        std::ofstream(path) << R"({"name": "t", "algorithms": ["pso:paper"], "problems": [)"
                            << R"({"controller": "stsmc", "scenario": "paper-nominal"}])" << tol
                            << "}";
        return load_suite(path);
    };
    EXPECT_EQ(suite_with("").tie_tolerance, 1e-9);
    EXPECT_EQ(suite_with(R"(, "tie_tolerance": 0.001)").tie_tolerance, 0.001);
    EXPECT_EQ(suite_with(R"(, "tie_tolerance": 0)").tie_tolerance, 0.0);
    for (const char* bad : {R"(, "tie_tolerance": -1e-9)", R"(, "tie_tolerance": 1)",
                            R"(, "tie_tolerance": "small")"}) {
        try {
            suite_with(bad);
            ADD_FAILURE() << bad << " was accepted";
        } catch (const std::exception& e) {
            EXPECT_NE(std::string(e.what()).find("tie_tolerance"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
        }
    }
    std::remove(path.c_str());
}

TEST(SuiteProgress, TheLineCountsRunsAndEstimatesTheRestFromTheMeanRun) {
    // 3 of 10 runs in 6 s: 2 s a run, 7 left: about 14 s.
    EXPECT_EQ(progress_line(3, 10, 6.0), "runs 3/10  elapsed 6.0 s  about 14 s left");
    EXPECT_EQ(progress_line(0, 10, 0.5), "runs 0/10  elapsed 0.5 s");      // nothing to go on
    EXPECT_EQ(progress_line(10, 10, 20.0), "runs 10/10  elapsed 20.0 s");  // done
}

SuiteStats hand_made_stats() {
    SuiteStats s;
    s.suite = "hand";
    s.reference = "A";
    s.algorithms = {"A", "B"};
    s.max_evals = 1000;
    s.seeds = {1, 2};
    s.target_offsets = {0.05};
    s.runs = 4;
    s.wall_time_s = 1.5;
    ProblemStats p;
    p.id = "paper-nominal/stsmc";
    p.scenario_path = "x.json";
    p.best_found = 0.5;
    p.targets = {0.525};
    AlgorithmStats a;
    a.algorithm = "A";
    a.reference = true;
    a.runs = 2;
    a.finished_runs = 2;
    a.median = 0.75;
    a.p10 = 0.55;
    a.p90 = 0.95;
    a.best = 0.5;
    a.worst = 1.0;
    a.targets = {{0.05, 0.525, 0.5, 3000}};
    a.median_us_per_eval = 12;
    a.rank = 1;
    AlgorithmStats b;
    b.algorithm = "B";
    b.runs = 0;
    b.rank = 2;
    p.algorithms = {a, b};
    s.problems = {p};
    s.ranking = {{"A", 1}, {"B", 2}};
    return s;
}

TEST(SuiteStatistics, MarkdownRowsAreTheTableAsDocumented) {
    const std::string md = statistics_markdown(hand_made_stats());
    EXPECT_EQ(md.rfind("# Comparison suite `hand`\n\n4 runs: 1 problems × 2 algorithms × 2 seeds, "
                       "1000 evaluations each; wall time 1.5 s.\n",
                       0),
              0u)
        << md;
    EXPECT_NE(
        md.find("| A (ref) | 2 | 0.75 | 0.55 | 0.95 | 0.5 | 1 | 50% | 3000 | 12 | – | – | 1 |\n"),
        std::string::npos)
        << md;
    EXPECT_NE(md.find("| B | 0 | – | – | – | – | – | – | – | – | – | – | – |\n"), std::string::npos)
        << md;
    EXPECT_NE(md.find("| 1 | A | 1.00 |\n| 2 | B | 2.00 |\n"), std::string::npos) << md;
    EXPECT_EQ(md.find("Interrupted"), std::string::npos);
}

TEST(SuiteStatistics, JsonHasNullsWhereNothingWasMeasured) {
    const auto j = statistics_json(hand_made_stats());
    EXPECT_EQ(j["suite"], "hand");
    const auto& algos = j["problems"][0]["algorithms"];
    EXPECT_EQ(algos[0]["median"], 0.75);
    EXPECT_EQ(algos[0]["targets"][0]["ert"], 3000);
    EXPECT_TRUE(algos[0]["p_holm"].is_null());  // the reference: untested
    EXPECT_TRUE(algos[1]["median"].is_null());
    EXPECT_FALSE(algos[1].contains("rank"));  // nothing measured, nothing ranked in the JSON
    EXPECT_TRUE(j["problems"][0]["best_known"].is_null());
    EXPECT_EQ(j["ranking"][1]["algorithm"], "B");
}

}  // namespace
}  // namespace pendulum::app
