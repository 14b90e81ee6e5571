#include "apps/cli_options.hpp"

#include <fmt/format.h>

#include "apps/app_common.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"

namespace pendulum::app {

void check_output_flag(const std::string& flag, const std::string& path) {
    try {
        check_writable(path);
    } catch (const InputError& e) {
        throw UsageError(flag, e.what());
    }
}

namespace {
void add_log_level(CLI::App& app, std::string& level) {
    app.add_option("--log-level", level, "trace, debug, info, warn, error, off")
        ->capture_default_str();
}
}  // namespace

// ---- simulate

void add_simulate_options(CLI::App& app, SimulateOptions& o) {
    if (o.scenario_path.empty()) o.scenario_path = default_scenario_path();
    // Required, but checked after parsing: CLI11 checks requirements before unknown flags, and a
    // typo (--controler) deserves its own message.
    app.add_option("--controller", o.controller, "smc, stsmc or astsmc (required)");
    app.add_option("--gains", o.gains,
                   "comma-separated gains in SPEC §2 order, e.g. 6.8089,4.9999,3.7992 (required)");
    app.add_option("--scenario", o.scenario_path, "scenario JSON file")->capture_default_str();
    app.add_flag("--json", o.json, "print one JSON object (SPEC §7)");
    app.add_option("--trajectory", o.trajectory_path,
                   "write the nominal plant's trajectory as CSV "
                   "(t,theta,omega,theta_ref,error,u,s,z,phihat,phi)");
    add_log_level(app, o.log_level);
}

SimulateInputs parse_simulate_flags(const CLI::App& app, const SimulateOptions& o) {
    if (o.controller.empty())
        throw UsageError("--controller", "is required (smc, stsmc or astsmc)");
    if (o.gains.empty())
        throw UsageError("--gains", "is required, e.g. --gains 6.8089,4.9999,3.7992");
    if (app.count("--trajectory") && o.trajectory_path.empty())
        throw UsageError("--trajectory", "empty path");
    SimulateInputs in;
    in.controller = parse_controller_flag("--controller", o.controller);
    in.gains = parse_gains_flag("--gains", o.gains, in.controller);
    return in;
}

void check_simulate_outputs(const SimulateOptions& o) {
    if (!o.trajectory_path.empty()) check_output_flag("--trajectory", o.trajectory_path);
}

// ---- tuner

void add_tuner_options(CLI::App& app, TunerOptions& o) {
    TuneFlags& t = o.tune;
    if (t.scenario_path.empty()) t.scenario_path = default_scenario_path();
    app.add_option("--algo", t.algo, "optimiser name; see --list-algos")->capture_default_str();
    app.add_option("--controller", t.controller, "smc, stsmc or astsmc (required)");
    app.add_option("--scenario", t.scenario_path, "scenario JSON file")->capture_default_str();
    // Signed on purpose: CLI11 would wrap "-5" into an unsigned 2^64 - 5.
    app.add_option("--seed", t.seed, "random seed")->capture_default_str();
    app.add_option("--threads", t.threads, "worker threads (0: all cores)")->capture_default_str();
    app.add_option("--max-evals", t.max_evals,
                   "evaluation budget (default: the algorithm's own, 3000 for the paper's PSO)");
    app.add_option("--time-limit", t.time_limit, "seconds after which no new evaluation starts");
    app.add_option("--target", t.target, "stop at the first cost at or below this");
    app.add_option("--swarm", t.swarm, "PSO swarm size (default 30)");
    app.add_option("--iterations", t.iterations,
                   "PSO iterations (default: max-evals / swarm, else 100)");
    app.add_option("--bounds", o.bounds_text, "override the tuning box, e.g. c=1:10,k1=0.1:20");
    app.add_option("--history", o.history_path,
                   "write the convergence history (CSV, or JSON for *.json)");
    app.add_flag("--json", o.json, "print one JSON object (SPEC §7)");
    app.add_flag("--list-algos", o.list_algos, "list the optimiser names and exit");
    add_log_level(app, o.log_level);
    app.add_option("--ioh", o.ioh_dir,
                   "also write the run in IOHprofiler's format into this folder (for IOHanalyzer)");

    ReproduceOptions& r = o.repro;
    o.reproduce = app.add_subcommand(
        "reproduce", "regenerate the paper's Tables 3-5 and Figures 3-12 beside our results");
    o.reproduce->add_option("--out", r.out_dir, "output folder")->capture_default_str();
    o.reproduce->add_option("--seeds", r.seeds, "PSO seeds per problem")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    o.reproduce->add_option("--max-evals", r.max_evals, "evaluations per run")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    o.reproduce->add_option("--threads", r.threads, "runs at once (0: all cores)")
        ->capture_default_str()
        ->check(CLI::Range(0, 4096));
    o.reproduce->add_flag("--quiet", r.quiet, "print only the report's path");
}

TuneRequest tuner_request(const CLI::App& app, const TunerOptions& o,
                          std::unique_ptr<opt::Optimizer>* probe) {
    TuneRequest req = build_tune_request(o.tune);
    if (app.count("--history") && o.history_path.empty())
        throw UsageError("--history", "empty path");
    apply_bounds_flag("--bounds", o.bounds_text, req.controller, req.lower, req.upper);
    std::unique_ptr<opt::Optimizer> p = probe_algorithm(req);
    if (probe) *probe = std::move(p);
    return req;
}

// ---- compare

void add_compare_options(CLI::App& app, CompareOptions& o) {
    app.add_option("--suite", o.suite_path, "suite JSON file (benchmarks/suites/*.json)")
        ->required();
    app.add_option("--out", o.out_dir, "output folder")->capture_default_str();
    app.add_option("--threads", o.threads, "runs at once (0: all cores)")
        ->capture_default_str()
        ->check(CLI::Range(0, 4096));
    app.add_option("--time-limit", o.time_limit, "override the suite's time limit (s)");
    app.add_option("--seeds", o.seeds, "override the suite's seeds with 1..N");
    app.add_option("--max-evals", o.max_evals, "override the suite's per-run budget");
    app.add_option("--baseline", o.baseline,
                   "fail (exit 4) when a median final cost is worse than this baseline's");
    app.add_option("--tolerance", o.tolerance,
                   "relative tolerance for --baseline (default: the baseline file's, else 0.05)");
    app.add_option("--write-baseline", o.write_baseline,
                   "record the medians of this run as a baseline file");
    app.add_flag("--quiet", o.quiet, "do not print the summary");
    add_log_level(app, o.log_level);
}

void apply_compare_overrides(const CompareOptions& o, Suite& suite) {
    if (o.time_limit) {
        if (!(*o.time_limit > 0)) throw UsageError("--time-limit", "must be > 0");
        suite.time_limit = o.time_limit;
    }
    if (o.seeds) {
        if (*o.seeds < 1)
            throw UsageError("--seeds", fmt::format("must be at least 1, got {}", *o.seeds));
        if (static_cast<std::uint64_t>(*o.seeds) > kMaxSuiteSeeds)
            throw UsageError("--seeds",
                             fmt::format("must be at most {}, got {}", kMaxSuiteSeeds, *o.seeds));
        suite.seeds.clear();
        for (std::uint64_t k = 1; k <= static_cast<std::uint64_t>(*o.seeds); ++k)
            suite.seeds.push_back(k);
    }
    if (o.max_evals) {
        if (*o.max_evals < 1)
            throw UsageError("--max-evals",
                             fmt::format("must be at least 1, got {}", *o.max_evals));
        suite.max_evals = static_cast<std::uint64_t>(*o.max_evals);
    }
    if (o.tolerance && !(*o.tolerance >= 0)) throw UsageError("--tolerance", "must be >= 0");
}

}  // namespace pendulum::app
