#pragma once
// The registry of control laws: one line per law, in the order every listing shows them. The
// runtime catalogue (core/controller.hpp: names, gains, boxes, --list-controllers, name
// parsing), the scalar rollout (core/simulator.cpp) and the batched kernel of every instruction
// set (core/batch_kernel.cpp), in both modes, are generated from it. A law's ControllerKind is
// its position here.
//
// Adding a law: write core/controllers/NAME.hpp (core/controllers/law.hpp lists what it holds),
// include it below and add it to the list.
#include <cstddef>

#include "core/controller.hpp"
#include "core/controllers/adrc.hpp"
#include "core/controllers/astsmc.hpp"
#include "core/controllers/backstepping.hpp"
#include "core/controllers/pid.hpp"
#include "core/controllers/smc.hpp"
#include "core/controllers/stsmc.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

template <class... Laws>
struct LawList {
    static constexpr std::size_t size = sizeof...(Laws);
};

using Controllers = LawList<Smc, Stsmc, Astsmc, Pid, Backstepping, Adrc>;

template <class F, class... Laws>
PENDULUM_SIMD_INLINE void visit_law_in(LawList<Laws...>, ControllerKind kind, F& f) {
    std::size_t i = 0;
    const std::size_t wanted = static_cast<std::size_t>(kind);
    (void)((i++ == wanted ? (f.template operator()<Laws>(), true) : false) || ...);
}

template <class F, class... Laws>
PENDULUM_SIMD_INLINE void for_each_law_in(LawList<Laws...>, F& f) {
    (f.template operator()<Laws>(), ...);
}

// Calls f.template operator()<Law>() for the law `kind` names (nothing for an index past the
// list). Resolved once per rollout, so the law is a template argument inside the time loop.
template <class F>
PENDULUM_SIMD_INLINE void visit_law(ControllerKind kind, F&& f) {
    visit_law_in(Controllers{}, kind, f);
}

// Calls f.template operator()<Law>() for every law, in registry order.
template <class F>
PENDULUM_SIMD_INLINE void for_each_law(F&& f) {
    for_each_law_in(Controllers{}, f);
}

// Every law must fit the kernel's fixed per-lane room.
template <class... Laws>
constexpr bool laws_fit(LawList<Laws...>) {
    return ((Laws::gain_names.size() <= kMaxGains &&
             Laws::lower.size() == Laws::gain_names.size() &&
             Laws::upper.size() == Laws::gain_names.size() &&
             Laws::example_gains.size() == Laws::gain_names.size() &&
             (Laws::paper_gains.empty() || Laws::paper_gains.size() == Laws::gain_names.size()) &&
             Laws::trace_names.size() <= kMaxTrace) &&
            ...);
}
static_assert(laws_fit(Controllers{}), "a law's gains, box or trace do not fit (law.hpp)");

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
