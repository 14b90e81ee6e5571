#pragma once
// Batched rollouts, zoh or continuous (docs/model.md §5): (gain vector, simulated plant) jobs
// stepped in lockstep, W at a time, by the vector units. The kernel is `rollout`'s own
// (core/rollout_kernel.hpp) at width W, so each job's result is bit-identical to `rollout` of the
// same pair, whatever its position in the batch and whatever the other lanes do.
#include <atomic>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "core/simulator.hpp"

namespace pendulum {

// The instruction sets the batched kernel is built for.
enum class SimdTarget { generic, avx2, avx512 };

std::string_view simd_target_name(SimdTarget target);

// The targets this build has and this CPU runs, generic first.
const std::vector<SimdTarget>& available_simd_targets();

// The fastest available target (AVX2 when the CPU has it).
SimdTarget default_simd_target();

// Lanes per kernel call on `target`: group jobs in multiples of it.
int batch_width(SimdTarget target = default_simd_target());

struct RolloutJob {
    std::span<const double> gains;
    const PlantParams* plant;  // the simulated plant
};

// results[i] = rollout(scenario, controller, jobs[i].gains, *jobs[i].plant), except that only the
// `wanted` metrics are summed (the others are left 0, or null): a cost needs only its own
// (cost_metrics), and the rest is a third of the work. Runs the jobs in groups of
// batch_width(target), padding the last group with copies of its last job (their results are
// dropped). Serial: callers parallelise over groups.
// Early stop for rollout_batch (docs/optimisation.md §9): job i is a rollout of gain vector
// vector[i] (a vector's jobs consecutive, in plant order); the vector's jobs are abandoned (their
// results marked abandoned_at ≥ 0, no metrics) once its cost so far, aggregated as the scenario
// aggregates it, is ≥ threshold[i], checked every cost.every samples. The caller vouches that the
// cost is monotone (every term a never-decreasing metric with weight ≥ 0) and that each threshold
// is ≤ the value a diverged vector gets.
struct BatchEarlyStop {
    EarlyStop cost;  // every, terms, weights, aggregate, plants; first and threshold set per group
    std::span<const std::size_t> vector;  // per job
    std::span<const double> threshold;    // per job, that of its vector; +inf: never abandoned
};

void rollout_batch(const Scenario& scenario, ControllerKind controller,
                   std::span<const RolloutJob> jobs, std::span<RolloutResult> results,
                   SimdTarget target = default_simd_target(), MetricMask wanted = kEveryMetric,
                   const BatchEarlyStop* early = nullptr);

// rollout_batch with early stop, merging the still-running lanes across groups (zoh only; docs/
// optimisation.md §9): the jobs start in groups of batch_width(target) in their order, every
// group at the same sample; after every chunk of checks (one after a chunk in which a lane
// ended, else twice the last, at most `chunk_checks`) the finished lanes leave their groups, and
// while fewer groups could hold the running ones, the emptiest group's vectors move into the
// others' free lanes. A vector's jobs (consecutive, at most batch_width of them) stay side by side
// in one group, so its bound is aggregated as rollout_batch aggregates it, over all its plants, and
// each job's result is the bits rollout_batch gives it: a lane's whole state moves with it, and the
// kernel is lane-agnostic. Serial; returns false, with `results` incomplete, once *cancel is set
// (checked between chunks; nullptr: never).
// Lets the shards of one batch (rollout_batch_merged called on several threads at once, one
// MergeShare for all) hand work to a shard that has run out of its own: while one waits, a shard
// with two groups or more gives it the group with the most running lanes, which it runs on its
// own to the end (no result depends on where a group runs). A shard with no work left waits,
// yielding, while some shard still has two groups or more; one that has not started yet when the
// others end runs alone.
class MergeShare {
  public:
    MergeShare();
    ~MergeShare();
    MergeShare(const MergeShare&) = delete;
    MergeShare& operator=(const MergeShare&) = delete;
    // Groups handed from one shard to another so far.
    std::size_t groups_handed() const;
    struct Impl;
    Impl& impl() { return *impl_; }

  private:
    std::unique_ptr<Impl> impl_;
};

bool rollout_batch_merged(const Scenario& scenario, ControllerKind controller,
                          std::span<const RolloutJob> jobs, std::span<RolloutResult> results,
                          const BatchEarlyStop& early, int chunk_checks = 1,
                          SimdTarget target = default_simd_target(),
                          MetricMask wanted = kEveryMetric,
                          const std::atomic<bool>* cancel = nullptr, MergeShare* share = nullptr);

}  // namespace pendulum
