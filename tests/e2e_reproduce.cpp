// tuner reproduce on a reduced budget: every file of the report exists, and its tables hold the
// numbers that `simulate` gives for the same gains.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "e2e_support.hpp"

namespace {
std::string gains_arg(const nlohmann::json& gains) {
    std::vector<std::string> parts;
    for (const auto& g : gains) parts.push_back(fmt::format("{:.17g}", g.get<double>()));
    return fmt::format("{}", fmt::join(parts, ","));
}
}  // namespace

TEST(CliReproduce, ReducedRunWritesEveryFileAndTablesMatchSimulate) {
    const std::string dir = e2e::temp_dir() + "/report";
    const auto r = e2e::run(
        "tuner", {"reproduce", "--out", dir, "--seeds", "2", "--max-evals", "60", "--quiet"}, 300);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    ASSERT_TRUE(e2e::exists(dir + "/report.md"));
    const auto report = nlohmann::json::parse(e2e::read_file(dir + "/report.json"));
    const std::string md = e2e::read_file(dir + "/report.md");
    ASSERT_EQ(report["figures"].size(),
              11u);  // Figs 3-12, with Fig 11 for STSMC and 11b for ASTSMC
    for (const auto& f : report["figures"]) {
        EXPECT_TRUE(e2e::exists(dir + "/" + f["script"].get<std::string>())) << f["script"];
        EXPECT_TRUE(e2e::exists(dir + "/" + f["file"].get<std::string>())) << f["file"];
        EXPECT_NE(md.find(f["file"].get<std::string>()), std::string::npos)
            << "report.md does not link " << f["file"];
    }
    EXPECT_TRUE(e2e::exists(dir + "/data/trajectories.json"));
    EXPECT_NE(md.find("Table 3"), std::string::npos);
    // Tables 4 and 5: every row's metrics are what simulate reports for its gains and scenario
    int checked = 0;
    for (const char* table : {"table4", "table5"}) {
        for (const auto& row : report[table]) {
            const std::string scenario =
                e2e::source_path("data/scenarios/" + row["scenario"].get<std::string>() + ".json");
            const auto sim = e2e::run(
                "simulate", {"--controller", row["controller"].get<std::string>(), "--gains",
                             gains_arg(row["gains"]), "--scenario", scenario, "--json"});
            ASSERT_EQ(sim.exit_code, 0) << sim.err;
            const auto j = nlohmann::json::parse(sim.out);
            for (const char* m :
                 {"settling_time", "steady_state_error_deg", "rmse", "itae", "chattering"}) {
                if (j["metrics"][m].is_null()) {
                    EXPECT_TRUE(row["metrics"][m].is_null());
                    continue;
                }
                const double want = j["metrics"][m].get<double>(),
                             got = row["metrics"][m].get<double>();
                EXPECT_NEAR(got, want, 1e-12 * std::max(1.0, std::abs(want)))
                    << table << " " << row["controller"] << " " << m;
            }
            ++checked;
        }
    }
    EXPECT_EQ(checked, 12);  // 3 controllers × (paper, found) × 2 tables
    // and the paper's own numbers are beside ours
    EXPECT_EQ(report["table5"][2]["paper"]["settling_time"].get<double>(), 3.64);
}
