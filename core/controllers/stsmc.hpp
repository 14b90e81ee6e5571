#pragma once
// stsmc: super-twisting sliding-mode control (the paper's eq. 20-27; docs/model.md §3.3).
//   u = (J/km)·(a + k1·√|s|·sgn(s) + k2·z),  ż = sgn(s), z(0) = 0.
#include "core/controllers/law.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

struct Stsmc {
    static constexpr std::string_view name = "stsmc";
    static constexpr std::string_view description =
        "super-twisting SMC, u = (J/km)(a + k1 sqrt|s| sgn s + k2 z), z' = sgn s";
    static constexpr std::array<std::string_view, 3> gain_names{"c", "k1", "k2"};
    static constexpr std::array<double, 3> lower{0.1, 0.1, 0.1};
    static constexpr std::array<double, 3> upper{20.0, 50.0, 50.0};
    static constexpr std::array<double, 3> paper_gains{6.8089, 4.9999, 3.7992};
    static constexpr std::array<double, 3> example_gains = paper_gains;
    static constexpr std::array<std::string_view, 2> trace_names{"s", "z"};
    static constexpr int states = 1;  // z
    static constexpr int Z = 0;

    template <class L>
    struct Coefficients {
        typename L::D c, k1, k2;
    };
    template <class L>
    struct Output {
        typename L::D u, s;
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
    PENDULUM_SIMD_INLINE static Output<L> law(const RolloutSetup& setup, const Coefficients<L>& k,
                                              const State<L>& x, const Measurement<L>& m,
                                              const RefSample& r) {
        SlidingTerms<L> t;
        sliding_terms<L>(setup, k.c, m, r, t);
        const typename L::D v = t.a + k.k1 * L::sqrt(abs<L>(t.s)) * sgn<L>(t.s) + k.k2 * x.v[Z];
        return {setup.J_over_km * v, t.s};
    }
    // z_{k+1} = z_k + h·sgn(s_k)
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> zoh_update(const RolloutSetup& setup,
                                                    const Coefficients<L>&, const State<L>& x,
                                                    const Measurement<L>&, const RefSample&,
                                                    const Output<L>& out, typename L::D) {
        return {{x.v[Z] + setup.h * sgn<L>(out.s)}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> derivative(const RolloutSetup&, const Coefficients<L>&,
                                                    const State<L>&, const Measurement<L>&,
                                                    const RefSample&, const Output<L>& out,
                                                    typename L::D) {
        return {{sgn<L>(out.s)}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Packs<L, 2> trace(const State<L>& x, const Output<L>& out) {
        return {{out.s, x.v[Z]}};
    }
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
