// One set of names at every door (docs/scenarios.md §5): a bare name is a shipped scenario (or
// suite) for simulate, tuner and compare as for suites and the service; a name that is not
// shipped is exit 2 naming the flag and listing the names there are.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "e2e_support.hpp"

namespace {

const std::vector<std::string> kStsmcPaper = {"--controller", "stsmc", "--gains",
                                              "6.8089,4.9999,3.7992", "--json"};

std::vector<std::string> with(std::vector<std::string> args, std::vector<std::string> more) {
    args.insert(args.end(), more.begin(), more.end());
    return args;
}

}  // namespace

TEST(Names, SimulateTakesAShippedScenarioByName) {
    for (const char* name : {"paper-nominal", "paper-load", "tracking", "hardware-robust"}) {
        const auto by_name = e2e::run("simulate", with(kStsmcPaper, {"--scenario", name}));
        const auto by_path = e2e::run(
            "simulate",
            with(kStsmcPaper, {"--scenario",
                               e2e::source_path(std::string("data/scenarios/") + name + ".json")}));
        ASSERT_EQ(by_name.exit_code, 0) << by_name.err;
        ASSERT_EQ(by_path.exit_code, 0) << by_path.err;
        EXPECT_EQ(by_name.out, by_path.out) << name;  // the same file, read the same way
        EXPECT_EQ(nlohmann::json::parse(by_name.out)["scenario"], name);
    }
}

TEST(Names, TheDefaultScenarioIsPaperNominal) {
    const auto r = e2e::run("simulate", kStsmcPaper);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["scenario"], "paper-nominal");
}

TEST(Names, TunerTakesAShippedScenarioByName) {
    const auto r = e2e::run(
        "tuner", {"--controller", "smc", "--scenario", "tracking", "--max-evals", "30", "--json"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(nlohmann::json::parse(r.out)["scenario"], "tracking");
}

TEST(Names, AnUnknownNameIsExit2ListingTheShippedOnes) {
    for (const auto& [program, args] :
         std::vector<std::pair<std::string, std::vector<std::string>>>{
             {"simulate", with(kStsmcPaper, {"--scenario", "paper-nominl"})},
             {"tuner", {"--controller", "smc", "--scenario", "paper-nominl"}}}) {
        const auto r = e2e::run(program, args);
        EXPECT_EQ(r.exit_code, 2) << program;
        EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
        for (const char* part : {"--scenario", "'paper-nominl' is not a shipped scenario",
                                 "hardware-robust", "paper-load", "paper-nominal", "tracking"})
            EXPECT_NE(r.err.find(part), std::string::npos) << program << ": " << r.err;
        EXPECT_EQ(r.out, "");
    }
    const auto c = e2e::run("compare", {"--suite", "no-such-suite", "--out", e2e::temp_dir()});
    EXPECT_EQ(c.exit_code, 2);
    for (const char* part : {"--suite", "'no-such-suite' is not a shipped suite", "ci", "smoke"})
        EXPECT_NE(c.err.find(part), std::string::npos) << c.err;
}

TEST(Names, ASlashOrJsonEndingMeansAPath) {
    // "paper-nominal.json" in the working folder is a path, not the shipped scenario.
    const auto r = e2e::run("simulate", with(kStsmcPaper, {"--scenario", "paper-nominal.json"}));
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find("paper-nominal.json"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("missing"), std::string::npos) << r.err;
}

TEST(Names, CompareTakesAShippedSuiteByName) {
    const std::string out = e2e::temp_dir();
    const auto r = e2e::run("compare", {"--suite", "smoke", "--out", out, "--seeds", "1",
                                        "--max-evals", "30", "--quiet"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(e2e::exists(out + "/runs.csv"));
}
