#pragma once
// Batched rollouts, zoh or continuous (docs/model.md §5): (gain vector, simulated plant) jobs
// stepped in lockstep, W at a time, by the vector units. The kernel is `rollout`'s own
// (core/rollout_kernel.hpp) at width W, so each job's result is bit-identical to `rollout` of the
// same pair, whatever its position in the batch and whatever the other lanes do.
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
void rollout_batch(const Scenario& scenario, ControllerKind controller,
                   std::span<const RolloutJob> jobs, std::span<RolloutResult> results,
                   SimdTarget target = default_simd_target(), MetricMask wanted = kEveryMetric);

}  // namespace pendulum
