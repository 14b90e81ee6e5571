// tuner export and tuner --export-c (apps/export/): the files, and bad input as exit 2 with one
// stderr line naming the flag, nothing written. The generated C's bits are checked in closed
// loop by tests/test_export_c.cpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>
#include <vector>

#include "e2e_support.hpp"

namespace {

std::vector<std::string> export_args(const std::string& out, std::vector<std::string> extra = {}) {
    std::vector<std::string> a{
        "export",     "--controller",    "stsmc",    "--gains", "6.8089,4.9999,3.7992",
        "--scenario", "hardware-robust", "--format", "c",       "--out",
        out};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

void expect_usage_error(const e2e::Run& r, const std::string& fragment) {
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(fragment), std::string::npos) << r.err;
    EXPECT_EQ(r.out, "");
}

}  // namespace

TEST(Export, WritesHeaderSourceAndReadme) {
    const std::string dir = e2e::temp_dir() + "/rig";
    const e2e::Run r = e2e::run("tuner", export_args(dir));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string h = e2e::read_file(dir + "/pendulum_stsmc.h");
    EXPECT_NE(h.find("double pendulum_stsmc_step(pendulum_stsmc_state *s, double theta"),
              std::string::npos);
    EXPECT_NE(h.find("#define PENDULUM_STSMC_U_MAX 0x1.8p+2"), std::string::npos);  // 6 V
    EXPECT_NE(h.find("#define PENDULUM_STSMC_DT 0x1.47ae147ae147bp-8"), std::string::npos);
    EXPECT_TRUE(e2e::exists(dir + "/pendulum_stsmc.c"));
    EXPECT_NE(e2e::read_file(dir + "/README.md").find("200 Hz"), std::string::npos);
}

TEST(Export, BadInputIsExit2AndNamed) {
    const std::string dir = e2e::temp_dir();
    expect_usage_error(
        e2e::run("tuner", {"export", "--controller", "lqr", "--gains", "1,2", "--out", dir + "/a"}),
        "--controller");
    expect_usage_error(e2e::run("tuner", {"export", "--controller", "smc", "--gains", "1,2,3",
                                          "--out", dir + "/a"}),
                       "--gains");
    expect_usage_error(e2e::run("tuner", export_args(dir + "/a", {"--format", "rust"})),
                       "--format");
    e2e::write_file(dir + "/file", "x");
    expect_usage_error(e2e::run("tuner", export_args(dir + "/file/sub")), "--out");
    expect_usage_error(e2e::run("tuner", {"export", "--controller", "smc", "--gains", "1,2"}),
                       "--out");
    const std::string cont = dir + "/cont.json";
    e2e::write_file(cont, R"({"name": "c", "reference": {"kind": "step", "value": 0.5},
        "horizon": 1, "dt": 0.001, "mode": "continuous", "cost": {"itae": 1}})");
    expect_usage_error(e2e::run("tuner", {"export", "--controller", "smc", "--gains", "1,2",
                                          "--scenario", cont, "--out", dir + "/a"}),
                       "mode");
    EXPECT_FALSE(e2e::exists(dir + "/a"));
}

TEST(Export, FromATuningRun) {
    const std::string dir = e2e::temp_dir();
    const e2e::Run r = e2e::run("tuner", {"--controller", "smc", "--max-evals", "60", "--threads",
                                          "1", "--json", "--export-c", dir + "/rig"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_TRUE(e2e::exists(dir + "/rig/pendulum_smc.c"));
    EXPECT_TRUE(e2e::exists(dir + "/rig/README.md"));
    e2e::write_file(dir + "/file", "x");
    expect_usage_error(e2e::run("tuner", {"--controller", "smc", "--max-evals", "60", "--export-c",
                                          dir + "/file/sub"}),
                       "--export-c");
}
