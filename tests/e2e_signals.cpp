// SIGINT / SIGTERM during long tuner and compare runs (README: "Ctrl-C (or SIGTERM) stops at the
// next iteration and still prints and writes the best-so-far and its history (exit 130 / 143)").
// Each test starts the program, waits until it has installed its handler and run for about a
// second, sends the signal, and then checks that the run stopped promptly, that every output file
// is whole (written to a temporary file, then renamed) and that no temporary file is left behind.
// Every wait is bounded: a program that does not stop is killed with SIGKILL and the test fails.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "e2e_support.hpp"

using Json = nlohmann::json;

namespace {

// How long a signalled program may take to stop and write its files, and to install its handler
// (both generous; multiplied by TUNER_TEST_TIMEOUT_SCALE, see e2e_support.hpp).
constexpr double kStopTimeout = 60;
constexpr double kStartTimeout = 30;

struct Tmp {
    std::string dir = e2e::temp_dir();
    ~Tmp() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string path(const std::string& name) const { return dir + "/" + name; }
};

std::string describe(const e2e::Finished& r) {
    return fmt::format(
        "exit {} (exited {}, signal {}, timed out {})\n--- stdout ---\n{}\n--- stderr ---\n{}",
        r.exit_code, r.exited, r.term_signal, r.timed_out, r.out, r.err);
}

// Every file under `dir`, relative, sorted.
std::vector<std::string> files_under(const std::string& dir) {
    std::vector<std::string> out;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir))
        if (e.is_regular_file()) out.push_back(std::filesystem::relative(e.path(), dir).string());
    std::sort(out.begin(), out.end());
    return out;
}

void expect_no_temp_files(const std::string& dir) {
    for (const auto& f : files_under(dir))
        EXPECT_EQ(f.find(".tmp."), std::string::npos) << "temporary file left: " << f;
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string cur;
    std::istringstream in(s);
    while (std::getline(in, cur, sep)) out.push_back(cur);
    if (!s.empty() && s.back() == sep) out.push_back("");
    return out;
}

bool parses_as_number(const std::string& cell, double& x) {
    if (cell.empty()) return false;
    char* end = nullptr;
    x = std::strtod(cell.c_str(), &end);
    return end && *end == '\0';
}

// Starts `program`, lets it run ~1 s after its handler is installed, sends `signal`, waits.
e2e::Finished interrupt(const std::string& program, const std::vector<std::string>& args,
                        int signal) {
    e2e::Process p = e2e::start(program, args);
    const bool catching = e2e::wait_until_catching(p, signal, kStartTimeout);
    if (catching) std::this_thread::sleep_for(std::chrono::milliseconds(1000));
    e2e::send_signal(p, signal);
    const auto t0 = std::chrono::steady_clock::now();
    e2e::Finished r = e2e::finish(p, kStopTimeout);
    const double stop_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(catching) << program << " never installed a handler for signal " << signal << "\n"
                          << describe(r);
    EXPECT_FALSE(r.timed_out) << program << " did not stop within "
                              << e2e::scaled_timeout(kStopTimeout) << " s of the signal\n"
                              << describe(r);
    EXPECT_TRUE(r.exited) << program << " was killed by the signal instead of handling it\n"
                          << describe(r);
    ::testing::Test::RecordProperty("stop_seconds", fmt::format("{:.3f}", stop_s));
    return r;
}

// The history CSV is whole: docs/optimisation.md §7 header, every row parses, the file ends with a
// newline, best_cost never increases, and the last row is the run's result.
void check_history(const std::string& path, const Json& result) {
    ASSERT_TRUE(e2e::exists(path)) << path;
    const std::string text = e2e::read_file(path);
    ASSERT_FALSE(text.empty());
    EXPECT_EQ(text.back(), '\n') << "history does not end with a newline (cut short?)";
    std::istringstream in(text);
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    EXPECT_EQ(line, "iteration,evaluations,wall_time_s,best_cost,c,k1,k2");
    std::vector<std::vector<double>> rows;
    while (std::getline(in, line)) {
        const auto cells = split(line, ',');
        ASSERT_EQ(cells.size(), 7u) << "row " << rows.size() + 1 << ": " << line;
        std::vector<double> row;
        for (const auto& c : cells) {
            double x = 0;
            ASSERT_TRUE(parses_as_number(c, x)) << "not a number: '" << c << "' in " << line;
            row.push_back(x);
        }
        rows.push_back(row);
    }
    ASSERT_GE(rows.size(), 1u) << "no history rows";
    for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(rows[i][0], static_cast<double>(i + 1)) << "row " << i + 1;
        if (i > 0) {
            EXPECT_LE(rows[i][3], rows[i - 1][3]) << "best_cost increased at row " << i + 1;
            EXPECT_GT(rows[i][1], rows[i - 1][1]) << "evaluations did not grow at row " << i + 1;
        }
    }
    EXPECT_EQ(rows.back()[1], result["evaluations"].get<double>());
    if (result["best_cost"].is_number()) {
        EXPECT_EQ(rows.back()[3], result["best_cost"].get<double>());
    }
    ASSERT_EQ(result["best_gains"].size(), 3u);
    for (std::size_t i = 0; i < 3; ++i)
        EXPECT_EQ(rows.back()[4 + i], result["best_gains"][i].get<double>());
}

void tuner_case(int signal, int expected_exit) {
    const Tmp t;
    const std::string history = t.path("H.csv");
    // 300 000 evaluations on hardware-robust (eight plants, no optimum on a corner of the box,
    // so no repeated points answered without simulating): minutes of work, so the signal, not
    // the budget, ends the run.
    const auto r = interrupt(
        "tuner",
        {"--algo", "pso", "--controller", "stsmc", "--max-evals", "300000", "--scenario",
         e2e::source_path("data/scenarios/hardware-robust.json"), "--history", history, "--json"},
        signal);
    ASSERT_TRUE(r.exited) << describe(r);
    EXPECT_EQ(r.exit_code, expected_exit) << describe(r);
    Json j;
    try {
        j = Json::parse(r.out);
    } catch (const std::exception& e) {
        FAIL() << "stdout is not one JSON object (" << e.what() << ")\n" << describe(r);
    }
    EXPECT_EQ(j["stop_reason"], "interrupted") << r.out;
    EXPECT_EQ(j["history"], history);
    ASSERT_TRUE(j["evaluations"].is_number_unsigned()) << r.out;
    EXPECT_GT(j["evaluations"].get<std::uint64_t>(), 0u);
    EXPECT_LT(j["evaluations"].get<std::uint64_t>(), 300000u);
    EXPECT_EQ(j["evaluations"].get<std::uint64_t>() % 30, 0u)
        << "stopped inside an iteration (swarm of 30)";
    check_history(history, j);
    EXPECT_EQ(files_under(t.dir), std::vector<std::string>{"H.csv"});
    expect_no_temp_files(t.dir);
}

std::string long_suite(const std::string& dir) {
    const std::string path = dir + "/suite.json";
    e2e::write_file(
        path,
        R"({"name": "long", "problems": [{"controller": "stsmc", "scenario": ")" +
            e2e::source_path("data/scenarios/hardware-robust.json") +
            R"("}], "algorithms": ["pso:paper", "nlopt:LN_BOBYQA"], "seeds": 3, "max_evals": 200000})");
    return path;
}

void compare_case(int signal, int expected_exit) {
    const Tmp t;
    const std::string suite = long_suite(t.dir);
    const std::string out = t.path("report");
    const auto r =
        interrupt("compare", {"--suite", suite, "--out", out, "--threads", "2", "--quiet"}, signal);
    ASSERT_TRUE(r.exited) << describe(r);
    EXPECT_EQ(r.exit_code, expected_exit) << describe(r);

    // runs.csv: header + one row per (problem, algorithm, seed) = 6, none finished, the runs that
    // had started marked "interrupted" and keeping their best-so-far, the others "not_run".
    const std::string runs_path = out + "/runs.csv";
    ASSERT_TRUE(e2e::exists(runs_path)) << describe(r);
    const std::string runs = e2e::read_file(runs_path);
    ASSERT_FALSE(runs.empty());
    EXPECT_EQ(runs.back(), '\n');
    std::istringstream in(runs);
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    const auto header = split(line, ',');
    ASSERT_GE(header.size(), 8u);
    EXPECT_EQ(header[3], "status");
    EXPECT_EQ(header[4], "best_cost");
    std::size_t rows = 0, interrupted = 0;
    while (std::getline(in, line)) {
        ++rows;
        const auto cells = split(line, ',');
        ASSERT_EQ(cells.size(), header.size()) << line;
        const std::string& status = cells[3];
        EXPECT_TRUE(status == "interrupted" || status == "not_run")
            << "unexpected status in " << line;
        if (status == "interrupted") {
            ++interrupted;
            double cost = 0;
            EXPECT_TRUE(parses_as_number(cells[4], cost))
                << "interrupted run without its best-so-far: " << line;
            EXPECT_EQ(cells[7], "interrupted") << line;
        }
    }
    EXPECT_EQ(rows, 6u);
    EXPECT_GE(interrupted, 1u) << runs;

    ASSERT_TRUE(e2e::exists(out + "/summary.md"));
    EXPECT_NE(e2e::read_file(out + "/summary.md").find("Interrupted"), std::string::npos);
    ASSERT_TRUE(e2e::exists(out + "/summary.json"));
    const Json summary = Json::parse(e2e::read_file(out + "/summary.json"));
    EXPECT_EQ(summary["interrupted"], true);
    EXPECT_EQ(summary["unfinished_runs"], 6);
    expect_no_temp_files(t.dir);
}

}  // namespace

TEST(CliSignals, TunerSigintWritesBestSoFarAndExits130) { tuner_case(SIGINT, 130); }
TEST(CliSignals, TunerSigtermWritesBestSoFarAndExits143) { tuner_case(SIGTERM, 143); }
TEST(CliSignals, CompareSigintWritesReportAndExits130) { compare_case(SIGINT, 130); }
TEST(CliSignals, CompareSigtermWritesReportAndExits143) { compare_case(SIGTERM, 143); }

// A second signal ends tuner at once: no best-so-far printed, no history written, exit 128 + the
// signal. Two different signals are sent while the process is stopped, so both are pending when
// it resumes (two of the same kind could merge into one).
TEST(CliSignals, ASecondSignalEndsTunerAtOnce) {
    Tmp t;
    const std::string hist = t.path("h.csv");
    e2e::Process p = e2e::start(
        "tuner", {"--algo", "pso", "--controller", "stsmc", "--max-evals", "100000000",
                  "--time-limit", "60", "--threads", "1", "--json", "--history", hist, "--scenario",
                  e2e::source_path("data/scenarios/hardware-robust.json")});
    ASSERT_TRUE(e2e::wait_until_catching(p, SIGTERM, kStartTimeout));
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    e2e::send_signal(p, SIGSTOP);
    e2e::send_signal(p, SIGTERM);
    e2e::send_signal(p, SIGINT);
    e2e::send_signal(p, SIGCONT);
    const e2e::Finished r = e2e::finish(p, kStopTimeout);
    ASSERT_TRUE(r.exited) << describe(r);
    EXPECT_TRUE(r.exit_code == 130 || r.exit_code == 143) << describe(r);
    EXPECT_EQ(r.out.find("best_cost"), std::string::npos) << "the clean stop ran: " << r.out;
    EXPECT_FALSE(e2e::exists(hist));
    expect_no_temp_files(t.dir);
}
