#pragma once
// The narrow entry point of the pagmo2 plug-in (tuner_pagmo.so, plugin/): everything that
// includes pagmo's headers lives there, loaded with dlopen the first time a pagmo:NAME optimiser
// is made or `tuner pareto` runs (optimizers/pagmo_loader.hpp), so that a program which uses no
// pagmo method does not pay for libpagmo's static initialisation at start-up (README: start-up).
//
// The plug-in calls no project code: what it needs from the caller (evaluate a batch, should the
// run stop, how much budget is left) comes as the function pointers of a host table, and it
// answers with a status and a message, never with an exception across the boundary. So it links
// only pagmo and fmt, holds no copy of the project's libraries (and of their state), needs no
// symbol exported from the programs, and works the same from a program, the Python module or a
// consumer project.
//
// Versioned: the table starts with kAbi and the build id of the build that made it; the loader
// refuses a plug-in whose two differ from its own.
#include <cstddef>
#include <cstdint>

namespace opt::pagmo_plugin {

inline constexpr std::uint32_t kAbi = 1;
inline constexpr const char* kEntryName = "tuner_pagmo_plugin";

// What a call returns.
enum Status : int {
    done = 0,        // finished (or stopped by a rule of the host's session)
    host_threw = 1,  // a host callback threw: the host rethrows what it kept
    failed = 2,      // the plug-in failed: `message` says why
};

// One run of a single-objective pagmo method (the pagmo:NAME optimisers).
struct SingleHost {
    void* self;
    // Evaluates `count` points (row-major, `dim` each) into f; returns how many were evaluated
    // (fewer: the budget or a stopping rule cut the batch), or SIZE_MAX if the objective threw.
    std::size_t (*evaluate)(void* self, const double* x, std::size_t count, double* f);
    bool (*should_stop)(void* self);
    std::uint64_t (*remaining)(void* self);
};

enum Drive : int { generational = 0, whole_batched = 1, whole_sequential = 2 };

struct SingleRun {
    const char* algorithm;  // pagmo's short name, e.g. "cmaes"
    int drive;              // Drive
    std::size_t population, dim;
    const double *lower, *upper;
    const double* x0;  // nullptr: none
    std::uint64_t seed;
};

// One `tuner pareto` search (NSGA-II or MOEA/D) after its initial population was evaluated.
struct ParetoHost {
    void* self;
    // Evaluates `count` points into f (two objectives each); 0: done, 1: cancelled (the search
    // stops with what it has), 2: threw (the host keeps the exception).
    int (*evaluate)(void* self, const double* x, std::size_t count, double* f);
    // Before generation g (from 0): 0 to go on, else the stop reason the host will report.
    int (*before_generation)(void* self, std::uint64_t g);
};

struct ParetoRun {
    const char* algorithm;  // "nsga2" or "moead"
    std::size_t population, dim;
    const double *lower, *upper;
    const double *x, *f;  // the initial population (population × dim) and its objectives (× 2)
    std::uint64_t generations;
    unsigned seed;
};

struct ParetoOutcome {
    std::uint64_t generations;  // completed
    int stopped;                // 0: all generations; else what before_generation returned, or
                                // -1: a cancelled evaluation within a generation
};

struct Api {
    std::uint32_t abi;     // kAbi of the plug-in's build; the rest is valid only if it matches
    const char* build_id;  // the build that made it (TUNER_PLUGIN_BUILD_ID)
    int (*run_single)(const SingleRun* run, const SingleHost* host, char* message,
                      std::size_t message_size);
    int (*run_pareto)(const ParetoRun* run, const ParetoHost* host, ParetoOutcome* outcome,
                      char* message, std::size_t message_size);
};

}  // namespace opt::pagmo_plugin

// The plug-in's one exported symbol (kEntryName).
extern "C" const opt::pagmo_plugin::Api* tuner_pagmo_plugin();
