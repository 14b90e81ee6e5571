#pragma once
// The rollout kernel's plain inputs and outputs (core/rollout_kernel.hpp). They cross from the
// target-specific kernel code to the rest of the program, so they are plain aggregates: no default
// member initialisers, hence no constructor that a kernel translation unit could emit
// (core/lanes.hpp explains the multi-target rules). core/rollout_setup.hpp builds them from a
// Scenario.
#include <cstdint>

#include "core/metrics_accumulator.hpp"

namespace pendulum {

// Room for the gains of the widest law, per lane (the registry checks every law fits).
inline constexpr int kMaxGains = 6;
// Room for the signals a law shows in a trajectory (s, z, φ̂, ...).
inline constexpr int kMaxTrace = 4;
// Most samples a sensor may delay the measurement by (its ring buffer is 2·delay values a lane).
inline constexpr std::int64_t kMaxSensorDelay = 10'000;

// θd(t): a step holds `value`; a sine is offset + amplitude·sin(omega·t).
struct ReferenceTerm {
    bool is_step;
    double value, offset, amplitude, omega;  // omega = (2π)·F
};

// One entry of φ(t), active for t ≥ start: a step adds `value`, a sine amplitude·sin(omega·t).
struct DisturbanceTerm {
    bool is_step;
    double start, value, amplitude, omega;  // omega = (2π)·F
};

// What every lane of a rollout shares: the scenario, and the nominal plant the laws use.
struct RolloutSetup {
    double h;
    std::int64_t steps;  // N
    bool continuous;     // the law inside the RK4 ODE; else zoh
    double theta0, omega0, phihat0;
    ReferenceTerm reference;
    const DisturbanceTerm* disturbances;
    int disturbance_count;
    bool clip;
    double u_max;
    // The nominal plant, as the laws read it: its J and km, and the ratios they share.
    double J, km;
    double C_over_J, mdg_over_J, J_over_km;  // C/J, ((m·d)·g)/J, J/km
    // The sensor (zoh only): the law sees θ of sample k − delay, quantised to a multiple of
    // quantization (0: none), and θ̇ of sample k − delay. sensed = either is non-zero.
    bool sensed;
    double quantization;
    std::int64_t delay;
    MetricsSetup metrics;
};

// One lane: the gains, in the law's order, and the simulated plant.
struct LaneSpec {
    double gains[kMaxGains];  // unused entries 0
    double km, C, mdg, J;     // simulated plant; mdg = (m·d)·g
};

struct LaneOutcome {
    bool diverged;
    std::int64_t diverged_at;   // sample k at which the state left the finite box, −1 if not
    MetricSums sums;            // meaningful only when !diverged and not abandoned
    std::int64_t abandoned_at;  // sample k after which early stop abandoned the lane, −1 if not
};

// Lanes per kernel call at most (the widest kernel: AVX-512, 16 lanes, two zmm registers per
// value). Callers keep one group's lanes and results on the stack in arrays of this size; every
// kernel is checked against it at compile time (core/batch_kernel.cpp).
inline constexpr int kMaxBatchWidth = 16;
// One term per metric at most.
inline constexpr int kMaxCostTerms = 11;

// Early stop (docs/optimisation.md §9): every `every` samples the kernel computes each lane's cost
// so far, Σ weight·metric over the terms in the scenario's order (every term a running sum or
// maximum that never decreases, every weight ≥ 0), aggregates the lanes of one gain vector
// (lanes [first[i], ...) with the same first, in plant order) as the scenario does (the mean
// divides by `plants`, the vector's plant count; a plant in another group counts as 0), and
// abandons the vector's lanes once that lower bound of its final cost is ≥ its threshold, or one
// of them has diverged (the caller passes only thresholds ≤ what a diverged vector costs).
// first[i] < 0: a padding lane (its result is dropped), abandoned at the first check.
struct EarlyStop {
    std::int64_t every;
    int terms;
    Metric metric[kMaxCostTerms];
    double weight[kMaxCostTerms];
    bool mean;  // the aggregate over plants: mean, else max
    double plants;
    int first[kMaxBatchWidth];
    double threshold[kMaxBatchWidth];  // per lane, that of its gain vector; +inf: never
};

// Early stop's merging of still-running lanes across groups (docs/optimisation.md §9): a group's
// rollout state between two chunks of samples, one column per lane (structure of arrays, so the
// kernel loads and stores whole packs). Every lane of every group of a batch is at the same sample
// k, so time, reference and disturbance stay shared, and so do the metrics' sample counts. A lane's
// column is everything the zoh kernel keeps per lane: copied to another slot or group, the lane
// goes on with the same bits.
inline constexpr int kMaxLawStates = 3;       // the widest law's x (the registry checks)
inline constexpr int kMetricLaneValues = 16;  // BasicMetricsAccumulator's per-lane sums
struct GroupState {
    // the lane's LaneSpec, by field
    double gains[kMaxGains][kMaxBatchWidth];
    double km[kMaxBatchWidth], C[kMaxBatchWidth], mdg[kMaxBatchWidth], J[kMaxBatchWidth];
    // the state at sample k, before its divergence test
    double theta[kMaxBatchWidth], omega[kMaxBatchWidth];
    double x[kMaxLawStates][kMaxBatchWidth];
    double metrics[kMetricLaneValues][kMaxBatchWidth];
    std::int64_t steady_count, last_k;  // the metrics' shared counts (the same for every group)
    double* ring;  // the sensor's delay line: 2·delay·width doubles, when sensed with a delay
    // 1: padding, or a lane already done: treated as abandoned from the chunk's first sample
    double idle[kMaxBatchWidth];
    LaneOutcome out[kMaxBatchWidth];
    bool reached_end;  // the chunk ended at sample N (the lanes still running have their sums)
};

}  // namespace pendulum
