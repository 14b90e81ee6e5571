// The C export (apps/export/c_export.hpp) in closed loop: for every controller of the registry,
// the generated C is compiled with the system C compiler (cc -std=c99 -Wall -Wextra -Werror
// -ffp-contract=off), loaded, and put in the loop of the project's own rollout kernel (its plant,
// its RK4 step, its sensor model and its clip) in place of the law; the u it returns at every
// sample must be the u of the project's own controller on the same scenario, bit for bit. Cases:
// no u_max, u_max with saturation, and a sensor (quantisation and delay) with u_max, a sine
// reference (θ̇d, θ̈d ≠ 0) and disturbances.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <bit>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "apps/export/c_export.hpp"
#include "core/errors.hpp"
#include "core/rollout_kernel.hpp"
#include "core/rollout_setup.hpp"
#include "core/scenario.hpp"
#include "core/simulator.hpp"

using namespace pendulum;

namespace {

using StepFn = double (*)(void*, double, double, double, double, double);
using InitFn = void (*)(void*);

StepFn g_step = nullptr;
void* g_state = nullptr;

// The exported controller as a law of the kernel: u from the C, which keeps its own states.
struct ExportedLaw {
    static constexpr bool needs_sine = false;
    [[maybe_unused]] static constexpr int states = 0;
    template <class L>
    struct Coefficients {};
    template <class L>
    struct Output {
        typename L::D u;
    };
    template <class L>
    using State = simd::Packs<L, 0>;
    template <class L>
    static Coefficients<L> coefficients(const RolloutSetup&, const simd::Packs<L, kMaxGains>&) {
        return {};
    }
    template <class L>
    static State<L> initial(const RolloutSetup&) {
        return {};
    }
    template <class L>
    static Output<L> law(const RolloutSetup&, const Coefficients<L>&, const State<L>&,
                         const simd::Measurement<L>& m, const simd::RefSample& r) {
        return {g_step(g_state, m.theta, m.omega, r.th, r.thd, r.thdd)};
    }
    template <class L>
    static State<L> zoh_update(const RolloutSetup&, const Coefficients<L>&, const State<L>& x,
                               const simd::Measurement<L>&, const simd::RefSample&,
                               const Output<L>&, typename L::D) {
        return x;
    }
    template <class L>
    static simd::Packs<L, 0> trace(const State<L>&, const Output<L>&) {
        return {};
    }
};

std::string scenario_text(const std::string& extra) {
    return R"({"name": "export-test", "reference": {"kind": "sine", "offset": 0.5,
      "amplitude": 0.25, "frequency": 0.5}, "initial": {"theta": 0.1, "omega": 0, "phihat": 0.01},
      "horizon": 2, "dt": 0.002, "mode": "zoh", "cost": {"itae": 1})" +
           extra + "}";
}

struct Case {
    const char* label;
    std::string json;
};

std::vector<Case> cases() {
    return {
        {"no u_max", scenario_text("")},
        {"u_max 3 (saturating)",
         R"({"name": "export-step", "reference": {"kind": "step", "value": 0.7853981633974483},
           "horizon": 2, "dt": 0.001, "mode": "zoh", "u_max": 3, "cost": {"itae": 1}})"},
        {"sensor, u_max, disturbances",
         scenario_text(R"(, "u_max": 6, "sensor": {"quantization": 0.0015, "delay": 2},
           "disturbance": [{"kind": "step", "start": 0.5, "value": 0.05},
                           {"kind": "sine", "start": 1, "amplitude": 0.02, "frequency": 1}])")},
    };
}

std::string compile(const std::string& dir, const exporter::CFiles& f) {
    const std::string so = dir + "/" + f.stem + ".so";
    const std::string log = dir + "/cc.log";
    const std::string cmd =
        "cc -std=c99 -Wall -Wextra -Werror -ffp-contract=off -O2 -fPIC -shared -o '" + so + "' '" +
        dir + "/" + f.stem + ".c' -lm > '" + log + "' 2>&1";
    if (std::system(cmd.c_str()) != 0) {
        std::ifstream in(log);
        std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        ADD_FAILURE() << "cc failed for " << f.stem << ":\n" << text;
        return "";
    }
    return so;
}

bool have_cc() { return std::system("cc --version > /dev/null 2>&1") == 0; }

}  // namespace

TEST(ExportC, EveryControllerGivesTheProjectsUBitForBit) {
    if (!have_cc()) GTEST_SKIP() << "no system C compiler (cc)";
    const std::string root =
        (std::filesystem::temp_directory_path() / ("export_c_" + std::to_string(::getpid())))
            .string();
    int checked = 0;
    for (const Case& c : cases()) {
        const Scenario scenario = parse_scenario(c.json, "export-test.json");
        for (const ControllerInfo& info : all_controllers()) {
            SCOPED_TRACE(std::string(info.name) + ", " + c.label);
            const std::vector<double>& gains = info.example_gains;
            const std::string dir = root + "/" + std::to_string(checked);
            const exporter::CFiles files = exporter::generate_c(info.kind, gains, scenario);
            exporter::write_c_files(dir, files);
            const std::string so = compile(dir, files);
            if (so.empty()) continue;
            void* lib = dlopen(so.c_str(), RTLD_NOW | RTLD_LOCAL);
            ASSERT_NE(lib, nullptr) << dlerror();
            const auto init = reinterpret_cast<InitFn>(dlsym(lib, (files.stem + "_init").c_str()));
            g_step = reinterpret_cast<StepFn>(dlsym(lib, (files.stem + "_step").c_str()));
            ASSERT_NE(init, nullptr);
            ASSERT_NE(g_step, nullptr);
            double state[16] = {};
            g_state = state;
            init(state);

            // The exported law in the kernel's loop: the project's plant, sensor and clip.
            const RolloutProblem problem(scenario);
            const RolloutSetup& setup = problem.setup();
            const LaneSpec lane = lane_spec(scenario, gains, scenario.plant);
            LaneOutcome outcome{};
            std::vector<double> ring(static_cast<std::size_t>(2 * setup.delay) + 2);
            std::vector<double> from_c;
            auto collect = [&](const simd::SampleView<simd::Lanes<1>>& v) {
                from_c.push_back(v.u);
            };
            if (setup.sensed)
                simd::rollout_zoh<simd::Lanes<1>, ExportedLaw, true>(setup, &lane, &outcome,
                                                                     ring.data(), collect);
            else
                simd::rollout_zoh<simd::Lanes<1>, ExportedLaw, false>(setup, &lane, &outcome,
                                                                      ring.data(), collect);
            dlclose(lib);

            // The project's own controller on the same scenario.
            std::vector<TrajectorySample> own;
            const RolloutResult r = rollout(scenario, info.kind, gains, scenario.plant, &own);
            ASSERT_FALSE(r.diverged);
            ASSERT_FALSE(outcome.diverged);
            ASSERT_EQ(from_c.size(), own.size());
            ASSERT_EQ(own.size(), static_cast<std::size_t>(scenario.steps) + 1);
            std::size_t first_diff = own.size();
            for (std::size_t k = 0; k < own.size() && first_diff == own.size(); ++k)
                if (std::bit_cast<std::uint64_t>(from_c[k]) !=
                    std::bit_cast<std::uint64_t>(own[k].u))
                    first_diff = k;
            EXPECT_EQ(first_diff, own.size())
                << "first differing sample " << first_diff << ": C " << from_c[first_diff]
                << ", project " << own[first_diff].u;
            // The case is not trivial: u moves, and saturates where u_max is set.
            double lo = own[0].u, hi = own[0].u;
            for (const auto& s : own) lo = std::min(lo, s.u), hi = std::max(hi, s.u);
            EXPECT_LT(lo, hi);
            if (scenario.u_max && std::string(c.label).find("saturating") != std::string::npos) {
                EXPECT_EQ(hi, *scenario.u_max);
            }
            ++checked;
        }
    }
    std::filesystem::remove_all(root);
    EXPECT_EQ(checked, static_cast<int>(3 * all_controllers().size()));
}

TEST(ExportC, RefusesBadInput) {
    const Scenario zoh = parse_scenario(scenario_text(""), "s.json");
    const ControllerKind smc = controller_kind("smc");
    EXPECT_THROW(exporter::generate_c(smc, std::vector<double>{1.0}, zoh), InputError);
    EXPECT_THROW(exporter::generate_c(smc, std::vector<double>{1.0, NAN}, zoh), InputError);
    Scenario continuous = zoh;
    continuous.mode = SimulationMode::continuous;
    try {
        exporter::generate_c(smc, std::vector<double>{1.0, 2.0}, continuous);
        FAIL() << "a continuous scenario was exported";
    } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "mode");
    }
}

TEST(ExportC, BakesTheGainsInAsExactLiterals) {
    const Scenario s = parse_scenario(scenario_text(R"(, "u_max": 6)"), "s.json");
    const std::vector<double> gains{0.1, 1.0 / 3.0, 3.7992};
    const auto f = exporter::generate_c(controller_kind("stsmc"), gains, s);
    // 1/3's every bit, as C's %a writes it, and u_max and dt
    char hex[64];
    std::snprintf(hex, sizeof hex, "%a", 1.0 / 3.0);
    EXPECT_NE(f.source.find(hex), std::string::npos) << f.source;
    std::snprintf(hex, sizeof hex, "%a", 0.002);
    EXPECT_NE(f.header.find(hex), std::string::npos) << f.header;
    EXPECT_NE(f.header.find("#define PENDULUM_STSMC_U_MAX 0x1.8p+2"), std::string::npos);
    EXPECT_NE(f.readme.find("500 Hz"), std::string::npos);
}
