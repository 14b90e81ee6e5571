#pragma once
// The W-lane packs of the batched rollout kernel (W doubles, on std::experimental::simd from
// libstdc++, the Parallelism TS v2); the scalar pack and the lane-wise helpers are in
// core/lanes.hpp, which explains the multi-target rules this follows. Included only by the
// batched kernel's compilations (core/batch_kernel.cpp) and the tests.
#include <cstdint>
#include <experimental/simd>

#include "core/lanes.hpp"

namespace pendulum::simd {
inline namespace PENDULUM_SIMD_TARGET {

namespace stdx = std::experimental;

// The widest vector registers the target has, as std::experimental::simd types (libstdc++'s
// Parallelism TS v2: native_simd<double> is 2 doubles with SSE2, 4 with AVX2, 8 with AVX-512).
// A W-pack is an array of native vectors rather than one fixed_size_simd<double, W>: each part
// is then one register and its operations map one to one onto instructions.
using NativeD = stdx::native_simd<double>;
using NativeI = stdx::rebind_simd_t<std::int64_t, NativeD>;  // the same lanes, as 64-bit integers
using NativeM = NativeD::mask_type;
inline constexpr int kNativeWidth = static_cast<int>(NativeD::size());

// W doubles as W / kNativeWidth native vectors. Several independent chains in flight is what the
// rollout needs, being latency-bound (each step runs four sines and four divisions in sequence):
// W = 8 is two AVX2 registers or four SSE2 ones, W = 16 two AVX-512 ones.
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
    struct M : Pack<NativeM> {};

    [[gnu::always_inline]] static D splat(double x) {
        D r;
        for (auto& p : r.v) p = NativeD(x);
        return r;
    }
    [[gnu::always_inline]] static D select(M m, D a, D b) {  // m ? a : b, lane-wise
        for (int p = 0; p < parts; ++p) stdx::where(m.v[p], b.v[p]) = a.v[p];
        return b;
    }
    [[gnu::always_inline]] static I bits(D x) {
        I r;
        for (int p = 0; p < parts; ++p) r.v[p] = stdx::__proposed::simd_bit_cast<NativeI>(x.v[p]);
        return r;
    }
    [[gnu::always_inline]] static D from_bits(I x) {
        D r;
        for (int p = 0; p < parts; ++p) r.v[p] = stdx::__proposed::simd_bit_cast<NativeD>(x.v[p]);
        return r;
    }
    [[gnu::always_inline]] static D sqrt(D x) {  // correctly rounded, as std::sqrt (IEEE 754)
        for (auto& p : x.v) p = stdx::sqrt(p);
        return x;
    }
    [[gnu::always_inline]] static M none() {
        M r;
        for (auto& p : r.v) p = NativeM(false);
        return r;
    }
    [[gnu::always_inline]] static M nonzero(I x) {
        M r;
        for (int p = 0; p < parts; ++p)
            r.v[p] = stdx::__proposed::static_simd_cast<NativeD>(x.v[p] != 0);
        return r;
    }
    [[gnu::always_inline]] static M mask_and(M a, M b) {
        for (int p = 0; p < parts; ++p) a.v[p] = a.v[p] && b.v[p];
        return a;
    }
    [[gnu::always_inline]] static M mask_or(M a, M b) {
        for (int p = 0; p < parts; ++p) a.v[p] = a.v[p] || b.v[p];
        return a;
    }
    [[gnu::always_inline]] static M mask_not(M a) {
        for (auto& p : a.v) p = !p;
        return a;
    }
    [[gnu::always_inline]] static bool any(M m) {
        NativeM acc = m.v[0];
        for (int p = 1; p < parts; ++p) acc = acc || m.v[p];
        return stdx::any_of(acc);
    }
    [[gnu::always_inline]] static bool all(M m) {
        NativeM acc = m.v[0];
        for (int p = 1; p < parts; ++p) acc = acc && m.v[p];
        return stdx::all_of(acc);
    }
    [[gnu::always_inline]] static double lane(D x, int i) {
        return x.v[i / kNativeWidth][i % kNativeWidth];
    }
    [[gnu::always_inline]] static bool lane(M m, int i) {
        return m.v[i / kNativeWidth][i % kNativeWidth];
    }
    [[gnu::always_inline]] static void set_lane(D& x, int i, double v) {
        x.v[i / kNativeWidth][i % kNativeWidth] = v;
    }
    [[gnu::always_inline]] static D load(const double* p) {  // W consecutive doubles
        D r;
        for (int k = 0; k < parts; ++k)
            r.v[k].copy_from(p + k * kNativeWidth, stdx::element_aligned);
        return r;
    }
    [[gnu::always_inline]] static void store(D x, double* p) {
        for (int k = 0; k < parts; ++k) x.v[k].copy_to(p + k * kNativeWidth, stdx::element_aligned);
    }

    // Lane-wise operators, as the scalar pack has them built in.
#define PENDULUM_SIMD_BINARY(T, OP, RHS, RESULT)                       \
    [[gnu::always_inline]] friend RESULT operator OP(T a, RHS b) {     \
        RESULT r;                                                      \
        for (int p = 0; p < parts; ++p) r.v[p] = a.v[p] OP part(b, p); \
        return r;                                                      \
    }
#define PENDULUM_SIMD_ARITH(OP)                                        \
    PENDULUM_SIMD_BINARY(D, OP, D, D)                                  \
    PENDULUM_SIMD_BINARY(D, OP, double, D)                             \
    [[gnu::always_inline]] friend D operator OP(double a, D b) {       \
        for (int p = 0; p < parts; ++p) b.v[p] = NativeD(a) OP b.v[p]; \
        return b;                                                      \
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
    PENDULUM_SIMD_BINARY(I, |, std::int64_t, I)
    PENDULUM_SIMD_BINARY(I, +, std::int64_t, I)
    PENDULUM_SIMD_BINARY(I, <<, int, I)
#undef PENDULUM_SIMD_ARITH
#undef PENDULUM_SIMD_BINARY
    [[gnu::always_inline]] friend D operator-(D a) {
        for (auto& p : a.v) p = -p;
        return a;
    }
    [[gnu::always_inline]] friend I operator~(I a) {
        for (auto& p : a.v) p = ~p;
        return a;
    }

  private:
    template <class T>
    [[gnu::always_inline]] static auto part(const T& x, int p) {
        return x.v[p];
    }
    [[gnu::always_inline]] static NativeD part(double x, int) { return NativeD(x); }
    [[gnu::always_inline]] static NativeI part(std::int64_t x, int) { return NativeI(x); }
    [[gnu::always_inline]] static int part(int x, int) { return x; }
};

}  // namespace PENDULUM_SIMD_TARGET
}  // namespace pendulum::simd
