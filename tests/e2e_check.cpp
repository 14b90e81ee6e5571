// End-to-end tests of `tuner check` (docs/cli.md §7) against `simulate` (the serial one-plant
// path): the per-plant breakdown, a Monte Carlo of zero spread, the replayed worst sample, the
// seeding, and bad input.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "e2e_support.hpp"

using Json = nlohmann::json;

namespace {

const std::vector<std::string> kStsmc = {"--controller", "stsmc", "--gains",
                                         "6.8089,4.9999,3.7992"};

struct Tmp {
    std::string dir = e2e::temp_dir();
    ~Tmp() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string path(const std::string& name) const { return dir + "/" + name; }
};

std::vector<std::string> check_args(const std::vector<std::string>& extra) {
    std::vector<std::string> a = {"check"};
    a.insert(a.end(), kStsmc.begin(), kStsmc.end());
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

Json run_json(const std::string& program, const std::vector<std::string>& args) {
    const auto r = e2e::run(program, args, 60);
    EXPECT_EQ(r.exit_code, 0) << describe(r);
    return r.exit_code == 0 ? Json::parse(r.out) : Json();
}

Json simulate_json(const std::string& scenario) {
    std::vector<std::string> a = kStsmc;
    a.insert(a.end(), {"--scenario", scenario, "--json"});
    return run_json("simulate", a);
}

// With zero spread every Monte Carlo sample is the nominal plant: each quantile of the cost and
// of every metric is simulate's number for that plant, bit for bit (the scenario has no variants,
// so simulate's cost is the nominal plant's), on the shipped scenario and with a sensor.
TEST(Check, ZeroSpreadMonteCarloIsSimulateOnTheNominalPlant) {
    Tmp tmp;
    const std::string sensor = tmp.path("sensor.json");
    Json s = Json::parse(e2e::read_file(e2e::source_path("data/scenarios/paper-nominal.json")));
    s["sensor"] = {{"quantization", 0.001}, {"delay", 2}};
    e2e::write_file(sensor, s.dump());
    for (const std::string& scenario :
         {e2e::source_path("data/scenarios/paper-nominal.json"), sensor}) {
        const Json sim = simulate_json(scenario);
        const Json chk = run_json(
            "tuner", check_args({"--scenario", scenario, "--samples", "5", "--spread",
                                 "J=0,C=0,km=0", "--json", "--replay", tmp.path("w.json")}));
        ASSERT_FALSE(chk.is_null());
        EXPECT_EQ(chk["cost"].get<double>(), sim["cost"].get<double>());
        EXPECT_EQ(chk["nominal"]["metrics"], sim["metrics"]);
        const Json& q = chk["monte_carlo"]["quantiles"];
        for (const char* p : {"p5", "p50", "p95"}) {
            EXPECT_EQ(q["cost"][p].get<double>(), sim["cost"].get<double>()) << p;
            for (auto it = sim["metrics"].begin(); it != sim["metrics"].end(); ++it)
                if (!it->is_null()) {
                    EXPECT_EQ(q[it.key()][p], *it) << it.key() << " " << p;
                }
        }
        EXPECT_EQ(chk["monte_carlo"]["diverged_fraction"].get<double>(), 0.0);
    }
}

// Each variant's cost is simulate's cost of a scenario with that variant alone (the law keeps
// the nominal plant); the scenario cost is simulate's mean over the eight; the worst is the max.
TEST(Check, PerPlantBreakdownIsSimulateOnEachVariant) {
    Tmp tmp;
    const std::string path = e2e::source_path("data/scenarios/hardware-robust.json");
    const Json chk = run_json("tuner", check_args({"--scenario", path, "--samples", "1", "--json",
                                                   "--replay", tmp.path("w.json")}));
    ASSERT_FALSE(chk.is_null());
    EXPECT_EQ(chk["cost"].get<double>(), simulate_json(path)["cost"].get<double>());
    const Json base = Json::parse(e2e::read_file(path));
    ASSERT_EQ(chk["variants"].size(), base["plant_variants"].size());
    double worst = -1;
    std::size_t worst_index = 0;
    for (std::size_t k = 0; k < base["plant_variants"].size(); ++k) {
        Json one = base;
        one["plant_variants"] = Json::array({base["plant_variants"][k]});
        const std::string file = tmp.path(fmt::format("v{}.json", k));
        e2e::write_file(file, one.dump());
        const double cost = simulate_json(file)["cost"].get<double>();
        EXPECT_EQ(chk["variants"][k]["cost"].get<double>(), cost) << "variant " << k;
        if (cost > worst) worst = cost, worst_index = k;
    }
    EXPECT_EQ(chk["worst_variant"].get<std::size_t>(), worst_index);
}

// The worst sample's scenario, simulated, gives the worst sample's cost; it is at least every
// quantile, and every sample's factors lie in the scenario's variant range (J, C, km ±20 %).
// Same seed: the same numbers on 1 and 2 threads; another seed: other samples.
TEST(Check, MonteCarloIsSeededAndItsWorstSampleReplays) {
    Tmp tmp;
    const std::string path = e2e::source_path("data/scenarios/hardware-robust.json");
    const auto args = [&](const std::string& seed, const std::string& threads) {
        return check_args({"--scenario", path, "--samples", "24", "--seed", seed, "--threads",
                           threads, "--json", "--replay", tmp.path("worst.json")});
    };
    const auto one = e2e::run("tuner", args("7", "1"), 60);
    ASSERT_EQ(one.exit_code, 0) << describe(one);
    const Json a = Json::parse(one.out);
    const Json replay = simulate_json(tmp.path("worst.json"));
    const Json& worst = a["monte_carlo"]["worst"];
    EXPECT_EQ(replay["cost"].get<double>(), worst["cost"].get<double>());
    EXPECT_GE(worst["cost"].get<double>(),
              a["monte_carlo"]["quantiles"]["cost"]["p95"].get<double>());
    const Json spread = a["monte_carlo"]["spread"];
    EXPECT_EQ(spread, Json::parse(R"({"J": [0.8, 1.2], "C": [0.8, 1.2], "km": [0.8, 1.2]})"));
    for (const char* p : {"J", "C", "km"}) {
        const double f = worst["factors"][p].get<double>();
        EXPECT_TRUE(f >= 0.8 && f < 1.2) << p << " " << f;
    }
    EXPECT_EQ(worst["factors"]["m"].get<double>(), 1.0);

    const auto two = e2e::run("tuner", args("7", "2"), 60);
    EXPECT_EQ(two.out, one.out) << describe(two);
    const auto other = e2e::run("tuner", args("8", "2"), 60);
    ASSERT_EQ(other.exit_code, 0) << describe(other);
    EXPECT_NE(Json::parse(other.out)["monte_carlo"]["quantiles"]["cost"],
              a["monte_carlo"]["quantiles"]["cost"]);
}

void expect_usage_error(const e2e::Run& r, std::initializer_list<std::string> fragments) {
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_EQ(r.out, "") << describe(r);
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << describe(r);
    for (const auto& f : fragments)
        EXPECT_NE(r.err.find(f), std::string::npos) << "missing '" << f << "'\n" << describe(r);
}

TEST(Check, BadSpreadIsAUsageErrorNamingTheFlagAndParameter) {
    Tmp tmp;
    const auto bad = [&](const std::string& spread) {
        return e2e::run(
            "tuner",
            check_args({"--samples", "2", "--spread", spread, "--replay", tmp.path("w.json")}), 30);
    };
    expect_usage_error(bad("J=0.2,mass=0.1"), {"--spread", "mass"});
    expect_usage_error(bad("J=-0.1"), {"--spread", "J", ">= 0"});
    expect_usage_error(bad("km=1.5"), {"--spread", "km", "< 1"});
    expect_usage_error(bad("C"), {"--spread", "C"});
    expect_usage_error(e2e::run("tuner", {"check", "--controller", "stsmc", "--gains", "1,2"}, 30),
                       {"--gains"});
    EXPECT_FALSE(e2e::exists(tmp.path("w.json")));
}

Json scenario_with_limits(const Json& limits) {
    Json s = Json::parse(e2e::read_file(e2e::source_path("data/scenarios/paper-nominal.json")));
    s["limits"] = limits;
    return s;
}

// docs/model.md §8, by hand from simulate's metrics of the scenario without limits: a peak_u
// limit of half the peak is violated by exactly 1 (relative), +1000; an overshoot limit of 0
// adds 1000·overshoot_pct; a limit that holds adds nothing. `tuner check` reports the margins.
TEST(Check, AViolatedLimitCostsTheDocumentedPenalty) {
    Tmp tmp;
    const Json plain = simulate_json(e2e::source_path("data/scenarios/paper-nominal.json"));
    const double cost = plain["cost"].get<double>();
    const double peak = plain["metrics"]["peak_u"].get<double>();
    const double overshoot = plain["metrics"]["overshoot_pct"].get<double>();
    ASSERT_GT(peak, 0);
    ASSERT_GT(overshoot, 0);
    const auto cost_with = [&](const Json& limits) {
        const std::string file = tmp.path("limited.json");
        e2e::write_file(file, scenario_with_limits(limits).dump());
        return simulate_json(file)["cost"].get<double>();
    };
    EXPECT_EQ(cost_with({{"peak_u", peak / 2}, {"chattering", 1e12}}), cost + 1000.0);
    EXPECT_DOUBLE_EQ(cost_with({{"overshoot_pct", 0}}), cost + 1000 * overshoot);
    EXPECT_EQ(cost_with({{"peak_u", peak}}), cost);  // met exactly: no penalty

    const std::string file = tmp.path("check.json");
    e2e::write_file(file, scenario_with_limits({{"peak_u", peak / 2}, {"itae", 1e6}}).dump());
    const Json chk = run_json("tuner", check_args({"--scenario", file, "--samples", "4", "--json",
                                                   "--replay", tmp.path("w.json")}));
    ASSERT_FALSE(chk.is_null());
    EXPECT_EQ(chk["feasible"], false);
    // In the file's order; this Json writes its keys sorted: itae, then peak_u.
    ASSERT_EQ(chk["limits"].size(), 2u);
    EXPECT_EQ(chk["limits"][0]["metric"], "itae");
    EXPECT_EQ(chk["limits"][0]["margin"].get<double>(),
              1e6 - plain["metrics"]["itae"].get<double>());
    EXPECT_EQ(chk["limits"][0]["holds"], true);
    EXPECT_EQ(chk["limits"][1]["metric"], "peak_u");
    EXPECT_EQ(chk["limits"][1]["margin"].get<double>(), peak / 2 - peak);
    EXPECT_EQ(chk["limits"][1]["holds"], false);
}

TEST(Check, BadLimitsAreUsageErrorsNamingTheFileAndField) {
    Tmp tmp;
    const auto bad = [&](const Json& scenario) {
        const std::string file = tmp.path("bad.json");
        e2e::write_file(file, scenario.dump());
        return e2e::run(
            "simulate",
            {"--controller", "stsmc", "--gains", "6.8089,4.9999,3.7992", "--scenario", file}, 30);
    };
    expect_usage_error(bad(scenario_with_limits({{"peak_voltage", 12}})),
                       {"bad.json", "limits.peak_voltage", "unknown metric"});
    expect_usage_error(bad(scenario_with_limits({{"peak_u", -1}})), {"bad.json", "limits.peak_u"});
    Json sine = scenario_with_limits({{"settling_time", 1.5}});
    sine["reference"] = {{"kind", "sine"}, {"amplitude", 0.5}, {"frequency", 0.5}};
    expect_usage_error(bad(sine), {"bad.json", "limits.settling_time", "step reference"});
    expect_usage_error(bad(scenario_with_limits(5)), {"bad.json", "limits"});
}

// A peak_u limit steers the search: on paper-nominal the unlimited stsmc optimum peaks far above
// 12 V (it sits at the box's corner), the limited run ends feasible, at or under 12 V, and says
// so; the unlimited optimum checked against the limit is infeasible. A limit no stabilising law
// can meet (1 mV) is reported infeasible, with its margin from the reported metrics.
TEST(Check, TunerEndsFeasibleWhereTheUnlimitedOptimumIsNot) {
    Tmp tmp;
    const auto tune = [&](const std::string& scenario) {
        return run_json("tuner", {"--algo", "pso", "--controller", "stsmc", "--scenario", scenario,
                                  "--max-evals", "300", "--json"});
    };
    const Json plain = tune(e2e::source_path("data/scenarios/paper-nominal.json"));
    ASSERT_FALSE(plain.is_null());
    EXPECT_TRUE(plain["feasible"].is_null());  // no limits
    EXPECT_TRUE(plain["limits"].empty());
    EXPECT_GT(plain["metrics"]["peak_u"].get<double>(), 12.0);

    const std::string file = tmp.path("limited.json");
    e2e::write_file(file, scenario_with_limits({{"peak_u", 12}}).dump());
    const Json limited = tune(file);
    ASSERT_FALSE(limited.is_null());
    EXPECT_EQ(limited["feasible"], true);
    const double peak = limited["metrics"]["peak_u"].get<double>();
    EXPECT_LE(peak, 12.0);
    ASSERT_EQ(limited["limits"].size(), 1u);
    EXPECT_EQ(limited["limits"][0]["holds"], true);
    EXPECT_EQ(limited["limits"][0]["margin"].get<double>(), 12.0 - peak);
    EXPECT_EQ(limited["best_cost"].get<double>(), limited["metrics"]["itae"].get<double>());

    std::string gains;
    for (const auto& g : plain["best_gains"])
        gains += fmt::format("{}{}", gains.empty() ? "" : ",", g.get<double>());
    const Json chk =
        run_json("tuner", {"check", "--controller", "stsmc", "--gains", gains, "--scenario", file,
                           "--samples", "2", "--json", "--replay", tmp.path("w.json")});
    ASSERT_FALSE(chk.is_null());
    EXPECT_EQ(chk["feasible"], false);

    e2e::write_file(file, scenario_with_limits({{"peak_u", 1e-3}, {"itae", 1e6}}).dump());
    const Json out = run_json("tuner", {"--algo", "pso", "--controller", "stsmc", "--scenario",
                                        file, "--max-evals", "30", "--json"});
    ASSERT_FALSE(out.is_null());
    EXPECT_EQ(out["feasible"], false);
    ASSERT_EQ(out["limits"].size(), 2u);  // itae, then peak_u (sorted keys, as above)
    EXPECT_EQ(out["limits"][0]["metric"], "itae");
    EXPECT_EQ(out["limits"][0]["holds"], true);
    EXPECT_EQ(out["limits"][1]["metric"], "peak_u");
    EXPECT_EQ(out["limits"][1]["holds"], false);
    EXPECT_EQ(out["limits"][1]["margin"].get<double>(),
              1e-3 - out["metrics"]["peak_u"].get<double>());
}

// The cells of the Markdown table row whose first cell is `label`, in the section that starts at
// `heading` (the first such row after it); empty when there is none.
std::vector<std::string> md_row(const std::string& md, const std::string& heading,
                                const std::string& label) {
    const std::size_t at = md.find(heading);
    if (at == std::string::npos) return {};
    const std::size_t row = md.find("\n| " + label + " |", at);
    if (row == std::string::npos) return {};
    const std::size_t end = md.find('\n', row + 1);
    const std::string line = md.substr(row + 1, end - row - 1);
    std::vector<std::string> cells;
    std::size_t p = 1;
    while (p < line.size()) {
        const std::size_t q = line.find('|', p);
        if (q == std::string::npos) break;
        std::string cell = line.substr(p, q - p);
        cell.erase(0, cell.find_first_not_of(' '));
        cell.erase(cell.find_last_not_of(' ') + 1);
        cells.push_back(cell);
        p = q + 1;
    }
    return cells;
}

// report.md writes numbers with six significant digits; JSON null is "null".
std::string six(const Json& x) {
    return x.is_null() ? "null" : fmt::format("{:.6g}", x.get<double>());
}

bool is_png(const std::string& path) {
    return e2e::exists(path) && e2e::read_file(path).rfind("\x89PNG\r\n\x1a\n", 0) == 0;
}

// --report DIR: report.md and its three figures; every number of report.md's tables is the
// --json number of the same run (to report.md's six digits), row by row.
TEST(Check, ReportHoldsTheJsonNumbersAndItsFigures) {
    Tmp tmp;
    Json sc = Json::parse(e2e::read_file(e2e::source_path("data/scenarios/hardware-robust.json")));
    sc["limits"] = {{"peak_u", 5.5}, {"overshoot_pct", 20}};
    const std::string file = tmp.path("limited.json");
    e2e::write_file(file, sc.dump());
    const std::string dir = tmp.path("report");
    const Json j = run_json("tuner", check_args({"--scenario", file, "--samples", "12", "--json",
                                                 "--replay", tmp.path("w.json"), "--report", dir}));
    ASSERT_FALSE(j.is_null());
    EXPECT_EQ(j["report"], dir + "/report.md");
    for (const char* png : {"mc_cost_histogram.png", "mc_responses.png", "fragility.png"})
        EXPECT_TRUE(is_png(dir + "/" + png)) << png;
    const std::string md = e2e::read_file(dir + "/report.md");
    for (const char* png : {"(mc_cost_histogram.png)", "(mc_responses.png)", "(fragility.png)"})
        EXPECT_NE(md.find(png), std::string::npos) << png;

    const auto expect_plant = [&](const std::string& label, const Json& run) {
        const auto cells = md_row(md, "## Per plant", label);
        ASSERT_EQ(cells.size(), 1u + 3 + 1 + 5) << label;  // plant, J C km, cost, 5 metrics
        EXPECT_EQ(cells[1], six(run["factors"]["J"])) << label;
        EXPECT_EQ(cells[2], six(run["factors"]["C"])) << label;
        EXPECT_EQ(cells[3], six(run["factors"]["km"])) << label;
        EXPECT_EQ(cells[4], six(run["cost"])) << label;
        std::size_t c = 5;
        for (const char* m : {"itae", "peak_u", "chattering", "overshoot_pct", "settling_time"})
            EXPECT_EQ(cells[c++], six(run["metrics"][m])) << label << " " << m;
    };
    expect_plant("nominal", j["nominal"]);
    ASSERT_EQ(j["variants"].size(), 8u);
    for (std::size_t i = 0; i < 8; ++i)
        expect_plant(fmt::format("variant {}", i), j["variants"][i]);

    const Json& q = j["monte_carlo"]["quantiles"];
    for (const auto& [name, value] : q.items()) {
        const auto cells = md_row(md, "## Monte Carlo", name);
        ASSERT_EQ(cells.size(), 4u) << name;
        if (value.is_null()) {
            EXPECT_EQ(cells[1], "null") << name;
            continue;
        }
        EXPECT_EQ(cells[1], six(value["p5"])) << name;
        EXPECT_EQ(cells[2], six(value["p50"])) << name;
        EXPECT_EQ(cells[3], six(value["p95"])) << name;
    }

    const Json& sens = j["sensitivity"];
    for (const auto& p : sens["fragility"]) {
        const auto cells = md_row(md, "## Fragility", six(p["size"]));
        ASSERT_EQ(cells.size(), 4u) << p;
        EXPECT_EQ(cells[1], six(p["median_rel"]));
        EXPECT_EQ(cells[2], six(p["worst_rel"]));
        EXPECT_EQ(cells[3], std::to_string(p["diverged"].get<int>()));
    }
    EXPECT_EQ(md_row(md, "## Fragility", "dt/2").at(1), six(sens["half_dt_rel"]));
    EXPECT_NE(md.find(sens["verdict"].get<std::string>()), std::string::npos);

    ASSERT_EQ(j["limits"].size(), 2u);
    for (const auto& l : j["limits"]) {
        const auto cells = md_row(md, "## Limits", l["metric"].get<std::string>());
        ASSERT_EQ(cells.size(), 6u) << l;
        EXPECT_EQ(cells[1], six(l["max"]));
        EXPECT_EQ(cells[2], six(l["worst"]));
        EXPECT_EQ(cells[3], fmt::format("variant {}", l["plant"].get<int>()));
        EXPECT_EQ(cells[4], six(l["margin"]));
        EXPECT_EQ(cells[5], l["holds"].get<bool>() ? "yes" : "**no**");
    }
    EXPECT_NE(md.find(j["feasible"].get<bool>() ? "- **Limits**: feasible"
                                                : "- **Limits**: **INFEASIBLE**"),
              std::string::npos);
    const Json& w = j["monte_carlo"]["worst"];
    EXPECT_NE(md.find(fmt::format("worst sample: #{} (", w["index"].get<int>())),
              std::string::npos);
}

// Without --replay, the worst sample's scenario goes into the --report folder (not the current
// one), the report and the JSON name it, and simulated it gives the worst sample's cost.
TEST(Check, DefaultReplayGoesIntoTheReportFolder) {
    Tmp tmp;
    const std::string dir = tmp.path("report");
    const Json j = run_json(
        "tuner", check_args({"--scenario", e2e::source_path("data/scenarios/hardware-robust.json"),
                             "--samples", "6", "--json", "--report", dir}));
    ASSERT_FALSE(j.is_null());
    const std::string replay = dir + "/check-hardware-robust-stsmc-worst.json";
    ASSERT_TRUE(e2e::exists(replay));
    EXPECT_EQ(j["monte_carlo"]["worst"]["scenario_file"], replay);
    EXPECT_NE(e2e::read_file(dir + "/report.md").find(replay), std::string::npos);
    EXPECT_EQ(simulate_json(replay)["cost"].get<double>(),
              j["monte_carlo"]["worst"]["cost"].get<double>());
}

// Gains that diverge on every plant (an ADRC observer at wo·h = 5) still give the whole report:
// the histogram says that no sample has a cost, the responses show the nominal plant and the
// worst sample up to the divergence.
TEST(Check, AReportOfGainsThatDivergeEverywhereIsStillWritten) {
    Tmp tmp;
    const std::string dir = tmp.path("report");
    const Json j = run_json("tuner", {"check", "--controller", "adrc", "--gains", "12,1000",
                                      "--scenario", "hardware-robust", "--samples", "3", "--json",
                                      "--replay", tmp.path("w.json"), "--report", dir});
    ASSERT_FALSE(j.is_null());
    EXPECT_EQ(j["monte_carlo"]["diverged_fraction"], 1.0);
    for (const char* png : {"mc_cost_histogram.png", "mc_responses.png", "fragility.png"})
        EXPECT_TRUE(is_png(dir + "/" + png)) << png;
    const std::string md = e2e::read_file(dir + "/report.md");
    EXPECT_NE(md.find("3 of 3 samples diverge"), std::string::npos) << md;
    EXPECT_NE(e2e::read_file(dir + "/mc_cost_histogram.gp").find("no sample has a cost"),
              std::string::npos);
}

// Without gnuplot on PATH, --report is one clear line before any work (exit 1: the tool is
// missing, the input is fine), and no report is written.
TEST(Check, ReportWithoutGnuplotIsAClearErrorBeforeTheRun) {
    Tmp tmp;
    std::vector<std::string> args = {"PATH=/nonexistent", e2e::bin("tuner")};
    for (const auto& a :
         check_args({"--samples", "2", "--replay", tmp.path("w.json"), "--report", tmp.path("r")}))
        args.push_back(a);
    const auto r = e2e::run("/usr/bin/env", args, 30);
    EXPECT_EQ(r.exit_code, 1) << describe(r);
    EXPECT_EQ(r.out, "") << describe(r);
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << describe(r);
    EXPECT_NE(r.err.find("--report"), std::string::npos) << describe(r);
    EXPECT_NE(r.err.find("gnuplot not found"), std::string::npos) << describe(r);
    EXPECT_FALSE(e2e::exists(tmp.path("r/report.md")));
    EXPECT_FALSE(e2e::exists(tmp.path("w.json")));
}

}  // namespace
