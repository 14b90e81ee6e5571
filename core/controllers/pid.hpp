#pragma once
// pid: proportional-integral-derivative control with clamping anti-windup (docs/model.md §3.5).
//   u = (kp·e + ki·q) + kd·ė,  q̇ = e, q(0) = 0 (derivative on the measured rate, no filter);
//   q is held (zoh: q_{k+1} = q_k; continuous: q̇ = 0) while u_max is set, |u| > u_max and
//   e·u > 0, with u the unclipped law and e the law's own error.
#include "core/controllers/law.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

struct Pid {
    static constexpr std::string_view name = "pid";
    static constexpr std::string_view description =
        "PID on the measured error, u = kp e + ki q + kd e', q' = e, clamping anti-windup";
    static constexpr std::array<std::string_view, 3> gain_names{"kp", "ki", "kd"};
    static constexpr std::array<double, 3> lower{0.0, 0.0, 0.0};
    static constexpr std::array<double, 3> upper{100.0, 200.0, 20.0};  // V/rad, V/(rad·s), V·s/rad
    static constexpr std::array<double, 0> paper_gains{};
    // Three closed-loop poles at −8 rad/s on the plant linearised at θ = 0 (J s³ + (C + km kd) s²
    // + (m d g + km kp) s + km ki = J (s + 8)³): kp = (192 J − m d g)/km, ki = 512 J/km,
    // kd = (24 J − C)/km, rounded.
    static constexpr std::array<double, 3> example_gains{65.0, 183.0, 8.3};
    static constexpr std::array<std::string_view, 1> trace_names{"q"};
    static constexpr bool needs_sine = false;
    static constexpr int states = 1;  // q
    static constexpr int Q = 0;

    template <class L>
    struct Coefficients {
        typename L::D kp, ki, kd;
    };
    template <class L>
    struct Output {
        typename L::D u, e;  // u unclipped
    };
    template <class L>
    using State = Packs<L, states>;

    template <class L>
    PENDULUM_SIMD_INLINE static Coefficients<L> coefficients(const RolloutSetup&,
                                                             const Packs<L, kMaxGains>& g) {
        return {g.v[0], g.v[1], g.v[2]};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> initial(const RolloutSetup&) {
        return {{L::splat(0.0)}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Output<L> law(const RolloutSetup&, const Coefficients<L>& k,
                                              const State<L>& x, const Measurement<L>& m,
                                              const RefSample& r) {
        using D = typename L::D;
        const D e = r.th - m.theta;
        const D edot = r.thd - m.omega;
        return {k.kp * e + k.ki * x.v[Q] + k.kd * edot, e};
    }
    // The integrator runs unless the clamp holds it: u_max set, |u| > u_max and e·u > 0.
    template <class L>
    PENDULUM_SIMD_INLINE static typename L::M integrating(const RolloutSetup& setup,
                                                          const Output<L>& out) {
        using M = typename L::M;
        if (!setup.clip) return L::mask_not(L::none());
        const M winding =
            L::mask_and(abs<L>(out.u) > L::splat(setup.u_max), out.e * out.u > L::splat(0.0));
        return L::mask_not(winding);
    }
    // q_{k+1} = q_k + h·e_k, or q_k while held
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> zoh_update(const RolloutSetup& setup,
                                                    const Coefficients<L>&, const State<L>& x,
                                                    const Measurement<L>&, const RefSample&,
                                                    const Output<L>& out, typename L::D) {
        const typename L::D q = x.v[Q];
        if (!setup.clip) return {{q + setup.h * out.e}};
        return {{L::select(integrating<L>(setup, out), q + setup.h * out.e, q)}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> derivative(const RolloutSetup& setup,
                                                    const Coefficients<L>&, const State<L>&,
                                                    const Measurement<L>&, const RefSample&,
                                                    const Output<L>& out, typename L::D) {
        if (!setup.clip) return {{out.e}};
        return {{L::select(integrating<L>(setup, out), out.e, L::splat(0.0))}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Packs<L, 1> trace(const State<L>& x, const Output<L>&) {
        return {{x.v[Q]}};
    }
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
