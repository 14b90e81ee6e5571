// End-to-end tests of build/bin/simulate and build/bin/tuner against docs/cli.md: exit codes, one
// stderr line naming the flag/file/field on errors, and the JSON/CSV outputs on success.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "e2e_support.hpp"

using Json = nlohmann::json;

namespace {

constexpr double kPi4 = 0.7853981633974483;
const std::vector<std::string> kPaperStsmc = {"--controller", "stsmc", "--gains",
                                              "6.8089,4.9999,3.7992"};

// A temp folder removed at the end of the test.
struct Tmp {
    std::string dir = e2e::temp_dir();
    ~Tmp() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string path(const std::string& name) const { return dir + "/" + name; }
    std::string write(const std::string& name, const std::string& content) const {
        e2e::write_file(path(name), content);
        return path(name);
    }
};

std::vector<std::string> cat(std::vector<std::string> a, const std::vector<std::string>& b) {
    a.insert(a.end(), b.begin(), b.end());
    return a;
}

// docs/cli.md §1: bad usage or bad input → exit 2, one line on stderr naming the flag/file/field,
// no stdout.
void expect_usage_error(const e2e::Run& r, std::initializer_list<std::string> fragments) {
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_EQ(r.out, "") << describe(r);
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << describe(r);
    for (const auto& f : fragments)
        EXPECT_NE(r.err.find(f), std::string::npos) << "missing '" << f << "'\n" << describe(r);
    EXPECT_EQ(r.err.find("terminate"), std::string::npos) << describe(r);
}

Json parse_json(const std::string& text) {
    try {
        return Json::parse(text);
    } catch (const std::exception& e) {
        ADD_FAILURE() << "invalid JSON (" << e.what() << "):\n" << text;
        return Json();
    }
}

std::vector<std::string> split(const std::string& s, char sep) {
    std::vector<std::string> out;
    std::string cur;
    std::istringstream in(s);
    while (std::getline(in, cur, sep)) out.push_back(cur);
    if (!s.empty() && s.back() == sep) out.push_back("");
    return out;
}

struct Csv {
    std::vector<std::string> header;
    std::vector<std::vector<double>> rows;
    std::vector<std::vector<std::string>> raw;
};

Csv read_csv(const std::string& text) {
    Csv csv;
    std::istringstream in(text);
    std::string line;
    bool first = true;
    while (std::getline(in, line)) {
        const auto cells = split(line, ',');
        if (first) {
            csv.header = cells;
            first = false;
            continue;
        }
        std::vector<double> row;
        for (const auto& c : cells) {
            char* end = nullptr;
            row.push_back(std::strtod(c.c_str(), &end));
            EXPECT_TRUE(end && *end == '\0' && !c.empty())
                << "not a number: '" << c << "' in " << line;
        }
        csv.rows.push_back(std::move(row));
        csv.raw.push_back(cells);
    }
    return csv;
}

std::size_t column(const Csv& csv, const std::string& name) {
    for (std::size_t i = 0; i < csv.header.size(); ++i)
        if (csv.header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return 0;
}

std::string gains_arg(const Json& gains) {
    std::string s;
    for (std::size_t i = 0; i < gains.size(); ++i)
        s += fmt::format("{}{:.17g}", i ? "," : "", gains[i].get<double>());
    return s;
}

const std::vector<std::string> kMetricNames = {
    "itae",           "iae",           "ise",
    "itse",           "rmse",          "steady_state_error_deg",
    "settling_time",  "overshoot_pct", "chattering",
    "control_energy", "peak_u"};

// The same PSO run, used by several tests (~0.1 s).
std::vector<std::string> tuner_pso300(const std::string& history) {
    return {"--algo", "pso",    "--controller", "stsmc", "--max-evals",
            "300",    "--json", "--history",    history};
}

}  // namespace

// =============================================================================================
// simulate: errors

TEST(CliSimulateErrors, UnknownFlag) {
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--bogus"}));
    expect_usage_error(r, {"simulate", "--bogus"});
}

TEST(CliSimulateErrors, UnknownFlagAloneStillExits2) {
    // With the required flags missing CLI11 reports those first (see the report): the message
    // names a flag, but not the mistyped one.
    const auto r = e2e::run("simulate", {"--bogus"});
    expect_usage_error(r, {"--"});
}

TEST(CliSimulateErrors, MissingController) {
    const auto r = e2e::run("simulate", {"--gains", "1,2,3"});
    expect_usage_error(r, {"--controller"});
}

TEST(CliSimulateErrors, MissingGains) {
    const auto r = e2e::run("simulate", {"--controller", "stsmc"});
    expect_usage_error(r, {"--gains"});
}

TEST(CliSimulateErrors, UnknownController) {
    const auto r = e2e::run("simulate", {"--controller", "lqr", "--gains", "1,2"});
    expect_usage_error(r, {"--controller", "lqr"});
}

TEST(CliSimulateErrors, WrongNumberOfGains) {
    const auto r = e2e::run("simulate", {"--controller", "stsmc", "--gains", "1,2"});
    expect_usage_error(r, {"--gains", "3"});
    const auto r4 = e2e::run("simulate", {"--controller", "smc", "--gains", "1,2,3"});
    expect_usage_error(r4, {"--gains", "2"});
}

TEST(CliSimulateErrors, NanGain) {
    const auto r = e2e::run("simulate", {"--controller", "stsmc", "--gains", "1,nan,2"});
    expect_usage_error(r, {"--gains", "k1"});
}

TEST(CliSimulateErrors, InfGain) {
    const auto r = e2e::run("simulate", {"--controller", "stsmc", "--gains", "inf,1,2"});
    expect_usage_error(r, {"--gains", "c"});
    const auto r2 = e2e::run("simulate", {"--controller", "stsmc", "--gains", "1,2,-inf"});
    expect_usage_error(r2, {"--gains", "k2"});
}

TEST(CliSimulateErrors, NonNumericGain) {
    const auto r = e2e::run("simulate", {"--controller", "stsmc", "--gains", "1,abc,2"});
    expect_usage_error(r, {"--gains", "abc"});
    for (const char* g : {"", ",", "1,,2", "1,2,3,", "1e999,1,1", "0x10,1,1", "1;2;3"}) {
        SCOPED_TRACE(std::string("--gains '") + g + "'");
        expect_usage_error(e2e::run("simulate", {"--controller", "stsmc", "--gains", g}),
                           {"--gains"});
    }
}

TEST(CliSimulateErrors, MissingScenarioFile) {
    const Tmp t;
    const std::string path = t.path("nope.json");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--scenario", path}));
    expect_usage_error(r, {"--scenario", path});
}

TEST(CliSimulateErrors, ScenarioIsADirectory) {
    const Tmp t;
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--scenario", t.dir}));
    expect_usage_error(r, {"--scenario", t.dir, "directory"});
}

TEST(CliSimulateErrors, MalformedScenarioJson) {
    const Tmp t;
    const std::string path =
        t.write("bad.json", "{\n  \"name\": \"x\",\n  \"horizon\": ,\n  \"dt\": 0.001\n}\n");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--scenario", path}));
    expect_usage_error(r, {"--scenario", path, "line 3, column 14", "invalid JSON"});
}

TEST(CliSimulateErrors, EmptyScenarioFile) {
    const Tmp t;
    const std::string path = t.write("empty.json", "");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--scenario", path}));
    expect_usage_error(r, {"--scenario", path, "line 1"});
}

TEST(CliSimulateErrors, OutOfRangeDt) {
    const Tmp t;
    const std::string neg =
        t.write("neg.json",
                R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":5,"dt":-0.001})");
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--scenario", neg})),
                       {"--scenario", neg, "dt", "> 0"});
    const std::string big = t.write(
        "big.json", R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":5,"dt":10})");
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--scenario", big})),
                       {"--scenario", big, "dt", "horizon"});
    const std::string tiny =
        t.write("tiny.json",
                R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":500,"dt":1e-7})");
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--scenario", tiny})),
                       {"--scenario", tiny, "dt"});
}

TEST(CliSimulateErrors, FieldErrorNamesFileAndFieldPath) {
    const Tmp t;
    const std::string path = t.write(
        "s.json", R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":5,"dt":0.001,
        "disturbance":[{"kind":"step","start":1,"value":0.1},{"kind":"sine","amplitude":0.1,"frequency":0}]})");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--scenario", path}));
    expect_usage_error(r, {"--scenario", path, "disturbance[1].frequency"});
}

TEST(CliSimulateErrors, UnknownScenarioKey) {
    const Tmp t;
    const std::string path = t.write(
        "s.json",
        R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":5,"dt":0.001,"u_mx":6})");
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--scenario", path})),
                       {"--scenario", path, "u_mx"});
}

TEST(CliSimulateErrors, NumberOverflowInScenarioIsBadInput) {
    // BUG: core/scenario.cpp:185-190 catches only nlohmann::parse_error; "dt": 1e400 raises
    // nlohmann's out_of_range.406, which reaches run_guarded as a plain std::exception: exit 1,
    // "simulate: failure: [json.exception.out_of_range.406] number overflow parsing '1e400'",
    // without the file name. docs/cli.md §1 wants exit 2 and a message naming the file.
    const Tmp t;
    const std::string path =
        t.write("inf.json",
                R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":5,"dt":1e400})");
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--scenario", path})),
                       {"--scenario", path});
}

TEST(CliSimulateErrors, UnwritableTrajectoryCreatesNothing) {
    const Tmp t;
    const std::string path = t.path("missing-folder/traj.csv");
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--trajectory", path})),
                       {"--trajectory", path});
    EXPECT_FALSE(e2e::exists(path));
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--trajectory", t.dir})),
                       {"--trajectory", "directory"});
}

TEST(CliSimulateErrors, BadLogLevel) {
    expect_usage_error(e2e::run("simulate", cat(kPaperStsmc, {"--log-level", "loud"})),
                       {"--log-level", "loud"});
}

// =============================================================================================
// simulate: success

TEST(CliSimulate, JsonOutputOnPaperNominal) {
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--json"}));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.err, "");
    const Json j = parse_json(r.out);
    ASSERT_TRUE(j.is_object()) << r.out;
    std::set<std::string> keys;
    for (auto it = j.begin(); it != j.end(); ++it) keys.insert(it.key());
    EXPECT_EQ(keys, (std::set<std::string>{"controller", "gains", "scenario", "cost", "diverged",
                                           "metrics"}));
    EXPECT_EQ(j["controller"], "stsmc");
    EXPECT_EQ(j["gains"], (Json{6.8089, 4.9999, 3.7992}));
    EXPECT_EQ(j["scenario"], "paper-nominal");
    EXPECT_EQ(j["diverged"], false);
    ASSERT_TRUE(j["metrics"].is_object());
    std::set<std::string> metric_keys;
    for (auto it = j["metrics"].begin(); it != j["metrics"].end(); ++it)
        metric_keys.insert(it.key());
    EXPECT_EQ(metric_keys, std::set<std::string>(kMetricNames.begin(), kMetricNames.end()));
    for (const auto& name : kMetricNames)
        EXPECT_TRUE(j["metrics"][name].is_number()) << name << " in " << r.out;
    ASSERT_TRUE(j["cost"].is_number());
    // paper-nominal: one plant, cost {"itae": 1}.
    EXPECT_EQ(j["cost"].get<double>(), j["metrics"]["itae"].get<double>());
    EXPECT_GT(j["cost"].get<double>(), 0.0);
    // An explicit --scenario naming the default file gives the same answer.
    const auto r2 = e2e::run(
        "simulate", cat(kPaperStsmc, {"--json", "--scenario",
                                      e2e::source_path("data/scenarios/paper-nominal.json")}));
    ASSERT_EQ(r2.exit_code, 0) << describe(r2);
    EXPECT_EQ(parse_json(r2.out), j);
}

TEST(CliSimulate, HumanOutputWithoutJson) {
    const auto r = e2e::run("simulate", kPaperStsmc);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.err, "");
    EXPECT_NE(r.out.find("paper-nominal"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("itae"), std::string::npos) << r.out;
}

TEST(CliSimulate, HelpExits0) {
    const auto r = e2e::run("simulate", {"--help"});
    EXPECT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_NE(r.out.find("--controller"), std::string::npos);
}

TEST(CliSimulate, SineReferenceHasNullStepMetrics) {
    const auto r =
        e2e::run("simulate", cat(kPaperStsmc, {"--json", "--scenario",
                                               e2e::source_path("data/scenarios/tracking.json")}));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["scenario"], "tracking");
    EXPECT_TRUE(j["metrics"]["settling_time"].is_null()) << r.out;
    EXPECT_TRUE(j["metrics"]["overshoot_pct"].is_null()) << r.out;
    EXPECT_EQ(j["cost"].get<double>(), j["metrics"]["itae"].get<double>());
}

TEST(CliSimulate, VariantsMakeCostDifferFromNominalMetrics) {
    const auto r = e2e::run(
        "simulate", cat(kPaperStsmc, {"--json", "--scenario",
                                      e2e::source_path("data/scenarios/hardware-robust.json")}));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["scenario"], "hardware-robust");
    ASSERT_TRUE(j["cost"].is_number()) << r.out;
    ASSERT_TRUE(j["metrics"].is_object()) << r.out;
    // The nominal metrics are reported without variant factors; peak_u respects u_max = 6.
    EXPECT_LE(j["metrics"]["peak_u"].get<double>(), 6.0);
    EXPECT_NE(j["cost"].get<double>(), j["metrics"]["itae"].get<double>());
}

TEST(CliSimulate, IdentityVariantsMeanEqualsNominal) {
    const Tmp t;
    const std::string path =
        t.write("v.json", R"({"name":"v","reference":{"kind":"step","value":0.7853981633974483},
        "horizon":5,"dt":0.001,"plant_variants":[{"J":1},{"km":1}],"aggregate":"mean"})");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--json", "--scenario", path}));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    // (c + c)/2 == c in doubles, and the nominal rollout equals paper-nominal's.
    EXPECT_EQ(j["cost"].get<double>(), j["metrics"]["itae"].get<double>());
    const Json nominal = parse_json(e2e::run("simulate", cat(kPaperStsmc, {"--json"})).out);
    EXPECT_EQ(j["metrics"], nominal["metrics"]);
}

TEST(CliSimulate, DivergingGainsGiveNullCost) {
    const auto r = e2e::run("simulate", {"--controller", "smc", "--gains", "-5,-5", "--json"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["diverged"], true) << r.out;
    EXPECT_TRUE(j["cost"].is_null()) << r.out;
    EXPECT_TRUE(j["metrics"].is_null()) << r.out;  // the nominal plant itself diverged
    EXPECT_EQ(j["gains"], (Json{-5.0, -5.0}));
    // Human output says so too, still exit 0.
    const auto h = e2e::run("simulate", {"--controller", "smc", "--gains", "-5,-5"});
    EXPECT_EQ(h.exit_code, 0) << describe(h);
    EXPECT_NE(h.out.find("null"), std::string::npos) << h.out;
}

TEST(CliSimulate, OnlyAVariantDivergesCostNullMetricsKept) {
    // A variant with J × 0.001 makes the nominal-model controller 1000× too strong: RK4 blows up.
    const Tmp t;
    const std::string path =
        t.write("v.json", R"({"name":"v","reference":{"kind":"step","value":0.7853981633974483},
        "horizon":5,"dt":0.001,"plant_variants":[{"J":1},{"J":0.001}]})");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--json", "--scenario", path}));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["diverged"], true) << r.out;
    EXPECT_TRUE(j["cost"].is_null()) << r.out;
    ASSERT_TRUE(j["metrics"].is_object()) << r.out;  // the nominal plant did not diverge
    const Json nominal = parse_json(e2e::run("simulate", cat(kPaperStsmc, {"--json"})).out);
    EXPECT_EQ(j["metrics"], nominal["metrics"]);
}

TEST(CliSimulate, TrajectoryCsvMatchesHandComputation) {
    const Tmp t;
    const std::string path = t.path("traj.csv");
    const auto r = e2e::run("simulate", cat(kPaperStsmc, {"--json", "--trajectory", path}));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    ASSERT_TRUE(e2e::exists(path));
    const Json j = parse_json(r.out);
    const Csv csv = read_csv(e2e::read_file(path));

    // stsmc's own signals are s and z (it has no φ̂), then the true disturbance.
    const std::vector<std::string> columns = {"t", "theta", "omega", "theta_ref", "error",
                                              "u", "s",     "z",     "phi"};
    EXPECT_EQ(csv.header, columns);
    ASSERT_EQ(csv.rows.size(), 5001u);  // N + 1 samples, N = 5 / 0.001
    for (const auto& row : csv.rows) ASSERT_EQ(row.size(), csv.header.size());

    const std::size_t T = column(csv, "t"), TH = column(csv, "theta"), OM = column(csv, "omega"),
                      REF = column(csv, "theta_ref"), E = column(csv, "error"),
                      U = column(csv, "u"), S = column(csv, "s"), Z = column(csv, "z"),
                      PHI = column(csv, "phi");
    const double h = 0.001;
    // t_k = k·h computed as a product, not accumulated (docs/model.md §2.3).
    for (std::size_t k = 0; k < csv.rows.size(); ++k)
        ASSERT_EQ(csv.rows[k][T], static_cast<double>(k) * h) << "k=" << k;
    EXPECT_EQ(csv.rows.back()[T], 5.0);

    // Row 0 by hand: θ = θ̇ = 0, θd = π/4, e = π/4, ė = 0, s = c·e, a = 0, z = 0.
    const double c = 6.8089, k1 = 4.9999, k2 = 3.7992;
    const double J = 0.0106, km = 0.0296, C = 0.0076, m = 0.36, d = 0.03, g = 9.81;
    const auto& r0 = csv.rows[0];
    EXPECT_EQ(r0[T], 0.0);
    EXPECT_EQ(r0[TH], 0.0);
    EXPECT_EQ(r0[OM], 0.0);
    EXPECT_EQ(r0[REF], kPi4);
    EXPECT_EQ(r0[E], kPi4);
    EXPECT_DOUBLE_EQ(r0[S], c * kPi4);
    const double u0 = (J / km) * (k1 * std::sqrt(c * kPi4));
    EXPECT_DOUBLE_EQ(r0[U], u0);
    EXPECT_EQ(r0[Z], 0.0);
    EXPECT_EQ(r0[PHI], 0.0);  // paper-nominal has no disturbance

    // Row 1 by hand: one classical RK4 step with u held at u0 and no disturbance, then the law.
    const double mdg = m * d * g;
    auto acc = [&](double th, double om) {
        return (km * u0 + 0.0 - C * om - mdg * std::sin(th)) / J;
    };
    const double a1t = 0.0, a1o = acc(0.0, 0.0);
    const double a2t = 0.0 + (h / 2) * a1o, a2o = acc(0.0 + (h / 2) * a1t, 0.0 + (h / 2) * a1o);
    const double a3t = 0.0 + (h / 2) * a2o, a3o = acc(0.0 + (h / 2) * a2t, 0.0 + (h / 2) * a2o);
    const double a4t = 0.0 + h * a3o, a4o = acc(0.0 + h * a3t, 0.0 + h * a3o);
    const double th1 = 0.0 + (h / 6) * (a1t + 2 * a2t + 2 * a3t + a4t);
    const double om1 = 0.0 + (h / 6) * (a1o + 2 * a2o + 2 * a3o + a4o);
    const auto& r1 = csv.rows[1];
    EXPECT_NEAR(r1[TH], th1, 1e-12 * std::abs(th1));
    EXPECT_NEAR(r1[OM], om1, 1e-12 * std::abs(om1));
    EXPECT_EQ(r1[Z], h);  // z_1 = z_0 + h·sgn(s_0), s_0 > 0
    const double e1 = kPi4 - r1[TH], edot1 = 0.0 - r1[OM];
    const double s1 = edot1 + c * e1;
    const double a_eq = 0.0 + (C / J) * r1[OM] + (mdg / J) * std::sin(r1[TH]) + c * edot1;
    const double u1 =
        (J / km) * (a_eq + k1 * std::sqrt(std::abs(s1)) * (s1 > 0 ? 1.0 : -1.0) + k2 * h);
    EXPECT_NEAR(r1[E], e1, 1e-15);
    EXPECT_NEAR(r1[S], s1, 1e-12 * std::abs(s1));
    EXPECT_NEAR(r1[U], u1, 1e-12 * std::abs(u1));

    // The metrics recomputed from the trajectory agree with --json (docs/model.md §7 trapezoid, k
    // order).
    double itae = 0, chattering = 0, peak = 0;
    for (std::size_t k = 0; k + 1 < csv.rows.size(); ++k) {
        const auto& a = csv.rows[k];
        const auto& b = csv.rows[k + 1];
        itae += h * (a[T] * std::abs(a[E]) + b[T] * std::abs(b[E])) / 2;
        chattering += std::abs(b[U] - a[U]);
    }
    for (const auto& row : csv.rows) peak = std::max(peak, std::abs(row[U]));
    const Json& mj = j["metrics"];
    EXPECT_NEAR(itae, mj["itae"].get<double>(), 1e-12 * mj["itae"].get<double>());
    EXPECT_NEAR(chattering, mj["chattering"].get<double>(), 1e-12 * mj["chattering"].get<double>());
    EXPECT_EQ(peak, mj["peak_u"].get<double>());
    EXPECT_EQ(peak, u0);  // paper-nominal stsmc: the largest |u| is at t = 0
}

TEST(CliSimulate, TrajectoryWithoutJsonAndOverwrite) {
    const Tmp t;
    const std::string path = t.write("traj.csv", "old content\n");
    const auto r = e2e::run(
        "simulate", {"--controller", "smc", "--gains", "9.9379,37.1658", "--trajectory", path});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const std::string text = e2e::read_file(path);
    EXPECT_EQ(text.rfind("t,theta,omega,theta_ref,error,u,s,phi\n", 0), 0u);  // smc: s only
    EXPECT_EQ(e2e::count_lines(text), 5002u);
    // No temporary file left beside it.
    std::size_t files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(t.dir))
        files += entry.is_regular_file();
    EXPECT_EQ(files, 1u);
}

// =============================================================================================
// tuner: errors

TEST(CliTunerErrors, UnknownAlgo) {
    expect_usage_error(e2e::run("tuner", {"--algo", "foo", "--controller", "stsmc"}),
                       {"--algo", "foo"});
}

TEST(CliTunerErrors, GradientNloptAlgoRejected) {
    expect_usage_error(e2e::run("tuner", {"--algo", "nlopt:LD_MMA", "--controller", "stsmc"}),
                       {"--algo", "LD_MMA"});
}

TEST(CliTunerErrors, MalformedAlgoNames) {
    for (const char* a : {"pso:nope", ">", "pso>", "pso>pso>pso", "nlopt:", "nlopt:GN_MLSL+LD_MMA",
                          "nlopt:LN_BOBYQA+LN_COBYLA"}) {
        SCOPED_TRACE(a);
        expect_usage_error(
            e2e::run("tuner", {"--algo", a, "--controller", "stsmc", "--max-evals", "30"}),
            {"--algo"});
    }
}

TEST(CliTunerErrors, MissingController) {
    expect_usage_error(e2e::run("tuner", {"--algo", "pso"}), {"--controller"});
}

TEST(CliTunerErrors, UnknownController) {
    expect_usage_error(e2e::run("tuner", {"--controller", "lqr"}), {"--controller", "lqr"});
}

TEST(CliTunerErrors, UnknownFlag) {
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--max-eval", "30"}),
                       {"--max-eval"});
}

TEST(CliTunerErrors, MaxEvalsZero) {
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "0"}),
                       {"--max-evals"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "abc"}),
                       {"--max-evals"});
}

TEST(CliTunerErrors, MaxEvalsNegative) {
    // BUG: apps/tuner.cpp:102/112 reads --max-evals into std::uint64_t and CLI11 wraps "-5" to
    // 2^64 − 5 without complaint; then optimizers/pso.cpp:43 computes (budget + n − 1) / n, which
    // overflows to 0 iterations: exit 0, "evaluations": 0, "best_cost": null, "stop_reason":
    // "converged". It should be exit 2 naming --max-evals.
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "-5"}),
                       {"--max-evals"});
}

TEST(CliTunerErrors, TimeLimitNotPositive) {
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--time-limit", "-1"}),
                       {"--time-limit"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--time-limit", "0"}),
                       {"--time-limit"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--time-limit", "nan"}),
                       {"--time-limit"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--time-limit", "inf"}),
                       {"--time-limit"});
}

TEST(CliTunerErrors, OtherNumericFlags) {
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--target", "nan"}),
                       {"--target"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--swarm", "0"}), {"--swarm"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--iterations", "0"}),
                       {"--iterations"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--threads", "-1"}),
                       {"--threads"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--seed", "x"}), {"--seed"});
}

TEST(CliTunerErrors, BadBounds) {
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--bounds", "c=5:1"}),
                       {"--bounds", "c"});
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--bounds", "zz=1:2"}),
                       {"--bounds", "zz"});
    for (const char* b :
         {"c=1", "c:1=2", "c=a:2", "c=1:2,", "c=nan:1", "k1=1:inf", "c=1:2:3", "k=1:2"}) {
        SCOPED_TRACE(b);
        expect_usage_error(
            e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "30", "--bounds", b}),
            {"--bounds"});
    }
}

TEST(CliTunerErrors, UnwritableHistoryCreatesNothing) {
    const std::string path = "/nonexistent/dir/h.csv";
    expect_usage_error(
        e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "30", "--history", path}),
        {"--history", path});
    EXPECT_FALSE(e2e::exists(path));
    EXPECT_FALSE(e2e::exists("/nonexistent"));
}

TEST(CliTunerErrors, HistoryIsADirectory) {
    const Tmp t;
    expect_usage_error(
        e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "30", "--history", t.dir}),
        {"--history", t.dir});
}

TEST(CliTunerErrors, EarlyErrorWritesNoHistory) {
    const Tmp t;
    const std::string path = t.path("h.csv");
    expect_usage_error(
        e2e::run("tuner", {"--controller", "stsmc", "--algo", "foo", "--history", path}),
        {"--algo"});
    EXPECT_FALSE(e2e::exists(path));
    expect_usage_error(
        e2e::run("tuner", {"--controller", "stsmc", "--bounds", "c=5:1", "--history", path}),
        {"--bounds"});
    EXPECT_FALSE(e2e::exists(path));
    EXPECT_TRUE(std::filesystem::is_empty(t.dir));
}

TEST(CliTunerErrors, BadScenario) {
    const Tmp t;
    const std::string missing = t.path("nope.json");
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--scenario", missing}),
                       {"--scenario", missing});
    const std::string bad = t.write(
        "bad.json",
        R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":5,"dt":0.001,"aggregate":"median"})");
    expect_usage_error(e2e::run("tuner", {"--controller", "stsmc", "--scenario", bad}),
                       {"--scenario", bad, "aggregate"});
}

// =============================================================================================
// tuner: success

TEST(CliTuner, ListAlgos) {
    const auto r = e2e::run("tuner", {"--list-algos"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.err, "");
    std::set<std::string> names;
    std::istringstream in(r.out);
    std::string line;
    while (std::getline(in, line)) {
        std::istringstream words(line);
        std::string first;
        words >> first;
        names.insert(first);
    }
    EXPECT_TRUE(names.count("pso:paper")) << r.out;
    EXPECT_TRUE(names.count("nlopt:GN_DIRECT_L")) << r.out;
    for (const char* a : {"auto", "pagmo:cmaes", "pagmo:xnes", "pagmo:sade", "pagmo:de",
                          "pagmo:de1220", "pagmo:pso", "pagmo:pso_gen", "pagmo:gwo",
                          "pagmo:bee_colony", "pagmo:sga", "pagmo:sa", "pagmo:compass_search"})
        EXPECT_TRUE(names.count(a)) << a << " missing in " << r.out;
    EXPECT_FALSE(names.count("nlopt:LD_MMA")) << r.out;  // gradient-based methods are not offered
}

TEST(CliTuner, PsoJsonHistoryAndResimulation) {
    const Tmp t;
    const std::string history = t.path("H.csv");
    const auto r = e2e::run("tuner", tuner_pso300(history));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.err, "");
    const Json j = parse_json(r.out);
    ASSERT_TRUE(j.is_object()) << r.out;
    for (const char* key : {"algo", "controller", "scenario", "seed", "best_gains", "best_cost",
                            "evaluations", "wall_time_s", "stop_reason", "history"})
        EXPECT_TRUE(j.contains(key)) << key << " missing in " << r.out;
    EXPECT_EQ(j["algo"], "pso:paper");  // --algo pso means pso:paper
    EXPECT_EQ(j["controller"], "stsmc");
    EXPECT_EQ(j["scenario"], "paper-nominal");
    EXPECT_EQ(j["seed"], 1);
    EXPECT_EQ(j["evaluations"], 300);
    EXPECT_EQ(j["history"], history);
    EXPECT_EQ(j["stop_reason"], "max_evals");
    ASSERT_TRUE(j["wall_time_s"].is_number());
    EXPECT_GE(j["wall_time_s"].get<double>(), 0.0);
    ASSERT_TRUE(j["best_cost"].is_number());
    ASSERT_TRUE(j["best_gains"].is_array());
    ASSERT_EQ(j["best_gains"].size(), 3u);
    const std::vector<double> lo = {0.1, 0.1, 0.1}, hi = {20, 50, 50};
    for (std::size_t i = 0; i < 3; ++i) {
        EXPECT_GE(j["best_gains"][i].get<double>(), lo[i]);
        EXPECT_LE(j["best_gains"][i].get<double>(), hi[i]);
    }
    const double best_cost = j["best_cost"].get<double>();

    // History CSV: docs/optimisation.md §7 columns, one row per iteration (300 / 30 = 10),
    // best_cost never increases.
    ASSERT_TRUE(e2e::exists(history));
    const Csv csv = read_csv(e2e::read_file(history));
    EXPECT_EQ(csv.header, (std::vector<std::string>{"iteration", "evaluations", "wall_time_s",
                                                    "best_cost", "c", "k1", "k2"}));
    ASSERT_EQ(csv.rows.size(), 10u);
    for (std::size_t i = 0; i < csv.rows.size(); ++i) {
        SCOPED_TRACE("row " + std::to_string(i));
        ASSERT_EQ(csv.rows[i].size(), 7u);
        EXPECT_EQ(csv.rows[i][0], static_cast<double>(i + 1));
        EXPECT_EQ(csv.rows[i][1], static_cast<double>(30 * (i + 1)));
        if (i > 0) {
            EXPECT_LE(csv.rows[i][3], csv.rows[i - 1][3]);
            EXPECT_GE(csv.rows[i][2], csv.rows[i - 1][2]);
        }
    }
    EXPECT_EQ(csv.rows.back()[3], best_cost);
    for (std::size_t i = 0; i < 3; ++i)
        EXPECT_EQ(csv.rows.back()[4 + i], j["best_gains"][i].get<double>());

    // Re-simulating the best gains reproduces the best cost.
    const auto s = e2e::run(
        "simulate", {"--controller", "stsmc", "--gains", gains_arg(j["best_gains"]), "--json"});
    ASSERT_EQ(s.exit_code, 0) << describe(s);
    const Json sj = parse_json(s.out);
    ASSERT_TRUE(sj["cost"].is_number()) << s.out;
    EXPECT_NEAR(sj["cost"].get<double>(), best_cost, 1e-12 * std::abs(best_cost));
    EXPECT_EQ(sj["gains"], j["best_gains"]);
}

TEST(CliTuner, ThreadCountDoesNotChangeTheResult) {
    const Tmp t;
    const auto r1 = e2e::run("tuner", cat(tuner_pso300(t.path("h1.csv")), {"--threads", "1"}));
    const auto r2 = e2e::run("tuner", cat(tuner_pso300(t.path("h2.csv")), {"--threads", "2"}));
    ASSERT_EQ(r1.exit_code, 0) << describe(r1);
    ASSERT_EQ(r2.exit_code, 0) << describe(r2);
    const Json j1 = parse_json(r1.out), j2 = parse_json(r2.out);
    EXPECT_EQ(j1["best_gains"], j2["best_gains"]);
    EXPECT_EQ(j1["best_cost"], j2["best_cost"]);
    EXPECT_EQ(j1["evaluations"], j2["evaluations"]);
    // The whole history, wall times aside, is bit-identical (docs/optimisation.md §3).
    const Csv c1 = read_csv(e2e::read_file(t.path("h1.csv"))),
              c2 = read_csv(e2e::read_file(t.path("h2.csv")));
    ASSERT_EQ(c1.raw.size(), c2.raw.size());
    for (std::size_t i = 0; i < c1.raw.size(); ++i) {
        auto a = c1.raw[i], b = c2.raw[i];
        a[2] = b[2] = "";
        EXPECT_EQ(a, b) << "row " << i;
    }
}

TEST(CliTuner, NoEarlyStopDoesNotChangeTheResult) {
    // paper-load: most evaluations are abandoned with early stop (docs/optimisation.md §9)
    const Tmp t;
    const auto args = [&](const std::string& history) {
        return std::vector<std::string>{"--algo",     "pso",        "--controller", "astsmc",
                                        "--scenario", "paper-load", "--max-evals",  "300",
                                        "--json",     "--history",  history};
    };
    const auto r1 = e2e::run("tuner", args(t.path("h1.csv")));
    const auto r2 = e2e::run("tuner", cat(args(t.path("h2.csv")), {"--no-early-stop"}));
    ASSERT_EQ(r1.exit_code, 0) << describe(r1);
    ASSERT_EQ(r2.exit_code, 0) << describe(r2);
    const Json j1 = parse_json(r1.out), j2 = parse_json(r2.out);
    EXPECT_EQ(j1["best_gains"], j2["best_gains"]);
    EXPECT_EQ(j1["best_cost"], j2["best_cost"]);
    EXPECT_EQ(j1["evaluations"], j2["evaluations"]);
    EXPECT_EQ(j1["stop_reason"], j2["stop_reason"]);
    // Without early stop nothing is abandoned; with it, some are, never one of the first swarm
    // (no personal best yet: no threshold), and the text output says how many.
    EXPECT_EQ(j2["abandoned"], 0);
    const auto abandoned = j1["abandoned"].get<std::uint64_t>();
    EXPECT_GT(abandoned, 0u);
    EXPECT_LE(abandoned, 300u - 30u);
    const auto text = e2e::run(
        "tuner", std::vector<std::string>{"--algo", "pso", "--controller", "astsmc", "--scenario",
                                          "paper-load", "--max-evals", "300"});
    ASSERT_EQ(text.exit_code, 0) << describe(text);
    const auto line = text.out.substr(text.out.find("evaluations 300 ("));
    EXPECT_NE(line.substr(0, line.find('\n')).find(fmt::format(" {} stopped early", abandoned)),
              std::string::npos)
        << text.out;
    const Csv c1 = read_csv(e2e::read_file(t.path("h1.csv"))),
              c2 = read_csv(e2e::read_file(t.path("h2.csv")));
    ASSERT_EQ(c1.raw.size(), c2.raw.size());
    for (std::size_t i = 0; i < c1.raw.size(); ++i) {
        auto a = c1.raw[i], b = c2.raw[i];
        a[2] = b[2] = "";
        EXPECT_EQ(a, b) << "row " << i;
    }
}

// The paper job's swarm piles onto the box's corner: most of its 3000 evaluations ask for a point
// asked before (docs/optimisation.md §9a). Reusing them changes nothing but the work: the same
// JSON (but the wall time and the counts of work saved) and the same history as --no-reuse.
TEST(CliTuner, NoReuseDoesNotChangeTheResult) {
    const Tmp t;
    const auto args = [&](const std::string& history) {
        return std::vector<std::string>{"--algo", "pso",       "--controller", "stsmc",
                                        "--json", "--history", history};
    };
    const auto r1 = e2e::run("tuner", args(t.path("h1.csv")));
    const auto r2 = e2e::run("tuner", cat(args(t.path("h2.csv")), {"--no-reuse"}));
    ASSERT_EQ(r1.exit_code, 0) << describe(r1);
    ASSERT_EQ(r2.exit_code, 0) << describe(r2);
    Json j1 = parse_json(r1.out), j2 = parse_json(r2.out);
    EXPECT_GT(j1["reused"].get<int>(), 1500) << r1.out;  // the corner, again and again
    EXPECT_EQ(j2["reused"], 0);
    for (Json* j : {&j1, &j2})
        for (const char* k : {"wall_time_s", "history", "reused", "abandoned"}) j->erase(k);
    EXPECT_EQ(j1, j2);
    EXPECT_EQ(e2e::csv_without_columns(e2e::read_file(t.path("h1.csv")), {"wall_time_s"}),
              e2e::csv_without_columns(e2e::read_file(t.path("h2.csv")), {"wall_time_s"}));
}

TEST(CliTuner, SameSeedSameResultDifferentSeedDifferentStart) {
    const Tmp t;
    const auto a = e2e::run("tuner", cat(tuner_pso300(t.path("a.csv")), {"--seed", "7"}));
    const auto b = e2e::run("tuner", cat(tuner_pso300(t.path("b.csv")), {"--seed", "7"}));
    const auto c = e2e::run("tuner", cat(tuner_pso300(t.path("c.csv")), {"--seed", "8"}));
    ASSERT_EQ(a.exit_code, 0) << describe(a);
    ASSERT_EQ(b.exit_code, 0) << describe(b);
    ASSERT_EQ(c.exit_code, 0) << describe(c);
    const Json ja = parse_json(a.out), jb = parse_json(b.out), jc = parse_json(c.out);
    EXPECT_EQ(ja["seed"], 7);
    EXPECT_EQ(ja["best_gains"], jb["best_gains"]);
    EXPECT_EQ(ja["best_cost"], jb["best_cost"]);
    // The first iteration's best (random initial swarm) depends on the seed.
    const Csv ca = read_csv(e2e::read_file(t.path("a.csv"))),
              cc = read_csv(e2e::read_file(t.path("c.csv")));
    ASSERT_FALSE(ca.rows.empty());
    ASSERT_FALSE(cc.rows.empty());
    EXPECT_NE(ca.raw[0], cc.raw[0]);
}

TEST(CliTuner, HistoryAsJson) {
    const Tmp t;
    const std::string history = t.path("H.json");
    const auto r = e2e::run("tuner", tuner_pso300(history));
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["history"], history);
    ASSERT_TRUE(e2e::exists(history));
    const Json h = parse_json(e2e::read_file(history));
    ASSERT_TRUE(h.is_object()) << e2e::read_file(history);
    ASSERT_TRUE(h.contains("columns"));
    EXPECT_EQ(h["columns"],
              (Json{"iteration", "evaluations", "wall_time_s", "best_cost", "c", "k1", "k2"}));
    ASSERT_TRUE(h.contains("rows"));
    ASSERT_EQ(h["rows"].size(), 10u);
    for (std::size_t i = 1; i < h["rows"].size(); ++i)
        EXPECT_LE(h["rows"][i][3].get<double>(), h["rows"][i - 1][3].get<double>());
    EXPECT_EQ(h["rows"].back()[3].get<double>(), j["best_cost"].get<double>());
}

TEST(CliTuner, NoHistoryFlagGivesNullHistory) {
    const auto r = e2e::run("tuner", {"--controller", "smc", "--max-evals", "60", "--json"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_TRUE(j["history"].is_null()) << r.out;
    EXPECT_EQ(j["evaluations"], 60);
    EXPECT_EQ(j["best_gains"].size(), 2u);
}

TEST(CliTuner, BoundsAreRespected) {
    const auto r = e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "60", "--json",
                                      "--bounds", "c=1:2,k2=3:4"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    ASSERT_EQ(j["best_gains"].size(), 3u);
    EXPECT_GE(j["best_gains"][0].get<double>(), 1.0);
    EXPECT_LE(j["best_gains"][0].get<double>(), 2.0);
    EXPECT_GE(j["best_gains"][2].get<double>(), 3.0);
    EXPECT_LE(j["best_gains"][2].get<double>(), 4.0);
}

TEST(CliTuner, NloptDirectRuns) {
    const auto r = e2e::run("tuner", {"--algo", "nlopt:GN_DIRECT_L", "--controller", "stsmc",
                                      "--max-evals", "50", "--json"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["algo"], "nlopt:GN_DIRECT_L");
    EXPECT_LE(j["evaluations"].get<std::uint64_t>(), 50u);
    EXPECT_TRUE(j["best_cost"].is_number());
}

TEST(CliTuner, HumanOutputPrintsReusableGains) {
    const auto r = e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "60"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_NE(r.out.find("--gains "), std::string::npos) << r.out;
}

TEST(CliTuner, HugeMaxEvalsWithTimeLimitStillEvaluates) {
    // BUG: optimizers/pso.cpp:43 computes iterations = (budget + n − 1) / n in uint64; for
    // --max-evals above 2^64 − 30 (e.g. "no cap, stop on --time-limit") it wraps to 0 iterations:
    // exit 0 with "evaluations": 0, "best_cost": null and "stop_reason": "converged".
    const auto r = e2e::run("tuner", {"--controller", "stsmc", "--max-evals",
                                      "18446744073709551615", "--time-limit", "0.3", "--json"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_GT(j["evaluations"].get<std::uint64_t>(), 0u) << r.out;
    EXPECT_EQ(j["stop_reason"], "time_limit") << r.out;
}

// =============================================================================================
// Never a crash: odd inputs give exit 0, 1 or 2 and, on error, one stderr line.

TEST(CliRobustness, OddArgumentsNeverCrash) {
    const Tmp t;
    const std::string scen =
        t.write("s.json",
                R"({"name":"x","reference":{"kind":"step","value":0.5},"horizon":0.5,"dt":0.001})");
    const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
        {"simulate", {}},
        {"simulate", {"--controller"}},
        {"simulate", {"--controller", "stsmc", "--gains", " 1, 2 ,3", "--scenario", scen}},
        {"simulate", {"--controller", "stsmc", "--gains", "1e300,1e300,1e300", "--scenario", scen}},
        {"simulate",
         {"--controller", "astsmc", "--gains", "1e300,1e300,1e300,1e300", "--scenario", scen}},
        {"simulate", {"--controller", "astsmc", "--gains", "0,0,0,0", "--scenario", scen}},
        {"simulate", {"--controller", "smc", "--gains", "-1e-300,5e-324", "--scenario", scen}},
        {"simulate", {"--controller", "stsmc", "--gains", "1,2,3", "--scenario", ""}},
        {"simulate", {"--controller", "stsmc", "--gains", "1,2,3", "--scenario", "/"}},
        {"simulate", {"--controller", "stsmc", "--gains", "1,2,3", "--scenario", scen, "extra"}},
        {"simulate", {"--controller", "", "--gains", "1,2,3"}},
        {"tuner", {}},
        {"tuner",
         {"--controller", "stsmc", "--max-evals", "30", "--scenario", scen, "--bounds", ""}},
        {"tuner",
         {"--controller", "stsmc", "--max-evals", "30", "--scenario", scen, "--target", "1e9"}},
        {"tuner",
         {"--controller", "stsmc", "--max-evals", "30", "--scenario", scen, "--time-limit",
          "1e-9"}},
        {"tuner",
         {"--controller", "stsmc", "--max-evals", "30", "--scenario", scen, "--seed",
          "18446744073709551615"}},
        {"tuner",
         {"--controller", "stsmc", "--max-evals", "30", "--scenario", scen, "--swarm", "1"}},
        {"tuner",
         {"--controller", "stsmc", "--max-evals", "7", "--scenario", scen, "--swarm", "5"}},
        {"tuner",
         {"--controller", "astsmc", "--max-evals", "30", "--scenario", scen, "--algo",
          "nlopt:LN_BOBYQA"}},
        {"tuner",
         {"--controller", "smc", "--max-evals", "30", "--scenario", scen, "--algo",
          "nlopt:GN_MLSL"}},
        {"tuner",
         {"--controller", "smc", "--max-evals", "30", "--scenario", scen, "--algo",
          "pso:clerc>nlopt:LN_BOBYQA"}},
        {"tuner",
         {"--controller", "smc", "--max-evals", "30", "--scenario", scen, "--bounds",
          "c=-5:-4,k=-5:-4", "--json"}},
        {"tuner", {"--controller", "stsmc", "--max-evals", "30", "--max-evals", "40"}},
        {"tuner", {"--list-algos", "--controller", "nope"}},
    };
    for (const auto& [program, args] : cases) {
        std::string label = program;
        for (const auto& a : args) label += " '" + a + "'";
        SCOPED_TRACE(label);
        const auto r = e2e::run(program, args, 60);
        EXPECT_TRUE(r.exit_code == 0 || r.exit_code == 1 || r.exit_code == 2) << describe(r);
        if (r.exit_code != 0) {
            EXPECT_EQ(e2e::count_lines(r.err), 1u) << describe(r);
            EXPECT_EQ(r.out, "") << describe(r);
        }
        EXPECT_EQ(r.err.find("terminate called"), std::string::npos) << describe(r);
    }
}

// A scenario whose cost overflows double precision without any plant diverging (any finite
// weight is allowed, docs/scenarios.md §3): the cost is reported as null, not as a number, and not
// as a divergence.
TEST(CliOverflow, CostThatOverflowsIsNullAndNamedNotADivergence) {
    const std::string dir = e2e::temp_dir();
    auto s = nlohmann::json::parse(
        e2e::read_file(e2e::source_path("data/scenarios/paper-nominal.json")));
    s["cost"] = {{"itae", 1},
                 {"chattering", 1e307}};  // total variation of u is tens of volts: × 1e307 = inf
    e2e::write_file(dir + "/s.json", s.dump());
    const auto sim =
        e2e::run("simulate", {"--controller", "stsmc", "--gains", "6.8089,4.9999,3.7992",
                              "--scenario", dir + "/s.json", "--json"});
    ASSERT_EQ(sim.exit_code, 0) << sim.err;
    const auto j = nlohmann::json::parse(sim.out);
    EXPECT_TRUE(j["cost"].is_null()) << sim.out;
    EXPECT_EQ(j["diverged"], false);
    const auto human =
        e2e::run("simulate", {"--controller", "stsmc", "--gains", "6.8089,4.9999,3.7992",
                              "--scenario", dir + "/s.json"});
    EXPECT_NE(human.out.find("without a divergence"), std::string::npos) << human.out;
    const auto tune = e2e::run("tuner", {"--controller", "stsmc", "--scenario", dir + "/s.json",
                                         "--max-evals", "60", "--json"});
    ASSERT_EQ(tune.exit_code, 0) << tune.err;
    const auto t = nlohmann::json::parse(tune.out);
    EXPECT_TRUE(t["best_cost"].is_null()) << tune.out;  // not the 1e9 penalty the optimiser saw
    EXPECT_EQ(t["diverged"], false);
}

// ---------------------------------------------------------------------------------------------
// The tuning box and the gains that end on it (issue 20, item 4)

namespace {
// Which gains sit on a bound, computed here from the box and the gains (1e-6 of the width).
std::vector<std::string> expected_at_bound(const Json& j) {
    std::vector<std::string> out;
    for (std::size_t i = 0; i < j["gain_names"].size(); ++i) {
        const std::string name = j["gain_names"][i];
        const double lo = j["box"][name][0], hi = j["box"][name][1];
        const double x = j["best_gains"][i], tol = 1e-6 * (hi - lo);
        if (x <= lo + tol)
            out.push_back(name + ":lower");
        else if (x >= hi - tol)
            out.push_back(name + ":upper");
    }
    return out;
}
}  // namespace

TEST(CliTuner, JsonNamesTheBoxAndTheGainsOnItsBounds) {
    // BOBYQA on paper-nominal ends in the corner c = 20, k1 = k2 = 50 (ITAE rewards larger
    // gains there: README "What holds"); before the session clamped, it evaluated
    // k1 = 50.000000000000007, outside the box.
    const Tmp t;
    const std::string history = t.path("B.csv");
    const auto r = e2e::run("tuner", {"--algo", "nlopt:LN_BOBYQA", "--controller", "stsmc",
                                      "--max-evals", "400", "--json", "--history", history});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["box"], Json::parse(R"({"c":[0.1,20.0],"k1":[0.1,50.0],"k2":[0.1,50.0]})"));
    ASSERT_TRUE(j["at_bound"].is_array());
    EXPECT_EQ(j["at_bound"].get<std::vector<std::string>>(), expected_at_bound(j));
    EXPECT_EQ(j["at_bound"], Json::parse(R"(["c:upper","k1:upper","k2:upper"])")) << r.out;
    // Every best-so-far point of the history lies in the box.
    const Csv csv = read_csv(e2e::read_file(history));
    const std::vector<double> lo = {0.1, 0.1, 0.1}, hi = {20, 50, 50};
    for (const auto& row : csv.rows)
        for (std::size_t i = 0; i < 3; ++i) {
            EXPECT_GE(row[4 + i], lo[i]);
            EXPECT_LE(row[4 + i], hi[i]);
        }
}

// A scenario whose cost averages plant variants leaves the nominal plant out: tuner shows the
// best gains' cost there too. Checked against simulate on the same scenario without its
// variants (then the nominal plant is all it simulates). A scenario without variants has no such
// line, and null in --json.
TEST(CliTuner, TheNominalPlantsCostIsShownWhenTheCostLeavesItOut) {
    const Tmp t;
    const std::vector<std::string> run = {"--algo",      "pso",        "--controller",
                                          "stsmc",       "--scenario", "hardware-robust",
                                          "--max-evals", "300"};
    auto with_json = run;
    with_json.push_back("--json");
    const auto r = e2e::run("tuner", with_json);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    ASSERT_TRUE(j["nominal_cost"].is_number()) << r.out;
    Json scenario = Json::parse(
        e2e::read_file(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json"));
    scenario.erase("plant_variants");
    scenario.erase("aggregate");
    const std::string nominal_only = t.path("nominal-only.json");
    e2e::write_file(nominal_only, scenario.dump());
    std::string gains;
    for (const auto& g : j["best_gains"])
        gains += (gains.empty() ? "" : ",") + fmt::format("{:.17g}", g.get<double>());
    const auto sim = e2e::run("simulate", {"--controller", "stsmc", "--gains", gains, "--scenario",
                                           nominal_only, "--json"});
    ASSERT_EQ(sim.exit_code, 0) << describe(sim);
    EXPECT_EQ(parse_json(sim.out)["cost"].get<double>(), j["nominal_cost"].get<double>());

    const auto text = e2e::run("tuner", run);
    ASSERT_EQ(text.exit_code, 0) << describe(text);
    EXPECT_NE(
        text.out.find("nominal     " + fmt::format("{:.10g}", j["nominal_cost"].get<double>()) +
                      " on the nominal plant, which the cost leaves out (the mean of its 8 "
                      "plant variants)"),
        std::string::npos)
        << text.out;

    const auto plain = e2e::run(
        "tuner", {"--algo", "pso", "--controller", "stsmc", "--max-evals", "60", "--json"});
    ASSERT_EQ(plain.exit_code, 0) << describe(plain);
    EXPECT_TRUE(parse_json(plain.out)["nominal_cost"].is_null()) << plain.out;
}

TEST(CliTuner, TextShowsTheBoxAndSuggestsWideningABoundTheGainsHit) {
    const auto r = e2e::run("tuner", {"--algo", "nlopt:LN_BOBYQA", "--controller", "stsmc",
                                      "--max-evals", "400", "--bounds", "c=1:10"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_NE(r.out.find("box         c [1, 10] k1 [0.1, 50] k2 [0.1, 50]"), std::string::npos)
        << r.out;
    EXPECT_NE(r.out.find("at bound    c:upper k1:upper k2:upper"), std::string::npos) << r.out;
    // Upper bounds move out by the box's width.
    EXPECT_NE(r.out.find("--bounds c=1:19,k1=0.1:99.9,k2=0.1:99.9"), std::string::npos) << r.out;
}

TEST(CliTuner, InteriorOptimumHasNoGainAtABound) {
    // smc on hardware-robust with a box around its interior optimum region: nothing on a bound
    // is reported when the best gains are away from the faces, whatever they are.
    const auto r =
        e2e::run("tuner", {"--algo", "pagmo:cmaes", "--controller", "smc", "--scenario",
                           std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json",
                           "--max-evals", "300", "--json"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["algo"], "pagmo:cmaes");
    EXPECT_EQ(j["at_bound"].get<std::vector<std::string>>(), expected_at_bound(j)) << r.out;
    const auto text =
        e2e::run("tuner", {"--algo", "pagmo:cmaes", "--controller", "smc", "--scenario",
                           std::string(TUNER_SOURCE_DIR) + "/data/scenarios/hardware-robust.json",
                           "--max-evals", "300"});
    ASSERT_EQ(text.exit_code, 0) << describe(text);
    EXPECT_EQ(text.out.find("at bound") != std::string::npos, !j["at_bound"].empty()) << text.out;
}

// =============================================================================================
// Every controller of the registry, through the programs

TEST(CliControllers, ListControllersNamesEveryLawWithItsBox) {
    for (const char* program : {"tuner", "simulate"}) {
        const auto r = e2e::run(program, {"--list-controllers"});
        ASSERT_EQ(r.exit_code, 0) << describe(r);
        EXPECT_EQ(r.err, "");
        for (const char* expected :
             {"smc ", "stsmc ", "astsmc ", "pid ", "backstepping ", "adrc ", "kp in [0, 100]",
              "ki in [0, 200]", "kd in [0, 20]", "c1 in [0.1, 20]", "c2 in [0.1, 50]",
              "wc in [1, 60]", "wo in [5, 400]", "n in [0, 0.1]"})
            EXPECT_NE(r.out.find(expected), std::string::npos)
                << program << ": " << expected << "\n"
                << r.out;
    }
}

TEST(CliControllers, SimulateAndTuneTheNewLaws) {
    const Tmp t;
    const struct {
        const char* name;
        const char* gains;
        std::size_t dimension;
        std::vector<std::string> trace;
    } laws[] = {{"pid", "65,183,8.3", 3, {"q"}},
                {"backstepping", "10,20", 2, {"s"}},
                {"adrc", "10,50", 2, {"z1", "z2", "z3"}}};
    for (const auto& law : laws) {
        SCOPED_TRACE(law.name);
        const std::string traj = t.path(std::string(law.name) + ".csv");
        const auto r = e2e::run("simulate", {"--controller", law.name, "--gains", law.gains,
                                             "--json", "--trajectory", traj});
        ASSERT_EQ(r.exit_code, 0) << describe(r);
        const Json j = parse_json(r.out);
        EXPECT_EQ(j["controller"], law.name);
        EXPECT_EQ(j["diverged"], false);
        EXPECT_LT(j["metrics"]["steady_state_error_deg"].get<double>(), 0.1) << r.out;
        const Csv csv = read_csv(e2e::read_file(traj));
        std::vector<std::string> header = {"t", "theta", "omega", "theta_ref", "error", "u"};
        header.insert(header.end(), law.trace.begin(), law.trace.end());
        header.push_back("phi");
        EXPECT_EQ(csv.header, header);

        const auto tuned = e2e::run("tuner", {"--controller", law.name, "--algo", "pso:clerc",
                                              "--max-evals", "60", "--json", "--threads", "1"});
        ASSERT_EQ(tuned.exit_code, 0) << describe(tuned);
        const Json tj = parse_json(tuned.out);
        EXPECT_EQ(tj["controller"], law.name);
        EXPECT_EQ(tj["evaluations"], 60);
        EXPECT_EQ(tj["gain_names"].size(), law.dimension);
        EXPECT_EQ(tj["best_gains"].size(), law.dimension);
    }
    // A wrong gain count names the law's own gains.
    expect_usage_error(e2e::run("simulate", {"--controller", "adrc", "--gains", "1,2,3"}),
                       {"--gains", "adrc takes 2 gains (wc,wo)"});
    expect_usage_error(e2e::run("tuner", {"--controller", "pid", "--bounds", "c=1:2"}),
                       {"--bounds", "c"});
    expect_usage_error(e2e::run("simulate", {"--controller", "lqr", "--gains", "1"}),
                       {"--controller", "lqr", "pid", "backstepping", "adrc"});
}
