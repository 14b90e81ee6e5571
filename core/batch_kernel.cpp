// One width of the rollout kernel for one instruction set: this file is compiled once per
// target, PENDULUM_SIMD_TARGET naming it (generic: the default; avx2: with -mavx2, and never
// -mfma, docs/model.md §9.1; avx512: with -mavx512f -mavx512dq). It includes no header that
// declares inline code outside the target's namespace, but for libstdc++'s std::experimental::simd,
// which is built to be compiled for several targets in one program (core/lanes.hpp explains).
#include "core/batch_kernel.hpp"

#include "core/lanes_simd.hpp"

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
using L = simd::Lanes<kWidth>;

void rollout_zoh(ControllerKind kind, const RolloutSetup& setup, const LaneSpec* lanes,
                 LaneOutcome* out) {
    switch (kind) {
        case ControllerKind::smc:
            return simd::rollout_zoh<L, ControllerKind::smc>(setup, lanes, out);
        case ControllerKind::stsmc:
            return simd::rollout_zoh<L, ControllerKind::stsmc>(setup, lanes, out);
        case ControllerKind::astsmc:
            return simd::rollout_zoh<L, ControllerKind::astsmc>(setup, lanes, out);
    }
}

}  // namespace

BatchKernel PENDULUM_CAT(batch_kernel_, PENDULUM_SIMD_TARGET)() { return {kWidth, &rollout_zoh}; }

}  // namespace pendulum
