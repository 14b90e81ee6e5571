// A table of bad inputs for simulate, tuner and compare (docs/cli.md §1, the reliability issue):
// each must give exit 2, exactly one line on stderr that names the flag and the field, nothing on
// stdout, and no output file at all: every --trajectory / --history / --out / --write-baseline
// points into an empty folder that must still be empty afterwards (not even a *.tmp.* file).
// Then the extreme-but-valid inputs (huge gains, tiny dt, instant divergence): exit 0, the
// divergence flagged (diverged true, cost null), never a crash.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <ostream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "e2e_support.hpp"

using Json = nlohmann::json;

namespace {

// --------------------------------------------------------------------------------------------
// The table

// Placeholders in args: {in} and {in2} are the case's input files (content, content2), {out} the
// output folder that must stay empty, {dir} the case's folder, {src} the source tree.
struct BadInput {
    std::string name;
    std::string program;
    std::vector<std::string> args;
    std::string content;                 // written to {in}
    std::string content2;                // written to {in2}
    std::vector<std::string> fragments;  // each must appear in the one stderr line
};

// gtest prints a parameter in the test's listed name; the case name is enough (and stable).
void PrintTo(const BadInput& c, std::ostream* os) { *os << c.name; }

const std::string kGains = "6.8089,4.9999,3.7992";

// A valid scenario body around `fields` (which must include dt, unless the case is about it).
std::string scenario(const std::string& fields, const std::string& horizon = "5") {
    return R"({"name": "bad", "reference": {"kind": "step", "value": 0.5}, "horizon": )" + horizon +
           (fields.empty() ? "" : ", " + fields) + "}";
}

std::vector<std::string> simulate_args(std::vector<std::string> extra = {}) {
    std::vector<std::string> a = {"--controller", "stsmc",        "--gains",
                                  kGains,         "--scenario",   "{in}",
                                  "--json",       "--trajectory", "{out}/traj.csv"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
}

// `base` with each (flag, value) of `changes` replacing the flag's value, or appended; a value
// of "" removes the flag (and its value).
std::vector<std::string> with(std::vector<std::string> base,
                              const std::vector<std::pair<std::string, std::string>>& changes) {
    for (const auto& [flag, value] : changes) {
        bool found = false;
        for (std::size_t i = 0; i + 1 < base.size(); ++i) {
            if (base[i] != flag) continue;
            found = true;
            if (value.empty())
                base.erase(base.begin() + static_cast<std::ptrdiff_t>(i),
                           base.begin() + static_cast<std::ptrdiff_t>(i + 2));
            else
                base[i + 1] = value;
            break;
        }
        if (!found && !value.empty()) {
            base.push_back(flag);
            base.push_back(value);
        }
    }
    return base;
}

std::vector<std::string> tuner_args(
    const std::vector<std::pair<std::string, std::string>>& changes = {}) {
    return with({"--algo", "pso", "--controller", "stsmc", "--max-evals", "30", "--scenario",
                 "{src}/data/scenarios/paper-nominal.json", "--history", "{out}/h.csv", "--json"},
                changes);
}

std::vector<std::string> compare_args(
    const std::vector<std::pair<std::string, std::string>>& changes = {}) {
    return with({"--suite", "{in}", "--out", "{out}/report", "--quiet"}, changes);
}

// A suite file; seeds and max_evals are JSON values (each key written once: a repeated key is an
// error of its own, which would hide the one a case is about).
std::string suite(const std::string& problems, const std::string& algorithms,
                  const std::string& seeds = "1", const std::string& max_evals = "30") {
    return R"({"name": "bad", "problems": [)" + problems + R"(], "algorithms": [)" + algorithms +
           R"(], "seeds": )" + seeds + R"(, "max_evals": )" + max_evals + "}";
}
const std::string kProblem = R"({"controller": "stsmc", "scenario": "paper-nominal"})";
const std::string kGoodSuite = suite(kProblem, R"("pso:paper")");

std::vector<BadInput> table() {
    const auto sim_scenario = [](std::string name, std::string content,
                                 std::vector<std::string> fragments) {
        fragments.insert(fragments.begin(), {"--scenario", "{in}"});
        return BadInput{std::move(name),    "simulate", simulate_args(),
                        std::move(content), "",         std::move(fragments)};
    };
    std::vector<BadInput> t = {
        // ---- simulate: malformed JSON and wrong types
        sim_scenario("simulate_malformed_json",
                     "{\n  \"name\": \"x\",\n  \"horizon\": ,\n  \"dt\": 0.001\n}\n",
                     {"line 3, column 14", "invalid JSON"}),
        sim_scenario("simulate_truncated_json", R"({"name": "x", "horizon": 5,)",
                     {"line 1", "invalid JSON"}),
        sim_scenario("simulate_empty_file", "", {"line 1", "invalid JSON"}),
        sim_scenario("simulate_deep_nesting", std::string(1000000, '['),
                     {"line 1, column 257", "nested deeper than 256"}),
        sim_scenario("simulate_huge_number", scenario("\"dt\": 1" + std::string(1000000, '0')),
                     {"invalid JSON", "(1000001 characters)"}),
        sim_scenario("simulate_nul_in_name",
                     R"({"name": "a\u0000b", "reference": {"kind": "step", "value": 0.5},
                         "horizon": 5, "dt": 0.001})",
                     {"name", "control characters"}),
        {"simulate_scenario_is_dev_zero",
         "simulate",
         with(simulate_args(), {{"--scenario", "/dev/zero"}}),
         "",
         "",
         {"--scenario", "/dev/zero", "larger than 16 MiB"}},
        sim_scenario("simulate_top_level_array", "[1, 2]", {"(top level)", "must be an object"}),
        sim_scenario("simulate_dt_string", scenario(R"("dt": "0.001")"),
                     {"dt", "must be a number, got a string"}),
        sim_scenario("simulate_dt_null", scenario(R"("dt": null)"),
                     {"dt", "must be a number, got null"}),
        sim_scenario("simulate_dt_missing", scenario(""), {"dt", "is required"}),
        sim_scenario(
            "simulate_name_number",
            R"({"name": 5, "reference": {"kind": "step", "value": 0.5}, "horizon": 5, "dt": 0.001})",
            {"name", "must be a string"}),
        sim_scenario("simulate_reference_string",
                     R"({"name": "x", "reference": "step", "horizon": 5, "dt": 0.001})",
                     {"reference", "must be an object"}),
        sim_scenario("simulate_initial_theta_string",
                     scenario(R"("dt": 0.001, "initial": {"theta": "0"})"),
                     {"initial.theta", "must be a number"}),
        sim_scenario("simulate_unknown_key", scenario(R"("dt": 0.001, "u_mx": 6)"),
                     {"u_mx", "unknown key"}),
        sim_scenario("simulate_duplicate_key", scenario(R"("dt": 0.001, "dt": 0.002)"),
                     {"dt", "duplicate key"}),
        // ---- simulate: dt and horizon
        sim_scenario("simulate_dt_nan", scenario(R"("dt": NaN)"),
                     {"line 1", "invalid JSON", "\"dt\":"}),
        sim_scenario("simulate_dt_infinity", scenario(R"("dt": Infinity)"),
                     {"line 1", "invalid JSON", "\"dt\":"}),
        sim_scenario("simulate_dt_overflows_to_inf", scenario(R"("dt": 1e400)"),
                     {"line 1, column", "overflow", "1e400"}),
        sim_scenario("simulate_dt_negative", scenario(R"("dt": -0.001)"), {"dt", "must be > 0"}),
        sim_scenario("simulate_dt_zero", scenario(R"("dt": 0)"), {"dt", "must be > 0"}),
        sim_scenario("simulate_dt_negative_zero", scenario(R"("dt": -0.0)"), {"dt", "must be > 0"}),
        sim_scenario("simulate_dt_above_horizon", scenario(R"("dt": 10)"), {"dt", "horizon"}),
        sim_scenario("simulate_too_many_samples", scenario(R"("dt": 1e-6)", "100"),
                     {"dt", "exceeds the limit of 20000000"}),
        sim_scenario("simulate_horizon_not_a_multiple_of_dt", scenario(R"("dt": 0.3)", "1"),
                     {"horizon", "multiple of dt"}),
        sim_scenario("simulate_horizon_negative", scenario(R"("dt": 0.001)", "-5"),
                     {"horizon", "must be > 0"}),
        // ---- simulate: other fields
        sim_scenario("simulate_unknown_mode", scenario(R"("dt": 0.001, "mode": "rk45")"),
                     {"mode", "rk45"}),
        sim_scenario("simulate_plant_J_zero", scenario(R"("dt": 0.001, "plant": {"J": 0})"),
                     {"plant.J", "must be > 0"}),
        sim_scenario("simulate_variant_factor_negative",
                     scenario(R"("dt": 0.001, "plant_variants": [{"J": 1}, {"km": -1}])"),
                     {"plant_variants[1].km", "must be > 0"}),
        sim_scenario(
            "simulate_disturbance_frequency_zero",
            scenario(
                R"("dt": 0.001, "disturbance": [{"kind": "sine", "amplitude": 0.1, "frequency": 0}])"),
            {"disturbance[0].frequency", "must be > 0"}),
        sim_scenario("simulate_disturbance_not_a_list",
                     scenario(R"("dt": 0.001, "disturbance": {"kind": "step"})"),
                     {"disturbance", "must be an array"}),
        sim_scenario("simulate_cost_unknown_metric", scenario(R"("dt": 0.001, "cost": {"foo": 1})"),
                     {"cost.foo", "unknown metric"}),
        sim_scenario("simulate_cost_all_zero", scenario(R"("dt": 0.001, "cost": {"itae": 0})"),
                     {"cost", "weight > 0"}),
        sim_scenario("simulate_u_max_negative", scenario(R"("dt": 0.001, "u_max": -6)"),
                     {"u_max", "must be > 0"}),
        {"simulate_missing_scenario_file",
         "simulate",
         with(simulate_args(), {{"--scenario", "{dir}/nope.json"}}),
         "",
         "",
         {"--scenario", "{dir}/nope.json", "missing"}},
        // ---- simulate: flags
        {"simulate_unknown_controller",
         "simulate",
         with(simulate_args(), {{"--controller", "lqr"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--controller", "lqr"}},
        {"simulate_wrong_number_of_gains",
         "simulate",
         with(simulate_args(), {{"--gains", "1,2"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--gains", "3"}},
        {"simulate_nan_gain",
         "simulate",
         with(simulate_args(), {{"--gains", "1,nan,2"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--gains", "k1"}},
        {"simulate_inf_gain",
         "simulate",
         with(simulate_args(), {{"--gains", "inf,1,2"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--gains", "c"}},
        {"simulate_gain_not_a_number",
         "simulate",
         with(simulate_args(), {{"--gains", "1,abc,2"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--gains", "abc"}},
        {"simulate_unwritable_trajectory",
         "simulate",
         with(simulate_args(), {{"--trajectory", "{out}/missing/traj.csv"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--trajectory", "{out}/missing/traj.csv", "does not exist"}},
        {"simulate_trajectory_is_a_folder",
         "simulate",
         with(simulate_args(), {{"--trajectory", "{out}"}}),
         scenario(R"("dt": 0.001)"),
         "",
         {"--trajectory", "directory"}},

        // ---- tuner
        {"tuner_unknown_algorithm",
         "tuner",
         tuner_args({{"--algo", "foo"}}),
         "",
         "",
         {"--algo", "foo"}},
        {"tuner_gradient_algorithm",
         "tuner",
         tuner_args({{"--algo", "nlopt:LD_MMA"}}),
         "",
         "",
         {"--algo", "LD_MMA"}},
        {"tuner_malformed_algorithm",
         "tuner",
         tuner_args({{"--algo", "pso>"}}),
         "",
         "",
         {"--algo"}},
        {"tuner_budget_zero",
         "tuner",
         tuner_args({{"--max-evals", "0"}}),
         "",
         "",
         {"--max-evals", "at least 1"}},
        {"tuner_budget_negative",
         "tuner",
         tuner_args({{"--max-evals", "-5"}}),
         "",
         "",
         {"--max-evals"}},
        {"tuner_budget_not_whole",
         "tuner",
         tuner_args({{"--max-evals", "1.5"}}),
         "",
         "",
         {"--max-evals"}},
        {"tuner_unknown_controller",
         "tuner",
         tuner_args({{"--controller", "lqr"}}),
         "",
         "",
         {"--controller", "lqr"}},
        {"tuner_missing_controller",
         "tuner",
         tuner_args({{"--controller", ""}}),
         "",
         "",
         {"--controller", "required"}},
        {"tuner_unwritable_history",
         "tuner",
         tuner_args({{"--history", "{out}/missing/h.csv"}}),
         "",
         "",
         {"--history", "{out}/missing/h.csv", "does not exist"}},
        {"tuner_history_is_a_folder",
         "tuner",
         tuner_args({{"--history", "{out}"}}),
         "",
         "",
         {"--history", "directory"}},
        {"tuner_scenario_dt_zero",
         "tuner",
         tuner_args({{"--scenario", "{in}"}}),
         scenario(R"("dt": 0)"),
         "",
         {"--scenario", "{in}", "dt", "must be > 0"}},
        {"tuner_scenario_malformed_json",
         "tuner",
         tuner_args({{"--scenario", "{in}"}}),
         "{\"name\": ",
         "",
         {"--scenario", "{in}", "invalid JSON"}},
        {"tuner_time_limit_zero",
         "tuner",
         tuner_args({{"--time-limit", "0"}}),
         "",
         "",
         {"--time-limit"}},
        {"tuner_time_limit_nan",
         "tuner",
         tuner_args({{"--time-limit", "nan"}}),
         "",
         "",
         {"--time-limit"}},
        {"tuner_target_infinite",
         "tuner",
         tuner_args({{"--target", "inf"}}),
         "",
         "",
         {"--target", "finite"}},
        {"tuner_swarm_zero", "tuner", tuner_args({{"--swarm", "0"}}), "", "", {"--swarm"}},
        {"tuner_swarm_huge",
         "tuner",
         tuner_args({{"--swarm", "100000000000"}}),
         "",
         "",
         {"--swarm", "at most 1000000"}},
        {"tuner_bounds_non_finite",
         "tuner",
         tuner_args({{"--bounds", "c=nan:1"}}),
         "",
         "",
         {"--bounds", "c", "finite"}},
        {"tuner_bounds_inverted",
         "tuner",
         tuner_args({{"--bounds", "k1=5:1"}}),
         "",
         "",
         {"--bounds", "k1"}},
        {"tuner_bounds_unknown_gain",
         "tuner",
         tuner_args({{"--bounds", "zz=1:2"}}),
         "",
         "",
         {"--bounds", "zz"}},
        {"tuner_unknown_flag", "tuner", tuner_args({{"--max-eval", "3"}}), "", "", {"--max-eval "}},
        {"tuner_seed_negative", "tuner", tuner_args({{"--seed", "-1"}}), "", "", {"--seed"}},
        // ---- the reliability issue's small ones (item 3)
        {"tuner_seed_empty",
         "tuner",
         tuner_args({{"--seed", "{empty}"}}),
         "",
         "",
         {"--seed", "empty value"}},
        {"tuner_max_evals_empty",
         "tuner",
         tuner_args({{"--max-evals", "{empty}"}}),
         "",
         "",
         {"--max-evals", "empty value"}},
        {"tuner_history_empty",
         "tuner",
         tuner_args({{"--history", "{empty}"}}),
         "",
         "",
         {"--history", "empty value"}},
        {"tuner_seed_two_to_the_63",
         "tuner",
         tuner_args({{"--seed", "9223372036854775808"}}),
         "",
         "",
         {"--seed", "out of range"}},
        {"tuner_max_evals_two_to_the_64",
         "tuner",
         tuner_args({{"--max-evals", "18446744073709551616"}}),
         "",
         "",
         {"--max-evals", "out of range"}},
        {"tuner_bounds_infinite_width",
         "tuner",
         tuner_args({{"--bounds", "c=-1e308:1e308"}}),
         "",
         "",
         {"--bounds", "c", "width"}},
        {"tuner_reproduce_seeds_huge",
         "tuner",
         {"reproduce", "--seeds", "99999999999", "--out", "{out}/paper"},
         "",
         "",
         {"--seeds"}},
        {"tuner_serve_workers_huge",
         "tuner",
         {"serve", "--workers", "1000000", "--port", "0", "--db", "{dir}/jobs.db"},
         "",
         "",
         {"--workers", "256"}},
        {"tuner_submit_deep_scenario",
         "tuner",
         {"submit", "--server", "http://127.0.0.1:9", "--controller", "stsmc", "--scenario",
          "{in}"},
         std::string(100000, '['),
         "",
         {"--scenario", "{in}", "nested deeper than 256"}},
        // a thread count TBB cannot build an arena for (it crashed inside libtbb before 4096 was
        // the cap)
        {"tuner_threads_huge",
         "tuner",
         tuner_args({{"--threads", "10000000"}}),
         "",
         "",
         {"--threads", "4096"}},

        // ---- compare
        {"compare_malformed_suite",
         "compare",
         compare_args(),
         R"({"name": "x", "problems": [)",
         "",
         {"--suite", "{in}", "invalid JSON"}},
        {"compare_suite_unknown_controller",
         "compare",
         compare_args(),
         suite(R"({"controller": "lqr", "scenario": "paper-nominal"})", R"("pso")"),
         "",
         {"--suite", "problems[0].controller", "lqr"}},
        {"compare_suite_unknown_algorithm",
         "compare",
         compare_args(),
         suite(kProblem, R"("pso", "nope")"),
         "",
         {"--suite", "algorithms[1]", "nope"}},
        {"compare_suite_budget_zero",
         "compare",
         compare_args(),
         suite(kProblem, R"("pso")", "1", "0"),
         "",
         {"--suite", "max_evals", "must be at least 1"}},
        {"compare_suite_seeds_wrong_type",
         "compare",
         compare_args(),
         suite(kProblem, R"("pso")", R"("five")"),
         "",
         {"--suite", "seeds", "whole number"}},
        {"compare_suite_scenario_dt_negative",
         "compare",
         compare_args(),
         suite(R"({"controller": "stsmc", "scenario": "{in2}"})", R"("pso")"),
         scenario(R"("dt": -1)"),
         {"--suite", "{in2}", "dt", "must be > 0"}},
        {"compare_budget_flag_zero",
         "compare",
         compare_args({{"--max-evals", "0"}}),
         kGoodSuite,
         "",
         {"--max-evals", "at least 1"}},
        {"compare_budget_flag_negative",
         "compare",
         compare_args({{"--max-evals", "-5"}}),
         kGoodSuite,
         "",
         {"--max-evals"}},
        {"compare_seeds_flag_negative",
         "compare",
         compare_args({{"--seeds", "-1"}}),
         kGoodSuite,
         "",
         {"--seeds"}},
        // a seed list the size of the number (1..N) would exhaust memory before the first run
        {"compare_seeds_flag_huge",
         "compare",
         compare_args({{"--seeds", "100000000000"}}),
         kGoodSuite,
         "",
         {"--seeds", "at most 100000"}},
        {"compare_suite_seeds_huge",
         "compare",
         compare_args(),
         suite(kProblem, R"("pso")", "100000000000"),
         "",
         {"--suite", "seeds", "at most 100000"}},
        {"compare_threads_huge",
         "compare",
         compare_args({{"--threads", "10000000"}}),
         kGoodSuite,
         "",
         {"--threads", "4096"}},
        {"compare_time_limit_zero",
         "compare",
         compare_args({{"--time-limit", "0"}}),
         kGoodSuite,
         "",
         {"--time-limit"}},
        {"compare_out_is_a_file",
         "compare",
         compare_args({{"--out", "{in}"}}),
         kGoodSuite,
         "",
         {"--out", "{in}"}},
        {"compare_missing_baseline",
         "compare",
         compare_args({{"--baseline", "{dir}/nope.json"}}),
         kGoodSuite,
         "",
         {"--baseline", "{dir}/nope.json"}},
        {"compare_unwritable_write_baseline",
         "compare",
         compare_args({{"--write-baseline", "{out}/missing/b.json"}}),
         kGoodSuite,
         "",
         {"--write-baseline", "{out}/missing/b.json", "does not exist"}},
        {"compare_missing_suite_flag",
         "compare",
         compare_args({{"--suite", ""}}),
         "",
         "",
         {"--suite"}},
    };
    return t;
}

std::string substitute(std::string s,
                       const std::vector<std::pair<std::string, std::string>>& vars) {
    for (const auto& [key, value] : vars)
        for (std::size_t at = s.find(key); at != std::string::npos;
             at = s.find(key, at + value.size()))
            s.replace(at, key.size(), value);
    return s;
}

std::vector<std::string> files_under(const std::string& dir) {
    std::vector<std::string> out;
    std::error_code ec;
    for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
         !ec && it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
        out.push_back(std::filesystem::relative(it->path(), dir).string());
    return out;
}

class CliBadInput : public ::testing::TestWithParam<BadInput> {};

TEST_P(CliBadInput, ExitsTwoWithOneLineNamingTheFieldAndWritesNothing) {
    const BadInput& c = GetParam();
    const std::string dir = e2e::temp_dir();
    const std::string in_dir = dir + "/in", out_dir = dir + "/out";
    std::filesystem::create_directories(in_dir);
    std::filesystem::create_directories(out_dir);
    const std::vector<std::pair<std::string, std::string>> vars = {{"{in2}", in_dir + "/in2.json"},
                                                                   {"{in}", in_dir + "/in.json"},
                                                                   {"{out}", out_dir},
                                                                   {"{dir}", dir},
                                                                   {"{empty}", ""},
                                                                   {"{src}", e2e::source_path("")}};
    e2e::write_file(in_dir + "/in.json", substitute(c.content, vars));
    if (!c.content2.empty()) e2e::write_file(in_dir + "/in2.json", substitute(c.content2, vars));
    std::vector<std::string> args;
    for (const auto& a : c.args) args.push_back(substitute(a, vars));

    const e2e::Run r = e2e::run(c.program, args, 60);
    std::string label = c.program;
    for (const auto& a : args) label += " '" + a + "'";
    SCOPED_TRACE(label);

    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_EQ(r.out, "") << describe(r);
    EXPECT_EQ(e2e::count_lines(r.err), 1u) << describe(r);
    EXPECT_FALSE(r.err.empty() || r.err.back() != '\n') << "stderr line not terminated\n"
                                                        << describe(r);
    EXPECT_EQ(r.err.rfind(c.program + ": error: ", 0), 0u) << describe(r);
    for (const auto& f : c.fragments) {
        const std::string want = substitute(f, vars);
        EXPECT_NE(r.err.find(want), std::string::npos) << "stderr does not name '" << want << "'\n"
                                                       << describe(r);
    }
    for (const char* never :
         {"terminate called", "Sanitizer", "runtime error", "Aborted", "core dumped"})
        EXPECT_EQ(r.err.find(never), std::string::npos) << describe(r);

    // Nothing written: the output folder is still empty, and only the inputs sit in theirs.
    EXPECT_EQ(files_under(out_dir), std::vector<std::string>{}) << describe(r);
    for (const auto& f : files_under(in_dir))
        EXPECT_TRUE(f == "in.json" || f == "in2.json") << "left behind: in/" << f;
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
}

INSTANTIATE_TEST_SUITE_P(Table, CliBadInput, ::testing::ValuesIn(table()),
                         [](const ::testing::TestParamInfo<BadInput>& info) {
                             return info.param.name;
                         });

TEST(CliBadInputTable, CoversEveryProgramAndTheIssueList) {
    const auto t = table();
    EXPECT_GE(t.size(), 25u);
    std::size_t simulate = 0, tuner = 0, compare = 0;
    for (const auto& c : t) {
        simulate += c.program == "simulate";
        tuner += c.program == "tuner";
        compare += c.program == "compare";
    }
    EXPECT_GE(simulate, 10u);
    EXPECT_GE(tuner, 10u);
    EXPECT_GE(compare, 10u);
    // The issue's list, by case name.
    for (const char* must :
         {"simulate_malformed_json", "simulate_dt_string", "simulate_dt_nan",
          "simulate_dt_overflows_to_inf", "simulate_dt_negative", "simulate_dt_zero",
          "simulate_dt_above_horizon", "simulate_too_many_samples", "tuner_unknown_algorithm",
          "simulate_unknown_controller", "simulate_wrong_number_of_gains", "simulate_nan_gain",
          "simulate_inf_gain", "simulate_unwritable_trajectory", "tuner_unwritable_history",
          "tuner_budget_zero", "compare_budget_flag_zero", "compare_suite_budget_zero"}) {
        bool found = false;
        for (const auto& c : t) found = found || c.name == must;
        EXPECT_TRUE(found) << must;
    }
}

// --------------------------------------------------------------------------------------------
// Extreme but valid inputs: exit 0, divergence flagged, never a crash.

Json parse_json(const std::string& text) {
    try {
        return Json::parse(text);
    } catch (const std::exception& e) {
        ADD_FAILURE() << "invalid JSON (" << e.what() << "):\n" << text;
        return Json::object();
    }
}

// simulate --json: consistent flags; returns the object.
Json simulate_ok(const std::vector<std::string>& args) {
    auto full = args;
    full.push_back("--json");
    const auto r = e2e::run("simulate", full, 120);
    EXPECT_EQ(r.exit_code, 0) << describe(r);
    EXPECT_EQ(r.err, "") << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_TRUE(j.contains("diverged") && j["diverged"].is_boolean()) << r.out;
    if (j.value("diverged", false)) {
        EXPECT_TRUE(j["cost"].is_null()) << "diverged but a cost: " << r.out;
    } else {
        EXPECT_TRUE(j["cost"].is_number()) << r.out;
        if (j["cost"].is_number()) {
            EXPECT_TRUE(std::isfinite(j["cost"].get<double>())) << r.out;
        }
        EXPECT_TRUE(j["metrics"].is_object()) << r.out;
    }
    return j;
}

struct Tmp {
    std::string dir = e2e::temp_dir();
    ~Tmp() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string write(const std::string& name, const std::string& content) const {
        e2e::write_file(dir + "/" + name, content);
        return dir + "/" + name;
    }
};

}  // namespace

TEST(CliBadInputExtreme, HugeGainsAreFlaggedNotFatal) {
    const Tmp t;
    for (const auto& [controller, gains] :
         std::vector<std::pair<std::string, std::string>>{{"smc", "1e6,1e6"},
                                                          {"stsmc", "1e6,1e6,1e6"},
                                                          {"astsmc", "1e6,1e6,1e6,1e6"},
                                                          {"pid", "1e6,1e6,1e6"},
                                                          {"backstepping", "1e6,1e6"},
                                                          {"adrc", "1e6,1e6"}}) {
        SCOPED_TRACE(controller);
        for (const char* scen : {"paper-nominal", "hardware-robust"}) {
            SCOPED_TRACE(scen);
            const std::string traj = t.dir + "/" + controller + "-" + scen + ".csv";
            simulate_ok({"--controller", controller, "--gains", gains, "--scenario",
                         e2e::source_path(std::string("data/scenarios/") + scen + ".json"),
                         "--trajectory", traj});
            EXPECT_TRUE(e2e::exists(traj));
        }
    }
    // Without saturation a 1e6 gain throws the pendulum out of the finite box at once.
    const Json j = simulate_ok({"--controller", "stsmc", "--gains", "1e6,1e6,1e6"});
    EXPECT_EQ(j["diverged"], true) << j.dump();
    EXPECT_TRUE(j["metrics"].is_null()) << j.dump();
}

TEST(CliBadInputExtreme, TinyDtWithAShortHorizon) {
    const Tmp t;
    const std::string s = t.write("tiny.json", scenario(R"("dt": 1e-6)", "0.01"));  // 10 000 steps
    const Json j = simulate_ok({"--controller", "stsmc", "--gains", kGains, "--scenario", s});
    EXPECT_EQ(j["diverged"], false) << j.dump();
    const Json k = simulate_ok(
        {"--controller", "astsmc", "--gains", "18.0941,47.4657,17.1689,0.0009", "--scenario", s});
    EXPECT_EQ(k["diverged"], false) << k.dump();
}

TEST(CliBadInputExtreme, InstantDivergenceIsFlaggedAndPenalised) {
    const Tmp t;
    // θ0 = 2000 rad is outside the finite box (|θ| ≤ 1000) at k = 0; J = 1e-300 overflows at once.
    const std::string far =
        t.write("far.json", scenario(R"("dt": 0.001, "initial": {"theta": 2000})", "1"));
    const std::string tiny_j =
        t.write("tiny-j.json", scenario(R"("dt": 0.001, "plant": {"J": 1e-300})", "1"));
    for (const auto& s : {far, tiny_j}) {
        SCOPED_TRACE(s);
        const Json j = simulate_ok({"--controller", "stsmc", "--gains", kGains, "--scenario", s});
        EXPECT_EQ(j["diverged"], true) << j.dump();
        EXPECT_TRUE(j["cost"].is_null()) << j.dump();
        EXPECT_TRUE(j["metrics"].is_null()) << j.dump();
    }
    // The tuner sees the penalty (1e9) everywhere: it finishes, flags it, and writes the history.
    const std::string history = t.dir + "/h.csv";
    const auto r = e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "60", "--scenario",
                                      far, "--json", "--history", history});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    EXPECT_EQ(j["diverged"], true) << r.out;
    EXPECT_TRUE(j["best_cost"].is_null()) << r.out;
    EXPECT_EQ(j["evaluations"], 60) << r.out;
    const std::string h = e2e::read_file(history);
    std::istringstream in(h);
    std::string line;
    std::getline(in, line);
    std::size_t rows = 0;
    while (std::getline(in, line)) {
        ++rows;
        EXPECT_NE(line.find(",1000000000,"), std::string::npos)
            << "not the divergence penalty: " << line;
    }
    EXPECT_EQ(rows, 2u);
}

TEST(CliBadInputExtreme, TunerOnABoxOfHugeGains) {
    const auto r = e2e::run("tuner", {"--controller", "stsmc", "--max-evals", "60", "--json",
                                      "--bounds", "c=1e6:2e6,k1=1e6:2e6,k2=1e6:2e6"});
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = parse_json(r.out);
    ASSERT_TRUE(j["diverged"].is_boolean()) << r.out;
    if (j["diverged"].get<bool>()) {
        EXPECT_TRUE(j["best_cost"].is_null()) << r.out;
    } else {
        EXPECT_TRUE(j["best_cost"].is_number()) << r.out;
    }
    for (const auto& g : j["best_gains"]) {
        EXPECT_GE(g.get<double>(), 1e6);
        EXPECT_LE(g.get<double>(), 2e6);
    }
}
