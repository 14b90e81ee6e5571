#pragma once
// The rollout (docs/model.md: the plant §1, the sensor §4, the discretisation §5), written once for
// any lane pack (core/lanes.hpp) and any law of the registry (core/controllers/registry.hpp).
// `rollout` runs it with the scalar pack, the batched path (core/batch_rollout.hpp) with W lanes in
// lockstep, each lane a (gain vector, simulated plant) pair. Both evaluate every formula in the
// order docs/model.md writes it, with the same sine, so a lane computes the bits
// `rollout` computes, in zoh and in continuous mode.
//
// This header is compiled into the target-specific kernel translation units, so it sees the
// scenario only through the plain structs of core/kernel_types.hpp (see core/lanes.hpp on
// multi-target builds); core/rollout_setup.hpp builds them from a Scenario.
#include <cstdint>
#include <type_traits>

#include "core/controllers/registry.hpp"
#include "core/kernel_types.hpp"
#include "core/metrics_accumulator.hpp"
#include "core/sine.hpp"

namespace pendulum {
namespace simd {
inline namespace PENDULUM_SIMD_TARGET {

inline constexpr double kDivergenceAngle = 1000.0;  // rad, docs/model.md §6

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

// The simulated plant of each lane, and its gains, as packs.
template <class L>
struct LanePacks {
    using D = typename L::D;
    D km = L::splat(0), C = L::splat(0), mdg = L::splat(0), J = L::splat(0);
    Packs<L, kMaxGains> gains;

    explicit LanePacks(const LaneSpec* lanes) {
        for (auto& g : gains.v) g = L::splat(0);
        for (int i = 0; i < L::width; ++i) {
            const LaneSpec& s = lanes[i];
            for (int j = 0; j < kMaxGains; ++j) L::set_lane(gains.v[j], i, s.gains[j]);
            L::set_lane(km, i, s.km);
            L::set_lane(C, i, s.C);
            L::set_lane(mdg, i, s.mdg);
            L::set_lane(J, i, s.J);
        }
    }

    // The same packs from a GroupState's columns (early stop's merging).
    explicit LanePacks(const GroupState& g)
        : km(L::load(g.km)), C(L::load(g.C)), mdg(L::load(g.mdg)), J(L::load(g.J)) {
        for (int j = 0; j < kMaxGains; ++j) gains.v[j] = L::load(g.gains[j]);
    }
};

// θ̈ = (km·u + φ − C·θ̇ − m·d·g·sin θ)/J, left to right (docs/model.md §1.1), with sin θ supplied so
// the law and the plant share one sine per stage when the law sees the true state.
template <class L>
PENDULUM_SIMD_INLINE typename L::D plant_acceleration(const LanePacks<L>& p,
                                                      typename L::D sin_theta, typename L::D omega,
                                                      typename L::D u, double phi) {
    return (p.km * u + phi - p.C * omega - p.mdg * sin_theta) / p.J;
}

// The clip to ±u_max after the law, when the scenario sets u_max.
template <class L>
PENDULUM_SIMD_INLINE typename L::D clip(const RolloutSetup& setup, typename L::D u) {
    if (setup.clip) u = min<L>(max<L>(u, L::splat(-setup.u_max)), L::splat(setup.u_max));
    return u;
}

// docs/model.md §6's divergence test, inverted: θ and θ̇ finite and |θ| ≤ 1000 (|θ| ≤ 1000 is false
// for NaN and ±∞ too).
template <class L>
PENDULUM_SIMD_INLINE typename L::M inside_finite_box(typename L::D theta, typename L::D omega) {
    return L::mask_and(abs<L>(theta) <= L::splat(kDivergenceAngle), is_finite<L>(omega));
}

template <class L, int N>
PENDULUM_SIMD_INLINE Packs<L, N> select_packs(typename L::M m, const Packs<L, N>& a,
                                              const Packs<L, N>& b) {
    Packs<L, N> r = b;
    for (int i = 0; i < N; ++i) r.v[i] = L::select(m, a.v[i], b.v[i]);
    return r;
}

// x + h·d, component by component (an RK4 stage's state).
template <class L, int N>
PENDULUM_SIMD_INLINE Packs<L, N> advance(const Packs<L, N>& x, double h, const Packs<L, N>& d) {
    Packs<L, N> r = x;
    for (int i = 0; i < N; ++i) r.v[i] = x.v[i] + h * d.v[i];
    return r;
}

// One sample as an observer sees it (before the step that follows it): the true state, what the
// law measured, the reference, the error and applied u the metrics use, the law's trace.
template <class L>
struct SampleView {
    std::int64_t k;
    double t;
    typename L::D theta, omega, theta_meas, omega_meas, e, u;
    RefSample r;
    Packs<L, kMaxTrace> trace;
};

// Sees each sample of a rollout; the batched path passes this one, which does nothing.
struct NoSampleObserver {
    template <class... Args>
    void operator()(const Args&...) const {}
};

template <class Observer>
inline constexpr bool kObserves = !std::is_same_v<std::remove_cvref_t<Observer>, NoSampleObserver>;

// 11 parameters: the sample's values as the kernel holds them in registers; a struct of them
// would be built on every sample of the hot path.
template <class L, class Law, class Observer>
// NOLINTNEXTLINE(readability-function-size)
PENDULUM_SIMD_INLINE void observe_sample(Observer& observe, std::int64_t k, double t,
                                         typename L::D th, typename L::D om,
                                         const Measurement<L>& m, const RefSample& r,
                                         typename L::D e, typename L::D u,
                                         const typename Law::template State<L>& x,
                                         const typename Law::template Output<L>& out) {
    if constexpr (kObserves<Observer>) {
        SampleView<L> view{k, t, th, om, m.theta, m.omega, e, u, r, {}};
        for (auto& v : view.trace.v) v = L::splat(0.0);
        const auto trace = Law::template trace<L>(x, out);
        for (int i = 0; i < trace.size; ++i) view.trace.v[i] = trace.v[i];
        observe(view);
    }
}

// The sensor between plant and law (zoh): θ̇ and θ delayed by `delay` samples through a ring of
// the true states (2·delay·W doubles at `ring`, filled with the initial state, so samples before
// k = delay see it), then θ quantised to q·nearbyint(θ/q). One call per sample, in k order.
// A rollout resumed at sample k (early stop's merging, GroupState): from its saved state, or from
// the initial state when k = 0.
struct ResumeAt {
    std::int64_t k;
};

template <class L>
class Sensor {
  public:
    using D = typename L::D;

    Sensor(const RolloutSetup& setup, double* ring) : setup_(setup), ring_(ring) { fill(); }

    // Resumed at sample k with the ring as the lanes left it: its next slot is k mod delay.
    Sensor(const RolloutSetup& setup, double* ring, ResumeAt at)
        : setup_(setup), ring_(ring), slot_(setup.delay > 0 ? at.k % setup.delay : 0) {
        if (at.k == 0) fill();
    }

    template <bool NeedsSine>
    PENDULUM_SIMD_INLINE Measurement<L> measure(D theta, D omega) {
        D mt = theta, mo = omega;
        if (setup_.delay > 0) {
            mt = L::load(slot_theta(slot_));
            mo = L::load(slot_omega(slot_));
            L::store(theta, slot_theta(slot_));
            L::store(omega, slot_omega(slot_));
            if (++slot_ == setup_.delay) slot_ = 0;
        }
        if (setup_.quantization > 0) {
            const double q = setup_.quantization;
            mt = q * round_half_even<L>(mt / q);
        }
        if constexpr (NeedsSine)
            return {mt, mo, sine<L>(mt)};
        else
            return {mt, mo, L::splat(0.0)};
    }

    // Lanes in `lanes` restart from the initial state (a diverged lane, parked).
    void park(typename L::M lanes) {
        const D theta0 = L::splat(setup_.theta0), omega0 = L::splat(setup_.omega0);
        for (std::int64_t j = 0; j < setup_.delay; ++j) {
            L::store(L::select(lanes, theta0, L::load(slot_theta(j))), slot_theta(j));
            L::store(L::select(lanes, omega0, L::load(slot_omega(j))), slot_omega(j));
        }
    }

  private:
    void fill() {
        for (std::int64_t j = 0; j < setup_.delay; ++j) {
            L::store(L::splat(setup_.theta0), slot_theta(j));
            L::store(L::splat(setup_.omega0), slot_omega(j));
        }
    }

    double* slot_theta(std::int64_t j) const { return ring_ + 2 * L::width * j; }
    double* slot_omega(std::int64_t j) const { return ring_ + 2 * L::width * j + L::width; }

    const RolloutSetup& setup_;
    double* ring_;
    std::int64_t slot_ = 0;
};

// What rollout_zoh holds instead of a Sensor when the law sees the true state.
struct NoSensor {
    NoSensor(const RolloutSetup&, double*) {}
    NoSensor(const RolloutSetup&, double*, ResumeAt) {}
};

// Early stop's check (core/kernel_types.hpp EarlyStop, docs/optimisation.md §9) after a sample:
// the lanes to abandon, given those already abandoned. Each lane's cost so far is summed as
// weighted_cost sums the final one (0 + w·m, term by term), and a gain vector's lanes are
// aggregated as aggregate_costs does, in plant order: every operation is monotone in its
// operands, so the bound is never above the final cost.
// Marks the lanes of `abandoned` not yet marked as abandoned after sample k.
template <class L>
void record_abandoned(LaneOutcome* out, typename L::M abandoned, std::int64_t k) {
    for (int i = 0; i < L::width; ++i)
        if (L::lane(abandoned, i) && out[i].abandoned_at < 0) out[i].abandoned_at = k;
}

template <class L>
typename L::M abandon_check(const EarlyStop& es, const BasicMetricsAccumulator<L>& metrics,
                            typename L::M diverged, typename L::M abandoned) {
    using D = typename L::D;
    D cost = L::splat(0.0);
    for (int t = 0; t < es.terms; ++t) cost = cost + es.weight[t] * metrics.running(es.metric[t]);
    D flag = L::splat(0.0);
    for (int i = 0; i < L::width;) {
        int end = i + 1;
        while (end < L::width && es.first[end] == es.first[i]) ++end;
        if (es.first[i] < 0) {  // padding: done from the first check on
            for (int j = i; j < end; ++j) L::set_lane(flag, j, 1.0);
        } else if (es.threshold[i] < __builtin_inf()) {
            bool any_diverged = false;
            double bound = 0.0;
            for (int j = i; j < end; ++j) {
                any_diverged = any_diverged || L::lane(diverged, j);
                const double c = L::lane(cost, j);
                if (es.mean)
                    bound += c;
                else
                    bound = j == i ? c : (bound < c ? c : bound);  // std::max's rule
            }
            if (es.mean) bound /= es.plants;
            if (any_diverged || bound >= es.threshold[i])
                for (int j = i; j < end; ++j) L::set_lane(flag, j, 1.0);
        }
        i = end;
    }
    return L::mask_or(abandoned, L::mask_and(flag > L::splat(0.5), L::mask_not(diverged)));
}

// After sample k's box test (`left`: the lanes outside it): records the lanes that have just
// diverged, then parks every finished lane (diverged or abandoned) on the initial state (θ0, θ̇0,
// the law's x0), unless none is left running. An abandoned lane that leaves the box is parked but
// stays abandoned. Returns the finished lanes.
template <class L, class State>
PENDULUM_SIMD_INLINE typename L::M park_finished(typename L::M left, std::int64_t k,
                                                 LaneOutcome* out, typename L::M& diverged,
                                                 typename L::M abandoned, typename L::D& th,
                                                 typename L::D& om, State& x, const State& x0,
                                                 typename L::D theta0, typename L::D omega0) {
    using M = typename L::M;
    const M fresh = L::mask_and(left, L::mask_not(L::mask_or(diverged, abandoned)));
    for (int i = 0; i < L::width; ++i)
        if (L::lane(fresh, i)) out[i].diverged_at = k;
    diverged = L::mask_or(diverged, fresh);
    const M done = L::mask_or(diverged, abandoned);
    if (!L::all(done)) {
        th = L::select(done, theta0, th);
        om = L::select(done, omega0, om);
        x = select_packs<L>(done, x0, x);
    }
    return done;
}

// zoh (docs/model.md §5.2): the controller samples at t_k and holds u over [t_k, t_k + h); its
// states advance after the plant step. Rolls out L::width lanes in lockstep until k = N or every
// lane has diverged. A lane that diverges is recorded and parked on the initial state: its later
// values are never used, and parking keeps NaN or huge angles out of the sine's slow path. Sensed:
// the law sees the sensor's output (`ring`: 2·delay·W doubles when setup.delay > 0), else the true
// state. `observe(SampleView)` sees every sample, before the step that follows it.
//
// Resume (early stop's merging, through rollout_zoh_chunk): the lanes, their state and outcomes
// are `group`'s columns (lanes, out and ring unused); runs samples k0 .. k1 − 1 (or to N, or until
// every lane is done), starting from the saved state unless k0 = 0, and saves the state at k1.
// Lanes with group.idle set count as abandoned from the start. The loop is the same either way.
template <class L, class Law, bool Sensed, class Observer = NoSampleObserver, bool Resume = false>
void rollout_zoh(const RolloutSetup& setup, const LaneSpec* lanes, LaneOutcome* out,
                 double* ring = nullptr, Observer&& observe = {}, const EarlyStop* early = nullptr,
                 GroupState* group = nullptr, std::int64_t k0 = 0, std::int64_t k1 = 0) {
    using D = typename L::D;
    using M = typename L::M;
    using State = typename Law::template State<L>;
    const LanePacks<L> p = [&] {
        if constexpr (Resume)
            return LanePacks<L>(*group);
        else
            return LanePacks<L>(lanes);
    }();
    const auto kc = Law::template coefficients<L>(setup, p.gains);
    const double h = setup.h, h2 = h / 2, h6 = h / 6;
    const std::int64_t N = setup.steps;
    const D theta0 = L::splat(setup.theta0), omega0 = L::splat(setup.omega0);
    const State x0 = Law::template initial<L>(setup);
    BasicMetricsAccumulator<L> metrics(setup.metrics);
    D th = theta0, om = omega0;
    State x = x0;
    M diverged = L::none(), abandoned = L::none();
    std::int64_t next_check = early ? early->every : -1;
    using SensorT = std::conditional_t<Sensed, Sensor<L>, NoSensor>;
    if constexpr (Resume) {
        out = group->out;
        ring = group->ring;
        if (k0 > 0) {
            th = L::load(group->theta);
            om = L::load(group->omega);
            for (int j = 0; j < State::size; ++j) x.v[j] = L::load(group->x[j]);
            metrics.restore(&group->metrics[0][0], kMaxBatchWidth, group->steady_count,
                            group->last_k);
            if (early) next_check = (k0 + early->every - 1) / early->every * early->every;
        }
        abandoned = L::load(group->idle) > L::splat(0.5);
    }
    if (!Resume || k0 == 0)
        for (int i = 0; i < L::width; ++i) out[i] = LaneOutcome{false, -1, {}, -1};
    [[maybe_unused]] SensorT sensor = [&] {
        if constexpr (Resume)
            return SensorT(setup, ring, ResumeAt{k0});
        else
            return SensorT(setup, ring);
    }();
    [[maybe_unused]] bool reached_end = false;

    for (std::int64_t k = Resume ? k0 : 0;; ++k) {
        if constexpr (Resume)
            if (k == k1) break;
        const double t = static_cast<double>(k) * h;
        const M left = L::mask_not(inside_finite_box<L>(th, om));
        if (L::any(L::mask_and(left, L::mask_not(diverged)))) [[unlikely]] {
            const M done =
                park_finished<L>(left, k, out, diverged, abandoned, th, om, x, x0, theta0, omega0);
            if (L::all(done)) break;
            if constexpr (Sensed) sensor.park(done);
        }
        const RefSample r = reference_at(setup.reference, t);
        const D sin_th = sine<L>(th);
        Measurement<L> m{th, om, sin_th};
        if constexpr (Sensed) m = sensor.template measure<kNeedsSine<Law>>(th, om);
        const auto c = Law::template law<L>(setup, kc, x, m, r);
        const D u = clip<L>(setup, c.u);
        const D e = r.th - th;
        metrics.add(k, t, th, r.th, e, u);
        observe_sample<L, Law>(observe, k, t, th, om, m, r, e, u, x, c);
        if (k == next_check) [[unlikely]] {
            next_check += early->every;
            abandoned = abandon_check<L>(*early, metrics, diverged, abandoned);
            record_abandoned<L>(out, abandoned, k);
            if (L::all(L::mask_or(diverged, abandoned))) break;
        }
        if (k == N) {
            reached_end = true;
            break;
        }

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
        x = Law::template zoh_update<L>(setup, kc, x, m, r, c, u);  // from sample k's values
    }
    if constexpr (Resume) {
        L::store(th, group->theta);
        L::store(om, group->omega);
        for (int j = 0; j < State::size; ++j) L::store(x.v[j], group->x[j]);
        metrics.save(&group->metrics[0][0], kMaxBatchWidth, group->steady_count, group->last_k);
        group->reached_end = reached_end;
        for (int i = 0; i < L::width; ++i) {
            out[i].diverged = L::lane(diverged, i);
            if (reached_end && !out[i].diverged && out[i].abandoned_at < 0)
                out[i].sums = metrics.sums(i);
        }
        return;
    }
    for (int i = 0; i < L::width; ++i) {
        out[i].diverged = L::lane(diverged, i);
        if (!out[i].diverged && out[i].abandoned_at < 0) out[i].sums = metrics.sums(i);
    }
}

// One chunk of a merged rollout (core/kernel_types.hpp GroupState): zoh, samples k0 .. k1 − 1.
template <class L, class Law, bool Sensed>
void rollout_zoh_chunk(const RolloutSetup& setup, GroupState& group, std::int64_t k0,
                       std::int64_t k1, const EarlyStop* early) {
    rollout_zoh<L, Law, Sensed, NoSampleObserver, true>(setup, nullptr, nullptr, nullptr,
                                                        NoSampleObserver{}, early, &group, k0, k1);
}

// One evaluation of the augmented ODE (continuous mode) at time t and state (θ, θ̇, x): the law
// from that state (the measurement is the true state), the clip, the plant's θ̈ and the law's
// state derivatives.
template <class L, class Law>
struct Stage {
    typename L::D omega_dot, u;
    typename Law::template State<L> x_dot;
    typename Law::template Output<L> out;
    RefSample r;
};

template <class L, class Law>
PENDULUM_SIMD_INLINE void continuous_stage(const RolloutSetup& setup, const LanePacks<L>& p,
                                           const typename Law::template Coefficients<L>& kc,
                                           double t, typename L::D th, typename L::D om,
                                           const typename Law::template State<L>& x,
                                           Stage<L, Law>& st) {
    st.r = reference_at(setup.reference, t);
    const Measurement<L> m{th, om, sine<L>(th)};
    st.out = Law::template law<L>(setup, kc, x, m, st.r);
    st.u = clip<L>(setup, st.out.u);
    st.omega_dot = plant_acceleration<L>(p, m.sin_theta, om, st.u, disturbance_at(setup, t));
    st.x_dot = Law::template derivative<L>(setup, kc, x, m, st.r, st.out, st.u);
}

// continuous: classical RK4 on the augmented state (θ, θ̇, the law's states), the law evaluated
// at every stage from that stage's state and time; the sample u_k of the metrics is u at
// (x_k, t_k). Lockstep, divergence and parking as in zoh.
//
// The stages run as a loop over a single inlined copy of the stage, and the weighted sum
// k1 + 2·k2 + 2·k3 + k4 is accumulated as the stages come, ((k1 + 2·k2) + 2·k3) + 1·k4: the same
// operations in the same order as the written sum (1·k4 is k4 exactly), so the same bits. Four
// inlined copies of a law with states made GCC 12 keep ~100 KB of the step's values on the stack
// (4-5x the zoh time per particle-step); one copy keeps them in registers. PeelFirstStage: stage
// 1 (with the sample's metrics and checks) runs before a loop over stages 2-4, two copies of the
// stage in all; else one loop over all four. Which is faster depends on the target's registers
// (core/batch_kernel.cpp chooses; the bits are the same either way).
template <class L, class Law, bool PeelFirstStage = false, class Observer = NoSampleObserver>
void rollout_continuous(const RolloutSetup& setup, const LaneSpec* lanes, LaneOutcome* out,
                        Observer&& observe = {}, const EarlyStop* early = nullptr) {
    using D = typename L::D;
    using M = typename L::M;
    using State = typename Law::template State<L>;
    const LanePacks<L> p(lanes);
    const auto kc = Law::template coefficients<L>(setup, p.gains);
    const double h = setup.h, h2 = h / 2, h6 = h / 6;
    const std::int64_t N = setup.steps;
    const D theta0 = L::splat(setup.theta0), omega0 = L::splat(setup.omega0);
    const State x0 = Law::template initial<L>(setup);
    BasicMetricsAccumulator<L> metrics(setup.metrics);
    D th = theta0, om = omega0;
    State x = x0;
    M diverged = L::none(), abandoned = L::none();
    for (int i = 0; i < L::width; ++i) out[i] = LaneOutcome{false, -1, {}, -1};
    std::int64_t next_check = early ? early->every : -1;
    // stage s runs at t + offset[s] from (θ, θ̇, x) + step[s]·(the previous stage's derivatives)
    const double offset[4] = {0.0, h2, h2, h};
    const double step[4] = {0.0, h2, h2, h};
    const double weight[4] = {1.0, 2.0, 2.0, 1.0};

    for (std::int64_t k = 0;; ++k) {
        const double t = static_cast<double>(k) * h;
        const M left = L::mask_not(inside_finite_box<L>(th, om));
        if (L::any(L::mask_and(left, L::mask_not(diverged)))) [[unlikely]] {
            const M done =
                park_finished<L>(left, k, out, diverged, abandoned, th, om, x, x0, theta0, omega0);
            if (L::all(done)) break;
        }
        Stage<L, Law> st;
        if constexpr (PeelFirstStage) {
            // stage 1, at (x_k, t_k): sample k's u, the metrics and the checks
            continuous_stage<L, Law>(setup, p, kc, t, th, om, x, st);
            {
                const D e = st.r.th - th;
                metrics.add(k, t, th, st.r.th, e, st.u);
                if constexpr (kObserves<Observer>)
                    observe_sample<L, Law>(observe, k, t, th, om,
                                           Measurement<L>{th, om, L::splat(0.0)}, st.r, e, st.u, x,
                                           st.out);
                if (k == next_check) [[unlikely]] {
                    next_check += early->every;
                    abandoned = abandon_check<L>(*early, metrics, diverged, abandoned);
                    record_abandoned<L>(out, abandoned, k);
                    if (L::all(L::mask_or(diverged, abandoned))) break;
                }
                if (k == N) break;
            }
            // the running weighted sums of the derivatives, and the last stage's derivatives
            D sum_t = om, sum_w = st.omega_dot;
            State sum_x = st.x_dot;
            D d_t = om, d_w = st.omega_dot;
            State d_x = st.x_dot;
#pragma GCC unroll 1
            for (int s = 1; s < 4; ++s) {
                // (θ, θ̇, x) + step[s]·(the previous stage's derivatives)
                const D th_s = th + step[s] * d_t;
                const D om_s = om + step[s] * d_w;
                const State x_s = advance<L>(x, step[s], d_x);
                continuous_stage<L, Law>(setup, p, kc, t + offset[s], th_s, om_s, x_s, st);
                sum_t = sum_t + weight[s] * om_s;
                sum_w = sum_w + weight[s] * st.omega_dot;
                sum_x = advance<L>(sum_x, weight[s], st.x_dot);
                d_t = om_s;
                d_w = st.omega_dot;
                d_x = st.x_dot;
            }
            th = th + h6 * sum_t;
            om = om + h6 * sum_w;
            x = advance<L>(x, h6, sum_x);
        } else {
            // the stage's state, and the running weighted sums of the derivatives
            D th_s = th, om_s = om, sum_t = om, sum_w = om;
            State x_s = x, sum_x = x;
            bool last = false;
#pragma GCC unroll 1
            for (int s = 0; s < 4; ++s) {
                if (s > 0) {  // (θ, θ̇, x) + step[s]·(the previous stage's derivatives)
                    th_s = th + step[s] * th_s;
                    om_s = om + step[s] * om_s;
                    x_s = advance<L>(x, step[s], x_s);
                }
                continuous_stage<L, Law>(setup, p, kc, t + offset[s], th_s, om_s, x_s, st);
                if (s == 0) {
                    const D e = st.r.th - th;
                    metrics.add(k, t, th, st.r.th, e, st.u);
                    if constexpr (kObserves<Observer>)
                        observe_sample<L, Law>(observe, k, t, th, om,
                                               Measurement<L>{th, om, L::splat(0.0)}, st.r, e, st.u,
                                               x, st.out);
                    if (k == next_check) [[unlikely]] {
                        next_check += early->every;
                        abandoned = abandon_check<L>(*early, metrics, diverged, abandoned);
                        record_abandoned<L>(out, abandoned, k);
                        if (L::all(L::mask_or(diverged, abandoned))) {
                            last = true;
                            break;
                        }
                    }
                    if (k == N) {
                        last = true;
                        break;
                    }
                    sum_t = om_s;
                    sum_w = st.omega_dot;
                    sum_x = st.x_dot;
                } else {
                    sum_t = sum_t + weight[s] * om_s;
                    sum_w = sum_w + weight[s] * st.omega_dot;
                    sum_x = advance<L>(sum_x, weight[s], st.x_dot);
                }
                // the next stage's state advances along this stage's derivatives
                th_s = om_s;
                om_s = st.omega_dot;
                x_s = st.x_dot;
            }
            if (last) break;
            th = th + h6 * sum_t;
            om = om + h6 * sum_w;
            x = advance<L>(x, h6, sum_x);
        }
    }
    for (int i = 0; i < L::width; ++i) {
        out[i].diverged = L::lane(diverged, i);
        if (!out[i].diverged && out[i].abandoned_at < 0) out[i].sums = metrics.sums(i);
    }
}

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace simd
}  // namespace pendulum
