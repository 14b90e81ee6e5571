#pragma once
// The project's sine and cosine, written once for any lane pack (core/lanes.hpp), so that the
// scalar and the batched rollouts take the same sine of the same argument and agree bit for bit
// (docs/model.md §9.2). libm's sin is a scalar call, and it dominated the scalar rollout (four per
// plant step); this one vectorises.
//
// Algorithm (fdlibm's, as in FreeBSD's msun): x = n·(π/2) + y with one Cody–Waite step, then
// fdlibm's minimax kernels for sin and cos on |y| ≤ π/4, and the quadrant n mod 4. Accuracy:
// faithful (measured against 200-bit mpmath: at most 0.77 ulp for sin, 0.82 for cos), so at most
// 1 ulp from glibc's sin and cos (tests/test_batch_rollout.cpp checks 10^6 points and more). No
// fused multiply-add: -ffp-contract=off keeps each × and + rounded.
//
// Lanes outside the fast path fall back to libm's sin, lane by lane, so they get the same bits
// in any pack: NaN, ±∞, |x| beyond about 2^15·π/4, and x within about 2^-15·|n| of n·π/2 for
// n ≠ 0, where the one-step reduction cancels (fdlibm then takes two more steps; libm does it for
// us). A rollout meets those only when it is diverging, or by rare chance.
#include "core/lanes.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

namespace sine_detail {

// fdlibm's constants, as hex literals so they are exactly its bits.
inline constexpr double kTwoOverPi = 0x1.45f306dc9c883p-1;
inline constexpr double kPiOver2Hi = 0x1.921fb54400000p+0;  // first 33 bits of π/2: n·hi is exact
inline constexpr double kPiOver2Lo = 0x1.0b4611a626331p-34;  // π/2 − hi
inline constexpr double kRoundingShift =
    0x1.8p52;  // x + 1.5·2^52 − 1.5·2^52 rounds x to an integer
inline constexpr double kCancellation = 0x1p-15;  // |y| below this·|n|: libm

inline constexpr double S1 = -0x1.5555555555549p-3, S2 = 0x1.111111110f8a6p-7,
                        S3 = -0x1.a01a019c161d5p-13, S4 = 0x1.71de357b1fe7dp-19,
                        S5 = -0x1.ae5e68a2b9cebp-26, S6 = 0x1.5d93a5acfd57cp-33;
inline constexpr double C1 = 0x1.555555555554cp-5, C2 = -0x1.6c16c16c15177p-10,
                        C3 = 0x1.a01a019cb1590p-16, C4 = -0x1.27e4f809c52adp-22,
                        C5 = 0x1.1ee9ebdb4b1c4p-29, C6 = -0x1.8fae9be8838d4p-37;

// sin(y + tail) on |y| ≤ π/4, |tail| ≤ ulp(y)/2: fdlibm's k_sin polynomial, y + y³·P(y²) with
// P = S1 + S2·z + … + S6·z^5, plus the tail's first-order term tail·(1 − z/2). P is evaluated by
// Estrin's scheme, not Horner's: a rollout step's critical path runs through two sines, and
// Estrin's takes about half the latency for the same operations.
template <class L>
PENDULUM_SIMD_INLINE typename L::D kernel_sin(typename L::D y, typename L::D tail) {
    using D = typename L::D;
    const D z = y * y, w = z * z;
    const D p =
        (L::splat(S1) + z * S2) + w * (L::splat(S3) + z * S4) + (w * w) * (L::splat(S5) + z * S6);
    // y + (y·z·P + tail·u), written so that the correction is +0, not −0, when it vanishes:
    // y − (+0) keeps the sign of y = ±0 (and 0 − a is exactly −a otherwise).
    return y - ((0.0 - tail * (1.0 - 0.5 * z)) - (z * y) * p);
}

// cos(y + tail) on |y| ≤ π/4: fdlibm's k_cos, 1 − z/2 + z²·P(z) with the rounding error of
// 1 − z/2 recovered, P = C1 + C2·z + … + C6·z^5 by Estrin's scheme.
template <class L>
PENDULUM_SIMD_INLINE typename L::D kernel_cos(typename L::D y, typename L::D tail) {
    using D = typename L::D;
    const D z = y * y, w = z * z;
    const D p =
        (L::splat(C1) + z * C2) + w * (L::splat(C3) + z * C4) + (w * w) * (L::splat(C5) + z * C6);
    const D hz = 0.5 * z;
    const D u = 1.0 - hz;
    return u + (((1.0 - u) - hz) + (w * p - y * tail));
}

// sin(x + quadrant_offset·π/2): quadrant_offset 0 gives sin, 1 gives cos.
template <class L>
PENDULUM_SIMD_INLINE typename L::D sin_quadrant(typename L::D x, int quadrant_offset) {
    using D = typename L::D;
    using I = typename L::I;
    // n = round(x·2/π); the low bits of the shifted sum's bit pattern are n mod 4.
    const D shifted = x * kTwoOverPi + kRoundingShift;
    const D n = shifted - kRoundingShift;
    const I quadrant = L::bits(shifted) + quadrant_offset;
    // One Cody–Waite step: n·hi is exact and x − n·hi is exact (Sterbenz), so y + tail is
    // x − n·π/2 to about 85 bits unless it cancels (caught below).
    const D r = x - n * kPiOver2Hi;
    const D w = n * kPiOver2Lo;
    const D y = r - w;
    const D tail = (r - y) - w;

    D result;
    const typename L::M odd = L::nonzero(quadrant & 1);
    if (!L::any(odd))
        result = kernel_sin<L>(y, tail);
    else if (L::all(odd))
        result = kernel_cos<L>(y, tail);
    else
        result = L::select(odd, kernel_cos<L>(y, tail), kernel_sin<L>(y, tail));
    result = L::from_bits(L::bits(result) ^ ((quadrant & 2) << 62));  // quadrants 2, 3: negate

    // The fast path holds where |y| ≥ 2^-15·|n|. That keeps y + tail accurate to 2^-70 relative
    // (the step's error is ~1e-26·|n|), and bounds |n| by 2^15·π/4, so n·hi is exact. It fails
    // for NaN and ±∞ (y is NaN), and for huge |x|, where |n|·2^-15 exceeds any |y|.
    const typename L::M fast = abs<L>(y) >= abs<L>(n) * kCancellation;
    if (!L::all(fast)) [[unlikely]] {
        for (int i = 0; i < L::width; ++i)
            if (!L::lane(fast, i)) {
                const double xi = L::lane(x, i);
                L::set_lane(result, i,
                            quadrant_offset == 0 ? __builtin_sin(xi) : __builtin_cos(xi));
            }
    }
    return result;
}

}  // namespace sine_detail

template <class L>
PENDULUM_SIMD_INLINE typename L::D sine(typename L::D x) {
    return sine_detail::sin_quadrant<L>(x, 0);
}

template <class L>
PENDULUM_SIMD_INLINE typename L::D cosine(typename L::D x) {
    return sine_detail::sin_quadrant<L>(x, 1);
}

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
