#pragma once
// astsmc: adaptive super-twisting sliding-mode control (the paper's eq. 28-31; docs/model.md §3.4).
//   u = (J/km)·(a − φ̂/J + k3·√|s|·sgn(s) + k4·z),  ż = sgn(s), z(0) = 0,
//   dφ̂/dt = −(n/J)·s, φ̂(0) = initial.phihat.
#include "core/controllers/law.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

struct Astsmc {
    static constexpr std::string_view name = "astsmc";
    static constexpr std::string_view description =
        "adaptive super-twisting SMC with disturbance estimate phihat' = -(n/J) s";
    static constexpr std::array<std::string_view, 4> gain_names{"c", "k3", "k4", "n"};
    static constexpr std::array<double, 4> lower{0.1, 0.1, 0.1, 0.0};
    static constexpr std::array<double, 4> upper{20.0, 50.0, 50.0, 0.1};
    static constexpr std::array<double, 4> paper_gains{18.0941, 47.4657, 17.1689, 0.0009};
    static constexpr std::array<double, 4> example_gains = paper_gains;
    static constexpr std::array<std::string_view, 3> trace_names{"s", "z", "phihat"};
    static constexpr int states = 2;
    static constexpr int Z = 0, PHIHAT = 1;

    template <class L>
    struct Coefficients {
        typename L::D c, k3, k4, n_over_J, h_n_over_J;  // n/J (nominal J), and h·(n/J)
    };
    template <class L>
    struct Output {
        typename L::D u, s;
    };
    template <class L>
    using State = Packs<L, states>;

    template <class L>
    PENDULUM_SIMD_INLINE static Coefficients<L> coefficients(const RolloutSetup& setup,
                                                             const Packs<L, kMaxGains>& g) {
        const typename L::D n_over_J = g.v[3] / setup.J;
        return {g.v[0], g.v[1], g.v[2], n_over_J, setup.h * n_over_J};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> initial(const RolloutSetup& setup) {
        return {{L::splat(0.0), L::splat(setup.phihat0)}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Output<L> law(const RolloutSetup& setup, const Coefficients<L>& k,
                                              const State<L>& x, const Measurement<L>& m,
                                              const RefSample& r) {
        SlidingTerms<L> t;
        sliding_terms<L>(setup, k.c, m, r, t);
        const typename L::D v =
            t.a - x.v[PHIHAT] / setup.J + k.k3 * L::sqrt(abs<L>(t.s)) * sgn<L>(t.s) + k.k4 * x.v[Z];
        return {setup.J_over_km * v, t.s};
    }
    // z_{k+1} = z_k + h·sgn(s_k);  φ̂_{k+1} = φ̂_k − h·(n/J)·s_k (eq. 31 at the controller's rate)
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> zoh_update(const RolloutSetup& setup,
                                                    const Coefficients<L>& k, const State<L>& x,
                                                    const Measurement<L>&, const RefSample&,
                                                    const Output<L>& out, typename L::D) {
        return {{x.v[Z] + setup.h * sgn<L>(out.s), x.v[PHIHAT] - k.h_n_over_J * out.s}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> derivative(const RolloutSetup&, const Coefficients<L>& k,
                                                    const State<L>&, const Measurement<L>&,
                                                    const RefSample&, const Output<L>& out,
                                                    typename L::D) {
        return {{sgn<L>(out.s), -k.n_over_J * out.s}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Packs<L, 3> trace(const State<L>& x, const Output<L>& out) {
        return {{out.s, x.v[Z], x.v[PHIHAT]}};
    }
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
