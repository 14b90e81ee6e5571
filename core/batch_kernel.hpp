#pragma once
// The batched rollout kernel's entry points, one per instruction set: core/batch_kernel.cpp is
// compiled once for baseline x86-64 and, where the compiler can, once more with -mavx2
// (core/CMakeLists.txt). core/batch_rollout.cpp picks one at run time.
#include "core/rollout_kernel.hpp"

namespace pendulum {

struct BatchKernel {
    int width;  // lanes per call
    // Rolls out exactly `width` lanes in zoh mode (docs/model.md §5.2); out[i] for lanes[i].
    void (*rollout_zoh)(ControllerKind kind, const RolloutSetup& setup, const LaneSpec* lanes,
                        LaneOutcome* out);
};

BatchKernel batch_kernel_generic();  // baseline x86-64 (SSE2), or whatever the compiler targets
BatchKernel batch_kernel_avx2();     // defined only when PENDULUM_HAVE_AVX2_KERNEL
BatchKernel batch_kernel_avx512();   // defined only when PENDULUM_HAVE_AVX512_KERNEL

}  // namespace pendulum
