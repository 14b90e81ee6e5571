#pragma once
// Controller catalogue (docs/model.md §3): names, gain names in order, default tuning box, paper
// gains.
#include <array>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pendulum {

enum class ControllerKind { smc, stsmc, astsmc };

struct ControllerInfo {
    ControllerKind kind;
    std::string_view name;
    std::string_view description;
    std::vector<std::string> gain_names;
    std::vector<double> lower;  // default tuning box
    std::vector<double> upper;
    std::vector<double> paper_gains;  // the paper's Table 3

    std::size_t dimension() const { return gain_names.size(); }
};

// Every controller, in a fixed order (smc, stsmc, astsmc).
std::span<const ControllerInfo> all_controllers();
const ControllerInfo& controller_info(ControllerKind kind);
// Throws InputError(source, field, ...) for an unknown name.
ControllerKind parse_controller(std::string_view name, const std::string& source = "",
                                const std::string& field = "controller");
std::string_view controller_name(ControllerKind kind);

// Checks a gain vector: right count, all finite. Throws InputError naming `field`.
void validate_gains(ControllerKind kind, std::span<const double> gains, const std::string& source,
                    const std::string& field);

}  // namespace pendulum
