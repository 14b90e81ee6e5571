// simulate --plot FILE.png (docs/cli.md §2): the figure's data files hold what simulate --json
// reports (the ITAE summed by hand from their columns), one file per plant variant, the phihat
// column for astsmc; a path that is not a .png is a usage error naming --plot.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "e2e_support.hpp"

namespace {

struct Folder {
    std::string dir = e2e::temp_dir();
    ~Folder() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
};

bool have_gnuplot() { return std::system("command -v gnuplot >/dev/null 2>&1") == 0; }

// The columns of a CSV with a header line, by name.
struct Csv {
    std::vector<std::string> names;
    std::vector<std::vector<double>> rows;
    std::vector<double> col(const std::string& name) const {
        std::size_t k = 0;
        while (k < names.size() && names[k] != name) ++k;
        EXPECT_LT(k, names.size()) << "no column " << name;
        std::vector<double> v;
        for (const auto& r : rows) v.push_back(k < r.size() ? r[k] : NAN);
        return v;
    }
};
Csv read_csv(const std::string& path) {
    std::istringstream in(e2e::read_file(path));
    Csv csv;
    std::string line, cell;
    std::getline(in, line);
    std::istringstream head(line);
    while (std::getline(head, cell, ',')) csv.names.push_back(cell);
    while (std::getline(in, line)) {
        std::istringstream row(line);
        csv.rows.emplace_back();
        while (std::getline(row, cell, ',')) csv.rows.back().push_back(std::stod(cell));
    }
    return csv;
}

TEST(SimulatePlot, TheFiguresDataAreTheRolloutSimulateReports) {
    if (!have_gnuplot()) GTEST_SKIP() << "gnuplot not installed";
    const Folder f;
    const std::string png = f.dir + "/load.png";
    const auto r =
        e2e::run("simulate", {"--controller", "astsmc", "--gains", "18.094,47.466,17.169,0.0009",
                              "--scenario", "paper-load", "--json", "--plot", png});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    // A PNG (its 8-byte signature), its script, and the nominal plant's data.
    const std::string bytes = e2e::read_file(png);
    ASSERT_GT(bytes.size(), 8u);
    EXPECT_EQ(bytes.substr(1, 3), "PNG");
    EXPECT_TRUE(std::filesystem::exists(f.dir + "/load.gp"));
    const Csv csv = read_csv(f.dir + "/load_nominal.csv");
    ASSERT_EQ(csv.rows.size(), 5001u);  // 5 s at 1 ms, both ends
    // ITAE = ∫ t·|e| dt by the trapezoid rule on the file's own columns, against --json.
    const auto t = csv.col("t"), e = csv.col("error");
    double itae = 0;
    for (std::size_t k = 1; k < t.size(); ++k)
        itae += 0.5 * (t[k] - t[k - 1]) * (t[k] * std::abs(e[k]) + t[k - 1] * std::abs(e[k - 1]));
    EXPECT_NEAR(itae, j["metrics"]["itae"].get<double>(), 1e-4 * itae);
    // The estimate is drawn against the true load: the columns exist and φ steps to 0.1 at 1 s.
    const auto phi = csv.col("phi");
    EXPECT_EQ(phi[999], 0.0);
    EXPECT_NEAR(phi[1000], 0.1, 1e-12);
    EXPECT_EQ(csv.col("phihat").size(), 5001u);
    EXPECT_NE(e2e::read_file(f.dir + "/load.gp").find("φ̂"), std::string::npos);
}

TEST(SimulatePlot, OneTracePerPlantVariantAndNoEstimateForSmc) {
    if (!have_gnuplot()) GTEST_SKIP() << "gnuplot not installed";
    const Folder f;
    const std::string png = f.dir + "/robust.png";
    const auto r = e2e::run("simulate", {"--controller", "smc", "--gains", "9.9379,37.1658",
                                         "--scenario", "hardware-robust", "--plot", png});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // hardware-robust lists 8 plant corners (its file): 8 variant files beside the nominal one.
    const auto scenario = nlohmann::json::parse(
        e2e::read_file(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json"));
    const std::size_t variants = scenario["plant_variants"].size();
    ASSERT_EQ(variants, 8u);
    for (std::size_t k = 1; k <= variants; ++k)
        EXPECT_TRUE(std::filesystem::exists(f.dir + "/robust_plant" + std::to_string(k) + ".csv"))
            << k;
    EXPECT_FALSE(std::filesystem::exists(f.dir + "/robust_plant9.csv"));
    const std::string gp = e2e::read_file(f.dir + "/robust.gp");
    EXPECT_EQ(gp.find("φ̂"), std::string::npos);  // smc estimates nothing
    // Every variant's u respects the scenario's 6 V saturation.
    for (std::size_t k = 1; k <= variants; ++k)
        for (double u : read_csv(f.dir + "/robust_plant" + std::to_string(k) + ".csv").col("u"))
            ASSERT_LE(std::abs(u), 6.0 + 1e-12);
}

TEST(SimulatePlot, APathThatIsNotAPngIsAUsageErrorNamingTheFlag) {
    const Folder f;
    const auto r = e2e::run("simulate", {"--controller", "smc", "--gains", "9.9379,37.1658",
                                         "--plot", f.dir + "/figure.svg"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find("--plot"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("figure.svg"), std::string::npos) << r.err;
}

}  // namespace
