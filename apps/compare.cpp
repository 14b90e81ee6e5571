// compare: run an optimiser comparison suite over seeds and write a statistical report.
#include <atomic>
#include <cstdio>
#include <filesystem>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "apps/app_common.hpp"
#include "apps/mpi_support.hpp"
#include "apps/suite.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"

using namespace pendulum;
using namespace pendulum::app;

namespace {

// Exit codes of compare beyond the common 0/1/2:
constexpr int kExitSuiteTimeLimit = 3;  // the suite's time limit stopped runs (report still written)
constexpr int kExitBaseline = 4;        // a median is worse than the baseline allows

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"Compare optimisers over seeds on controller-tuning problems (a suite file), with statistics and plots."};
    std::string suite_path, out_dir = "compare-out", baseline, write_baseline, log_level = "warn";
    int threads = 0;
    std::optional<double> time_limit, tolerance;
    // Signed on purpose (as in tuner): CLI11 would wrap "-1" into an unsigned 2^64 - 1.
    std::optional<std::int64_t> seeds, max_evals;
    bool quiet = false;
    app.add_option("--suite", suite_path, "suite JSON file (benchmarks/suites/*.json)")->required();
    app.add_option("--out", out_dir, "output folder")->capture_default_str();
    app.add_option("--threads", threads, "runs at once (0: all cores)")->capture_default_str()->check(CLI::Range(0, 4096));
    app.add_option("--time-limit", time_limit, "override the suite's time limit (s)");
    app.add_option("--seeds", seeds, "override the suite's seeds with 1..N");
    app.add_option("--max-evals", max_evals, "override the suite's per-run budget");
    app.add_option("--baseline", baseline, "fail (exit 4) when a median final cost is worse than this baseline's");
    app.add_option("--tolerance", tolerance, "relative tolerance for --baseline (default: the baseline file's, else 0.05)");
    app.add_option("--write-baseline", write_baseline, "record the medians of this run as a baseline file");
    app.add_flag("--quiet", quiet, "do not print the summary");
    app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off")->capture_default_str();

    // Under mpirun (MPI build): the runs are dealt to the ranks; rank 0 writes the report.
    const mpi::World world = mpi::init(&argc, &argv);
    mpi::Phases phases(world, "compare");
    init_logging("compare");
    const int exit_code = run_guarded("compare", app, argc, argv, [&]() -> int {
        set_log_level(log_level);
        Suite suite;
        try {
            suite = load_suite(suite_path);
        } catch (const InputError& e) {
            throw UsageError("--suite", e.what());
        }
        if (time_limit) {
            if (!(*time_limit > 0)) throw UsageError("--time-limit", "must be > 0");
            suite.time_limit = time_limit;
        }
        if (seeds) {
            if (*seeds < 1) throw UsageError("--seeds", fmt::format("must be at least 1, got {}", *seeds));
            suite.seeds.clear();
            for (std::uint64_t k = 1; k <= static_cast<std::uint64_t>(*seeds); ++k) suite.seeds.push_back(k);
        }
        if (max_evals) {
            if (*max_evals < 1) throw UsageError("--max-evals", fmt::format("must be at least 1, got {}", *max_evals));
            suite.max_evals = static_cast<std::uint64_t>(*max_evals);
        }
        if (tolerance && !(*tolerance >= 0)) throw UsageError("--tolerance", "must be >= 0");
        if (!baseline.empty() && world.root()) {
            try {
                (void)read_text_file(baseline, "baseline file");
            } catch (const InputError& e) {
                throw UsageError("--baseline", e.what());
            }
        }
        if (!write_baseline.empty() && world.root()) {
            try {
                check_writable(write_baseline);
            } catch (const InputError& e) {
                throw UsageError("--write-baseline", e.what());
            }
        }
        if (world.root()) {
            try {
                std::filesystem::create_directories(out_dir);
                check_writable(out_dir + "/runs.csv");
            } catch (const std::exception& e) {
                throw UsageError("--out", e.what());
            }
        }

        if (mpi::fault_injected(world, "setup"))
            throw UsageError("--suite", "injected fault (TUNER_MPI_FAULT) in this rank's set-up");
        if (const int failed = phases.setup_done()) return failed;  // another rank printed why

        install_cancel_handlers();
        RunSharing sharing;
        if (world.distributed()) {
            sharing.owns = [&](std::size_t i) { return mpi::owns_run(world, i); };
            sharing.gather = [&](std::vector<RunRecord>& runs) { mpi::gather_runs(world, runs); };
        }
        const SuiteRun run = run_suite(suite, threads, cancel_flag(), !quiet && world.root(), sharing);
        phases.run_done();
        if (!world.root()) return kExitOk;
        const Summary summary = summarise(run);
        write_report(run, summary, out_dir);
        if (!quiet) std::fputs(summary.markdown.c_str(), stdout);
        std::printf("\nreport: %s/summary.md (%zu runs, %.1f s)\n", out_dir.c_str(), run.runs.size(), run.wall_time_s);

        if (!write_baseline.empty()) {
            write_file_atomically(write_baseline, baseline_json(run, tolerance.value_or(0.05)).dump(2) + "\n");
            std::printf("baseline written: %s\n", write_baseline.c_str());
        }
        int rc = kExitOk;
        if (!baseline.empty()) {
            const auto failures = check_baseline(run, baseline, tolerance);
            for (const auto& f : failures) std::fprintf(stderr, "compare: baseline: %s\n", f.c_str());
            if (failures.empty())
                std::printf("baseline %s: every median within tolerance\n", baseline.c_str());
            else
                rc = kExitBaseline;
        }
        std::fflush(stdout);
        if (cancel_signal() != 0) return signal_exit_code(rc);
        if (run.hit_time_limit) {
            std::fprintf(stderr, "compare: the suite's time limit (%.0f s) stopped runs; the report marks them\n",
                         suite.time_limit.value_or(0.0));
            return kExitSuiteTimeLimit;
        }
        return rc;
    });
    mpi::finalize();
    return exit_code;
}
