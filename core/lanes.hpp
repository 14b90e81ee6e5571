#pragma once
// Lane packs: the arithmetic type of the rollout kernel (core/rollout_kernel.hpp). The kernel is
// written once against a pack `L` and instantiated for L = Lanes<1> (plain double: the scalar
// path of `rollout`) and L = Lanes<W> (W doubles: the batched path). Every operation here is
// lane-wise IEEE arithmetic (+ − × ÷ √, compares, selects, bit masks), so each lane of a W-pack
// computes the bits the scalar pack computes from that lane's inputs. That is what makes the
// batched and the scalar rollouts agree bit for bit (docs/model.md §9.3), given the build's
// -ffp-contract=off and no -ffast-math.
//
// This header has the scalar pack; the W-lane packs, on std::experimental::simd, are in
// core/lanes_simd.hpp, which only the batched kernel's compilations include.
//
// Multi-target builds: core/batch_kernel.cpp is compiled once per instruction set (baseline
// x86-64, -mavx2 and -mavx512f -mavx512dq where the compiler has them), each with its own
// PENDULUM_SIMD_TARGET. All code in this header, lanes_simd.hpp, sine.hpp,
// metrics_accumulator.hpp and rollout_kernel.hpp lives in the inline namespace that macro names,
// so the compilations share no symbol: otherwise the linker could keep the AVX2 copy of an inline
// function for the whole program. For the same reason this code calls no inline or template
// function from outside that namespace (no std::max, std::bit_cast, ...) except libstdc++'s
// std::experimental::simd, which is made for this: its operations are always-inline, and every
// out-of-line template of it carries the target's instruction-set flags in its signature
// (std::experimental::__detail::__odr_helper), so two targets' copies never merge.
#include <cstdint>

#ifndef PENDULUM_SIMD_TARGET
#define PENDULUM_SIMD_TARGET generic
#define PENDULUM_SIMD_TARGET_IS_GENERIC 1
#endif

// A pack of several native vectors passed to an out-of-line function travels through memory,
// and the rollout's step is one long chain of such calls: everything on it is inlined.
#define PENDULUM_SIMD_INLINE [[gnu::always_inline]] inline

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

template <int W>
struct Lanes;

// The scalar pack: what `rollout` (and so `simulate`) runs.
template <>
struct Lanes<1> {
    static constexpr int width = 1;
    using D = double;        // a value per lane
    using I = std::int64_t;  // its bits
    using M = bool;          // a mask, as compares yield it

    static D splat(double x) { return x; }
    static D select(M m, D a, D b) { return m ? a : b; }
    static I bits(D x) { return __builtin_bit_cast(I, x); }
    static D from_bits(I x) { return __builtin_bit_cast(D, x); }
    static D sqrt(D x) { return __builtin_sqrt(x); }
    static M none() { return false; }
    static M nonzero(I x) { return x != 0; }
    static M mask_and(M a, M b) { return a && b; }
    static M mask_or(M a, M b) { return a || b; }
    static M mask_not(M a) { return !a; }
    static bool any(M m) { return m; }
    static bool all(M m) { return m; }
    static double lane(D x, int) { return x; }
    static bool lane(M m, int) { return m; }
    static void set_lane(D& x, int, double v) { x = v; }
    static D load(const double* p) { return *p; }
    static void store(D x, double* p) { *p = x; }
};

// Lane-wise helpers with the exact semantics of the scalar code they stand for.
template <class L>
PENDULUM_SIMD_INLINE typename L::D abs(
    typename L::D x) {  // std::fabs: clears the sign bit (NaN stays NaN)
    return L::from_bits(L::bits(x) & INT64_MAX);
}

// std::max(a, b) is (a < b) ? b : a, and std::min(a, b) is (b < a) ? b : a: with a NaN these
// keep the first argument, unlike maxpd / minpd; spelled out so every pack behaves as the
// standard library does.
template <class L>
PENDULUM_SIMD_INLINE typename L::D max(typename L::D a, typename L::D b) {
    return L::select(a < b, b, a);
}
template <class L>
PENDULUM_SIMD_INLINE typename L::D min(typename L::D a, typename L::D b) {
    return L::select(b < a, b, a);
}

// sgn with sgn(0) = 0 (docs/model.md §3.1), as the double (s > 0) − (s < 0).
template <class L>
PENDULUM_SIMD_INLINE typename L::D sgn(typename L::D s) {
    const typename L::D one = L::splat(1.0), zero = L::splat(0.0);
    return L::select(s > zero, one, zero) - L::select(s < zero, one, zero);
}

// std::nearbyint in the default rounding mode (to nearest, ties to even), lane-wise: for
// |x| < 2^52, |x| + 2^52 lands where the spacing of doubles is 1, so the addition rounds |x| to
// an integer (ties to even, as 2^52 is even) and the subtraction is exact; from 2^52 on, every
// double is an integer already. The sign is x's, as nearbyint keeps it (−0.3 → −0). NaN and ±∞
// pass through.
template <class L>
PENDULUM_SIMD_INLINE typename L::D round_half_even(typename L::D x) {
    using D = typename L::D;
    const D two52 = L::splat(0x1p52);
    const D ax = abs<L>(x);
    const D rounded = L::select(ax < two52, (ax + two52) - two52, ax);
    return L::from_bits(L::bits(rounded) | (L::bits(x) & INT64_MIN));
}

// std::isfinite, lane-wise: |x| ≤ DBL_MAX is false for ±∞ and NaN.
template <class L>
PENDULUM_SIMD_INLINE typename L::M is_finite(typename L::D x) {
    return abs<L>(x) <= L::splat(1.7976931348623157e308);
}

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
