#include "apps/check/check_cli.hpp"

#include <fmt/format.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "apps/check/check_report.hpp"
#include "apps/check/robustness.hpp"
#include "apps/common/app_common.hpp"
#include "apps/plot/gnuplot.hpp"
#include "core/atomic_file.hpp"
#include "core/errors.hpp"
#include "core/json_reader.hpp"

namespace pendulum::check {

namespace {

using Json = nlohmann::ordered_json;

constexpr std::int64_t kMaxSamples = 1'000'000;

std::string gains_text(const std::vector<double>& g) {
    std::string s;
    for (std::size_t i = 0; i < g.size(); ++i)
        s += fmt::format("{}{}", i ? "," : "", g[i]);  // shortest round trip
    return s;
}

Json factors_json(const PlantFactors& f) {
    Json j = Json::object();
    for (std::size_t p = 0; p < kParamNames.size(); ++p) j[kParamNames[p]] = factor_of(f, p);
    return j;
}

Json run_json(const PlantRun& r) {
    Json j;
    j["factors"] = factors_json(r.factors);
    j["diverged"] = r.result.diverged;
    j["cost"] = app::optional_number(r.cost);
    j["metrics"] = r.result.diverged ? Json(nullptr) : app::metrics_json(r.result.metrics);
    return j;
}

Json quantiles_json(const std::optional<Quantiles>& q) {
    if (!q) return nullptr;
    return Json{{"p5", q->p5}, {"p50", q->p50}, {"p95", q->p95}};
}

Json spread_json(const Spread& s) {
    Json j = Json::object();
    for (std::size_t p = 0; p < kParamNames.size(); ++p)
        if (s.lo[p] < s.hi[p]) j[kParamNames[p]] = Json::array({s.lo[p], s.hi[p]});
    return j;
}

std::string number_or(const std::optional<double>& x, const char* none = "null") {
    return x ? fmt::format("{:.6g}", *x) : std::string(none);
}

std::string plant_row(const std::string& label, const PlantRun& r,
                      const std::vector<std::size_t>& params) {
    std::string s = fmt::format("  {:<12}", label);
    for (std::size_t p : params) s += fmt::format(" {:>6.3f}", factor_of(r.factors, p));
    if (r.result.diverged) return s + "  diverged\n";
    const Metrics& m = r.result.metrics;
    s += fmt::format(" {:>12} {:>11.5g} {:>9.4g} {:>11.5g} {:>10} {:>9}\n", number_or(r.cost),
                     m.itae, m.peak_u, m.chattering, number_or(m.overshoot_pct),
                     number_or(m.settling_time));
    return s;
}

std::string plant_header(const std::vector<std::size_t>& params) {
    std::string s = fmt::format("  {:<12}", "plant");
    for (std::size_t p : params) s += fmt::format(" {:>6}", kParamNames[p]);
    return s + fmt::format(" {:>12} {:>11} {:>9} {:>11} {:>10} {:>9}\n", "cost", "itae", "peak_u",
                           "chattering", "overshoot%", "settling");
}

std::string factors_text(const PlantFactors& f, const std::vector<std::size_t>& params) {
    std::string s;
    for (std::size_t p : params)
        s += fmt::format("{}{}={:.4f}", s.empty() ? "" : " ", kParamNames[p], factor_of(f, p));
    return s;
}

// The scenario file that replays one plant: the scenario as written, its variants replaced by
// that plant's factors (so `simulate`'s cost is that plant's cost).
std::string replay_scenario(const Scenario& s, const PlantFactors& f, std::size_t index) {
    Json j = Json::parse(read_text_file(s.source, "scenario file"));
    j["name"] = fmt::format("{}-worst-sample", s.name);
    j["description"] = fmt::format(
        "tuner check's worst Monte Carlo sample #{} of {}: the plant's factors as the only variant",
        index, s.name);
    j["plant_variants"] = Json::array({factors_json(f)});
    return j.dump(2) + "\n";
}

std::string text_report(const CheckRequest& req, const CheckReport& rep, const CheckOptions& o,
                        const std::string& replay) {
    const Scenario& s = req.scenario;
    const auto params = shown_params(s, req.spread);
    std::string out;
    out += fmt::format("scenario    {} ({})\n", s.name, s.source);
    out += fmt::format("controller  {}  {}\n", o.controller,
                       app::format_gains(req.controller, req.gains));
    out +=
        fmt::format("cost        {} ({} over {} plant(s), as simulate reports it)\n",
                    number_or(rep.scenario_cost, "null (a plant diverged)"),
                    aggregate_name(s.aggregate), std::max<std::size_t>(1, s.plant_variants.size()));
    out +=
        "\nper plant (factors on the nominal plant; cost: the scenario's weights on that plant)\n";
    out += plant_header(params);
    out += plant_row("nominal", rep.nominal, params);
    for (std::size_t i = 0; i < rep.variants.size(); ++i)
        out += plant_row(fmt::format("variant {}", i), rep.variants[i], params);
    if (rep.worst_variant)
        out += fmt::format("worst       variant {} ({}): cost {}\n", *rep.worst_variant,
                           factors_text(rep.variants[*rep.worst_variant].factors, params),
                           number_or(rep.variants[*rep.worst_variant].cost, "diverged"));

    const MonteCarlo& mc = rep.monte_carlo;
    std::string ranges;
    for (std::size_t p = 0; p < kParamNames.size(); ++p)
        if (mc.spread.lo[p] < mc.spread.hi[p])
            ranges +=
                fmt::format(" {} [{:g}, {:g}]", kParamNames[p], mc.spread.lo[p], mc.spread.hi[p]);
    out +=
        fmt::format("\nMonte Carlo {} samples (seed {}), uniform factors{}\n", mc.samples, mc.seed,
                    ranges.empty() ? " none (every sample is the nominal plant)" : ranges);
    if (s.sensor.present)
        out += fmt::format("            sensor: quantization {:g} rad, delay {} sample(s)\n",
                           s.sensor.quantization, s.sensor.delay);
    out += fmt::format("  {:<24} {:>12} {:>12} {:>12}\n", "quantile", "5 %", "50 %", "95 %");
    const auto qrow = [&](std::string_view name, const std::optional<Quantiles>& q) {
        if (!q) return fmt::format("  {:<24} {:>12} {:>12} {:>12}\n", name, "null", "null", "null");
        return fmt::format("  {:<24} {:>12.6g} {:>12.6g} {:>12.6g}\n", name, q->p5, q->p50, q->p95);
    };
    out += qrow("cost", mc.cost);
    for (const auto& [m, q] : mc.metrics) out += qrow(metric_name(m), q);
    const auto count = [&](double frac) {
        return static_cast<std::size_t>(std::llround(frac * static_cast<double>(mc.samples)));
    };
    out += fmt::format("diverged    {} of {} ({:.1f} %)\n", count(mc.diverged_fraction), mc.samples,
                       100 * mc.diverged_fraction);
    if (mc.saturated_fraction)
        out += fmt::format("saturated   {} of {} ({:.1f} %) reached u_max = {:g} V\n",
                           count(*mc.saturated_fraction), mc.samples, 100 * *mc.saturated_fraction,
                           *s.u_max);
    if (mc.worst) {
        const PlantRun& w = mc.runs[*mc.worst];
        out += fmt::format("worst       sample {} ({}): cost {}\n", *mc.worst,
                           factors_text(w.factors, params), number_or(w.cost, "diverged"));
        out += fmt::format("replay      simulate --controller {} --gains {} --scenario {}\n",
                           o.controller, gains_text(req.gains), replay);
    }
    if (rep.mc_violating_fraction)
        out += fmt::format("limits      {} of {} samples ({:.1f} %) violate a limit\n",
                           count(*rep.mc_violating_fraction), mc.samples,
                           100 * *rep.mc_violating_fraction);
    if (!rep.limits.empty()) out += "\n" + app::limits_text(rep.limits, s);
    out += "\n" + app::sensitivity_text(rep.sensitivity);
    return out;
}

Json json_report(const CheckRequest& req, const CheckReport& rep, const CheckOptions& o,
                 const std::string& replay) {
    Json j;
    j["controller"] = o.controller;
    j["gains"] = req.gains;
    j["scenario"] = req.scenario.name;
    j["cost"] = app::optional_number(rep.scenario_cost);
    j["nominal"] = run_json(rep.nominal);
    Json variants = Json::array();
    for (const auto& v : rep.variants) variants.push_back(run_json(v));
    j["variants"] = variants;
    j["worst_variant"] = rep.worst_variant ? Json(*rep.worst_variant) : Json(nullptr);
    const MonteCarlo& mc = rep.monte_carlo;
    Json m;
    m["samples"] = mc.samples;
    m["seed"] = mc.seed;
    m["spread"] = spread_json(mc.spread);
    m["diverged_fraction"] = mc.diverged_fraction;
    m["saturated_fraction"] = app::optional_number(mc.saturated_fraction);
    Json q;
    q["cost"] = quantiles_json(mc.cost);
    for (const auto& [metric, mq] : mc.metrics)
        q[std::string(metric_name(metric))] = quantiles_json(mq);
    m["quantiles"] = q;
    if (mc.worst) {
        Json w = run_json(mc.runs[*mc.worst]);
        w["index"] = *mc.worst;
        w["scenario_file"] = replay;
        w["simulate"] = fmt::format("simulate --controller {} --gains {} --scenario {}",
                                    o.controller, gains_text(req.gains), replay);
        m["worst"] = w;
    } else {
        m["worst"] = nullptr;
    }
    j["monte_carlo"] = m;
    j["sensitivity"] = app::sensitivity_json(rep.sensitivity);
    j["feasible"] = req.scenario.limits.empty() ? Json(nullptr) : Json(limits_hold(rep.limits));
    j["limits"] = app::limits_json(rep.limits);
    j["monte_carlo"]["violating_fraction"] = app::optional_number(rep.mc_violating_fraction);
    return j;
}

}  // namespace

void add_check_command(CLI::App& app, CheckOptions& o) {
    o.command = app.add_subcommand(
        "check",
        "judge a gain vector before it goes on a rig: every plant variant, a seeded Monte "
        "Carlo over the plant, the worst sample to replay (docs/cli.md §7)");
    CLI::App& c = *o.command;
    c.add_option("--controller", o.controller, controller_names_text() + " (required)");
    c.add_option("--gains", o.gains, "comma-separated gains in the law's order (required)");
    c.add_option("--scenario", o.scenario_path,
                 "a shipped scenario's name (e.g. hardware-robust) or a scenario JSON file")
        ->capture_default_str();
    c.add_option("--samples", o.samples, "Monte Carlo samples of the plant")
        ->capture_default_str()
        ->check(app::whole_number());
    c.add_option("--spread", o.spread,
                 "relative spread per plant parameter, e.g. J=0.2,C=0.2,km=0.2 (default: the "
                 "scenario's variant range, else J, C, km +-20 %)");
    c.add_option("--seed", o.seed, "Monte Carlo seed (0 to 2^63 - 1)")
        ->capture_default_str()
        ->check(app::whole_number());
    c.add_option("--threads", o.threads, "worker threads (0: all cores)")
        ->capture_default_str()
        ->check(app::whole_number());
    c.add_option("--replay", o.replay_path,
                 "where to write the worst sample's scenario (default: "
                 "check-SCENARIO-CONTROLLER-worst.json in the current folder)");
    c.add_option("--report", o.report_dir,
                 "also write DIR/report.md with PNG figures (gnuplot): the Monte Carlo cost "
                 "histogram, the step responses of the nominal, best and worst samples, the "
                 "fragility curve");
    c.add_flag("--json", o.json, "print one JSON object (docs/cli.md §7)");
}

int run_check_command(const CheckOptions& o, const std::atomic<bool>* cancel) {
    if (o.controller.empty())
        throw app::UsageError("--controller", "is required (" + controller_names_text() + ")");
    if (o.gains.empty()) throw app::UsageError("--gains", "is required, e.g. --gains 6.8,5,3.8");
    CheckRequest req;
    req.controller = app::parse_controller_flag("--controller", o.controller);
    req.gains = app::parse_gains_flag("--gains", o.gains, req.controller);
    req.scenario = app::load_scenario_flag("--scenario", o.scenario_path);
    if (o.samples < 1 || o.samples > kMaxSamples)
        throw app::UsageError("--samples",
                              fmt::format("must be 1 to {}, got {}", kMaxSamples, o.samples));
    if (o.seed < 0) throw app::UsageError("--seed", fmt::format("must be >= 0, got {}", o.seed));
    if (o.threads < 0 || o.threads > app::kMaxThreads)
        throw app::UsageError("--threads",
                              fmt::format("must be 0 to {}, got {}", app::kMaxThreads, o.threads));
    req.samples = static_cast<std::size_t>(o.samples);
    req.seed = static_cast<std::uint64_t>(o.seed);
    req.threads = o.threads;
    req.spread = default_spread(req.scenario);
    if (!o.spread.empty()) req.spread = parse_spread("--spread", o.spread, req.spread);
    // The default replay file goes beside the report when there is one, else into the current
    // folder (docs/cli.md §7).
    const std::string default_replay =
        fmt::format("check-{}-{}-worst.json", app::file_name_part(req.scenario.name), o.controller);
    const std::string replay = !o.replay_path.empty() ? o.replay_path
                               : !o.report_dir.empty()
                                   ? (std::filesystem::path(o.report_dir) / default_replay).string()
                                   : default_replay;
    const bool replay_in_report = o.replay_path.empty() && !o.report_dir.empty();
    if (!replay_in_report) app::check_output_flag("--replay", replay);
    if (!o.report_dir.empty()) {
        // Before the run: a report that cannot be drawn or written is known at once.
        std::error_code ec;
        std::filesystem::create_directories(o.report_dir, ec);
        if (ec)
            throw app::UsageError("--report", o.report_dir + ": cannot create: " + ec.message());
        app::check_output_flag("--report", o.report_dir + "/report.md");
        if (replay_in_report) app::check_output_flag("--replay", replay);
        if (!app::gnuplot_available())
            throw app::WriteError("--report",
                                  "gnuplot not found on PATH: it draws the report's figures "
                                  "(scripts/setup.sh installs it); nothing was run");
    }

    CheckReport rep;
    try {
        rep = run_check(req, cancel);
    } catch (const BatchCancelled&) {
        std::fputs("tuner: check stopped by a signal before its numbers were complete\n", stderr);
        return app::kExitOk;  // signal_exit_code turns it into 128 + the signal
    }
    const std::string report_md = o.report_dir.empty() ? "" : o.report_dir + "/report.md";
    if (o.json) {
        Json j = json_report(req, rep, o, replay);
        j["report"] = report_md.empty() ? Json(nullptr) : Json(report_md);
        std::puts(j.dump(2).c_str());
    } else {
        std::string text = text_report(req, rep, o, replay);
        if (!report_md.empty()) text += fmt::format("report      {} with its figures\n", report_md);
        std::fputs(text.c_str(), stdout);
    }
    app::flush_stdout();
    if (!o.report_dir.empty())
        write_check_report(o.report_dir, req, rep, ReportContext{o.controller, replay});
    if (rep.monte_carlo.worst)
        app::write_output_flag(
            "--replay", replay,
            replay_scenario(req.scenario, rep.monte_carlo.runs[*rep.monte_carlo.worst].factors,
                            *rep.monte_carlo.worst));
    return app::kExitOk;
}

}  // namespace pendulum::check
