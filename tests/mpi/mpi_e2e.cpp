// The MPI build (-DWITH_MPI=ON) end to end: `mpirun -np N tuner|compare` against one process,
// and the failure protocol (apps/mpi/mpi_support.hpp). Built and run only in the MPI build.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "apps/mpi/mpi_support.hpp"
#include "apps/suite/suite.hpp"
#include "e2e_support.hpp"

namespace {

// mpirun as CI runs it: as root in a container, more ranks than cores allowed.
std::vector<std::string> mpirun(int ranks, std::vector<std::string> program_and_args,
                                const std::vector<std::string>& env = {}) {
    std::vector<std::string> a = {"--allow-run-as-root", "--oversubscribe", "-np",
                                  std::to_string(ranks)};
    for (const auto& e : env) {
        a.push_back("-x");
        a.push_back(e);
    }
    program_and_args[0] = e2e::bin(program_and_args[0]);
    a.insert(a.end(), program_and_args.begin(), program_and_args.end());
    return a;
}

e2e::Run run_mpi(int ranks, const std::vector<std::string>& program_and_args,
                 const std::vector<std::string>& env = {}, double timeout_s = 120) {
    return e2e::run(TUNER_MPIEXEC, mpirun(ranks, program_and_args, env), timeout_s);
}

std::size_t occurrences(const std::string& text, const std::string& what) {
    std::size_t n = 0;
    for (auto pos = text.find(what); pos != std::string::npos; pos = text.find(what, pos + 1)) ++n;
    return n;
}

// Runs `args` as one process and on `ranks` ranks; the JSON results and histories must agree in
// everything but the wall time.
void expect_tuner_same_on_ranks(int ranks, std::vector<std::string> args) {
    const std::string dir = e2e::temp_dir();
    auto with = [&](const std::string& history) {
        auto a = args;
        a.insert(a.end(), {"--json", "--history", history});
        return a;
    };
    const auto one = e2e::run("tuner", with(dir + "/one.csv"));
    auto mpi_args = with(dir + "/many.csv");
    mpi_args.insert(mpi_args.begin(), "tuner");
    const auto many = run_mpi(ranks, mpi_args);
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(many.exit_code, 0) << many.err;
    auto a = nlohmann::json::parse(one.out), b = nlohmann::json::parse(many.out);
    EXPECT_EQ(a["best_gains"], b["best_gains"]);  // exact: JSON keeps every double's digits
    EXPECT_EQ(a["best_cost"], b["best_cost"]);
    EXPECT_EQ(a["evaluations"], b["evaluations"]);
    EXPECT_EQ(a["stop_reason"], b["stop_reason"]);
    EXPECT_EQ(a["metrics"], b["metrics"]);
    // "abandoned" is work early stop saved, not a result: one process stops hopeless rollouts
    // early, the distributed evaluator runs every one to its end (the same costs where it counts).
    for (auto* j : {&a, &b}) {
        j->erase("wall_time_s");
        j->erase("history");
        j->erase("abandoned");
    }
    EXPECT_EQ(a, b);
    const std::string ha = e2e::read_file(dir + "/one.csv"), hb = e2e::read_file(dir + "/many.csv");
    EXPECT_GT(e2e::count_lines(ha), 2u);
    EXPECT_EQ(e2e::csv_without_columns(ha, {"wall_time_s"}),
              e2e::csv_without_columns(hb, {"wall_time_s"}));
}

}  // namespace

TEST(MpiTuner, PaperPsoOnTwoRanksEqualsOneProcess) {
    expect_tuner_same_on_ranks(2, {"--algo", "pso", "--controller", "stsmc"});
}

TEST(MpiTuner, RobustScenarioOnThreeRanksEqualsOneProcess) {
    // 8 plant variants per gain vector, split unevenly over 3 ranks (and mid-vector).
    expect_tuner_same_on_ranks(
        3, {"--algo", "nlopt:GN_CRS2_LM", "--controller", "astsmc", "--scenario",
            e2e::source_path("data/scenarios/hardware-robust.json"), "--max-evals", "400",
            "--threads", "1"});
}

TEST(MpiTuner, OnePointMethodOnTwoRanksEqualsOneProcess) {
    // A local method asks for one point at a time: each rank gets 4 of its 8 plant jobs.
    expect_tuner_same_on_ranks(
        2, {"--algo", "nlopt:LN_SBPLX", "--controller", "smc", "--scenario",
            e2e::source_path("data/scenarios/hardware-robust.json"), "--max-evals", "150"});
}

TEST(MpiTuner, BadFlagEndsEveryRankWithOneMessage) {
    const auto r = run_mpi(2, {"tuner", "--algo", "nope", "--controller", "stsmc"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(occurrences(r.err, "tuner: error: --algo"), 1u) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
}

TEST(MpiTuner, BadInputOnOneRankEndsTheJobWithItsMessage) {
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = run_mpi(2, {"tuner", "--algo", "pso", "--controller", "stsmc"},
                           {"TUNER_MPI_FAULT=setup:1"});
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(occurrences(r.err, "tuner: error: --scenario: injected fault"), 1u) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;  // rank 0 never started tuning
    EXPECT_LT(s, 60.0);
}

TEST(MpiTuner, RankThatThrowsMidRunEndsTheJob) {
    const std::string dir = e2e::temp_dir();
    const auto t0 = std::chrono::steady_clock::now();
    const auto r = run_mpi(
        2,
        {"tuner", "--algo", "pso", "--controller", "stsmc", "--json", "--history", dir + "/h.csv"},
        {"TUNER_MPI_FAULT=batch:1"});
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_NE(r.exit_code, -1) << "timed out: " << r.err;
    EXPECT_EQ(occurrences(r.err, "tuner: failure: injected fault"), 1u) << r.err;
    EXPECT_LT(s, 60.0);
    // Rank 0 finds rank 1's connection closed, does the lost share itself and goes on alone;
    // mpirun then stops it (SIGTERM, SIGKILL a second later). Which comes first is a race: the
    // paper job takes rank 0 about 0.1 s, mpirun's stop a similar time. If rank 0 got to write
    // its output, it said which rank it lost, and the output is either a stopped run of whole
    // batches or the whole run (every batch complete, rank 0 having done rank 1's shares).
    if (e2e::exists(dir + "/h.csv")) {
        EXPECT_EQ(occurrences(r.err, "tuner: failure: MPI: lost rank 1 on "), 1u) << r.err;
        const auto j = nlohmann::json::parse(r.out);
        const int evals = j["evaluations"].get<int>();
        EXPECT_EQ(evals % 30, 0) << r.out;
        if (j["stop_reason"] == "max_evals")
            EXPECT_EQ(evals, 3000) << r.out;
        else
            EXPECT_EQ(j["stop_reason"], "interrupted") << r.out;
        EXPECT_EQ(e2e::read_file(dir + "/h.csv").empty(), false);
    }
}

TEST(MpiCompare, TwoRanksWriteTheSameRunsAsOneProcess) {
    const std::string dir = e2e::temp_dir();
    const std::string suite = dir + "/suite.json";
    e2e::write_file(
        suite,
        R"({"name": "mpi", "problems": [{"controller": "stsmc", "scenario": ")" +
            e2e::source_path("data/scenarios/paper-nominal.json") +
            R"("}, {"controller": "smc", "scenario": ")" +
            e2e::source_path("data/scenarios/tracking.json") +
            R"("}], "algorithms": ["pso:clerc", "nlopt:LN_SBPLX", "nlopt:GN_DIRECT_L"], "seeds": 3, "max_evals": 200})");
    const auto one = e2e::run("compare", {"--suite", suite, "--out", dir + "/one", "--quiet"});
    const auto many = run_mpi(2, {"compare", "--suite", suite, "--out", dir + "/many", "--quiet"});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(many.exit_code, 0) << many.err;
    const std::string ra = e2e::read_file(dir + "/one/runs.csv"),
                      rb = e2e::read_file(dir + "/many/runs.csv");
    EXPECT_EQ(e2e::count_lines(ra), 1u + 2 * 3 * 3);
    EXPECT_EQ(e2e::csv_without_columns(ra, {"wall_time_s"}),
              e2e::csv_without_columns(rb, {"wall_time_s"}));
    // Every history was carried over whole (rank 1 ran the odd-numbered runs).
    for (const char* h :
         {"paper-nominal_stsmc__pso_clerc__seed2.csv", "tracking_smc__nlopt_LN_SBPLX__seed1.csv",
          "tracking_smc__nlopt_GN_DIRECT_L__seed3.csv"})
        EXPECT_EQ(
            e2e::csv_without_columns(e2e::read_file(dir + "/one/histories/" + h), {"wall_time_s"}),
            e2e::csv_without_columns(e2e::read_file(dir + "/many/histories/" + h), {"wall_time_s"}))
            << h;
    EXPECT_TRUE(e2e::exists(dir + "/many/summary.md"));
}

TEST(MpiCompare, BadInputOnOneRankEndsTheJobWithItsMessage) {
    const std::string dir = e2e::temp_dir();
    const auto r = run_mpi(
        2,
        {"compare", "--suite", e2e::source_path("benchmarks/suites/ci.json"), "--out", dir + "/o"},
        {"TUNER_MPI_FAULT=setup:1"});
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_EQ(occurrences(r.err, "compare: error: --suite: injected fault"), 1u) << r.err;
    EXPECT_FALSE(e2e::exists(dir + "/o/runs.csv"));
}

// The record packing that carries compare's runs between ranks: exact, and loud when damaged.
TEST(MpiRecords, PackingRoundTripsEveryFieldBitForBit) {
    using namespace pendulum::app;
    RunRecord r;
    r.problem = 3;
    r.algorithm = 7;
    r.seed = 1234567890123ull;
    r.status = RunStatus::suite_time_limit;
    r.result.algorithm = "nlopt:GN_CRS2_LM";
    r.result.best_x = {0.1, -0.0, std::numeric_limits<double>::denorm_min(), 1e308};
    r.result.best_cost = std::numeric_limits<double>::infinity();
    r.result.evaluations = 2999;
    r.result.wall_time_s = std::nextafter(1.0, 2.0);
    r.result.stop_reason = opt::StopReason::time_limit;
    r.result.names = {"c", "k1", ""};
    r.result.history = {{1, 30, 0.5, 1e9, {1, 2, 3}}, {2, 60, 0.75, 0.25, {}}};
    r.result.improvements = {{1, 1e9}, {41, 0.25}};
    r.result.last_cost = -0.0;
    r.result.evaluation_costs = {1e9, 0.5, 0.25};
    const std::string bytes = mpi::pack_record(r);
    RunRecord back;
    mpi::unpack_record(bytes, back);
    EXPECT_EQ(back.problem, 3u);
    EXPECT_EQ(back.algorithm, 7u);
    EXPECT_EQ(back.seed, r.seed);
    EXPECT_EQ(back.status, RunStatus::suite_time_limit);
    EXPECT_EQ(back.result.algorithm, r.result.algorithm);
    ASSERT_EQ(back.result.best_x.size(), 4u);
    EXPECT_TRUE(std::signbit(back.result.best_x[1]));
    EXPECT_EQ(back.result.best_x, r.result.best_x);
    EXPECT_EQ(back.result.best_cost, r.result.best_cost);
    EXPECT_EQ(back.result.evaluations, 2999u);
    EXPECT_EQ(back.result.wall_time_s, r.result.wall_time_s);
    EXPECT_EQ(back.result.stop_reason, opt::StopReason::time_limit);
    EXPECT_EQ(back.result.names, r.result.names);
    ASSERT_EQ(back.result.history.size(), 2u);
    EXPECT_EQ(back.result.history[0].best_x, (std::vector<double>{1, 2, 3}));
    EXPECT_EQ(back.result.history[1].evaluations, 60u);
    EXPECT_EQ(back.result.history[1].best_cost, 0.25);
    ASSERT_EQ(back.result.improvements.size(), 2u);
    EXPECT_EQ(back.result.improvements[1].evaluation, 41u);
    EXPECT_EQ(back.result.improvements[1].cost, 0.25);
    EXPECT_TRUE(std::signbit(back.result.last_cost));
    EXPECT_EQ(back.result.evaluation_costs, r.result.evaluation_costs);

    for (std::size_t cut : {std::size_t{0}, std::size_t{7}, bytes.size() / 2, bytes.size() - 1})
        EXPECT_THROW(mpi::unpack_record(bytes.substr(0, cut), back), std::runtime_error) << cut;
    EXPECT_THROW(mpi::unpack_record(bytes + "x", back), std::runtime_error);
}

TEST(MpiRecords, SharesCoverTheJobsInOrderWithSizesWithinOne) {
    for (std::size_t jobs : {0, 1, 7, 8, 30, 240, 241})
        for (int size : {1, 2, 3, 5, 16}) {
            std::size_t next = 0, lo = jobs, hi = 0;
            for (int r = 0; r < size; ++r) {
                const auto [b, e] = pendulum::app::mpi::share_of(jobs, r, size);
                EXPECT_EQ(b, next);
                next = e;
                lo = std::min(lo, e - b);
                hi = std::max(hi, e - b);
            }
            EXPECT_EQ(next, jobs);
            EXPECT_LE(hi - lo, 1u);
        }
}
