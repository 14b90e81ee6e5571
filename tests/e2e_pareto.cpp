// End-to-end tests of `tuner pareto` (docs/cli.md §8): every returned point's metrics are what
// `simulate --json` reports for its gains, bit for bit; the files; Ctrl-C and --time-limit write
// the front found so far; bad input is exit 2 with one line naming the flag.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <csignal>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "e2e_support.hpp"

using Json = nlohmann::json;

namespace {

struct Tmp {
    std::string dir = e2e::temp_dir();
    ~Tmp() {
        std::error_code ec;
        std::filesystem::remove_all(dir, ec);
    }
    std::string path(const std::string& name) const { return dir + "/" + name; }
};

// A short step (1000 samples) so the whole test takes about a second.
std::string short_scenario(const Tmp& tmp) {
    const std::string path = tmp.path("short.json");
    e2e::write_file(path, R"({"name": "pareto-e2e", "reference": {"kind": "step",
        "value": 0.7853981633974483}, "horizon": 2, "dt": 0.002, "mode": "zoh",
        "cost": {"itae": 1}})");
    return path;
}

std::string gains_text(const Json& gains) {
    std::string s;
    for (std::size_t i = 0; i < gains.size(); ++i)
        s += fmt::format("{}{}", i ? "," : "", gains[i].get<double>());  // shortest round trip
    return s;
}

}  // namespace

TEST(Pareto, EveryPointsMetricsAreSimulatesBitForBit) {
    Tmp tmp;
    const std::string scenario = short_scenario(tmp);
    const auto r = e2e::run(
        "tuner",
        {"pareto", "--controller", "smc", "--scenario", scenario, "--metrics", "itae,chattering",
         "--pop", "16", "--gens", "6", "--threads", "2", "--out", tmp.path("out"), "--json"},
        60);
    ASSERT_EQ(r.exit_code, 0) << describe(r);
    const Json j = Json::parse(r.out);
    EXPECT_EQ(j, Json::parse(e2e::read_file(tmp.path("out/front.json"))));
    const Json& front = j["front"];
    ASSERT_GE(front.size(), 2u);
    EXPECT_EQ(j["evaluations"].get<int>(), 16 * 7);
    // The CSV: a header and one row per point, the knee marked once.
    const std::string csv = e2e::read_file(tmp.path("out/front.csv"));
    EXPECT_EQ(csv.substr(0, csv.find('\n')), "c,k,itae,chattering,knee");
    EXPECT_EQ(e2e::count_lines(csv), front.size() + 1);
    ASSERT_TRUE(j["knee"].is_object());
    EXPECT_EQ(j["knee"]["gains"], front[j["knee"]["index"].get<std::size_t>()]["gains"]);
    if (!j["plot"].is_null()) {
        EXPECT_TRUE(e2e::exists(tmp.path("out/front.png")));
    }
    // simulate of each point (at most 6: spread over the front) gives its two numbers.
    const std::size_t n = front.size(), step = n <= 6 ? 1 : (n + 5) / 6;
    for (std::size_t i = 0; i < n; i += step) {
        const auto s =
            e2e::run("simulate", {"--controller", "smc", "--gains", gains_text(front[i]["gains"]),
                                  "--scenario", scenario, "--json"});
        ASSERT_EQ(s.exit_code, 0) << describe(s);
        const Json sim = Json::parse(s.out);
        EXPECT_EQ(front[i]["itae"].get<double>(), sim["metrics"]["itae"].get<double>()) << i;
        EXPECT_EQ(front[i]["chattering"].get<double>(), sim["metrics"]["chattering"].get<double>())
            << i;
    }
    // The text output names the knee and the command that replays it.
    const auto t = e2e::run("tuner",
                            {"pareto", "--controller", "smc", "--scenario", scenario, "--pop", "16",
                             "--gens", "6", "--out", tmp.path("out2")},
                            60);
    ASSERT_EQ(t.exit_code, 0) << describe(t);
    EXPECT_NE(t.out.find("knee        point "), std::string::npos) << t.out;
    EXPECT_NE(t.out.find("simulate --controller smc --gains " + gains_text(j["knee"]["gains"])),
              std::string::npos)
        << t.out;
}

TEST(Pareto, SigintAndTimeLimitWriteTheFrontSoFar) {
    Tmp tmp;
    const std::string scenario = short_scenario(tmp);
    {
        const auto r =
            e2e::run("tuner",
                     {"pareto", "--controller", "smc", "--scenario", scenario, "--pop", "16",
                      "--gens", "1000000", "--time-limit", "0.3", "--out", tmp.path("t"), "--json"},
                     60);
        ASSERT_EQ(r.exit_code, 0) << describe(r);
        const Json j = Json::parse(e2e::read_file(tmp.path("t/front.json")));
        EXPECT_EQ(j["stopped"], "time limit");
        EXPECT_FALSE(j["front"].empty());
    }
    e2e::Process p =
        e2e::start(e2e::bin("tuner"), {"pareto", "--controller", "smc", "--scenario", scenario,
                                       "--pop", "16", "--gens", "1000000", "--out", tmp.path("s")});
    const bool catching = e2e::wait_until_catching(p, SIGINT, 30);
    e2e::send_signal(p, SIGINT);
    const e2e::Finished f = e2e::finish(p, 30);
    ASSERT_TRUE(catching) << describe(f);
    ASSERT_TRUE(f.exited) << describe(f);
    EXPECT_EQ(f.exit_code, 130) << describe(f);
    const Json j = Json::parse(e2e::read_file(tmp.path("s/front.json")));
    EXPECT_EQ(j["stopped"], "signal");
    EXPECT_TRUE(e2e::exists(tmp.path("s/front.csv")));
}

TEST(Pareto, BadInputIsExit2NamingTheFlag) {
    Tmp tmp;
    const std::string scenario = short_scenario(tmp);
    const std::vector<std::pair<std::vector<std::string>, std::string>> cases = {
        {{"--metrics", "itae,wobble"}, "--metrics"},
        {{"--metrics", "itae,itae"}, "--metrics"},
        {{"--metrics", "itae"}, "--metrics"},
        {{"--pop", "10"}, "--pop"},
        {{"--pop", "4"}, "--pop"},
        {{"--algo", "spea2"}, "--algo"},
        {{"--gens", "3", "--max-evals", "100"}, "--max-evals"},
        {{"--max-evals", "10"}, "--max-evals"},
        {{"--bounds", "c=5:1"}, "--bounds"},
        {{"--time-limit", "-1"}, "--time-limit"},
    };
    for (const auto& [extra, flag] : cases) {
        std::vector<std::string> a = {"pareto", "--controller", "smc",          "--scenario",
                                      scenario, "--out",        tmp.path("bad")};
        a.insert(a.end(), extra.begin(), extra.end());
        const auto r = e2e::run("tuner", a);
        EXPECT_EQ(r.exit_code, 2) << fmt::format("{}", fmt::join(extra, " ")) << describe(r);
        EXPECT_EQ(e2e::count_lines(r.err), 1u) << describe(r);
        EXPECT_NE(r.err.find(flag), std::string::npos) << flag << ": " << r.err;
    }
    const auto r = e2e::run("tuner", {"pareto", "--scenario", scenario});
    EXPECT_EQ(r.exit_code, 2) << describe(r);
    EXPECT_NE(r.err.find("--controller"), std::string::npos) << r.err;
}
