#pragma once
// The option sets of simulate, tuner and compare, declared once. The programs and the
// command-line fuzzer (tests/fuzz/fuzz_cli.cpp) parse with these same declarations and run the
// same checks after parsing, so what the fuzzer explores is what users type.
#include <CLI/CLI.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "apps/reproduce.hpp"
#include "apps/suite.hpp"
#include "apps/tuning.hpp"
#include "core/controller.hpp"

namespace pendulum::app {

// check_writable(path), its InputError turned into a UsageError naming the flag.
void check_output_flag(const std::string& flag, const std::string& path);

// ---- simulate
struct SimulateOptions {
    std::string controller, gains, scenario_path, trajectory_path, log_level = "warn";
    bool json = false;
};
void add_simulate_options(CLI::App& app, SimulateOptions& o);

struct SimulateInputs {
    ControllerKind controller;
    std::vector<double> gains;
};
// The checks after parsing, in simulate's order, except loading the scenario (the caller's,
// between the gains and the trajectory path).
SimulateInputs parse_simulate_flags(const CLI::App& app, const SimulateOptions& o);
void check_simulate_outputs(const SimulateOptions& o);

// ---- tuner
struct TunerOptions {
    TuneFlags tune;  // --algo, --controller, --scenario, --seed, --threads and the budget flags
    std::string history_path, bounds_text, ioh_dir, log_level = "warn";
    bool json = false, list_algos = false;
    ReproduceOptions repro;
    CLI::App* reproduce = nullptr;  // the `reproduce` subcommand
};
// Declares tuner's options and its `reproduce` subcommand (not the service's subcommands).
void add_tuner_options(CLI::App& app, TunerOptions& o);
// build_tune_request, the --history and --bounds checks and the algorithm probe, in tuner's
// order. Output paths are checked by the caller (on an MPI cluster, only rank 0 does).
TuneRequest tuner_request(const CLI::App& app, const TunerOptions& o,
                          std::unique_ptr<opt::Optimizer>* probe);

// ---- compare
struct CompareOptions {
    std::string suite_path, out_dir = "compare-out", baseline, write_baseline, log_level = "warn";
    int threads = 0;
    std::optional<double> time_limit, tolerance;
    // Signed on purpose (as in tuner): CLI11 would wrap "-1" into an unsigned 2^64 - 1.
    std::optional<std::int64_t> seeds, max_evals;
    bool quiet = false;
};
void add_compare_options(CLI::App& app, CompareOptions& o);
// Checks the overriding flags and applies them to the suite (seeds become 1..N).
void apply_compare_overrides(const CompareOptions& o, Suite& suite);

}  // namespace pendulum::app
