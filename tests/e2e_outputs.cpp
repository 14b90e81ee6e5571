// Output files and stdout of the programs, end to end (the reliability issue, items 1 and 2):
// a device or a FIFO is written through, /dev/stdout is the program's own stdout, a write that
// fails after the run prints the result first and exits 1 naming the flag and the file, and a
// failed stdout is a failed run.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "e2e_support.hpp"

using Json = nlohmann::json;

namespace {

std::vector<std::string> tune_args(std::vector<std::string> extra) {
    std::vector<std::string> a = {
        "--algo",       "pso",
        "--controller", "stsmc",
        "--max-evals",  "60",
        "--threads",    "1",
        "--scenario",   e2e::source_path("data/scenarios/paper-nominal.json")};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> out;
    std::size_t pos = 0;
    while (pos < text.size()) {
        const auto nl = text.find('\n', pos);
        out.push_back(text.substr(pos, nl == std::string::npos ? std::string::npos : nl - pos));
        if (nl == std::string::npos) break;
        pos = nl + 1;
    }
    return out;
}

}  // namespace

// /dev/full accepts the open and fails every write with ENOSPC: a full disk, reproducibly.
TEST(CliOutputs, ALateHistoryWriteFailurePrintsTheResultFirstAndExitsOne) {
    const auto r = e2e::run("tuner", tune_args({"--json", "--history", "/dev/full"}));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    const Json j = Json::parse(r.out);  // the result is there, whole
    EXPECT_EQ(j["evaluations"], 60);
    EXPECT_EQ(j["best_gains"].size(), 3u);
    ASSERT_EQ(lines_of(r.err).size(), 1u) << r.err;
    EXPECT_NE(r.err.find("--history"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("/dev/full"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("No space left"), std::string::npos) << r.err;
}

TEST(CliOutputs, AFailedWriteKeepsTheOtherOutputs) {
    const std::string dir = e2e::temp_dir();
    const auto r = e2e::run("tuner", tune_args({"--history", "/dev/full", "--ioh", dir + "/ioh"}));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.out.find("best gains"), std::string::npos) << r.out;
    EXPECT_TRUE(e2e::exists(dir + "/ioh/IOHprofiler_f1_paper-nominal_stsmc.info")) << r.err;
}

TEST(CliOutputs, SimulateTrajectoryWriteFailureExitsOneAfterTheResult) {
    const auto r = e2e::run("simulate", {"--controller", "stsmc", "--gains", "6.8089,4.9999,3.7992",
                                         "--json", "--trajectory", "/dev/full"});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_TRUE(Json::parse(r.out).contains("cost"));
    EXPECT_NE(r.err.find("--trajectory: /dev/full"), std::string::npos) << r.err;
}

TEST(CliOutputs, AFullStdoutIsAFailedRun) {
    std::string cmd = "exec '" + e2e::bin("tuner") + "'";
    for (const auto& a : tune_args({"--json"})) cmd += " '" + a + "'";
    const auto r = e2e::run("/bin/sh", {"-c", cmd + " > /dev/full"});
    EXPECT_EQ(r.exit_code, 1) << r.err;
    EXPECT_NE(r.err.find("stdout"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("No space left"), std::string::npos) << r.err;
}

TEST(CliOutputs, HistoryToDevStdoutGoesToTheProgramsStdout) {
    const auto r = e2e::run("tuner", tune_args({"--json", "--history", "/dev/stdout"}));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // The result first, then the history's CSV on the same stream.
    const auto brace = r.out.rfind("\n}\n");
    ASSERT_NE(brace, std::string::npos) << r.out;
    EXPECT_TRUE(Json::parse(r.out.substr(0, brace + 3), nullptr, false).is_object());
    const std::string csv = r.out.substr(brace + 3);
    EXPECT_EQ(csv.rfind("iteration,evaluations,", 0), 0u) << csv;
    EXPECT_EQ(e2e::count_lines(csv), 1u + 2u);  // header and two iterations of 30
}

TEST(CliOutputs, HistoryToADeviceLeavesTheDeviceADevice) {
    const std::string dir = e2e::temp_dir();
    std::string dev = dir + "/null";
    if (::mknod(dev.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0) dev = "/dev/null";
    const auto r = e2e::run("tuner", tune_args({"--history", dev}));
    EXPECT_EQ(r.exit_code, 0) << r.err;
    struct stat st {};
    ASSERT_EQ(::lstat(dev.c_str(), &st), 0);
    EXPECT_TRUE(S_ISCHR(st.st_mode));
}

TEST(CliOutputs, ADanglingSymlinkIsABadOutputPathBeforeTheRun) {
    const std::string dir = e2e::temp_dir();
    const std::string link = dir + "/h.csv";
    ASSERT_EQ(::symlink("missing-folder/h.csv", link.c_str()), 0);
    const auto r = e2e::run("tuner", tune_args({"--history", link}));
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("--history"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("symbolic link"), std::string::npos) << r.err;
    EXPECT_TRUE(r.out.empty());
}

// A scenario's name reaches file names (tuner --ioh) only as letters, digits, '-', '_' and '.':
// "../../../escaped/x y" must not write outside the --ioh folder.
TEST(CliOutputs, AScenarioNameWithSlashesStaysInsideTheIohFolder) {
    const std::string dir = e2e::temp_dir();
    std::string text = e2e::read_file(e2e::source_path("data/scenarios/paper-nominal.json"));
    const std::string key = "\"name\": \"paper-nominal\"";
    const auto at = text.find(key);
    ASSERT_NE(at, std::string::npos) << "the shipped scenario's name line changed";
    text.replace(at, key.size(), "\"name\": \"../../../escaped/x y\"");
    e2e::write_file(dir + "/s.json", text);
    std::vector<std::string> args = tune_args({"--ioh", dir + "/a/b/ioh"});
    args[9] = dir + "/s.json";  // the --scenario value
    const auto r = e2e::run("tuner", args);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    // unsanitised, data_f1_NAME_stsmc/ would resolve to a/b/escaped/
    EXPECT_FALSE(e2e::exists(dir + "/a/b/escaped")) << "a name escaped the --ioh folder";
    EXPECT_TRUE(e2e::exists(dir + "/a/b/ioh/IOHprofiler_f1_.._.._.._escaped_x_y_stsmc.info"));
    EXPECT_TRUE(
        e2e::exists(dir + "/a/b/ioh/data_f1_.._.._.._escaped_x_y_stsmc/IOHprofiler_f1_DIM3.dat"));
    // The printed problem line keeps the name as the scenario gives it.
    EXPECT_NE(r.out.find("../../../escaped/x y"), std::string::npos) << r.out;
}
