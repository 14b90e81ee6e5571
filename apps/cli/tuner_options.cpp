#include "apps/cli/tuner_options.hpp"

#include <fmt/format.h>

#include "apps/common/app_common.hpp"
#include "apps/common/job_fields.hpp"

namespace pendulum::app {

void add_tuner_options(CLI::App& app, TunerOptions& o) {
    TuneFields& t = o.tune;
    if (t.scenario_path.empty()) t.scenario_path = "paper-nominal";
    app.add_option(job_flag("algo"), t.algo, "optimiser name; see --list-algos")
        ->capture_default_str();
    app.add_option(job_flag("controller"), t.controller,
                   controller_names_text() + " (required; see --list-controllers)");
    app.add_option(job_flag("scenario"), t.scenario_path,
                   "a shipped scenario's name (e.g. hardware-robust) or a scenario JSON file")
        ->capture_default_str();
    // Signed on purpose: CLI11 would wrap "-5" into an unsigned 2^64 - 5.
    app.add_option(job_flag("seed"), t.seed, "random seed (0 to 2^63 - 1)")
        ->capture_default_str()
        ->check(whole_number());
    app.add_option(job_flag("threads"), t.threads, "worker threads (0: all cores)")
        ->capture_default_str()
        ->check(whole_number());
    app.add_option(job_flag("max_evals"), t.max_evals,
                   fmt::format("evaluation budget (default: the algorithm's own, {} for the "
                               "paper's PSO)",
                               opt::kPaperBudget))
        ->check(whole_number(/*saturate=*/true));
    app.add_option(job_flag("time_limit"), t.time_limit,
                   "seconds after which no new evaluation starts");
    app.add_option(job_flag("target"), t.target, "stop at the first cost at or below this");
    app.add_option(job_flag("swarm"), t.swarm, "PSO swarm size (default 30)")
        ->check(whole_number());
    app.add_option(job_flag("iterations"), t.iterations,
                   "PSO iterations (default: max-evals / swarm, else 100)")
        ->check(whole_number());
    app.add_flag_callback(
        "--no-early-stop", [&t] { t.early_stop = false; },
        "run every evaluation to its end (same result; docs/optimisation.md section 9)");
    app.add_flag_callback(
        "--no-reuse", [&t] { t.reuse = false; },
        "evaluate repeated points again instead of reusing their first evaluation (same "
        "result; docs/optimisation.md section 9a)");
    app.add_option(job_flag("bounds"), o.bounds_text,
                   "override the tuning box, e.g. c=1:10,k1=0.1:20");
    app.add_option("--history", o.history_path,
                   "write the convergence history (CSV, or JSON for *.json)");
    app.add_flag("--json", o.json, "print one JSON object (docs/cli.md §3)");
    app.add_flag("--list-algos", o.list_algos, "list the optimiser names and exit");
    app.add_flag("--list-controllers", o.list_controllers,
                 "list the controllers, their gains and default boxes, and exit");
    add_log_level(app, o.log_level);
    app.add_option("--ioh", o.ioh_dir,
                   "also write the run in IOHprofiler's format into this folder (for IOHanalyzer): "
                   "rows at each improvement");
    app.add_flag("--ioh-all", o.ioh_all,
                 "with --ioh: a row at every evaluation, each with its own exact cost");

    app.add_option("--export-c", o.export_c_dir,
                   "also write the best gains as C99 for the rig into this folder (tuner export)");

    ReproduceOptions& r = o.repro;
    o.reproduce = app.add_subcommand(
        "reproduce", "regenerate the paper's Tables 3-5 and Figures 3-12 beside our results");
    o.reproduce->add_option("--out", r.out_dir, "output folder")->capture_default_str();
    o.reproduce->add_option("--seeds", r.seeds, "PSO seeds per problem (at most 1000)")
        ->capture_default_str()
        ->check(whole_number())
        ->check(CLI::Range(1, 1000));
    o.reproduce->add_option("--max-evals", r.max_evals, "evaluations per run")
        ->capture_default_str()
        ->check(CLI::PositiveNumber);
    o.reproduce->add_option("--threads", r.threads, "runs at once (0: all cores)")
        ->capture_default_str()
        ->check(CLI::Range(0, kMaxThreads));
    o.reproduce->add_flag("--quiet", r.quiet, "print only the report's path");
    reject_empty_values(app);
}

TuneRequest tuner_request(const CLI::App& app, const TunerOptions& o,
                          std::unique_ptr<opt::Optimizer>* probe) {
    TuneRequest req = build_tune_request(o.tune);
    if (app.count("--history") && o.history_path.empty())
        throw UsageError("--history", "empty path");
    apply_bounds_flag("--bounds", o.bounds_text, req.controller, req.lower, req.upper);
    if (o.ioh_all && o.ioh_dir.empty()) throw UsageError("--ioh-all", "needs --ioh DIR");
    req.record_evaluations = o.ioh_all;
    std::unique_ptr<opt::Optimizer> p = probe_algorithm(req);
    if (probe) *probe = std::move(p);
    return req;
}

}  // namespace pendulum::app
