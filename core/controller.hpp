#pragma once
// The controller catalogue (docs/model.md §3): every control law of the registry
// (core/controllers/registry.hpp) with its name, gain names in order, default tuning box, and the
// paper's gains where it has them. Built once from the laws' own files.
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pendulum {

// A control law: its position in the registry (core/controllers/registry.hpp). A plain enum with
// no named values, so it carries no code into the kernel's translation units.
enum class ControllerKind : std::uint8_t {};

struct ControllerInfo {
    ControllerKind kind;
    std::string_view name;
    std::string_view description;
    std::vector<std::string> gain_names;
    std::vector<double> lower;  // default tuning box
    std::vector<double> upper;
    std::vector<double> paper_gains;       // the paper's Table 3; empty for a law the paper lacks
    std::vector<double> example_gains;     // a stable point: the paper's gains, or the law's own
    std::vector<std::string> trace_names;  // the law's own columns of a trajectory
    std::size_t states;                    // controller states

    std::size_t dimension() const { return gain_names.size(); }
};

// Every controller, in registry order (smc, stsmc, astsmc, pid, backstepping, adrc).
std::span<const ControllerInfo> all_controllers();
const ControllerInfo& controller_info(ControllerKind kind);
std::string_view controller_name(ControllerKind kind);
// "smc, stsmc, astsmc, pid, backstepping or adrc", for messages and help texts.
const std::string& controller_names_text();

// Throws InputError(source, field, ...) for an unknown name.
ControllerKind parse_controller(std::string_view name, const std::string& source = "",
                                const std::string& field = "controller");
// The law called `name`, for code that names one (tests, benchmarks, reports); throws
// std::invalid_argument for an unknown name.
ControllerKind controller_kind(std::string_view name);

// Checks a gain vector: right count, all finite. Throws InputError naming `field`.
void validate_gains(ControllerKind kind, std::span<const double> gains, const std::string& source,
                    const std::string& field);

}  // namespace pendulum
