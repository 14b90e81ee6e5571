#pragma once
// Fixtures shared by the unit tests: the shipped scenarios, and gain vectors drawn uniformly in a
// controller's default box.
#include <cstddef>
#include <random>
#include <string>
#include <vector>

#include "core/controller.hpp"
#include "core/scenario.hpp"

namespace unit {

// data/scenarios/NAME.json of the source tree.
inline pendulum::Scenario load(const std::string& name) {
    return pendulum::load_scenario(std::string(TUNER_SOURCE_DIR) + "/data/scenarios/" + name +
                                   ".json");
}

// `count` gain vectors, one after the other, each gain uniform in [lower, upper) of `info`'s box.
inline std::vector<double> random_gains(const pendulum::ControllerInfo& info, std::size_t count,
                                        unsigned seed) {
    std::mt19937_64 rng(seed);
    std::vector<double> g;
    for (std::size_t i = 0; i < count; ++i)
        for (std::size_t j = 0; j < info.dimension(); ++j)
            g.push_back(info.lower[j] +
                        (info.upper[j] - info.lower[j]) * std::generate_canonical<double, 53>(rng));
    return g;
}

inline std::vector<double> random_gains(pendulum::ControllerKind kind, std::size_t count,
                                        unsigned seed) {
    return random_gains(pendulum::controller_info(kind), count, seed);
}

}  // namespace unit
