// compare end to end: scheduling independence, the suite time limit, baselines.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <sstream>

#include "e2e_support.hpp"

namespace {

std::string suite_file(const std::string& dir, int seeds, int max_evals,
                       const std::string& extra = "") {
    const std::string path = dir + "/suite.json";
    e2e::write_file(
        path,
        R"({"name": "t", "problems": [{"controller": "stsmc", "scenario": ")" +
            e2e::source_path("data/scenarios/paper-nominal.json") +
            R"("}, {"controller": "astsmc", "scenario": ")" +
            e2e::source_path("data/scenarios/paper-load.json") +
            R"("}], "algorithms": ["pso:clerc", "nlopt:GN_CRS2_LM", "nlopt:LN_SBPLX"], "seeds": )" +
            std::to_string(seeds) + R"(, "max_evals": )" + std::to_string(max_evals) + extra + "}");
    return path;
}

}  // namespace

TEST(CliCompare, ResultsDoNotDependOnTheNumberOfThreads) {
    const std::string dir = e2e::temp_dir();
    const std::string suite = suite_file(dir, 3, 200);
    const auto a =
        e2e::run("compare", {"--suite", suite, "--out", dir + "/a", "--threads", "1", "--quiet"});
    const auto b =
        e2e::run("compare", {"--suite", suite, "--out", dir + "/b", "--threads", "2", "--quiet"});
    ASSERT_EQ(a.exit_code, 0) << a.err;
    ASSERT_EQ(b.exit_code, 0) << b.err;
    const std::string ra = e2e::read_file(dir + "/a/runs.csv"),
                      rb = e2e::read_file(dir + "/b/runs.csv");
    EXPECT_EQ(e2e::count_lines(ra), 1u + 2 * 3 * 3);
    EXPECT_EQ(e2e::csv_without_columns(ra, {"wall_time_s"}),
              e2e::csv_without_columns(rb, {"wall_time_s"}));
    for (const char* f : {"summary.md", "summary.json", "convergence_paper-nominal_stsmc.gp",
                          "ecdf_paper-load_astsmc.gp"})
        EXPECT_TRUE(e2e::exists(dir + "/a/" + f)) << f;
    EXPECT_TRUE(e2e::exists(dir + "/a/histories/paper-nominal_stsmc__pso_clerc__seed1.csv"));
    const auto summary = nlohmann::json::parse(e2e::read_file(dir + "/a/summary.json"));
    EXPECT_EQ(summary["problems"].size(), 2u);
    EXPECT_EQ(summary["problems"][0]["algorithms"].size(), 3u);
}

TEST(CliCompare, SuiteTimeLimitStopsRunsMarksThemAndStillReports) {
    const std::string dir = e2e::temp_dir();
    // far more work than fits in half a second
    const std::string suite = suite_file(dir, 10, 3000, R"(, "time_limit": 0.5)");
    const auto r = e2e::run(
        "compare", {"--suite", suite, "--out", dir + "/o", "--threads", "2", "--quiet"}, 60);
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_NE(r.err.find("time limit"), std::string::npos);
    const std::string runs = e2e::read_file(dir + "/o/runs.csv");
    EXPECT_NE(runs.find("suite_time_limit"), std::string::npos);
    EXPECT_NE(runs.find("not_run"), std::string::npos);
    EXPECT_TRUE(e2e::exists(dir + "/o/summary.md"));
    EXPECT_NE(e2e::read_file(dir + "/o/summary.md").find("time limit"), std::string::npos);
}

TEST(CliCompare, ProblemsWithoutAnyEvaluationGetNoFigureAndNoGnuplotError) {
    const std::string dir = e2e::temp_dir();
    // A time limit that is over before the first run starts: every run is not_run.
    const std::string suite = suite_file(dir, 2, 3000, R"(, "time_limit": 1e-9)");
    const auto r = e2e::run("compare", {"--suite", suite, "--out", dir + "/o", "--quiet"}, 60);
    EXPECT_EQ(r.exit_code, 3) << r.err;
    EXPECT_EQ(r.err.find("gnuplot failed"), std::string::npos) << r.err;
    const std::string md = e2e::read_file(dir + "/o/summary.md");
    EXPECT_NE(md.find("paper-nominal/stsmc: no run made an evaluation, so no figure"),
              std::string::npos)
        << md;
    EXPECT_NE(md.find("paper-load/astsmc: no run made an evaluation, so no figure"),
              std::string::npos)
        << md;
    EXPECT_FALSE(e2e::exists(dir + "/o/convergence_paper-nominal_stsmc.png"));
}

TEST(CliCompare, BaselineGatesOnTheMedian) {
    const std::string dir = e2e::temp_dir();
    const std::string suite = suite_file(dir, 3, 150);
    const auto w = e2e::run("compare", {"--suite", suite, "--out", dir + "/o", "--quiet",
                                        "--write-baseline", dir + "/base.json"});
    ASSERT_EQ(w.exit_code, 0) << w.err;
    // the same run passes its own baseline
    const auto same = e2e::run("compare", {"--suite", suite, "--out", dir + "/o2", "--quiet",
                                           "--baseline", dir + "/base.json"});
    EXPECT_EQ(same.exit_code, 0) << same.err;
    // a baseline 10x better than what the run finds fails, naming the problem and algorithm
    auto base = nlohmann::ordered_json::parse(e2e::read_file(dir + "/base.json"));
    base["medians"]["paper-nominal/stsmc"]["nlopt:LN_SBPLX"] =
        base["medians"]["paper-nominal/stsmc"]["nlopt:LN_SBPLX"].get<double>() / 10;
    e2e::write_file(dir + "/better.json", base.dump());
    const auto worse = e2e::run("compare", {"--suite", suite, "--out", dir + "/o3", "--quiet",
                                            "--baseline", dir + "/better.json"});
    EXPECT_EQ(worse.exit_code, 4);
    EXPECT_NE(worse.err.find("paper-nominal/stsmc nlopt:LN_SBPLX"), std::string::npos) << worse.err;
}

TEST(CliCompare, BadSuiteFilesNameTheField) {
    const std::string dir = e2e::temp_dir();
    struct Case {
        std::string json, field;
    };
    const Case cases[] = {
        {R"({"name":"x","problems":[{"controller":"lqr","scenario":"paper-nominal"}],"algorithms":["pso"]})",
         "problems[0].controller"},
        {R"({"name":"x","problems":[{"controller":"smc","scenario":"paper-nominal"}],"algorithms":["pso","nope"]})",
         "algorithms[1]"},
        {R"({"name":"x","problems":[{"controller":"smc","scenario":"paper-nominal"}],"algorithms":["pso"],"seeds":0})",
         "seeds"},
        {R"({"name":"x","problems":[{"controller":"smc","scenario":"paper-nominal"}],"algorithms":["pso"],"max_evals":-3})",
         "max_evals"},
        {R"({"name":"x","problems":[{"controller":"smc","scenario":"paper-nominal","bounds":{"k9":[1,2]}}],"algorithms":["pso"]})",
         "problems[0].bounds.k9"},
        {R"({"name":"x","problems":[],"algorithms":["pso"]})", "problems"},
        {R"({"name":"x","problems":[{"controller":"smc","scenario":"paper-nominal"}],"algorithms":["pso"],"colour":1})",
         "colour"},
    };
    for (const auto& c : cases) {
        e2e::write_file(dir + "/bad.json", c.json);
        const auto r = e2e::run("compare", {"--suite", dir + "/bad.json", "--out", dir + "/o"});
        EXPECT_EQ(r.exit_code, 2) << c.json;
        EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
        EXPECT_NE(r.err.find(c.field), std::string::npos) << r.err;
        EXPECT_NE(r.err.find("--suite"), std::string::npos) << r.err;
    }
}
