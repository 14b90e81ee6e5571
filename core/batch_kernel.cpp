// One width of the rollout kernel for one instruction set: this file is compiled once per
// target, PENDULUM_SIMD_TARGET naming it (generic: the default; avx2: with -mavx2, and never
// -mfma, docs/model.md §9.1; avx512: with -mavx512f -mavx512dq). It includes no header that
// declares inline code outside the target's namespace, but for libstdc++'s std::experimental::simd,
// which is built to be compiled for several targets in one program (core/lanes.hpp explains).
#include "core/batch_kernel.hpp"

#include "core/lanes_simd.hpp"
#include "core/rollout_kernel.hpp"

#define PENDULUM_CAT_(a, b) a##b
#define PENDULUM_CAT(a, b) PENDULUM_CAT_(a, b)

namespace pendulum {

namespace {

// Eight lanes: two AVX2 registers or four SSE2 ones per value. A step is a long chain of
// dependent operations (through two sines and two divisions on its critical path), so four lanes
// leave the pipelines waiting on latency; measured on AVX2, eight are ~1.5x faster per lane than
// four, twelve ~5% faster than eight but they leave a 30-particle swarm unbalanced on two
// threads, and sixteen spill registers and are slower.
#ifndef PENDULUM_BATCH_WIDTH
#define PENDULUM_BATCH_WIDTH 8
#endif
constexpr int kWidth = PENDULUM_BATCH_WIDTH;
static_assert(kWidth >= 1 && kWidth <= kMaxBatchWidth, "PENDULUM_BATCH_WIDTH above kMaxBatchWidth");
using L = simd::Lanes<kWidth>;

// continuous mode's stage 1 before the loop over stages 2-4 (core/rollout_kernel.hpp) where a
// register holds 2 or 4 doubles (generic, AVX2): measured there 0-10% less time per particle-step
// than one loop over the four stages, depending on the law; with AVX-512's 32 registers of 8
// doubles the one loop is 2-9% faster (README, "Continuous mode beside zoh").
constexpr bool kPeelFirstStage = simd::kNativeWidth < 8;

// Every law of the registry, in both modes (and zoh with a sensor), from one template each.
void rollout(ControllerKind kind, const RolloutSetup& setup, const LaneSpec* lanes,
             LaneOutcome* out, double* ring, const EarlyStop* early) {
    simd::visit_law(kind, [&]<class Law>() {
        const simd::NoSampleObserver none;
        if (setup.continuous)
            simd::rollout_continuous<L, Law, kPeelFirstStage>(setup, lanes, out, none, early);
        else if (setup.sensed)
            simd::rollout_zoh<L, Law, true>(setup, lanes, out, ring, none, early);
        else
            simd::rollout_zoh<L, Law, false>(setup, lanes, out, nullptr, none, early);
    });
}

static_assert(simd::BasicMetricsAccumulator<L>::lane_values == kMetricLaneValues,
              "GroupState's metric columns do not match the accumulator");

void rollout_chunk(ControllerKind kind, const RolloutSetup& setup, GroupState& group,
                   std::int64_t k0, std::int64_t k1, const EarlyStop* early) {
    simd::visit_law(kind, [&]<class Law>() {
        static_assert(Law::states <= kMaxLawStates, "a law's x does not fit GroupState");
        if (setup.sensed)
            simd::rollout_zoh_chunk<L, Law, true>(setup, group, k0, k1, early);
        else
            simd::rollout_zoh_chunk<L, Law, false>(setup, group, k0, k1, early);
    });
}

}  // namespace

BatchKernel PENDULUM_CAT(batch_kernel_, PENDULUM_SIMD_TARGET)() {
    return {kWidth, &rollout, &rollout_chunk};
}

}  // namespace pendulum
