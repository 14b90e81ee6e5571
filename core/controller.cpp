#include "core/controller.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

#include "core/controllers/registry.hpp"
#include "core/errors.hpp"

namespace pendulum {

namespace {

template <class Array>
std::vector<double> numbers(const Array& a) {
    return std::vector<double>(a.begin(), a.end());
}

template <class Array>
std::vector<std::string> words(const Array& a) {
    return std::vector<std::string>(a.begin(), a.end());
}

// Built once, at first use, from the registry (the boxes are docs/model.md §3.8's).
// test_controller.cpp checks the bounds element by element (GCC 12 at -O3 with AVX-512 once turned
// {0.1, 0.1, 0.1, 0.0} into four 0.1s).
const std::vector<ControllerInfo>& catalogue() {
    static const std::vector<ControllerInfo> controllers = [] {
        std::vector<ControllerInfo> out;
        simd::for_each_law([&]<class Law>() {
            out.push_back({ControllerKind{static_cast<std::uint8_t>(out.size())}, Law::name,
                           Law::description, words(Law::gain_names), numbers(Law::lower),
                           numbers(Law::upper), numbers(Law::paper_gains),
                           numbers(Law::example_gains), words(Law::trace_names),
                           static_cast<std::size_t>(Law::states)});
        });
        return out;
    }();
    return controllers;
}

}  // namespace

std::span<const ControllerInfo> all_controllers() { return catalogue(); }

const ControllerInfo& controller_info(ControllerKind kind) {
    const auto i = static_cast<std::size_t>(kind);
    if (i >= catalogue().size()) throw std::invalid_argument("controller_info: unknown kind");
    return catalogue()[i];
}

std::string_view controller_name(ControllerKind kind) { return controller_info(kind).name; }

const std::string& controller_names_text() {
    static const std::string text = [] {
        std::string t;
        const auto& c = catalogue();
        for (std::size_t i = 0; i < c.size(); ++i)
            t += fmt::format("{}{}", i == 0 ? "" : i + 1 == c.size() ? " or " : ", ", c[i].name);
        return t;
    }();
    return text;
}

ControllerKind parse_controller(std::string_view name, const std::string& source,
                                const std::string& field) {
    for (const auto& c : catalogue())
        if (c.name == name) return c.kind;
    throw InputError(
        source, field,
        fmt::format("unknown controller '{}' (expected {})", name, controller_names_text()));
}

ControllerKind controller_kind(std::string_view name) {
    for (const auto& c : catalogue())
        if (c.name == name) return c.kind;
    throw std::invalid_argument(fmt::format("controller_kind: no law named '{}'", name));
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
