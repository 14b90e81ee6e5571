#include "core/simulator.hpp"

#include "core/rollout_kernel.hpp"
#include "core/rollout_setup.hpp"

namespace pendulum {

namespace {

// The scalar pack: `rollout` is the one-lane instance of the kernel the batched path runs.
using S = simd::Lanes<1>;
using simd::ControlOutput;
using simd::RefSample;

// Appends each sample to a trajectory (simulate --trajectory).
struct TrajectoryRecorder {
    const RolloutSetup& setup;
    std::vector<TrajectorySample>& out;

    void operator()(std::int64_t, double t, double th, double om, const RefSample& r,
                    const ControlOutput<S>& c, double z, double ph) const {
        out.push_back({t, th, om, r.th, c.e, c.u, c.s, z, ph, simd::disturbance_at(setup, t)});
    }
};

struct Derivative {
    double th, om, z, ph;
};

// continuous: the controller inside the ODE; RK4 on (θ, θ̇, z, φ̂), u recomputed per stage.
template <ControllerKind K>
inline Derivative augmented_rhs(const RolloutSetup& setup, const simd::LanePacks<S>& p, double t,
                                double th, double om, double z, double ph,
                                ControlOutput<S>* control_out = nullptr) {
    const RefSample r = simd::reference_at(setup.reference, t);
    const double sin_th = simd::sine<S>(th);
    const ControlOutput<S> c = simd::control_law<S, K>(setup, p, th, om, sin_th, r, z, ph);
    if (control_out) *control_out = c;
    return {om, simd::plant_acceleration<S>(p, sin_th, om, c.u, simd::disturbance_at(setup, t)),
            simd::sgn<S>(c.s), -p.n_over_J * c.s};
}

template <ControllerKind K, class Observer>
RolloutResult rollout_continuous(const RolloutSetup& setup, const LaneSpec& lane,
                                 Observer&& observe) {
    const simd::LanePacks<S> p(&lane);
    const double h = setup.h, h2 = h / 2, h6 = h / 6;
    const std::int64_t N = setup.steps;
    simd::BasicMetricsAccumulator<S> metrics(setup.metrics);
    double th = setup.theta0, om = setup.omega0, z = 0.0, ph = setup.phihat0;
    for (std::int64_t k = 0;; ++k) {
        const double t = static_cast<double>(k) * h;
        if (!simd::inside_finite_box<S>(th, om)) return {true, k, {}};
        ControlOutput<S> c{};
        const Derivative k1 = augmented_rhs<K>(setup, p, t, th, om, z, ph, &c);
        const RefSample r = simd::reference_at(setup.reference, t);  // k1's own sample, again
        metrics.add(k, t, th, r.th, c.e, c.u);
        observe(k, t, th, om, r, c, z, ph);
        if (k == N) break;

        const Derivative k2 = augmented_rhs<K>(setup, p, t + h2, th + h2 * k1.th, om + h2 * k1.om,
                                               z + h2 * k1.z, ph + h2 * k1.ph);
        const Derivative k3 = augmented_rhs<K>(setup, p, t + h2, th + h2 * k2.th, om + h2 * k2.om,
                                               z + h2 * k2.z, ph + h2 * k2.ph);
        const Derivative k4 = augmented_rhs<K>(setup, p, t + h, th + h * k3.th, om + h * k3.om,
                                               z + h * k3.z, ph + h * k3.ph);
        th = th + h6 * (k1.th + 2 * k2.th + 2 * k3.th + k4.th);
        om = om + h6 * (k1.om + 2 * k2.om + 2 * k3.om + k4.om);
        z = z + h6 * (k1.z + 2 * k2.z + 2 * k3.z + k4.z);
        ph = ph + h6 * (k1.ph + 2 * k2.ph + 2 * k3.ph + k4.ph);
    }
    return {false, -1, finish_metrics(metrics.sums(0), setup.metrics)};
}

template <ControllerKind K, class Observer>
RolloutResult rollout_mode(SimulationMode mode, const RolloutSetup& setup, const LaneSpec& lane,
                           Observer&& observe) {
    if (mode == SimulationMode::continuous) return rollout_continuous<K>(setup, lane, observe);
    LaneOutcome outcome;
    simd::rollout_zoh<S, K>(setup, &lane, &outcome, observe);
    return rollout_result(outcome, setup.metrics);
}

template <ControllerKind K>
RolloutResult dispatch_observer(SimulationMode mode, const RolloutSetup& setup,
                                const LaneSpec& lane, std::vector<TrajectorySample>* trajectory) {
    if (trajectory)
        return rollout_mode<K>(mode, setup, lane, TrajectoryRecorder{setup, *trajectory});
    return rollout_mode<K>(mode, setup, lane, simd::NoSampleObserver{});
}

}  // namespace

RolloutResult rollout(const Scenario& scenario, ControllerKind controller,
                      std::span<const double> gains, const PlantParams& simulated,
                      std::vector<TrajectorySample>* trajectory) {
    const RolloutProblem problem(scenario);
    const LaneSpec lane = lane_spec(scenario, gains, simulated);
    if (trajectory) {
        trajectory->clear();
        trajectory->reserve(static_cast<std::size_t>(scenario.steps) + 1);
    }
    const RolloutSetup& setup = problem.setup();
    switch (controller) {
        case ControllerKind::smc:
            return dispatch_observer<ControllerKind::smc>(scenario.mode, setup, lane, trajectory);
        case ControllerKind::stsmc:
            return dispatch_observer<ControllerKind::stsmc>(scenario.mode, setup, lane, trajectory);
        case ControllerKind::astsmc:
            return dispatch_observer<ControllerKind::astsmc>(scenario.mode, setup, lane,
                                                             trajectory);
    }
    return {true, 0, {}};
}

double weighted_cost(const Scenario& scenario, const Metrics& metrics) {
    double cost = 0.0;
    for (const auto& term : scenario.cost)
        cost += term.weight * metrics.get(term.metric).value_or(0.0);
    return cost;
}

MetricMask cost_metrics(const Scenario& scenario) {
    MetricMask mask = 0;
    for (const auto& term : scenario.cost) mask |= metric_bit(term.metric);
    return mask;
}

std::vector<PlantParams> simulated_plants(const Scenario& scenario) {
    if (scenario.plant_variants.empty()) return {scenario.plant};
    std::vector<PlantParams> plants;
    plants.reserve(scenario.plant_variants.size());
    for (const auto& f : scenario.plant_variants)
        plants.push_back(apply_factors(scenario.plant, f));
    return plants;
}

std::optional<double> aggregate_costs(const Scenario& scenario,
                                      std::span<const std::optional<double>> per_plant) {
    double acc = 0.0;
    for (std::size_t i = 0; i < per_plant.size(); ++i) {
        if (!per_plant[i]) return std::nullopt;
        if (scenario.aggregate == Aggregate::mean)
            acc += *per_plant[i];
        else
            acc = i == 0 ? *per_plant[i] : std::max(acc, *per_plant[i]);
    }
    if (scenario.aggregate == Aggregate::mean) acc /= static_cast<double>(per_plant.size());
    return acc;
}

ScenarioEvaluation evaluate_scenario(const Scenario& scenario, ControllerKind controller,
                                     std::span<const double> gains) {
    const auto plants = simulated_plants(scenario);
    std::vector<std::optional<double>> costs;
    std::optional<RolloutResult> first;
    for (const auto& p : plants) {
        RolloutResult r = rollout(scenario, controller, gains, p);
        costs.push_back(r.diverged ? std::nullopt
                                   : std::optional<double>(weighted_cost(scenario, r.metrics)));
        if (!first) first = r;
    }
    ScenarioEvaluation out;
    out.cost = aggregate_costs(scenario, costs);
    out.diverged = !out.cost.has_value();
    const RolloutResult nominal = scenario.plant_variants.empty()
                                      ? *first
                                      : rollout(scenario, controller, gains, scenario.plant);
    if (!nominal.diverged) out.metrics = nominal.metrics;
    return out;
}

}  // namespace pendulum
