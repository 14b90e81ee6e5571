#include "core/metrics.hpp"

#include <numbers>

namespace pendulum {

std::string_view metric_name(Metric m) {
    switch (m) {
        case Metric::itae:
            return "itae";
        case Metric::iae:
            return "iae";
        case Metric::ise:
            return "ise";
        case Metric::itse:
            return "itse";
        case Metric::rmse:
            return "rmse";
        case Metric::steady_state_error_deg:
            return "steady_state_error_deg";
        case Metric::settling_time:
            return "settling_time";
        case Metric::overshoot_pct:
            return "overshoot_pct";
        case Metric::chattering:
            return "chattering";
        case Metric::control_energy:
            return "control_energy";
        case Metric::peak_u:
            return "peak_u";
    }
    return "?";
}

std::optional<Metric> parse_metric(std::string_view name) {
    for (Metric m : kAllMetrics)
        if (metric_name(m) == name) return m;
    return std::nullopt;
}

std::optional<double> Metrics::get(Metric m) const {
    switch (m) {
        case Metric::itae:
            return itae;
        case Metric::iae:
            return iae;
        case Metric::ise:
            return ise;
        case Metric::itse:
            return itse;
        case Metric::rmse:
            return rmse;
        case Metric::steady_state_error_deg:
            return steady_state_error_deg;
        case Metric::settling_time:
            return settling_time;
        case Metric::overshoot_pct:
            return overshoot_pct;
        case Metric::chattering:
            return chattering;
        case Metric::control_energy:
            return control_energy;
        case Metric::peak_u:
            return peak_u;
    }
    return std::nullopt;
}

MetricsSetup metrics_setup(double h, double horizon, std::optional<double> step_delta,
                           MetricMask wanted) {
    MetricsSetup s{};
    s.h = h;
    s.wanted = wanted;
    s.steady_from = horizon - 0.5 - 1e-9;
    if (step_delta && *step_delta != 0.0) {
        s.step = true;
        s.band = 0.02 * std::abs(*step_delta);
        s.excursion_sign = *step_delta > 0 ? 1.0 : -1.0;
        s.abs_delta = std::abs(*step_delta);
    }
    return s;
}

Metrics finish_metrics(const MetricSums& sums, const MetricsSetup& setup) {
    Metrics out;
    out.itae = sums.itae;
    out.iae = sums.iae;
    out.ise = sums.ise;
    out.itse = sums.itse;
    const std::int64_t samples = sums.last_k + 1;  // N + 1
    out.rmse = std::sqrt(sums.sum_e2 / static_cast<double>(samples));
    // The window t ≥ horizon − 0.5 s always holds the last sample, so the count is ≥ 1.
    out.steady_state_error_deg =
        sums.steady_count > 0
            ? sums.steady_sum / static_cast<double>(sums.steady_count) * (180.0 / std::numbers::pi)
            : 0.0;
    if (setup.step) {
        const std::int64_t n = sums.last_k;
        if (sums.last_outside < 0)
            out.settling_time = 0.0;
        else if (sums.last_outside < n)
            out.settling_time = static_cast<double>(sums.last_outside + 1) * setup.h;
        // last_outside == N: never settles, stays null
        out.overshoot_pct = 100.0 * sums.max_excursion / setup.abs_delta;
        if (!(setup.wanted & metric_bit(Metric::settling_time))) out.settling_time.reset();
        if (!(setup.wanted & metric_bit(Metric::overshoot_pct))) out.overshoot_pct.reset();
    }
    out.chattering = sums.chattering;
    out.control_energy = sums.energy;
    out.peak_u = sums.peak_u;
    return out;
}

}  // namespace pendulum
