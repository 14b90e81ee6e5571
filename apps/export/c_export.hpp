#pragma once
// Tuned controllers for the rig (README "Exporting a controller to the rig"): a controller of the
// registry with its gains, the scenario's nominal plant, sample time and u_max, as dependency-free
// C99 (a header and a source) plus a README of units and call rate.
//
// One generator for every law: the C is not written per law but recorded from the law's own text
// (core/controllers/NAME.hpp), run once on a lane pack whose values are C expressions
// (c_export.cpp, CodeLanes). Every operation the law makes becomes one C statement in the same
// order, on doubles with the same rounding, so a new law of the registry exports with no code
// here, and the C computes the kernel's bits.
#include <span>
#include <string>

#include "core/controller.hpp"
#include "core/scenario.hpp"

namespace pendulum::exporter {

struct CFiles {
    std::string stem;  // "pendulum_stsmc": the file names' stem and the C identifiers' prefix
    std::string header, source, readme;
};

// Throws InputError naming the field: a continuous-mode scenario (the rig samples), a bad gain
// vector (count, finite); std::logic_error for a law the recorder cannot follow (c_export.cpp).
CFiles generate_c(ControllerKind controller, std::span<const double> gains,
                  const Scenario& scenario);

// Writes stem.h, stem.c and README.md into `dir` (created if missing); OutputError when it
// cannot.
void write_c_files(const std::string& dir, const CFiles& files);

}  // namespace pendulum::exporter
