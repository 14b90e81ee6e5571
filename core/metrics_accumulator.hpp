#pragma once
// The online sums behind the metrics of docs/model.md §7, written once for any lane pack
// (core/lanes.hpp). MetricsAccumulator (core/metrics.hpp) is the scalar instance; the batched
// rollout runs the same code on W lanes, so both sum in the same order and agree bit for bit.
#include <cstdint>

#include "core/lanes.hpp"

namespace pendulum {

enum class Metric {
    itae,
    iae,
    ise,
    itse,
    rmse,
    steady_state_error_deg,
    settling_time,
    overshoot_pct,
    chattering,
    control_energy,
    peak_u,
};

// A set of metrics, bit i for Metric i.
using MetricMask = std::uint32_t;
constexpr MetricMask metric_bit(Metric m) { return MetricMask{1} << static_cast<int>(m); }

// These two cross from the target-specific kernel code to the rest of the program, so they are
// plain aggregates: no default member initialisers, hence no constructor that the kernel's
// translation units could emit (see core/lanes.hpp on multi-target builds).

// Everything the accumulator needs that is the same for every lane of a batch.
struct MetricsSetup {
    double h;
    double steady_from;     // horizon − 0.5 − 1e-9: the steady-state window
    bool step;              // a step reference with Δ = θd − θ(0) ≠ 0: settling, overshoot
    double band;            // 0.02·|Δ|
    double excursion_sign;  // sign(Δ)
    double abs_delta;       // |Δ|
    MetricMask wanted;      // the metrics to sum; a cost needs only its own (docs/model.md §8)
};

// One rollout's sums, before the divisions of finish_metrics (core/metrics.hpp).
struct MetricSums {
    double itae, iae, ise, itse;
    double sum_e2, steady_sum;
    std::int64_t steady_count;
    std::int64_t last_outside;  // last k with |e_k| > band, −1 if none
    std::int64_t last_k;
    double max_excursion, chattering, energy, peak_u;
};

namespace simd {
inline namespace PENDULUM_SIMD_TARGET {

// Feeds on samples k = 0..N in order (docs/model.md §7 literally: trapezoid T(y) = Σ_{k<N} h·(y_k +
// y_{k+1})/2 accumulated in k order). t and θd are the same for every lane.
template <class L>
class BasicMetricsAccumulator {
  public:
    using D = typename L::D;

    explicit BasicMetricsAccumulator(const MetricsSetup& setup)
        : setup_(setup), last_outside_(L::splat(-1.0)) {}

    // Each metric is summed only if wanted (a branch the same for every sample, so free).
    PENDULUM_SIMD_INLINE void add(std::int64_t k, double t, D theta, double theta_ref, D e, D u) {
        const double h = setup_.h;
        const D abs_e = abs<L>(e);
        const D e2 = e * e;
        if (wants(Metric::itae)) {
            const D y = t * abs_e;
            if (k > 0) itae_ = itae_ + h * (prev_itae_ + y) / 2;
            prev_itae_ = y;
        }
        if (wants(Metric::iae)) {
            if (k > 0) iae_ = iae_ + h * (prev_iae_ + abs_e) / 2;
            prev_iae_ = abs_e;
        }
        if (wants(Metric::ise)) {
            if (k > 0) ise_ = ise_ + h * (prev_ise_ + e2) / 2;
            prev_ise_ = e2;
        }
        if (wants(Metric::itse)) {
            const D y = t * e2;
            if (k > 0) itse_ = itse_ + h * (prev_itse_ + y) / 2;
            prev_itse_ = y;
        }
        if (wants(Metric::chattering)) {
            if (k > 0) chattering_ = chattering_ + abs<L>(u - prev_u_);
            prev_u_ = u;
        }
        if (wants(Metric::rmse)) sum_e2_ = sum_e2_ + e2;
        if (t >= setup_.steady_from) {
            if (wants(Metric::steady_state_error_deg)) steady_sum_ = steady_sum_ + abs_e;
            ++steady_count_;
        }
        if (setup_.step) {
            // k ≤ N ≤ 2·10^7 (kMaxSamples) is exact as a double
            if (wants(Metric::settling_time))
                last_outside_ = L::select(abs_e > L::splat(setup_.band),
                                          L::splat(static_cast<double>(k)), last_outside_);
            if (wants(Metric::overshoot_pct))
                max_excursion_ =
                    max<L>(max_excursion_, setup_.excursion_sign * (theta - theta_ref));
        }
        if (wants(Metric::control_energy)) energy_ = energy_ + h * (u * u);
        if (wants(Metric::peak_u)) peak_u_ = max<L>(peak_u_, abs<L>(u));
        last_k_ = k;
    }

    const MetricsSetup& setup() const { return setup_; }

    // The value so far of a metric that never decreases along a rollout (itae, iae, ise, itse,
    // chattering, control_energy, peak_u): what finish_metrics would report if the rollout ended
    // at the last sample added. 0 for the others (early stop never asks for them).
    PENDULUM_SIMD_INLINE D running(Metric m) const {
        switch (m) {
            case Metric::itae:
                return itae_;
            case Metric::iae:
                return iae_;
            case Metric::ise:
                return ise_;
            case Metric::itse:
                return itse_;
            case Metric::chattering:
                return chattering_;
            case Metric::control_energy:
                return energy_;
            case Metric::peak_u:
                return peak_u_;
            default:
                return L::splat(0);
        }
    }

    MetricSums sums(int lane) const {
        MetricSums s{};
        s.itae = L::lane(itae_, lane);
        s.iae = L::lane(iae_, lane);
        s.ise = L::lane(ise_, lane);
        s.itse = L::lane(itse_, lane);
        s.sum_e2 = L::lane(sum_e2_, lane);
        s.steady_sum = L::lane(steady_sum_, lane);
        s.steady_count = steady_count_;
        s.last_outside = static_cast<std::int64_t>(L::lane(last_outside_, lane));
        s.last_k = last_k_;
        s.max_excursion = L::lane(max_excursion_, lane);  // starts at 0: max(0, ...) of §4
        s.chattering = L::lane(chattering_, lane);
        s.energy = L::lane(energy_, lane);
        s.peak_u = L::lane(peak_u_, lane);
        return s;
    }

    // Early stop's merging (core/kernel_types.hpp GroupState): the per-lane sums as packs, value i
    // at values + i·stride (lane j of the pack at + j), and the counts every lane shares. restore
    // after save gives back the same accumulator, bit for bit.
    static constexpr int lane_values = 16;
    void save(double* values, int stride, std::int64_t& steady_count, std::int64_t& last_k) const {
        const D* const v[lane_values] = {
            &prev_itae_,     &prev_iae_,   &prev_ise_, &prev_itse_, &prev_u_,     &itae_,
            &iae_,           &ise_,        &itse_,     &sum_e2_,    &steady_sum_, &last_outside_,
            &max_excursion_, &chattering_, &energy_,   &peak_u_};
        for (int i = 0; i < lane_values; ++i) L::store(*v[i], values + i * stride);
        steady_count = steady_count_;
        last_k = last_k_;
    }
    void restore(const double* values, int stride, std::int64_t steady_count, std::int64_t last_k) {
        D* const v[lane_values] = {&prev_itae_,     &prev_iae_,   &prev_ise_,   &prev_itse_,
                                   &prev_u_,        &itae_,       &iae_,        &ise_,
                                   &itse_,          &sum_e2_,     &steady_sum_, &last_outside_,
                                   &max_excursion_, &chattering_, &energy_,     &peak_u_};
        for (int i = 0; i < lane_values; ++i) *v[i] = L::load(values + i * stride);
        steady_count_ = steady_count;
        last_k_ = last_k;
    }

  private:
    // (not metric_bit: this code calls nothing from outside its target's namespace, lanes.hpp)
    bool wants(Metric m) const { return ((setup_.wanted >> static_cast<int>(m)) & 1) != 0; }

    MetricsSetup setup_;
    D prev_itae_ = L::splat(0), prev_iae_ = L::splat(0), prev_ise_ = L::splat(0),
      prev_itse_ = L::splat(0), prev_u_ = L::splat(0);
    D itae_ = L::splat(0), iae_ = L::splat(0), ise_ = L::splat(0), itse_ = L::splat(0);
    D sum_e2_ = L::splat(0), steady_sum_ = L::splat(0);
    std::int64_t steady_count_ = 0;
    D last_outside_;
    std::int64_t last_k_ = -1;
    D max_excursion_ = L::splat(0);
    D chattering_ = L::splat(0), energy_ = L::splat(0), peak_u_ = L::splat(0);
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace simd
}  // namespace pendulum
