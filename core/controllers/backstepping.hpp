#pragma once
// backstepping: backstepping control on the nominal model (docs/model.md §3.6).
// With s = ė + c1·e and a = θ̈d + (C/J)·θ̇ + (m·d·g/J)·sin θ + c1·ė (the sliding laws' equivalent
// part with c = c1):
//   u = (J/km)·(a + e + c2·s), no controller states.
// On the nominal plant without disturbance this gives ṡ = −e − c2·s, so V = (e² + s²)/2 has
// V̇ = −c1·e² − c2·s².
#include "core/controllers/law.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

struct Backstepping {
    static constexpr std::string_view name = "backstepping";
    static constexpr std::string_view description =
        "backstepping on the nominal model, u = (J/km)(a + e + c2 s), s = e' + c1 e";
    static constexpr std::array<std::string_view, 2> gain_names{"c1", "c2"};
    static constexpr std::array<double, 2> lower{0.1, 0.1};
    static constexpr std::array<double, 2> upper{20.0, 50.0};
    static constexpr std::array<double, 0> paper_gains{};
    static constexpr std::array<double, 2> example_gains{10.0, 20.0};
    static constexpr std::array<std::string_view, 1> trace_names{"s"};
    static constexpr int states = 0;

    template <class L>
    struct Coefficients {
        typename L::D c1, c2;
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
        return {g.v[0], g.v[1]};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> initial(const RolloutSetup&) {
        return {};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Output<L> law(const RolloutSetup& setup, const Coefficients<L>& k,
                                              const State<L>&, const Measurement<L>& m,
                                              const RefSample& r) {
        SlidingTerms<L> t;
        sliding_terms<L>(setup, k.c1, m, r, t);
        return {setup.J_over_km * (t.a + t.e + k.c2 * t.s), t.s};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> zoh_update(const RolloutSetup&, const Coefficients<L>&,
                                                    const State<L>& x, const Measurement<L>&,
                                                    const RefSample&, const Output<L>&,
                                                    typename L::D) {
        return x;
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> derivative(const RolloutSetup&, const Coefficients<L>&,
                                                    const State<L>& x, const Measurement<L>&,
                                                    const RefSample&, const Output<L>&,
                                                    typename L::D) {
        return x;
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Packs<L, 1> trace(const State<L>&, const Output<L>& out) {
        return {{out.s}};
    }
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
