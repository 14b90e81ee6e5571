// The parts of `tuner reproduce` (apps/reproduce/reproduce_parts.hpp) on hand-made runs, against
// numbers worked out by hand and the paper's Table 3.
#include <gtest/gtest.h>

#include "apps/reproduce/reproduce_parts.hpp"

namespace pendulum::app {
namespace {

RunRecord run_with_cost(std::size_t problem, std::size_t algorithm, std::uint64_t seed,
                        double cost) {
    RunRecord r;
    r.problem = problem;
    r.algorithm = algorithm;
    r.seed = seed;
    r.status = RunStatus::finished;
    r.result.best_cost = cost;
    r.result.best_x = {cost, 2 * cost};
    r.result.evaluations = 100;
    r.result.history.push_back({1, 100, 0.0, cost, r.result.best_x});
    return r;
}

SuiteRun two_algorithm_run(const std::vector<double>& a, const std::vector<double>& b) {
    SuiteRun run;
    run.suite.algorithms = {"pso:paper", "pso:clerc"};
    SuiteProblem p;
    p.id = "paper-nominal/stsmc";
    run.suite.problems.push_back(p);
    for (std::size_t i = 0; i < a.size(); ++i) run.runs.push_back(run_with_cost(0, 0, i + 1, a[i]));
    for (std::size_t i = 0; i < b.size(); ++i) run.runs.push_back(run_with_cost(0, 1, i + 1, b[i]));
    return run;
}

TEST(ReproduceParts, TheMedianRunIsTheMiddleCostLowerForAnEvenCount) {
    SuiteRun odd = two_algorithm_run({5, 1, 4, 2, 3}, {});
    ASSERT_NE(median_run(odd, 0, 0), nullptr);
    EXPECT_EQ(median_run(odd, 0, 0)->result.best_cost, 3);
    EXPECT_EQ(median_run(odd, 0, 1), nullptr);  // no run of pso:clerc
    SuiteRun even = two_algorithm_run({4, 1, 3, 2}, {});
    EXPECT_EQ(median_run(even, 0, 0)->result.best_cost, 2);
    // A run that made no evaluation is not a candidate.
    even.runs.push_back(RunRecord{});
    even.runs.back().algorithm = 0;
    EXPECT_EQ(median_run(even, 0, 0)->result.best_cost, 2);
    const auto gains = median_gains(odd);
    ASSERT_EQ(gains.size(), 1u);
    EXPECT_EQ(gains[0], (std::vector<double>{3, 6}));
}

TEST(ReproduceParts, TheWComparisonGivesMediansAndTheExactMannWhitneyP) {
    SuiteRun run = two_algorithm_run({1, 2, 3, 4, 5}, {6, 7, 8, 9, 10});
    SuiteProblem q;
    q.id = "paper-load/stsmc";  // pso:clerc has no run here: the row is left out
    run.suite.problems.push_back(q);
    run.runs.push_back(run_with_cost(1, 0, 1, 1.0));
    const ReportSection w = w_comparison(run);
    ASSERT_EQ(w.json.size(), 1u);
    EXPECT_EQ(w.json[0]["problem"], "paper-nominal/stsmc");
    EXPECT_EQ(w.json[0]["pso_paper_median"], 3.0);
    EXPECT_EQ(w.json[0]["pso_clerc_median"], 8.0);
    // every pso:clerc cost above every pso:paper one: 2 of the C(10, 5) = 252 splits
    EXPECT_NEAR(w.json[0]["p"].get<double>(), 2.0 / 252.0, 1e-12);
    EXPECT_NE(w.markdown.find("| paper-nominal/stsmc | 3 | 8 | 0.00794 |\n"), std::string::npos)
        << w.markdown;
    EXPECT_EQ(w.markdown.find("paper-load"), std::string::npos);
}

TEST(ReproduceParts, TheSuiteIsBothPaperScenariosTimesThePapersControllers) {
    ReproduceOptions o;
    o.seeds = 3;
    o.max_evals = 600;
    const Suite s = reproduce_suite(o);
    // The paper tunes SMC, STSMC and ASTSMC (its Table 3).
    ASSERT_EQ(paper_controllers().size(), 3u);
    ASSERT_EQ(s.problems.size(), 6u);
    EXPECT_EQ(s.problems[0].id, "paper-nominal/smc");
    EXPECT_EQ(s.problems[4].id, "paper-load/stsmc");
    EXPECT_EQ(s.seeds, (std::vector<std::uint64_t>{1, 2, 3}));
    EXPECT_EQ(s.max_evals, 600u);
    EXPECT_EQ(s.algorithms, (std::vector<std::string>{"pso:paper", "pso:clerc"}));
}

TEST(ReproduceParts, TableThreeHasThePapersGainsAndTheSpreadOverSeeds) {
    ReproduceOptions o;
    o.seeds = 5;
    SuiteRun run;
    run.suite = reproduce_suite(o);
    for (std::uint64_t s = 1; s <= 5; ++s)  // stsmc on paper-nominal: final costs 1..5
        run.runs.push_back(run_with_cost(1, 0, s, static_cast<double>(s)));
    const ReportSection t = gains_table(load_paper_tables(), run, median_gains(run));
    // The paper's Table 3 for STSMC: c = 6.8089, k1 = 4.9999, k2 = 3.7992.
    EXPECT_NE(t.markdown.find("| stsmc | c, k1, k2 | [6.8089, 4.9999, 3.7992] | [3, 6] | – | "
                              "1 – 5 | – |\n"),
              std::string::npos)
        << t.markdown;
    ASSERT_EQ(t.json.size(), 3u);
    EXPECT_EQ(t.json[1]["found_nominal"], (std::vector<double>{3, 6}));
    EXPECT_TRUE(t.json[1]["found_load"].empty());
}

TEST(ReproduceParts, TheFiguresSectionListsEachFigureWithItsScript) {
    const ReportSection f = figures_section({{"fig03_cost_smc", "Figs 3: cost"}});
    EXPECT_NE(f.markdown.find("### Figs 3: cost\n\n![Figs 3: cost](fig03_cost_smc.png)\n"),
              std::string::npos);
    EXPECT_EQ(f.json[0]["script"], "fig03_cost_smc.gp");
}

nlohmann::ordered_json metric_row(const char* controller, const char* label, const char* scenario,
                                  double chattering, double settling, double rmse, double itae,
                                  double sse, double paper_sse) {
    return {{"controller", controller},
            {"gains_label", label},
            {"scenario", scenario},
            {"metrics",
             {{"chattering", chattering},
              {"settling_time", settling},
              {"rmse", rmse},
              {"itae", itae},
              {"steady_state_error_deg", sse}}},
            {"paper", {{"steady_state_error_deg", paper_sse}}}};
}

const Finding& finding_about(const std::vector<Finding>& fs, const std::string& words) {
    for (const auto& f : fs)
        if (f.claim.find(words) != std::string::npos) return f;
    ADD_FAILURE() << "no finding about " << words;
    return fs.front();
}

// A hand-made run: each verdict follows from the numbers by the rules of reproduce_parts.hpp.
FindingsInput hand_made_findings() {
    FindingsInput in;
    in.table4 = nlohmann::ordered_json::array(
        {metric_row("stsmc", "paper's gains", "paper-nominal", 50, 0.9, 0.19, 0.09, 0, 0.1),
         metric_row("stsmc", "found (pso:paper)", "paper-nominal", 4000, 0.3, 0.09, 0.0055, 0, 0.1),
         metric_row("smc", "paper's gains", "paper-nominal", 1000, 0.5, 0.13, 0.04, 0, 0.13)});
    in.table5 = nlohmann::ordered_json::array(
        {metric_row("astsmc", "paper's gains", "paper-load", 3000, 0.3, 0.09, 0.0066, 0, 0.13),
         metric_row("stsmc", "paper's gains", "paper-load", 15, 3.7, 0.25, 1.3, 0.0017, 29.76),
         metric_row("smc", "paper's gains", "paper-load", 900, 0.5, 0.13, 0.033, 0, 0.18)});
    in.w_comparison = nlohmann::ordered_json::array(
        {{{"problem", "a"}, {"pso_paper_median", 2.0}, {"pso_clerc_median", 1.0}, {"p", 0.01}},
         {{"problem", "b"}, {"pso_paper_median", 1.0}, {"pso_clerc_median", 0.9}, {"p", 0.2}}});
    in.load_onset = 1.0;
    in.phihat_paper = PhiHatSummary{0.0, -0.05, 0.1};   // 150 % off the load
    in.phihat_found = PhiHatSummary{0.117, 0.11, 0.1};  // 10 % off
    return in;
}

TEST(ReproduceParts, EachFindingsVerdictFollowsFromTheRunsNumbers) {
    FindingsInput in = hand_made_findings();
    auto fs = findings(in);
    ASSERT_EQ(fs.size(), 7u);
    EXPECT_EQ(finding_about(fs, "chatters").verdict, Verdict::holds);  // 1000 / 50 = 20×
    EXPECT_EQ(finding_about(fs, "settles faster").verdict, Verdict::holds);
    EXPECT_EQ(finding_about(fs, "loses the reference").verdict, Verdict::holds);
    EXPECT_EQ(finding_about(fs, "steady-state error").verdict, Verdict::does_not_hold);
    EXPECT_EQ(finding_about(fs, "estimates the disturbance").verdict, Verdict::depends);
    EXPECT_NE(finding_about(fs, "estimates the disturbance").evidence.find("0.117 N·m before"),
              std::string::npos);
    EXPECT_EQ(finding_about(fs, "optimal gains").verdict, Verdict::does_not_hold);
    EXPECT_EQ(finding_about(fs, "w = 1.4").verdict, Verdict::depends);  // 1 of 2 problems

    // Flip each: 5× less chattering is a matter of degree; SMC slower but with lower RMSE;
    // ASTSMC settling after the onset too; STSMC's error within 2× of the paper's; φ̂ within 20 %
    // with the paper's n; no found run 1 % better; no problem where pso:clerc wins with p < 0.05.
    in.table4[2]["metrics"]["chattering"] = 250.0;
    in.table4[2]["metrics"]["settling_time"] = 1.0;
    in.table5[0]["metrics"]["settling_time"] = 1.2;
    in.table5[1]["metrics"]["steady_state_error_deg"] = 20.0;
    in.phihat_paper = PhiHatSummary{0.0, 0.085, 0.1};
    in.table4[1]["metrics"]["itae"] = 0.0895;
    in.w_comparison[0]["p"] = 0.06;
    fs = findings(in);
    EXPECT_EQ(finding_about(fs, "chatters").verdict, Verdict::depends);
    EXPECT_EQ(finding_about(fs, "settles faster").verdict, Verdict::depends);
    EXPECT_EQ(finding_about(fs, "loses the reference").verdict, Verdict::depends);
    EXPECT_EQ(finding_about(fs, "steady-state error").verdict, Verdict::holds);
    EXPECT_EQ(finding_about(fs, "estimates the disturbance").verdict, Verdict::holds);
    EXPECT_EQ(finding_about(fs, "optimal gains").verdict, Verdict::holds);
    EXPECT_EQ(finding_about(fs, "w = 1.4").verdict, Verdict::holds);

    // STSMC that never settles (null) has lost the reference; SMC chattering less than STSMC.
    in.table5[1]["metrics"]["settling_time"] = nullptr;
    in.table5[0]["metrics"]["settling_time"] = 0.4;
    in.table4[2]["metrics"]["chattering"] = 10.0;
    fs = findings(in);
    EXPECT_EQ(finding_about(fs, "loses the reference").verdict, Verdict::holds);
    EXPECT_EQ(finding_about(fs, "chatters").verdict, Verdict::does_not_hold);
    const ReportSection md = findings_section(fs);
    EXPECT_NE(md.markdown.find("| does not hold |\n"), std::string::npos) << md.markdown;
    EXPECT_EQ(md.json[0]["verdict"], "does not hold");
}

TEST(ReproduceParts, ThePhiHatSummaryAveragesFromHalfASecondToTheLoadsOnset) {
    std::vector<TrajectorySample> samples;
    for (int k = 0; k <= 20; ++k) {
        TrajectorySample p{};
        p.t = 0.1 * k;
        p.phi = p.t >= 1.0 - 1e-12 ? 0.1 : 0.0;
        p.trace[2] = k;  // φ̂ = k: samples 5..9 (t = 0.5..0.9) average to 7
        samples.push_back(p);
    }
    const PhiHatSummary s = summarise_phihat(samples, 2);
    EXPECT_DOUBLE_EQ(s.before_load, 7.0);
    EXPECT_EQ(s.end, 20.0);
    EXPECT_EQ(s.phi_end, 0.1);
}

}  // namespace
}  // namespace pendulum::app
