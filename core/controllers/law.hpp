#pragma once
// What a control law is made of, for the laws in this folder (one file each) and the rollout
// kernel that runs them (core/rollout_kernel.hpp). A law is a struct with
//
//   name, description             std::string_view
//   gain_names, lower, upper      std::array of its gains, in order, and the default tuning box
//   paper_gains                   the paper's Table 3 (an empty array for a law the paper lacks)
//   example_gains                 a stable, sensible point (the paper's where it has one)
//   trace_names                   the signals it shows in a trajectory (simulate --trajectory)
//   states                        the number of controller states
//   Coefficients<L>, Output<L>    per-lane constants; what the law computes at one evaluation
//   coefficients(setup, gains)    the constants from the gains and the nominal plant, once
//   initial(setup)                the states at t = 0
//   law(setup, k, x, m, r)        u before the clip to ±u_max, from the states x, the
//                                 measurement m and the reference r
//   zoh_update(setup, k, x, m, r, out, u)   the states at the next sample (forward Euler over h,
//                                 from this sample's values and the applied u)
//   derivative(setup, k, x, m, r, out, u)   their time derivatives (continuous mode, inside RK4)
//   trace(x, out)                 the trace_names' values
//   needs_sine (optional)         false if the law never reads m.sin_theta (default true)
//
// all templated on the lane pack L (core/lanes.hpp), so one text serves the scalar rollout and
// every SIMD width, and registered by one line in core/controllers/registry.hpp. The kernel
// clips u, steps the plant and the metrics; the law never sees the true state, only what the
// sensor delivers (m), and only the scenario's nominal plant (setup).
//
// Everything here lives in the target's inline namespace and calls nothing inline from outside
// it (core/lanes.hpp on multi-target builds).
#include <algorithm>
#include <array>
#include <string_view>

#include "core/kernel_types.hpp"
#include "core/lanes.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

// θd, θ̇d, θ̈d at one time; the same for every lane.
struct RefSample {
    double th, thd, thdd;
};

// N values per lane (a law's states, its derivatives, its trace), as an array of packs.
template <class L, int N>
struct Packs {
    static constexpr int size = N;
    typename L::D v[std::max(N, 1)];  // one unused pack when N = 0
};

// What the law sees: the measured angle and rate, and the sine of that angle (shared with the
// plant's when the measurement is the true state).
template <class L>
struct Measurement {
    typename L::D theta, omega, sin_theta;
};

// The sliding-mode family's common part (docs/model.md §3.1): with
// e = θd − θ, ė = θ̇d − θ̇, the surface s = ė + c·e and the equivalent part in acceleration units
// a = θ̈d + (C/J)·θ̇ + (m·d·g/J)·sin θ + c·ė, left to right, on the nominal plant.
template <class L>
struct SlidingTerms {
    typename L::D e, edot, s, a;
};

template <class L>
PENDULUM_SIMD_INLINE void sliding_terms(const RolloutSetup& setup, typename L::D c,
                                        const Measurement<L>& m, const RefSample& r,
                                        SlidingTerms<L>& t) {
    t.e = r.th - m.theta;
    t.edot = r.thd - m.omega;
    t.s = t.edot + c * t.e;
    t.a = r.thdd + setup.C_over_J * m.omega + setup.mdg_over_J * m.sin_theta + c * t.edot;
}

// Law::needs_sine if the law states it, else true.
template <class Law>
inline constexpr bool kNeedsSine = [] {
    if constexpr (requires { Law::needs_sine; })
        return Law::needs_sine;
    else
        return true;
}();

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
