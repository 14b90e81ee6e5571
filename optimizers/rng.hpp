#pragma once
// The one random generator of the optimisers: seeded by the caller, nothing global.
#include <cstdint>
#include <random>

namespace opt {

class Rng {
  public:
    explicit Rng(std::uint64_t seed) : engine_(seed) {}
    // U[0, 1) with 53 random bits; written out so results do not depend on the standard
    // library's distribution code.
    double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }
    double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
    std::uint64_t next() { return engine_(); }

  private:
    std::mt19937_64 engine_;
};

}  // namespace opt
