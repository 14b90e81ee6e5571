#pragma once
// The single-axis propeller pendulum (paper eq. 1, 2, 4; docs/model.md §1).
#include <cmath>

namespace pendulum {

// Table 2 of the paper.
struct PlantParams {
    double m = 0.36;     // kg
    double d = 0.03;     // m, pivot to centre of mass
    double J = 0.0106;   // kg·m²
    double g = 9.81;     // m/s²
    double C = 0.0076;   // N·m·s/rad, viscous damping
    double km = 0.0296;  // N·m/V, motor constant
};

// Multiplicative factors on the plant parameters (a plant variant, docs/model.md §1.3).
struct PlantFactors {
    double m = 1, d = 1, J = 1, g = 1, C = 1, km = 1;
};

inline PlantParams apply_factors(const PlantParams& p, const PlantFactors& f) {
    return {p.m * f.m, p.d * f.d, p.J * f.J, p.g * f.g, p.C * f.C, p.km * f.km};
}

// θ̈ = (km·u + φ − C·θ̇ − m·d·g·sin θ) / J, evaluated left to right as docs/model.md §1.1 pins it.
// The product m·d·g is formed once; (m·d)·g is the left-to-right order, so the bits are those
// of the formula written out.
struct PlantDynamics {
    double km, C, mdg, J;

    explicit PlantDynamics(const PlantParams& p) : km(p.km), C(p.C), mdg(p.m * p.d * p.g), J(p.J) {}

    double angular_acceleration(double theta, double omega, double u, double phi) const {
        return (km * u + phi - C * omega - mdg * std::sin(theta)) / J;
    }
};

}  // namespace pendulum
