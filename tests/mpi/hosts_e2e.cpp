// The MPI build across test hosts (ctest label mpi-hosts): tests/mpi/hosts.sh makes node-a,
// node-b and node-c as network namespaces with their own hostnames, joined over TCP only, and runs
// this binary with TUNER_HOSTS_* set; without them every test skips. `tuner` and `compare`
// across the hosts must give the one-process results bit for bit; a host's rank or daemon killed
// mid-run must end the job within seconds with rank 0's one line; the tuning job goes through
// Slurm's sbatch too when hosts.sh started a Slurm controller (--slurm).
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <thread>

#include "e2e_support.hpp"

namespace {

std::string env(const char* name) {
    const char* v = std::getenv(name);
    return v ? v : "";
}

#define REQUIRE_HOSTS()                                                                     \
    if (env("TUNER_HOSTS_MPIRUN").empty())                                                  \
    GTEST_SKIP() << "no test hosts (run through tests/mpi/hosts.sh, as ctest -L mpi-hosts " \
                    "does)"

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

constexpr int kSigkillGraceS = 3;
// A job ends this long after a rank or a daemon is lost at most: measured here, about three
// graces and 1-2 s (mpirun notices the loss; its daemons send SIGCONT, SIGTERM and SIGKILL a
// grace apart and wait a grace more), plus a margin for the loaded machine.
constexpr double kJobEndBoundS = 3 * kSigkillGraceS + 8.0;

// The launcher hosts.sh wrote: mpirun on node-a with the hostfile, the rsh agent and TCP only.
std::vector<std::string> across(int ranks, const std::string& program,
                                const std::vector<std::string>& args) {
    std::vector<std::string> a = {"-np", std::to_string(ranks), "--bind-to", "none",
                                  e2e::bin(program)};
    a.insert(a.end(), args.begin(), args.end());
    return a;
}

// The failure tests give rank 0 three seconds between mpirun's SIGTERM and its SIGKILL instead
// of OpenMPI's one (odls_base_sigkill_timeout, README "When a rank or a host is lost"): on this
// loaded 2-core test machine one second is sometimes too little to write the report.
std::vector<std::string> across_with_grace(int ranks, const std::string& program,
                                           const std::vector<std::string>& args) {
    auto a = across(ranks, program, args);
    a.insert(a.begin(), {"--mca", "odls_base_sigkill_timeout", std::to_string(kSigkillGraceS)});
    return a;
}

e2e::Run run_across(int ranks, const std::string& program, const std::vector<std::string>& args) {
    return e2e::run(env("TUNER_HOSTS_MPIRUN"), across(ranks, program, args), 120);
}

// host name → network namespace, from TUNER_HOSTS ("node-a=tph12a node-b=tph12b ...").
std::map<std::string, std::string> host_namespaces() {
    std::map<std::string, std::string> m;
    std::istringstream in(env("TUNER_HOSTS"));
    std::string item;
    while (in >> item) {
        const auto eq = item.find('=');
        if (eq != std::string::npos) m[item.substr(0, eq)] = item.substr(eq + 1);
    }
    return m;
}

// The processes named `comm` whose network namespace is `host`'s.
std::vector<int> processes_on(const std::string& host, const std::string& comm) {
    std::vector<int> pids;
    struct stat ns {};
    if (::stat(("/run/netns/" + host_namespaces()[host]).c_str(), &ns) != 0) return pids;
    for (const auto& entry : std::filesystem::directory_iterator("/proc")) {
        const std::string name = entry.path().filename();
        if (name.find_first_not_of("0123456789") != std::string::npos) continue;
        struct stat st {};
        if (::stat((entry.path() / "ns/net").c_str(), &st) != 0 || st.st_ino != ns.st_ino ||
            st.st_dev != ns.st_dev)
            continue;
        std::ifstream f(entry.path() / "comm");
        std::string c;
        std::getline(f, c);
        if (c == comm) pids.push_back(std::stoi(name));
    }
    return pids;
}

// CPU seconds a process has used (utime + stime), or -1 once it is gone.
double cpu_seconds(int pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
    std::string s;
    if (!std::getline(f, s)) return -1;
    std::istringstream in(s.substr(s.rfind(')') + 2));
    std::string field;
    double ticks = 0;
    for (int k = 3; k <= 15 && in >> field; ++k)
        if (k >= 14) ticks += std::stod(field);
    return ticks / static_cast<double>(::sysconf(_SC_CLK_TCK));
}

// True once the process catches SIGTERM (Linux: SigCgt in /proc/PID/status): the programs install
// their handler when every rank is through set-up, right before the run starts.
bool catches_sigterm(int pid) {
    std::ifstream f("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("SigCgt:", 0) == 0)
            return (std::stoull(line.substr(7), nullptr, 16) >> (SIGTERM - 1)) & 1u;
    return false;
}

// The one process named `comm` on `host`, once there is one; -1 after the bound.
int process_on(const std::string& host, const std::string& comm, double timeout_s = 60) {
    const auto t0 = std::chrono::steady_clock::now();
    while (seconds_since(t0) < e2e::scaled_timeout(timeout_s)) {
        const auto pids = processes_on(host, comm);
        if (pids.size() == 1) return pids[0];
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return -1;
}

// Waits until the job's rank on node-a (rank 0) runs (its SIGTERM handler is in: set-up is over
// on every rank) and `victim` has then used `cpu_s` more CPU seconds, i.e. it is that far into
// its work; false if that did not happen within the bound. (CPU time before that is no measure:
// a rank spins while MPI starts.)
bool well_into_the_run(const std::string& comm, int victim, double cpu_s, double timeout_s = 60) {
    const auto t0 = std::chrono::steady_clock::now();
    const int root = process_on("node-a", comm, timeout_s);
    if (root < 0) return false;
    while (!catches_sigterm(root)) {
        if (seconds_since(t0) > e2e::scaled_timeout(timeout_s) || cpu_seconds(root) < 0)
            return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    const double start = cpu_seconds(victim);
    while (cpu_seconds(victim) < start + cpu_s) {
        if (seconds_since(t0) > e2e::scaled_timeout(timeout_s) || cpu_seconds(victim) < 0)
            return false;
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    return true;
}

std::vector<std::string> lines_of(const std::string& text) {
    std::vector<std::string> out;
    std::istringstream in(text);
    std::string line;
    while (std::getline(in, line)) out.push_back(line);
    return out;
}

std::vector<std::string> lines_starting(const std::string& text, const std::string& prefix) {
    std::vector<std::string> out;
    for (const auto& l : lines_of(text))
        if (l.rfind(prefix, 0) == 0) out.push_back(l);
    return out;
}

// A runs.csv as rows of cells keyed by "problem,algorithm,seed", without its timing column and
// the evaluations to the targets (those are relative to the best cost of all the suite's runs).
std::map<std::string, std::vector<std::string>> runs_by_key(const std::string& csv) {
    std::map<std::string, std::vector<std::string>> rows;
    std::vector<std::string> drop = {"wall_time_s"};
    std::stringstream header(lines_of(csv).at(0));
    for (std::string cell; std::getline(header, cell, ',');)
        if (cell.rfind("evals_to_", 0) == 0) drop.push_back(cell);
    const auto lines = lines_of(e2e::csv_without_columns(csv, drop));
    for (std::size_t k = 1; k < lines.size(); ++k) {
        std::vector<std::string> cells;
        std::stringstream in(lines[k]);
        std::string cell;
        while (std::getline(in, cell, ',')) cells.push_back(cell);
        if (cells.size() >= 3) rows[cells[0] + "," + cells[1] + "," + cells[2]] = cells;
    }
    return rows;
}

const std::vector<std::string> kRobustPso = {"--algo",     "pso",      "--controller", "astsmc",
                                             "--scenario", "SCENARIO", "--threads",    "1"};

std::vector<std::string> robust_pso(std::vector<std::string> extra = {}) {
    auto a = kRobustPso;
    a[5] = e2e::source_path("data/scenarios/hardware-robust.json");
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

// `tuner --json` output and its history against one process, all but the wall times.
void expect_same_tuning(const std::string& one_json, const std::string& one_history,
                        const std::string& many_json, const std::string& many_history) {
    auto a = nlohmann::json::parse(one_json), b = nlohmann::json::parse(many_json);
    EXPECT_EQ(a["best_gains"], b["best_gains"]);  // exact: JSON keeps every double's digits
    EXPECT_EQ(a["best_cost"], b["best_cost"]);
    EXPECT_EQ(a["evaluations"], b["evaluations"]);
    // "abandoned" is work early stop saved, not a result: one process stops hopeless rollouts
    // early, the distributed evaluator runs every one to its end (the same costs where it counts).
    for (auto* j : {&a, &b}) {
        j->erase("wall_time_s");
        j->erase("history");
        j->erase("abandoned");
    }
    EXPECT_EQ(a, b);
    EXPECT_GT(e2e::count_lines(one_history), 2u);
    EXPECT_EQ(e2e::csv_without_columns(one_history, {"wall_time_s"}),
              e2e::csv_without_columns(many_history, {"wall_time_s"}));
}

}  // namespace

TEST(Hosts, EachRankRunsOnItsOwnHostWithItsOwnNetwork) {
    REQUIRE_HOSTS();
    // Independent of the project: what each rank's host looks like from inside.
    const auto r = e2e::run(env("TUNER_HOSTS_MPIRUN"),
                            {"-np", "3", "sh", "-c",
                             "echo $(hostname) $(readlink /proc/self/ns/net) $(ip -4 -o addr show "
                             "dev eth0 | awk '{print $4}')"},
                            60);
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::map<std::string, std::string> net_of;
    std::map<std::string, std::string> addr_of;
    for (const auto& l : lines_of(r.out)) {
        std::istringstream in(l);
        std::string host, net, addr;
        in >> host >> net >> addr;
        net_of[host] = net;
        addr_of[host] = addr;
    }
    ASSERT_EQ(net_of.size(), 3u) << r.out;
    EXPECT_EQ(addr_of["node-a"], "10.77.21.1/24");
    EXPECT_EQ(addr_of["node-b"], "10.77.21.2/24");
    EXPECT_EQ(addr_of["node-c"], "10.77.21.3/24");
    EXPECT_NE(net_of["node-a"], net_of["node-b"]);
    EXPECT_NE(net_of["node-b"], net_of["node-c"]);
    EXPECT_NE(net_of["node-a"], net_of["node-c"]);
}

TEST(Hosts, TunerAcrossThreeHostsEqualsOneProcess) {
    REQUIRE_HOSTS();
    const std::string dir = e2e::temp_dir();
    auto with = [&](const std::string& history) {
        auto a = robust_pso({"--json", "--history", history});
        return a;
    };
    const auto one = e2e::run("tuner", with(dir + "/one.csv"));
    const auto many = run_across(3, "tuner", with(dir + "/many.csv"));
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(many.exit_code, 0) << many.err;
    EXPECT_TRUE(many.err.empty()) << many.err;
    expect_same_tuning(one.out, e2e::read_file(dir + "/one.csv"), many.out,
                       e2e::read_file(dir + "/many.csv"));
}

TEST(Hosts, CompareAcrossThreeHostsEqualsOneProcess) {
    REQUIRE_HOSTS();
    const std::string dir = e2e::temp_dir();
    const std::string suite = dir + "/suite.json";
    e2e::write_file(
        suite,
        R"({"name": "hosts", "problems": [{"controller": "stsmc", "scenario": ")" +
            e2e::source_path("data/scenarios/paper-nominal.json") +
            R"("}, {"controller": "smc", "scenario": ")" +
            e2e::source_path("data/scenarios/tracking.json") +
            R"("}], "algorithms": ["pso:clerc", "nlopt:LN_SBPLX"], "seeds": 3, "max_evals": 150})");
    const auto one = e2e::run("compare", {"--suite", suite, "--out", dir + "/one", "--quiet"});
    const auto many =
        run_across(3, "compare", {"--suite", suite, "--out", dir + "/many", "--quiet"});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    ASSERT_EQ(many.exit_code, 0) << many.err;
    const std::string ra = e2e::read_file(dir + "/one/runs.csv"),
                      rb = e2e::read_file(dir + "/many/runs.csv");
    EXPECT_EQ(e2e::count_lines(ra), 1u + 2 * 2 * 3);
    EXPECT_EQ(e2e::csv_without_columns(ra, {"wall_time_s"}),
              e2e::csv_without_columns(rb, {"wall_time_s"}));
    // Runs 1, 4, 7, 10 ran on node-b and 2, 5, 8, 11 on node-c: their histories came over TCP.
    for (const char* h :
         {"paper-nominal_stsmc__pso_clerc__seed2.csv",
          "paper-nominal_stsmc__nlopt_LN_SBPLX__seed3.csv", "tracking_smc__pso_clerc__seed3.csv",
          "tracking_smc__nlopt_LN_SBPLX__seed2.csv"})
        EXPECT_EQ(
            e2e::csv_without_columns(e2e::read_file(dir + "/one/histories/" + h), {"wall_time_s"}),
            e2e::csv_without_columns(e2e::read_file(dir + "/many/histories/" + h), {"wall_time_s"}))
            << h;
}

// Ctrl-C to mpirun: it passes SIGTERM to every rank; rank 0 stops at its next iteration and
// writes its best so far, which is the one-process run up to there. No rank is lost.
TEST(Hosts, CtrlCStopsTheTunerAcrossHostsWithItsBestSoFar) {
    REQUIRE_HOSTS();
    const std::string dir = e2e::temp_dir();
    auto job = e2e::start(
        env("TUNER_HOSTS_MPIRUN"),
        across(3, "tuner",
               robust_pso({"--iterations", "6667", "--json", "--history", dir + "/h.csv"})));
    const int rank = process_on("node-b", "tuner");
    ASSERT_TRUE(rank > 0 && well_into_the_run("tuner", rank, 0.3)) << "the run never got going";
    e2e::send_signal(job, SIGINT);
    auto r = e2e::finish(job, 60);
    ASSERT_FALSE(r.timed_out) << r.err;
    EXPECT_TRUE(lines_starting(r.err, "tuner: failure:").empty()) << r.err;
    std::printf("[ info ] mpirun's exit code after Ctrl-C: %d\n", r.exit_code);
    ASSERT_TRUE(e2e::exists(dir + "/h.csv")) << r.err;
    const auto result = nlohmann::json::parse(r.out);
    EXPECT_EQ(result["stop_reason"], "interrupted");
    const auto evals = result["evaluations"].get<std::uint64_t>();
    const auto one =
        e2e::run("tuner", robust_pso({"--iterations", "6667", "--max-evals", std::to_string(evals),
                                      "--json", "--history", dir + "/one.csv"}));
    ASSERT_EQ(one.exit_code, 0) << one.err;
    EXPECT_EQ(nlohmann::json::parse(one.out)["best_cost"], result["best_cost"]);
    EXPECT_EQ(e2e::csv_without_columns(e2e::read_file(dir + "/one.csv"), {"wall_time_s"}),
              e2e::csv_without_columns(e2e::read_file(dir + "/h.csv"), {"wall_time_s"}));
}

// A host's rank killed mid-run: mpirun stops the job; rank 0 names the rank it lost, finishes
// the batch in flight itself and writes what it has, which is the one-process run up to there.
TEST(HostFailure, KilledRemoteRankEndsTheTunerWithRankZerosLine) {
    REQUIRE_HOSTS();
    const std::string dir = e2e::temp_dir();
    // 200 000 evaluations: minutes on one host, so the run is always mid-way at the kill.
    auto job = e2e::start(env("TUNER_HOSTS_MPIRUN"),
                          across_with_grace(2, "tuner",
                                            robust_pso({"--iterations", "6667", "--json",
                                                        "--history", dir + "/h.csv"})));
    const int victim = process_on("node-b", "tuner");
    ASSERT_TRUE(victim > 0 && well_into_the_run("tuner", victim, 0.3)) << "the run never got going";
    const auto t0 = std::chrono::steady_clock::now();
    ::kill(victim, SIGKILL);
    auto r = e2e::finish(job, 60);
    const double s = seconds_since(t0);
    ASSERT_FALSE(r.timed_out) << r.err;
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_LT(s, e2e::scaled_timeout(kJobEndBoundS)) << "the job took " << s << " s to end";
    const auto lost = lines_starting(r.err, "tuner: failure: MPI: lost rank 1 on node-b (");
    EXPECT_EQ(lost.size(), 1u) << r.err;
    std::printf("[ info ] ended %.2f s after the kill; rank 0 said: %s\n", s,
                lost.empty() ? "" : lost[0].c_str());

    // What rank 0 wrote is the one-process run, cut at the batch where the rank was lost.
    ASSERT_TRUE(e2e::exists(dir + "/h.csv")) << r.err;
    const auto result = nlohmann::json::parse(r.out);
    EXPECT_EQ(result["stop_reason"], "interrupted");
    const auto evals = result["evaluations"].get<std::uint64_t>();
    EXPECT_GT(evals, 0u);
    EXPECT_EQ(evals % 30, 0u);  // whole batches only
    const auto one =
        e2e::run("tuner", robust_pso({"--iterations", "6667", "--max-evals", std::to_string(evals),
                                      "--json", "--history", dir + "/one.csv"}));
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const auto ref = nlohmann::json::parse(one.out);
    EXPECT_EQ(ref["best_gains"], result["best_gains"]);
    EXPECT_EQ(ref["best_cost"], result["best_cost"]);
    EXPECT_EQ(e2e::csv_without_columns(e2e::read_file(dir + "/one.csv"), {"wall_time_s"}),
              e2e::csv_without_columns(e2e::read_file(dir + "/h.csv"), {"wall_time_s"}));
}

TEST(HostFailure, KilledRemoteDaemonEndsTheTunerWithRankZerosLine) {
    REQUIRE_HOSTS();
    const std::string dir = e2e::temp_dir();
    auto job = e2e::start(
        env("TUNER_HOSTS_MPIRUN"),
        across_with_grace(3, "tuner",
                          robust_pso({"--iterations", "6667", "--history", dir + "/h.csv"})));
    const int rank = process_on("node-c", "tuner");
    ASSERT_TRUE(rank > 0 && well_into_the_run("tuner", rank, 0.3)) << "the run never got going";
    const auto daemons = processes_on("node-c", "orted");
    ASSERT_EQ(daemons.size(), 1u);
    const auto t0 = std::chrono::steady_clock::now();
    ::kill(daemons[0], SIGKILL);
    auto r = e2e::finish(job, 60);
    const double s = seconds_since(t0);
    ASSERT_FALSE(r.timed_out) << r.err;
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_LT(s, e2e::scaled_timeout(kJobEndBoundS)) << "the job took " << s << " s to end";
    const auto lost = lines_starting(r.err, "tuner: failure: MPI: lost rank 2 on node-c (");
    EXPECT_EQ(lost.size(), 1u) << r.err;
    std::printf("[ info ] ended %.2f s after the kill; rank 0 said: %s\n", s,
                lost.empty() ? "" : lost[0].c_str());
    EXPECT_TRUE(e2e::exists(dir + "/h.csv")) << r.err;
}

// compare with a host's rank killed after it sent some of its runs: the report has every run,
// those received bit-identical to one process, the lost rank's unsent ones marked `lost`.
TEST(HostFailure, CompareWithALostRankWritesTheRunsItHasMarked) {
    REQUIRE_HOSTS();
    const std::string dir = e2e::temp_dir();
    const std::string suite = dir + "/suite.json";
    // 12 runs, 4 per rank, each some 0.05-0.1 s of one core (node-b's: runs 1, 4, 7 and 10).
    e2e::write_file(
        suite,
        R"({"name": "lost", "problems": [{"controller": "stsmc", "scenario": ")" +
            e2e::source_path("data/scenarios/hardware-robust.json") +
            R"("}], "algorithms": ["pso:clerc", "nlopt:LN_SBPLX"], "seeds": 6, "max_evals": 1000})");
    auto job = e2e::start(
        env("TUNER_HOSTS_MPIRUN"),
        across_with_grace(3, "compare",
                          {"--suite", suite, "--out", dir + "/many", "--quiet", "--threads", "1"}));
    // Kill node-b's rank once it has done one or two runs' work (some sent, some not).
    const int victim = process_on("node-b", "compare");
    ASSERT_TRUE(victim > 0 && well_into_the_run("compare", victim, 0.12))
        << "the suite never got going";
    const auto t0 = std::chrono::steady_clock::now();
    ::kill(victim, SIGKILL);
    auto r = e2e::finish(job, 60);
    const double s = seconds_since(t0);
    ASSERT_FALSE(r.timed_out) << r.err;
    EXPECT_NE(r.exit_code, 0) << r.err;
    EXPECT_LT(s, e2e::scaled_timeout(kJobEndBoundS)) << "the job took " << s << " s to end";
    // Rank 0 names node-b's rank first; another rank too if nothing more could arrive from it
    // (OpenMPI can block rank 0's MPI thread on the lost peer).
    const auto lost = lines_starting(r.err, "compare: failure: MPI: lost rank 1 on node-b (");
    EXPECT_EQ(lost.size(), 1u) << r.err;
    EXPECT_EQ(lines_starting(r.err, "compare: failure:").size(), 1u) << r.err;
    const bool lost_c = !lost.empty() && lost[0].find("rank 2 on node-c") != std::string::npos;
    std::printf("[ info ] ended %.2f s after the kill; rank 0 said: %s\n", s,
                lost.empty() ? "" : lost[0].c_str());

    const auto one = e2e::run("compare", {"--suite", suite, "--out", dir + "/one", "--quiet"});
    ASSERT_EQ(one.exit_code, 0) << one.err;
    const auto ref = runs_by_key(e2e::read_file(dir + "/one/runs.csv"));
    ASSERT_TRUE(e2e::exists(dir + "/many/runs.csv")) << r.err;
    const auto got = runs_by_key(e2e::read_file(dir + "/many/runs.csv"));
    ASSERT_EQ(got.size(), ref.size());
    std::map<std::string, int> statuses;
    std::size_t i = 0;  // run index: problem-major, then algorithm, then seed (runs.csv order)
    for (const auto& line : lines_of(e2e::read_file(dir + "/many/runs.csv"))) {
        std::vector<std::string> cells;
        std::stringstream in(line);
        std::string cell;
        while (std::getline(in, cell, ',')) cells.push_back(cell);
        if (cells.size() < 4 || cells[0] == "problem") continue;
        const std::string key = cells[0] + "," + cells[1] + "," + cells[2], status = cells[3];
        ++statuses[status];
        if (status == "finished") {
            EXPECT_EQ(got.at(key), ref.at(key)) << key;
        }
        if (status == "lost") {
            EXPECT_TRUE(i % 3 == 1 || (i % 3 == 2 && lost_c)) << key << ": not a lost rank's run";
        }
        ++i;
    }
    EXPECT_GE(statuses["lost"], 1) << r.err;
    EXPECT_GE(statuses["finished"], 1) << r.err;
    EXPECT_NE(e2e::read_file(dir + "/many/summary.md").find("MPI: lost rank 1 on node-b"),
              std::string::npos);
}

// Through Slurm: hosts.sh --slurm started munged, slurmctld on node-a and slurmd on every host.
TEST(Slurm, SbatchTuningJobEqualsOneProcess) {
    REQUIRE_HOSTS();
    if (env("TUNER_HOSTS_SLURM").empty()) GTEST_SKIP() << "hosts.sh started no Slurm (--slurm)";
    const std::string dir = e2e::temp_dir();
    const std::string script = dir + "/job.sh";
    // The README's sbatch example, with the test network's settings.
    e2e::write_file(script,
                    "#!/bin/sh\n"
                    "#SBATCH --nodes=2 --ntasks-per-node=1\n"
                    "export OMPI_MCA_btl=tcp,self OMPI_MCA_btl_tcp_if_include=10.77.21.0/24\n"
                    "export OMPI_MCA_oob_tcp_if_include=10.77.21.0/24\n"
                    "mpirun --allow-run-as-root --bind-to none " +
                        e2e::bin("tuner") + " --algo pso --controller astsmc --scenario " +
                        e2e::source_path("data/scenarios/hardware-robust.json") +
                        " --threads 1 --json --history " + dir + "/many.csv > " + dir +
                        "/many.json\n"
                        "echo $? > " +
                        dir + "/rc.tmp && mv " + dir + "/rc.tmp " + dir + "/rc\n");
    const auto t0 = std::chrono::steady_clock::now();
    const auto submitted = e2e::run(
        env("TUNER_HOSTS_ON"),
        {"node-a", "sbatch", "--parsable", "-o", dir + "/slurm.out", "-D", dir, script}, 30);
    ASSERT_EQ(submitted.exit_code, 0) << submitted.err;
    while (!e2e::exists(dir + "/rc") && seconds_since(t0) < e2e::scaled_timeout(90))
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    ASSERT_TRUE(e2e::exists(dir + "/rc"))
        << "job " << submitted.out << " did not end: " << e2e::read_file(dir + "/slurm.out");
    std::printf("[ info ] sbatch to the end of the job: %.1f s\n", seconds_since(t0));
    EXPECT_EQ(e2e::read_file(dir + "/rc"), "0\n") << e2e::read_file(dir + "/slurm.out");
    const auto one = e2e::run("tuner", robust_pso({"--json", "--history", dir + "/one.csv"}));
    ASSERT_EQ(one.exit_code, 0) << one.err;
    expect_same_tuning(one.out, e2e::read_file(dir + "/one.csv"),
                       e2e::read_file(dir + "/many.json"), e2e::read_file(dir + "/many.csv"));
}
