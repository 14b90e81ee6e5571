#pragma once
// adrc: linear active disturbance rejection control, bandwidth-parameterised (docs/model.md §3.7).
// b0 = km/J of the nominal plant; a third-order extended state observer ẑ = (ẑ1, ẑ2, ẑ3) estimates
// θ, θ̇ and the total disturbance, ẑ(0) = (θ(0), θ̇(0), 0), with l1 = 3·wo, l2 = 3·(wo·wo), l3 =
// (wo·wo)·wo:
//   u = ((((wc·wc)·(θd − ẑ1) + (2·wc)·(θ̇d − ẑ2)) + θ̈d) − ẑ3)/b0, then the clip;
//   with ε = θ − ẑ1 (θ measured) and the applied u:
//   ẑ1' = ẑ2 + l1·ε,  ẑ2' = (ẑ3 + b0·u) + l2·ε,  ẑ3' = l3·ε.
#include "core/controllers/law.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

struct Adrc {
    static constexpr std::string_view name = "adrc";
    static constexpr std::string_view description =
        "linear ADRC: 3rd-order extended state observer (bandwidth wo), PD on its estimates "
        "(bandwidth wc), b0 = km/J";
    static constexpr std::array<std::string_view, 2> gain_names{"wc", "wo"};
    static constexpr std::array<double, 2> lower{1.0, 5.0};     // rad/s
    static constexpr std::array<double, 2> upper{60.0, 400.0};  // rad/s
    static constexpr std::array<double, 0> paper_gains{};
    static constexpr std::array<double, 2> example_gains{10.0, 50.0};  // wo = 5 wc, a common rule
    static constexpr std::array<std::string_view, 3> trace_names{"z1", "z2", "z3"};
    static constexpr bool needs_sine = false;
    static constexpr int states = 3;
    static constexpr int Z1 = 0, Z2 = 1, Z3 = 2;

    template <class L>
    struct Coefficients {
        typename L::D wc2, two_wc, l1, l2, l3;  // wc·wc, 2·wc, 3·wo, 3·(wo·wo), (wo·wo)·wo
        double b0;
    };
    template <class L>
    struct Output {
        typename L::D u;
    };
    template <class L>
    using State = Packs<L, states>;

    template <class L>
    PENDULUM_SIMD_INLINE static Coefficients<L> coefficients(const RolloutSetup& setup,
                                                             const Packs<L, kMaxGains>& g) {
        using D = typename L::D;
        const D wc = g.v[0], wo = g.v[1];
        const D wo2 = wo * wo;
        return {wc * wc, 2.0 * wc, 3.0 * wo, 3.0 * wo2, wo2 * wo, setup.km / setup.J};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> initial(const RolloutSetup& setup) {
        return {{L::splat(setup.theta0), L::splat(setup.omega0), L::splat(0.0)}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Output<L> law(const RolloutSetup&, const Coefficients<L>& k,
                                              const State<L>& x, const Measurement<L>&,
                                              const RefSample& r) {
        return {(k.wc2 * (r.th - x.v[Z1]) + k.two_wc * (r.thd - x.v[Z2]) + r.thdd - x.v[Z3]) /
                k.b0};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> derivative(const RolloutSetup&, const Coefficients<L>& k,
                                                    const State<L>& x, const Measurement<L>& m,
                                                    const RefSample&, const Output<L>&,
                                                    typename L::D u) {
        const typename L::D eps = m.theta - x.v[Z1];
        return {{x.v[Z2] + k.l1 * eps, x.v[Z3] + k.b0 * u + k.l2 * eps, k.l3 * eps}};
    }
    // ẑ_{k+1} = ẑ_k + h·ẑ'_k, from this sample's values
    template <class L>
    PENDULUM_SIMD_INLINE static State<L> zoh_update(const RolloutSetup& setup,
                                                    const Coefficients<L>& k, const State<L>& x,
                                                    const Measurement<L>& m, const RefSample& r,
                                                    const Output<L>& out, typename L::D u) {
        const State<L> d = derivative<L>(setup, k, x, m, r, out, u);
        return {{x.v[Z1] + setup.h * d.v[Z1], x.v[Z2] + setup.h * d.v[Z2],
                 x.v[Z3] + setup.h * d.v[Z3]}};
    }
    template <class L>
    PENDULUM_SIMD_INLINE static Packs<L, 3> trace(const State<L>& x, const Output<L>&) {
        return {{x.v[Z1], x.v[Z2], x.v[Z3]}};
    }
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
