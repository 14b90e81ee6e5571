#pragma once
// Lane packs: the arithmetic type of the rollout kernel (core/rollout_kernel.hpp). The kernel is
// written once against a pack `L` and instantiated for L = Lanes<1> (plain double: the scalar
// path of `rollout`) and L = Lanes<W> (W doubles: the batched path). Every operation here is
// lane-wise IEEE arithmetic (+ − × ÷ √, compares, selects, bit masks), so each lane of a W-pack
// computes the bits the scalar pack computes from that lane's inputs. That is what makes the
// batched and the scalar rollouts agree bit for bit (SPEC §8), given the build's
// -ffp-contract=off and no -ffast-math.
//
// Multi-target builds: core/batch_kernel.cpp is compiled once per instruction set (baseline
// x86-64, and -mavx2 where the compiler has it), each with its own PENDULUM_SIMD_TARGET. All code
// in this header, sine.hpp, metrics_accumulator.hpp and rollout_kernel.hpp lives in the inline
// namespace that macro names, so the two compilations share no symbol: otherwise the linker
// could keep the AVX2 copy of an inline function for the whole program. For the same reason this
// code calls no inline or template function from outside that namespace (no std::max,
// std::bit_cast, ...): only operators, __builtin_* functions, always-inline intrinsics and libm's
// sin and cos.
#include <cstdint>

#if defined(__AVX__)
#include <immintrin.h>
#elif defined(__SSE2__)
#include <emmintrin.h>  // all the generic target needs; lighter, and core/metrics.hpp includes us
#endif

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
};

// The widest vector registers the target has, as GCC vector types. GCC lowers arithmetic on a
// wider vector type well, but compares, selects and bit casts badly (lane by lane, through
// memory), so a W-pack is an array of native vectors instead.
#if defined(__AVX512F__)
inline constexpr int kNativeWidth = 8;
typedef double NativeD __attribute__((vector_size(64)));
typedef std::int64_t NativeI __attribute__((vector_size(64)));
#elif defined(__AVX__)
inline constexpr int kNativeWidth = 4;
typedef double NativeD __attribute__((vector_size(32)));
typedef std::int64_t NativeI __attribute__((vector_size(32)));
#else
inline constexpr int kNativeWidth = 2;  // SSE2 is baseline x86-64; GCC lowers it elsewhere
typedef double NativeD __attribute__((vector_size(16)));
typedef std::int64_t NativeI __attribute__((vector_size(16)));
#endif

// W doubles as W / kNativeWidth native vectors. W = 8 is two AVX2 registers or four SSE2 ones:
// several independent chains in flight, which the rollout needs, being latency-bound (each step
// runs four sines and four divisions in sequence).
template <int W>
struct Lanes {
    static_assert(W % kNativeWidth == 0, "a pack holds whole native vectors");
    static constexpr int width = W;
    static constexpr int parts = W / kNativeWidth;

    template <class V>
    struct Pack {
        V v[parts];
    };
    struct D : Pack<NativeD> {};
    struct I : Pack<NativeI> {};
    using M = I;  // compares yield −1 (all bits set) or 0 per lane

    static D splat(double x) {
        D r;
        for (auto& p : r.v) p = NativeD{} + x;
        return r;
    }
    static D select(M m, D a, D b) {
        for (int p = 0; p < parts; ++p) a.v[p] = m.v[p] ? a.v[p] : b.v[p];
        return a;
    }
    static I bits(D x) {
        I r;
        for (int p = 0; p < parts; ++p) r.v[p] = reinterpret_cast<NativeI>(x.v[p]);
        return r;
    }
    static D from_bits(I x) {
        D r;
        for (int p = 0; p < parts; ++p) r.v[p] = reinterpret_cast<NativeD>(x.v[p]);
        return r;
    }
    static D sqrt(D x) {
        for (auto& p : x.v) {
#if defined(__AVX512F__)
            // = _mm512_sqrt_pd(p), whose undefined pass-through operand GCC 12 warns about.
            p = _mm512_mask_sqrt_pd(p, static_cast<__mmask8>(0xFF), p);
#elif defined(__AVX__)
            p = _mm256_sqrt_pd(p);
#elif defined(__SSE2__)
            p = _mm_sqrt_pd(p);
#else
            for (int i = 0; i < kNativeWidth; ++i) p[i] = __builtin_sqrt(p[i]);
#endif
        }
        return x;
    }
    static M none() {
        M r;
        for (auto& p : r.v) p = NativeI{};
        return r;
    }
    static M nonzero(I x) {
        for (auto& p : x.v) p = p != 0;
        return x;
    }
    static M mask_and(M a, M b) { return a & b; }
    static M mask_or(M a, M b) { return a | b; }
    static M mask_not(M a) { return ~a; }
    static bool any(M m) {
        NativeI acc = m.v[0];
        for (int p = 1; p < parts; ++p) acc |= m.v[p];
#if defined(__AVX512F__)
        const __m512i a = reinterpret_cast<__m512i>(acc);
        return _mm512_test_epi64_mask(a, a) != 0;
#elif defined(__AVX__)
        const __m256i a = reinterpret_cast<__m256i>(acc);
        return !_mm256_testz_si256(a, a);
#elif defined(__SSE2__)
        return _mm_movemask_epi8(reinterpret_cast<__m128i>(acc)) != 0;
#else
        for (int i = 0; i < kNativeWidth; ++i)
            if (acc[i]) return true;
        return false;
#endif
    }
    static bool all(M m) { return !any(~m); }
    static double lane(D x, int i) { return x.v[i / kNativeWidth][i % kNativeWidth]; }
    static bool lane(M m, int i) { return m.v[i / kNativeWidth][i % kNativeWidth] != 0; }
    static void set_lane(D& x, int i, double v) { x.v[i / kNativeWidth][i % kNativeWidth] = v; }

    // Lane-wise operators, as the scalar pack has them built in.
#define PENDULUM_SIMD_BINARY(T, OP, RHS, RESULT)          \
    friend RESULT operator OP(T a, RHS b) {               \
        RESULT r;                                         \
        for (int p = 0; p < parts; ++p) r.v[p] = a.v[p] OP part(b, p); \
        return r;                                         \
    }
#define PENDULUM_SIMD_ARITH(OP)                                                   \
    PENDULUM_SIMD_BINARY(D, OP, D, D)                                             \
    PENDULUM_SIMD_BINARY(D, OP, double, D)                                        \
    friend D operator OP(double a, D b) {                                         \
        for (int p = 0; p < parts; ++p) b.v[p] = a OP b.v[p];                     \
        return b;                                                                 \
    }
    PENDULUM_SIMD_ARITH(+)
    PENDULUM_SIMD_ARITH(-)
    PENDULUM_SIMD_ARITH(*)
    PENDULUM_SIMD_ARITH(/)
    PENDULUM_SIMD_BINARY(D, <, D, M)
    PENDULUM_SIMD_BINARY(D, <=, D, M)
    PENDULUM_SIMD_BINARY(D, >, D, M)
    PENDULUM_SIMD_BINARY(D, >=, D, M)
    PENDULUM_SIMD_BINARY(I, &, I, I)
    PENDULUM_SIMD_BINARY(I, |, I, I)
    PENDULUM_SIMD_BINARY(I, ^, I, I)
    PENDULUM_SIMD_BINARY(I, &, std::int64_t, I)
    PENDULUM_SIMD_BINARY(I, +, std::int64_t, I)
    PENDULUM_SIMD_BINARY(I, <<, int, I)
#undef PENDULUM_SIMD_ARITH
#undef PENDULUM_SIMD_BINARY
    friend D operator-(D a) {
        for (auto& p : a.v) p = -p;
        return a;
    }
    friend I operator~(I a) {
        for (auto& p : a.v) p = ~p;
        return a;
    }

private:
    template <class T>
    static auto part(const T& x, int p) { return x.v[p]; }
    static double part(double x, int) { return x; }
    static std::int64_t part(std::int64_t x, int) { return x; }
    static int part(int x, int) { return x; }
};

// Lane-wise helpers with the exact semantics of the scalar code they stand for.
template <class L>
PENDULUM_SIMD_INLINE typename L::D abs(typename L::D x) {  // std::fabs: clears the sign bit (NaN stays NaN)
    return L::from_bits(L::bits(x) & INT64_MAX);
}

// std::max(a, b) is (a < b) ? b : a, and std::min(a, b) is (b < a) ? b : a: with a NaN these
// keep the first argument, unlike maxpd / minpd; spelled out so every pack behaves as the
// standard library does.
template <class L>
PENDULUM_SIMD_INLINE typename L::D max(typename L::D a, typename L::D b) { return L::select(a < b, b, a); }
template <class L>
PENDULUM_SIMD_INLINE typename L::D min(typename L::D a, typename L::D b) { return L::select(b < a, b, a); }

// sgn with sgn(0) = 0 (SPEC §2), as the double (s > 0) − (s < 0).
template <class L>
PENDULUM_SIMD_INLINE typename L::D sgn(typename L::D s) {
    const typename L::D one = L::splat(1.0), zero = L::splat(0.0);
    return L::select(s > zero, one, zero) - L::select(s < zero, one, zero);
}

// std::isfinite, lane-wise: |x| ≤ DBL_MAX is false for ±∞ and NaN.
template <class L>
PENDULUM_SIMD_INLINE typename L::M is_finite(typename L::D x) {
    return abs<L>(x) <= L::splat(1.7976931348623157e308);
}

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
