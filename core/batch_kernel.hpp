#pragma once
// The batched rollout kernel's entry points, one per instruction set: core/batch_kernel.cpp is
// compiled once for baseline x86-64 and, where the compiler can, once more with -mavx2 and once
// with -mavx512f -mavx512dq (core/CMakeLists.txt). core/batch_rollout.cpp picks one at run time.
#include "core/controller.hpp"
#include "core/kernel_types.hpp"

namespace pendulum {

struct BatchKernel {
    int width;  // lanes per call
    // Rolls out exactly `width` lanes of the law `kind`, in the setup's mode (docs/model.md §5);
    // out[i] for lanes[i]. A zoh setup with a sensor delay needs 2·delay·width doubles at `ring`.
    // early: abandon lanes as it says (nullptr: run every lane to its end).
    void (*rollout)(ControllerKind kind, const RolloutSetup& setup, const LaneSpec* lanes,
                    LaneOutcome* out, double* ring, const EarlyStop* early);
    // Early stop's merging (zoh only): runs `group`'s `width` lanes over samples k0 .. k1 − 1 (to
    // N at most, or until every lane is done), from the state it holds (the initial state when
    // k0 = 0), and leaves there the state at k1 and each lane's outcome (GroupState). A zoh
    // setup with a sensor delay needs 2·delay·width doubles at group.ring.
    void (*rollout_chunk)(ControllerKind kind, const RolloutSetup& setup, GroupState& group,
                          std::int64_t k0, std::int64_t k1, const EarlyStop* early);
};

BatchKernel batch_kernel_generic();  // baseline x86-64 (SSE2), or whatever the compiler targets
BatchKernel batch_kernel_avx2();     // defined only when PENDULUM_HAVE_AVX2_KERNEL
BatchKernel batch_kernel_avx512();   // defined only when PENDULUM_HAVE_AVX512_KERNEL

}  // namespace pendulum
