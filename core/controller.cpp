#include "core/controller.hpp"

#include <fmt/format.h>

#include <cmath>

#include "core/errors.hpp"

namespace pendulum {

namespace {
// Built once, at first use. The bounds are docs/model.md §3.8's defaults; test_controller.cpp
// checks them element by element (GCC 12 at -O3 with AVX-512 once turned {0.1, 0.1, 0.1, 0.0} into
// four 0.1s).
const std::vector<ControllerInfo>& catalogue() {
    static const std::vector<ControllerInfo> controllers = {
        {ControllerKind::smc,
         "smc",
         "classical sliding-mode control, u = (J/km)(a + k sgn s)",
         {"c", "k"},
         {0.1, 0.1},
         {20.0, 50.0},
         {9.9379, 37.1658}},
        {ControllerKind::stsmc,
         "stsmc",
         "super-twisting SMC, u = (J/km)(a + k1 sqrt|s| sgn s + k2 z), z' = sgn s",
         {"c", "k1", "k2"},
         {0.1, 0.1, 0.1},
         {20.0, 50.0, 50.0},
         {6.8089, 4.9999, 3.7992}},
        {ControllerKind::astsmc,
         "astsmc",
         "adaptive super-twisting SMC with disturbance estimate phihat' = -(n/J) s",
         {"c", "k3", "k4", "n"},
         {0.1, 0.1, 0.1, 0.0},
         {20.0, 50.0, 50.0, 0.1},
         {18.0941, 47.4657, 17.1689, 0.0009}},
    };
    return controllers;
}
}  // namespace

std::span<const ControllerInfo> all_controllers() { return catalogue(); }

const ControllerInfo& controller_info(ControllerKind kind) {
    return catalogue()[static_cast<std::size_t>(kind)];
}

std::string_view controller_name(ControllerKind kind) { return controller_info(kind).name; }

ControllerKind parse_controller(std::string_view name, const std::string& source,
                                const std::string& field) {
    for (const auto& c : catalogue())
        if (c.name == name) return c.kind;
    throw InputError(source, field,
                     fmt::format("unknown controller '{}' (expected smc, stsmc or astsmc)", name));
}

void validate_gains(ControllerKind kind, std::span<const double> gains, const std::string& source,
                    const std::string& field) {
    const auto& info = controller_info(kind);
    if (gains.size() != info.dimension())
        throw InputError(source, field,
                         fmt::format("{} takes {} gains ({}), got {}", info.name, info.dimension(),
                                     fmt::join(info.gain_names, ","), gains.size()));
    for (std::size_t i = 0; i < gains.size(); ++i)
        if (!std::isfinite(gains[i]))
            throw InputError(source, field,
                             fmt::format("gain {} ({}) is not finite", i + 1, info.gain_names[i]));
}

}  // namespace pendulum
