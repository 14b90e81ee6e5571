#pragma once
// smc: classical sliding-mode control (the paper's eq. 5-12; docs/model.md §3.2).
//   u = (J/km)·(a + k·sgn(s)), no controller states.
#include "core/controllers/law.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

struct Smc {
    static constexpr std::string_view name = "smc";
    static constexpr std::string_view description =
        "classical sliding-mode control, u = (J/km)(a + k sgn s)";
    static constexpr std::array<std::string_view, 2> gain_names{"c", "k"};
    static constexpr std::array<double, 2> lower{0.1, 0.1};
    static constexpr std::array<double, 2> upper{20.0, 50.0};
    static constexpr std::array<double, 2> paper_gains{9.9379, 37.1658};
    static constexpr std::array<double, 2> example_gains = paper_gains;
    static constexpr std::array<std::string_view, 1> trace_names{"s"};
    static constexpr int states = 0;

    template <class L>
    struct Coefficients {
        typename L::D c, k;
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
        sliding_terms<L>(setup, k.c, m, r, t);
        return {setup.J_over_km * (t.a + k.k * sgn<L>(t.s)), t.s};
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
