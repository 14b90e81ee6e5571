// data/best_known.json, the fixed bases of compare's targets: every entry names a real problem,
// its gains lie in its box, and re-simulating them gives the recorded cost (so an entry cannot
// claim a cost that no point has, and a change of the model that moves it is noticed). The
// suite's lookup finds an entry by scenario, controller and exact box, and nothing else.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "apps/suite/suite.hpp"
#include "core/scenario.hpp"
#include "core/simulator.hpp"

namespace {

using Json = nlohmann::json;
const std::string kRoot = TUNER_SOURCE_DIR;

std::string scenario_file(const std::string& name) {
    for (const char* dir : {"/data/scenarios/", "/benchmarks/suites/scenarios/"}) {
        const std::string p = kRoot + dir + name + ".json";
        if (std::filesystem::exists(p)) return p;
    }
    return "";
}

pendulum::ControllerKind controller(const std::string& name) {
    return pendulum::controller_kind(name);
}

TEST(BestKnown, EveryEntryIsAPointOfItsProblemWithTheRecordedCost) {
    std::ifstream in(kRoot + "/data/best_known.json");
    const Json j = Json::parse(in);
    ASSERT_FALSE(j["problems"].empty());
    for (const auto& e : j["problems"]) {
        const std::string id =
            e["scenario"].get<std::string>() + "/" + e["controller"].get<std::string>();
        SCOPED_TRACE(id);
        const std::string file = scenario_file(e["scenario"]);
        ASSERT_FALSE(file.empty()) << "no scenario file";
        const auto kind = controller(e["controller"]);
        const auto lo = e["lower"].get<std::vector<double>>(),
                   hi = e["upper"].get<std::vector<double>>();
        const auto scenario = pendulum::load_scenario(file);
        // The suite finds it by scenario name, controller and box.
        EXPECT_EQ(pendulum::app::lookup_best_known(scenario.name, kind, lo, hi),
                  std::optional<double>(e["cost"].get<double>()));
        // An entry without gains (a cost published elsewhere) must say where it comes from.
        ASSERT_TRUE(e.contains("found_by"));
        if (e["gains"].is_null()) continue;
        const auto gains = e["gains"].get<std::vector<double>>();
        ASSERT_EQ(gains.size(), pendulum::controller_info(kind).dimension());
        ASSERT_EQ(lo.size(), gains.size());
        for (std::size_t i = 0; i < gains.size(); ++i) {
            EXPECT_GE(gains[i], lo[i]);
            EXPECT_LE(gains[i], hi[i]);
        }
        const auto cost = pendulum::evaluate_scenario(scenario, kind, gains).cost;
        ASSERT_TRUE(cost.has_value());
        EXPECT_NEAR(*cost, e["cost"].get<double>(), 1e-12 * std::abs(*cost));
        // Not for another box.
        auto wider = hi;
        wider[0] *= 2;
        EXPECT_EQ(pendulum::app::lookup_best_known(scenario.name, kind, lo, wider), std::nullopt);
    }
    EXPECT_EQ(
        pendulum::app::lookup_best_known("no-such-scenario", pendulum::controller_kind("stsmc"),
                                         {0.1, 0.1, 0.1}, {20, 50, 50}),
        std::nullopt);
}

TEST(BestKnown, EveryShippedSuiteLoadsFromAnyFolderAndTheHardwareSuitesUseTheFixedTargets) {
    // A suite's relative scenario paths are relative to the suite's folder: loading works from
    // a working directory that is not the repository root.
    const auto cwd = std::filesystem::current_path();
    std::filesystem::current_path(std::filesystem::temp_directory_path());
    const std::string suites = std::string(kRoot) + "/benchmarks/suites";
    for (const auto& f : std::filesystem::directory_iterator(suites)) {
        if (f.path().extension() != ".json") continue;
        SCOPED_TRACE(f.path().string());
        EXPECT_NO_THROW(pendulum::app::load_suite(f.path().string()));
    }
    const auto hw = pendulum::app::load_suite(suites + "/hardware.json");
    const auto own = pendulum::app::load_suite(suites + "/hardware-own.json");
    std::filesystem::current_path(cwd);
    ASSERT_EQ(hw.problems.size(), 2u);
    for (const auto& p : hw.problems) EXPECT_TRUE(p.best_known.has_value()) << p.id;
    ASSERT_EQ(own.problems.size(), 10u);
    EXPECT_EQ(own.problems[0].scenario_path, suites + "/scenarios/hw-sine-tracking.json");
}

TEST(BestKnown, SuiteScenarioPathsResolveAgainstTheSuitesFolder) {
    using pendulum::app::suite_scenario_path;
    EXPECT_EQ(suite_scenario_path("/a/b/suite.json", "s/x.json"), "/a/b/s/x.json");
    EXPECT_EQ(suite_scenario_path("/a/b/suite.json", "../x.json"), "/a/x.json");
    EXPECT_EQ(suite_scenario_path("/a/b/suite.json", "./x.json"), "/a/b/x.json");
    EXPECT_EQ(suite_scenario_path("/a/b/suite.json", "/c/x.json"), "/c/x.json");
    EXPECT_EQ(suite_scenario_path("rel/suite.json", "x.json"), "rel/x.json");
    EXPECT_EQ(suite_scenario_path("suite.json", "x.json"), "x.json");
    // A bare name is a shipped scenario wherever the suite is.
    const std::string shipped = suite_scenario_path("/a/b/suite.json", "paper-nominal");
    EXPECT_TRUE(shipped.ends_with("/scenarios/paper-nominal.json")) << shipped;
    EXPECT_TRUE(std::filesystem::is_regular_file(shipped)) << shipped;
}

}  // namespace
