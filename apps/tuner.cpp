// tuner: tune a controller's gains on a scenario with one optimiser (docs/cli.md §3).
#include <fmt/format.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/check/check_cli.hpp"
#include "apps/cli/tuner_options.hpp"
#include "apps/common/app_common.hpp"
#include "apps/export/c_export.hpp"
#include "apps/export/export_cli.hpp"
#include "apps/mpi/mpi_support.hpp"
#include "apps/pareto/pareto_cli.hpp"
#include "apps/reproduce/reproduce.hpp"
#include "apps/service/serve_cli.hpp"
#include "apps/tuning/ioh.hpp"
#include "apps/tuning/tuning.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "optimizers/history.hpp"

using namespace pendulum;
using namespace pendulum::app;

namespace {

// A one-line progress display on stderr, only when stderr is a terminal.
class ProgressLine {
  public:
    ProgressLine(std::uint64_t max_evals)
        : enabled_(::isatty(STDERR_FILENO) != 0), max_evals_(max_evals) {}
    void update(const opt::HistoryRow& row) {
        if (!enabled_) return;
        if (row.wall_time_s - last_ < 0.1 && row.evaluations < max_evals_) return;  // ≤ 10 Hz
        last_ = row.wall_time_s;
        const double frac =
            max_evals_ ? static_cast<double>(row.evaluations) / static_cast<double>(max_evals_)
                       : 0.0;
        const double eta = frac > 0 ? row.wall_time_s * (1 - frac) / frac : 0.0;
        std::fprintf(
            stderr,
            "\r  iteration %llu  evaluations %llu/%llu  best %.6g  elapsed %.1fs  ETA %.1fs   ",
            static_cast<unsigned long long>(row.iteration),
            static_cast<unsigned long long>(row.evaluations),
            static_cast<unsigned long long>(max_evals_), row.best_cost, row.wall_time_s, eta);
        std::fflush(stderr);
        shown_ = true;
    }
    void finish() {
        if (shown_) std::fputs("\n", stderr);
    }

  private:
    bool enabled_;
    std::uint64_t max_evals_;
    double last_ = -1;
    bool shown_ = false;
};

// IOHprofiler's format (apps/tuning/ioh.hpp): the run as function 1 of a one-run folder.
// The scenario's name reaches file names only through file_name_part: "a/../b" stays in `dir`.
void write_ioh(const std::string& dir, const TuneRequest& req, const opt::Result& r,
               bool every_evaluation) {
    IohFunction fn;
    fn.id = 1;
    fn.name = req.scenario.name + "_" + std::string(controller_name(req.controller));
    fn.comment = fmt::format("{} on {} ({})", controller_name(req.controller), req.scenario.name,
                             req.scenario_path);
    fn.runs = {&r};
    write_ioh_folder(dir, "pendulum-tuner", r.algorithm, fmt::format("seed {}", req.seed), {fn},
                     every_evaluation);
}

void print_algorithms() {
    for (const auto& a : opt::list_algorithms())
        std::printf("%-28s %s\n", a.name.c_str(), a.summary.c_str());
}

std::string human_summary(const TuneRequest& req, const TuneOutcome& out,
                          const std::optional<std::string>& history) {
    const auto& r = out.result;
    std::string s;
    s += fmt::format(
        "algorithm   {} (seed {}, {} thread(s))\n", r.algorithm, req.seed,
        req.threads > 0 ? req.threads : static_cast<int>(tbb::info::default_concurrency()));
    s += fmt::format("problem     {} on {} ({})\n", controller_name(req.controller),
                     req.scenario.name, req.scenario_path);
    const TuningBox box = tuning_box(req);
    const auto& names = controller_info(req.controller).gain_names;
    s += "box        ";
    for (std::size_t i = 0; i < names.size() && i < box.lower.size(); ++i)
        s += fmt::format(" {} [{:g}, {:g}]", names[i], box.lower[i], box.upper[i]);
    s += "\n";
    if (r.best_x.empty()) return s + "no evaluation was made\n";
    s += fmt::format("best gains  {}\n", format_gains(req.controller, r.best_x));
    if (const auto at = gains_at_bound(names, r.best_x, box); !at.empty()) {
        s += fmt::format("at bound    {}: the box stopped the search there", fmt::join(at, " "));
        if (const auto wider = widened_bounds(names, r.best_x, box); !wider.empty())
            s += fmt::format("; widen it, e.g. --bounds {}", wider);
        s += "\n";
    }
    s += fmt::format("            --gains {:.17g}", r.best_x[0]);
    for (std::size_t i = 1; i < r.best_x.size(); ++i) s += fmt::format(",{:.17g}", r.best_x[i]);
    s += "\n";
    if (!out.best.cost)
        s += "best cost   diverged (penalty 1e9): no stabilising gains found\n";
    else if (!std::isfinite(*out.best.cost))
        s += fmt::format(
            "best cost   {} without a divergence: the scenario's weights or reference overflow "
            "double "
            "precision (penalty 1e9)\n",
            *out.best.cost);
    else
        s += fmt::format("best cost   {:.10g}\n", *out.best.cost);
    if (const auto nominal = nominal_plant_cost(req.scenario, out))
        s += fmt::format(
            "nominal     {:.10g} on the nominal plant, which the cost leaves out (the {} of its "
            "{} plant variants); `tuner check` samples the plants between them\n",
            *nominal, req.scenario.aggregate == Aggregate::mean ? "mean" : "worst",
            req.scenario.plant_variants.size());
    // Work saved, both still counted as evaluations: repeated points answered from their first
    // evaluation (docs/optimisation.md §9a), and early stop (§9): evaluations that ended before
    // their last sample because they could no longer beat their threshold.
    std::string saved;
    if (r.reused > 0) saved = fmt::format("{} repeated points reused", r.reused);
    if (r.abandoned > 0)
        saved += fmt::format("{}{} stopped early, unable to beat their threshold",
                             saved.empty() ? "" : "; ", r.abandoned);
    s += fmt::format("evaluations {}{}, wall time {:.3f} s, stopped: {}\n", r.evaluations,
                     saved.empty() ? "" : " (" + saved + ")", r.wall_time_s,
                     opt::stop_reason_name(r.stop_reason));
    s += limits_text(out.limits, req.scenario);
    if (out.sensitivity) s += sensitivity_text(*out.sensitivity);
    if (history) s += fmt::format("history     {}\n", *history);
    if (out.best.metrics)
        s += "metrics of the best gains (nominal plant)\n" + metrics_table(*out.best.metrics);
    return s;
}

// The output flags' paths, checked before the run (rank 0's business: on a cluster the other
// ranks may not even see them).
void check_output_flags(const TunerOptions& o, const TuneRequest& req, const mpi::World& world) {
    if (!o.history_path.empty() && world.root()) check_output_flag("--history", o.history_path);
    if (!o.ioh_dir.empty() && world.root()) {
        try {
            std::filesystem::create_directories(o.ioh_dir);
            check_writable(o.ioh_dir + "/probe");
        } catch (const std::exception& e) {
            throw UsageError("--ioh", e.what());
        }
    }

    if (!o.export_c_dir.empty() && world.root()) {
        try {  // a continuous scenario cannot be exported: say so before the run
            exporter::generate_c(req.controller, controller_info(req.controller).example_gains,
                                 req.scenario);
        } catch (const InputError& e) {
            throw UsageError("--export-c", e.what());
        }
        exporter::check_export_dir("--export-c", o.export_c_dir);
    }
}

// Under mpirun, rank 0's objective: every batch spread over the ranks (`distributed` holds
// the evaluator for the run's length).
TuningHooks mpi_hooks(const mpi::World& world, mpi::Phases& phases,
                      std::unique_ptr<mpi::DistributedEvaluator>& distributed) {
    TuningHooks hooks;
    if (world.distributed()) {
        hooks.objective = [&world, &distributed](CostEngine& engine) -> opt::BatchObjective {
            distributed = std::make_unique<mpi::DistributedEvaluator>(engine, world, cancel_flag());
            // As run_tuning's own objective: a cancel abandons the batch (SIGINT/SIGTERM
            // stops rank 0's cost engine between rollout groups), and the run stops there.
            return [d = distributed.get()](std::span<const double> x, std::span<double> f) {
                try {
                    d->evaluate(x, f);
                } catch (const BatchCancelled&) {
                    throw opt::EvaluationCancelled();
                }
            };
        };
        hooks.after_search = [&distributed, &phases] {
            distributed->stop();
            phases.run_done();
        };
    }
    return hooks;
}

// The files of --history, --ioh and --export-c after the result is printed: every file that can
// be written is, and the failures are one WriteError naming each flag.
void write_outputs(const TunerOptions& o, const TuneRequest& req, const TuneOutcome& out) {
    std::vector<std::string> failures;
    if (!o.history_path.empty()) {
        try {
            write_output_flag("--history", o.history_path,
                              opt::history_for_path(out.result, o.history_path));
        } catch (const WriteError& e) {
            failures.push_back(e.what());
        }
    }
    if (!o.ioh_dir.empty()) {
        try {
            write_ioh(o.ioh_dir, req, out.result, o.ioh_all);
        } catch (const std::exception& e) {
            failures.push_back(std::string("--ioh: ") + e.what());
        }
    }
    if (!o.export_c_dir.empty() && !out.result.best_x.empty()) {
        try {
            exporter::export_c(o.export_c_dir, req.controller, out.result.best_x, req.scenario);
        } catch (const std::exception& e) {
            failures.push_back(std::string("--export-c: ") + e.what());
        }
    }
    if (!failures.empty()) throw WriteError("", fmt::format("{}", fmt::join(failures, "; ")));
}

// A tuning run (no subcommand): the request from the flags, the run, its result and files.
int run_tuning_command(const CLI::App& app, const TunerOptions& o, const mpi::World& world,
                       mpi::Phases& phases) {
    std::unique_ptr<opt::Optimizer> probe;
    TuneRequest req = tuner_request(app, o, &probe);
    const auto max_evals = req.budget.max_evals;
    check_output_flags(o, req, world);

    if (mpi::fault_injected(world, "setup"))
        throw UsageError("--scenario", "injected fault (TUNER_MPI_FAULT) in this rank's set-up");
    if (const int failed = phases.setup_done()) return failed;  // another rank printed why

    install_cancel_handlers();
    if (!world.root()) {
        // mpirun sends SIGINT/SIGTERM to every rank: this one goes on serving until rank 0,
        // which stops at its next iteration, releases it.
        CostEngine engine(req.scenario, req.controller, req.threads);
        mpi::DistributedEvaluator(engine, world, cancel_flag()).serve();
        phases.run_done();
        return kExitOk;
    }
    std::unique_ptr<mpi::DistributedEvaluator> distributed;
    const TuningHooks hooks = mpi_hooks(world, phases, distributed);
    ProgressLine progress(
        max_evals.value_or(probe->default_max_evals(controller_info(req.controller).dimension())));
    spdlog::info("tuning {} on {} with {}", o.tune.controller, req.scenario.name, probe->name());
    TuneOutcome out = run_tuning(
        req, [&](const opt::HistoryRow& row) { progress.update(row); }, cancel_flag(),
        /*with_sensitivity=*/cancel_signal() == 0, hooks);
    phases.run_done();
    progress.finish();
    if (out.result.evaluations == 0 && cancel_signal() == 0)
        throw std::runtime_error("no evaluation was made (is --time-limit too short?)");

    // The result is printed first: a late write failure (a full disk) must not throw away
    // the run. Then the files; a failure names the flag and the file and exits 1, and every
    // file that could be written is kept.
    std::optional<std::string> written;
    if (!o.history_path.empty()) written = o.history_path;
    if (o.json)
        std::puts(tune_result_json(req, out, written).dump(2).c_str());
    else
        std::fputs(human_summary(req, out, written).c_str(), stdout);
    flush_stdout();
    write_outputs(o, req, out);
    return signal_exit_code(kExitOk);
}

#ifndef TUNER_WITH_SERVICE
// `tuner` itself does not link the service's libraries (cpp-httplib with OpenSSL, brotli and
// zlib; SQLite): loading them took about 10 ms of every start, a sixth of a tuning run. It parses
// the service's subcommands like the others (apps/service/serve_options.cpp) and hands a parsed
// one over to `tuner-service`, the same program built with the service, from the same folder:
// exec, so the same process (pid, signals, standard streams) runs it with the same arguments.
[[noreturn]] void run_service_program(const std::vector<std::string>& args,
                                      const std::string& command) {
    std::error_code ec;
    const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
    const std::filesystem::path program =
        (ec ? std::filesystem::path(args.front()).parent_path() : self.parent_path()) /
        "tuner-service";
    std::vector<char*> argv;
    for (const auto& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    std::fflush(nullptr);
    ::execv(program.c_str(), argv.data());
    const int err = errno;
    throw std::runtime_error(
        fmt::format("{}: cannot run {} (the service's program, installed "
                    "beside tuner): {}",
                    command, program.string(), std::strerror(err)));
}
#endif

}  // namespace

int main(int argc, char** argv) {
    [[maybe_unused]] const std::vector<std::string> args(argv,
                                                         argv + argc);  // before MPI edits argv
    CLI::App app{"Tune controller gains by optimisation (PSO, NLopt) on a pendulum scenario."};
    TunerOptions o;
    add_tuner_options(app, o);
    const ReproduceOptions& repro = o.repro;
    CLI::App* const reproduce = o.reproduce;

    // The tuning service: `tuner serve` and its clients `submit`, `status`, `fetch`
    // (apps/service/serve*.cpp).
    const auto service = serve::add_service_commands(app);
    // `tuner export`: a controller with its gains as C for the rig (apps/export/).
    const auto export_command = exporter::add_export_command(app);
    // `tuner check`: a gain vector on every plant variant and a Monte Carlo (apps/check).
    check::CheckOptions check_options;
    check::add_check_command(app, check_options);
    // `tuner pareto`: the trade-off of two metrics as a non-dominated set (apps/pareto).
    pareto::ParetoOptions pareto_options;
    pareto::add_pareto_command(app, pareto_options);

    // Under mpirun (MPI build): rank 0 tunes, the others evaluate their share of every batch.
    const mpi::World world = mpi::init(&argc, &argv);
    mpi::Phases phases(world, "tuner");
    init_logging("tuner");
    const int rc = run_guarded("tuner", app, argc, argv, [&]() -> int {
        set_log_level(o.log_level);
        if (world.distributed() && (o.list_algos || o.list_controllers ||
                                    !app.get_subcommands().empty()))  // the parsed ones
            throw UsageError("mpirun",
                             "only a tuning run is spread over MPI ranks; run --list-algos, "
                             "--list-controllers, reproduce and "
                             "the service as one process");
        if (o.list_algos) {
            print_algorithms();
            return kExitOk;
        }
        if (o.list_controllers) {
            std::fputs(controllers_listing().c_str(), stdout);
            return kExitOk;
        }
#ifdef TUNER_WITH_SERVICE
        if (const auto rc = serve::run_service_command(*service)) return *rc;
#else
        for (const CLI::App* sub : {service->serve, service->submit, service->status, service->fetch})
            if (sub->parsed()) run_service_program(args, sub->get_name());
#endif
        if (const auto rc = exporter::run_export_command(*export_command)) return *rc;
        if (check_options.command->parsed()) {
            install_cancel_handlers();
            return signal_exit_code(check::run_check_command(check_options, cancel_flag()));
        }
        if (pareto_options.command->parsed()) {
            install_cancel_handlers();
            return signal_exit_code(pareto::run_pareto_command(pareto_options, cancel_flag()));
        }
        if (reproduce->parsed()) {
            install_cancel_handlers();
            return signal_exit_code(run_reproduce(repro, cancel_flag()));
        }
        return run_tuning_command(app, o, world, phases);
    });
    return mpi::finalize(rc);
}
