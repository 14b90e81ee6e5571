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

std::string describe(const e2e::Run& r) {
    return fmt::format("exit {}\n--- stdout ---\n{}\n--- stderr ---\n{}", r.exit_code, r.out,
                       r.err);
}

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

}  // namespace
