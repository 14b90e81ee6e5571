#pragma once
// The zoh rollout (docs/model.md §3, §5.2), written once for any lane pack (core/lanes.hpp).
// `rollout` runs it with the scalar pack, the batched path (core/batch_rollout.hpp) with W lanes in
// lockstep, each lane a (gain vector, simulated plant) pair. Both evaluate every formula in the
// order docs/model.md writes it, with the same sine, so a lane computes the bits `rollout`
// computes.
//
// This header is compiled into the target-specific kernel translation units, so it sees the
// scenario only through the plain structs below (see core/lanes.hpp on multi-target builds);
// core/rollout_setup.hpp builds them from a Scenario.
#include <cstdint>
#include <type_traits>

#include "core/controller.hpp"
#include "core/metrics_accumulator.hpp"
#include "core/sine.hpp"

namespace pendulum {

// θd(t) (docs/model.md §2.1): a step holds `value`; a sine is offset + amplitude·sin(omega·t).
struct ReferenceTerm {
    bool is_step;
    double value, offset, amplitude, omega;  // omega = (2π)·F
};

// One entry of φ(t), active for t ≥ start: a step adds `value`, a sine amplitude·sin(omega·t).
struct DisturbanceTerm {
    bool is_step;
    double start, value, amplitude, omega;  // omega = (2π)·F
};

// What every lane of a rollout shares: the scenario, and the nominal plant the law uses (§2).
struct RolloutSetup {
    double h;
    std::int64_t steps;  // N
    double theta0, omega0, phihat0;
    ReferenceTerm reference;
    const DisturbanceTerm* disturbances;
    int disturbance_count;
    bool clip;
    double u_max;
    double C_over_J, mdg_over_J, J_over_km, J;  // nominal plant
    MetricsSetup metrics;
};

// One lane: the gains, as the law uses them, and the simulated plant.
struct LaneSpec {
    double c, ka, kb;             // (c, k) | (c, k1, k2) | (c, k3, k4); kb = 0 for smc
    double n_over_J, h_n_over_J;  // astsmc's adaptation rate n/J (nominal J), and h·n/J
    double km, C, mdg, J;         // simulated plant; mdg = (m·d)·g
};

struct LaneOutcome {
    bool diverged;
    std::int64_t diverged_at;  // sample k at which the state left the finite box, −1 if not
    MetricSums sums;           // meaningful only when !diverged
};

namespace simd {
inline namespace PENDULUM_SIMD_TARGET {

inline constexpr double kDivergenceAngle = 1000.0;  // rad, docs/model.md §6

struct RefSample {
    double th, thd, thdd;  // θd, θ̇d, θ̈d
};

// θd(t) and its analytic derivatives; the same for every lane. Sine: θd = O + A·sin(ω t),
// θ̇d = (A·ω)·cos(ω t), θ̈d = −((A·ω)·ω)·sin(ω t).
inline RefSample reference_at(const ReferenceTerm& r, double t) {
    if (r.is_step) return {r.value, 0.0, 0.0};
    using S = Lanes<1>;
    const double wt = r.omega * t;
    const double sn = sine<S>(wt);
    return {r.offset + r.amplitude * sn, r.amplitude * r.omega * cosine<S>(wt),
            -(r.amplitude * r.omega * r.omega) * sn};
}

// φ(t): the disturbances summed in list order, each active for t ≥ start.
inline double disturbance_at(const RolloutSetup& setup, double t) {
    double phi = 0.0;
    for (int i = 0; i < setup.disturbance_count; ++i) {
        const DisturbanceTerm& d = setup.disturbances[i];
        if (!(t >= d.start)) continue;
        if (d.is_step)
            phi += d.value;
        else
            phi += d.amplitude * sine<Lanes<1>>(d.omega * t);
    }
    return phi;
}

// The per-lane constants as packs.
template <class L>
struct LanePacks {
    using D = typename L::D;
    D c = L::splat(0), ka = L::splat(0), kb = L::splat(0), h_n_over_J = L::splat(0),
      n_over_J = L::splat(0);
    D km = L::splat(0), C = L::splat(0), mdg = L::splat(0), J = L::splat(0);

    explicit LanePacks(const LaneSpec* lanes) {
        for (int i = 0; i < L::width; ++i) {
            const LaneSpec& s = lanes[i];
            L::set_lane(c, i, s.c);
            L::set_lane(ka, i, s.ka);
            L::set_lane(kb, i, s.kb);
            L::set_lane(n_over_J, i, s.n_over_J);
            L::set_lane(h_n_over_J, i, s.h_n_over_J);
            L::set_lane(km, i, s.km);
            L::set_lane(C, i, s.C);
            L::set_lane(mdg, i, s.mdg);
            L::set_lane(J, i, s.J);
        }
    }
};

// θ̈ = (km·u + φ − C·θ̇ − m·d·g·sin θ)/J, left to right (docs/model.md §1.1), with sin θ supplied so
// the law and the plant share one sine per stage.
template <class L>
PENDULUM_SIMD_INLINE typename L::D plant_acceleration(const LanePacks<L>& p,
                                                      typename L::D sin_theta, typename L::D omega,
                                                      typename L::D u, double phi) {
    return (p.km * u + phi - p.C * omega - p.mdg * sin_theta) / p.J;
}

template <class L>
struct ControlOutput {
    typename L::D u, s, e;
};

// eq. 5-12, 20-31 as docs/model.md §3 writes them, evaluated left to right; u clipped to ±u_max.
template <class L, ControllerKind K>
PENDULUM_SIMD_INLINE ControlOutput<L> control_law(const RolloutSetup& setup, const LanePacks<L>& p,
                                                  typename L::D theta, typename L::D omega,
                                                  typename L::D sin_theta, const RefSample& r,
                                                  typename L::D z, typename L::D phihat) {
    using D = typename L::D;
    const D e = r.th - theta;
    const D edot = r.thd - omega;
    const D s = edot + p.c * e;  // sliding surface
    // equivalent part, acceleration units
    const D a = r.thdd + setup.C_over_J * omega + setup.mdg_over_J * sin_theta + p.c * edot;
    D v;
    if constexpr (K == ControllerKind::smc) {
        v = a + p.ka * sgn<L>(s);
    } else if constexpr (K == ControllerKind::stsmc) {
        v = a + p.ka * L::sqrt(abs<L>(s)) * sgn<L>(s) + p.kb * z;
    } else {
        v = a - phihat / setup.J + p.ka * L::sqrt(abs<L>(s)) * sgn<L>(s) + p.kb * z;
    }
    D u = setup.J_over_km * v;
    if (setup.clip) u = min<L>(max<L>(u, L::splat(-setup.u_max)), L::splat(setup.u_max));
    return {u, s, e};
}

// docs/model.md §6's divergence test, inverted: θ and θ̇ finite and |θ| ≤ 1000 (|θ| ≤ 1000 is false
// for NaN and ±∞ too).
template <class L>
PENDULUM_SIMD_INLINE typename L::M inside_finite_box(typename L::D theta, typename L::D omega) {
    return L::mask_and(abs<L>(theta) <= L::splat(kDivergenceAngle), is_finite<L>(omega));
}

// Sees each sample of a rollout; the batched path passes this one, which does nothing.
struct NoSampleObserver {
    template <class... Args>
    void operator()(const Args&...) const {}
};

template <class Observer>
inline constexpr bool kObserves = !std::is_same_v<std::remove_cvref_t<Observer>, NoSampleObserver>;

// zoh: the controller samples at t_k and holds u over [t_k, t_k + h) (docs/model.md §5.2). Rolls
// out L::width lanes in lockstep until k = N or every lane has diverged. A lane that diverges is
// recorded and parked on the initial state: its later values are never used, and parking keeps
// NaN or huge angles out of the sine's slow path. `observe(k, t, θ, θ̇, r, control, z, φ̂)` sees
// every sample, before the step that follows it.
template <class L, ControllerKind K, class Observer = NoSampleObserver>
void rollout_zoh(const RolloutSetup& setup, const LaneSpec* lanes, LaneOutcome* out,
                 Observer&& observe = {}) {
    using D = typename L::D;
    using M = typename L::M;
    const LanePacks<L> p(lanes);
    const double h = setup.h, h2 = h / 2, h6 = h / 6;
    const std::int64_t N = setup.steps;
    const D theta0 = L::splat(setup.theta0), omega0 = L::splat(setup.omega0),
            phihat0 = L::splat(setup.phihat0);
    BasicMetricsAccumulator<L> metrics(setup.metrics);
    D th = theta0, om = omega0, z = L::splat(0.0), ph = phihat0;
    M diverged = L::none();
    for (int i = 0; i < L::width; ++i) out[i] = LaneOutcome{false, -1, {}};

    for (std::int64_t k = 0;; ++k) {
        const double t = static_cast<double>(k) * h;
        const M left = L::mask_not(inside_finite_box<L>(th, om));
        if (L::any(L::mask_and(left, L::mask_not(diverged)))) [[unlikely]] {
            for (int i = 0; i < L::width; ++i)
                if (L::lane(left, i) && !L::lane(diverged, i)) out[i].diverged_at = k;
            diverged = L::mask_or(diverged, left);
            if (L::all(diverged)) break;
            th = L::select(diverged, theta0, th);
            om = L::select(diverged, omega0, om);
            z = L::select(diverged, L::splat(0.0), z);
            ph = L::select(diverged, phihat0, ph);
        }
        const RefSample r = reference_at(setup.reference, t);
        const D sin_th = sine<L>(th);
        const ControlOutput<L> c = control_law<L, K>(setup, p, th, om, sin_th, r, z, ph);
        metrics.add(k, t, th, r.th, c.e, c.u);
        observe(k, t, th, om, r, c, z, ph);
        if (k == N) break;

        const D u = c.u;
        const double phi1 = disturbance_at(setup, t);
        const double phi2 = disturbance_at(setup, t + h2);
        const double phi4 = disturbance_at(setup, t + h);
        const D k1t = om;
        const D k1w = plant_acceleration<L>(p, sin_th, om, u, phi1);
        const D th2 = th + h2 * k1t, om2 = om + h2 * k1w;
        const D k2t = om2;
        const D k2w = plant_acceleration<L>(p, sine<L>(th2), om2, u, phi2);
        const D th3 = th + h2 * k2t, om3 = om + h2 * k2w;
        const D k3t = om3;
        const D k3w = plant_acceleration<L>(p, sine<L>(th3), om3, u, phi2);
        const D th4 = th + h * k3t, om4 = om + h * k3w;
        const D k4t = om4;
        const D k4w = plant_acceleration<L>(p, sine<L>(th4), om4, u, phi4);
        th = th + h6 * (k1t + 2 * k2t + 2 * k3t + k4t);
        om = om + h6 * (k1w + 2 * k2w + 2 * k3w + k4w);
        // The controller states, where the law or an observer reads them.
        if (K != ControllerKind::smc || kObserves<Observer>) z = z + h * sgn<L>(c.s);
        if (K == ControllerKind::astsmc || kObserves<Observer>)
            ph = ph - p.h_n_over_J * c.s;  // eq. 31, Euler at the controller's rate
    }
    for (int i = 0; i < L::width; ++i) {
        out[i].diverged = L::lane(diverged, i);
        if (!out[i].diverged) out[i].sums = metrics.sums(i);
    }
}

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace simd
}  // namespace pendulum
