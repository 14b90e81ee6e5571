// The C exporter (c_export.hpp): the law's own text, run on CodeLanes, records the C.
//
// CodeLanes is a lane pack (core/lanes.hpp's interface) of width one whose values are C
// expressions: each arithmetic operation, compare, select, square root and bit operation the law
// makes appends one statement `const double tN = A op B;` to a list and yields tN; constants
// become hex-float literals (every bit kept). The law's coefficients, its u, the kernel's clip
// (core/rollout_kernel.hpp) and its zoh_update are recorded this way into the step function, its
// initial states into the init function. Unused statements are dropped. The sine of the measured
// angle, where the law reads it, is the project's own (core/sine.hpp), written out in C below.
//
// The reference (θd, θ̇d, θ̈d) reaches a law as plain doubles (RefSample), not lane values: the
// recorder passes NaNs whose payload names them, and turns a NaN operand with such a payload
// back into its name. A law that computed on the reference alone, in plain doubles, would slip
// past this; the export test (tests/test_export_c.cpp) runs every law on a sine reference and
// would catch it.
#include "apps/export/c_export.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <stdexcept>
#include <vector>

#include "core/atomic_file.hpp"
#include "core/controllers/registry.hpp"
#include "core/errors.hpp"
#include "core/rollout_kernel.hpp"
#include "core/rollout_setup.hpp"
#include "core/version.hpp"

namespace pendulum::exporter {

namespace {

// ---- the recorder -------------------------------------------------------------------------

struct Statement {
    std::string type, name, text;  // "const TYPE NAME = TEXT;"
    std::vector<int> uses;         // statements it reads
};

// The statements of one function body, in order. One recorder at a time (set by Recording).
struct Recorder {
    std::vector<Statement> statements;
    bool uses_bits = false;

    int add(std::string type, const char* prefix, std::string text, std::vector<int> uses) {
        const int id = static_cast<int>(statements.size());
        statements.push_back(
            {std::move(type), fmt::format("{}{}", prefix, id), std::move(text), std::move(uses)});
        return id;
    }
};
Recorder* g_recorder = nullptr;

Recorder& rec() {
    if (!g_recorder) throw std::logic_error("C export: a lane value outside a recording");
    return *g_recorder;
}

// A value: a statement's result (id ≥ 0) or a literal / a name (id < 0).
struct Value {
    std::string text;
    int id = -1;
};

std::vector<int> ids(std::initializer_list<const Value*> vs) {
    std::vector<int> out;
    for (const Value* v : vs)
        if (v->id >= 0) out.push_back(v->id);
    return out;
}

// The reference's three names, as NaN payloads (see the top of this file).
constexpr std::uint64_t kReferenceTag = 0x7ff8'de5e'0000'0000ULL;
const char* const kReferenceNames[3] = {"theta_d", "theta_dot_d", "theta_ddot_d"};

double reference_marker(int i) {
    return std::bit_cast<double>(kReferenceTag | static_cast<std::uint64_t>(i));
}

std::string literal(double x) {
    if (std::isnan(x)) {
        const auto bits = std::bit_cast<std::uint64_t>(x);
        if ((bits & ~std::uint64_t{0xf}) == kReferenceTag && (bits & 0xf) < 3)
            return kReferenceNames[bits & 0xf];
        throw std::logic_error(
            "C export: the law computed a NaN at generation time (arithmetic on the reference "
            "in plain doubles?)");
    }
    if (std::isinf(x)) throw std::logic_error("C export: an infinite constant");
    const std::string hex = fmt::format("{:a}", x);
    return x < 0 || std::signbit(x) ? "(" + hex + ")" : hex;
}

struct D : Value {
    D() : Value{"0x0p+0", -1} {}
    D(std::string t, int i) : Value{std::move(t), i} {}
};
struct M : Value {
    M() : Value{"0", -1} {}
    M(std::string t, int i) : Value{std::move(t), i} {}
};
struct I : Value {
    I(std::string t, int i) : Value{std::move(t), i} {}
};

D constant(double x) { return D(literal(x), -1); }

D make_d(std::string text, std::vector<int> uses) {
    const int id = rec().add("double", "t", std::move(text), std::move(uses));
    return D(rec().statements[static_cast<std::size_t>(id)].name, id);
}
M make_m(std::string text, std::vector<int> uses) {
    const int id = rec().add("int", "m", std::move(text), std::move(uses));
    return M(rec().statements[static_cast<std::size_t>(id)].name, id);
}
I make_i(std::string text, std::vector<int> uses) {
    rec().uses_bits = true;
    const int id = rec().add("uint64_t", "b", std::move(text), std::move(uses));
    return I(rec().statements[static_cast<std::size_t>(id)].name, id);
}

D binary(const D& a, const char* op, const D& b) {
    return make_d(fmt::format("{} {} {}", a.text, op, b.text), ids({&a, &b}));
}
// The whole arithmetic of core/lanes.hpp's interface, whether or not a law uses each operator yet
// ([[maybe_unused]]: clang warns of the ones no law calls today).
inline D operator+(const D& a, const D& b) { return binary(a, "+", b); }
inline D operator-(const D& a, const D& b) { return binary(a, "-", b); }
inline D operator*(const D& a, const D& b) { return binary(a, "*", b); }
inline D operator/(const D& a, const D& b) { return binary(a, "/", b); }
inline D operator+(const D& a, double b) { return a + constant(b); }
[[maybe_unused]] inline D operator-(const D& a, double b) { return a - constant(b); }
[[maybe_unused]] inline D operator*(const D& a, double b) { return a * constant(b); }
inline D operator/(const D& a, double b) { return a / constant(b); }
inline D operator+(double a, const D& b) { return constant(a) + b; }
inline D operator-(double a, const D& b) { return constant(a) - b; }
inline D operator*(double a, const D& b) { return constant(a) * b; }
[[maybe_unused]] inline D operator/(double a, const D& b) { return constant(a) / b; }
[[maybe_unused]] inline D operator-(const D& a) { return make_d("-" + a.text, ids({&a})); }

M compare(const D& a, const char* op, const D& b) {
    return make_m(fmt::format("{} {} {}", a.text, op, b.text), ids({&a, &b}));
}
inline M operator<(const D& a, const D& b) { return compare(a, "<", b); }
inline M operator>(const D& a, const D& b) { return compare(a, ">", b); }
[[maybe_unused]] inline M operator<=(const D& a, const D& b) { return compare(a, "<=", b); }
[[maybe_unused]] inline M operator>=(const D& a, const D& b) { return compare(a, ">=", b); }

std::string u64(std::int64_t x) {
    return fmt::format("UINT64_C(0x{:016x})", static_cast<std::uint64_t>(x));
}
inline I operator&(const I& a, std::int64_t b) {
    return make_i(a.text + " & " + u64(b), ids({&a}));
}
[[maybe_unused]] inline I operator|(const I& a, const I& b) {
    return make_i(a.text + " | " + b.text, ids({&a, &b}));
}
[[maybe_unused]] inline I operator^(const I& a, const I& b) {
    return make_i(a.text + " ^ " + b.text, ids({&a, &b}));
}

// The lane pack of recorded C (core/lanes.hpp's interface, width one).
struct CodeLanes {
    [[maybe_unused]] static constexpr int width = 1;
    using D = exporter::D;
    using M = exporter::M;
    using I = exporter::I;

    static D splat(double x) { return constant(x); }
    static D select(const M& m, const D& a, const D& b) {
        return make_d(fmt::format("{} ? {} : {}", m.text, a.text, b.text), ids({&m, &a, &b}));
    }
    static I bits(const D& x) { return make_i(fmt::format("pt_bits({})", x.text), ids({&x})); }
    static D from_bits(const I& x) {
        return make_d(fmt::format("pt_from_bits({})", x.text), ids({&x}));
    }
    static D sqrt(const D& x) { return make_d(fmt::format("sqrt({})", x.text), ids({&x})); }
    static M none() { return M("0", -1); }
    static M nonzero(const I& x) { return make_m(x.text + " != 0", ids({&x})); }
    static M mask_and(const M& a, const M& b) {
        return make_m(a.text + " && " + b.text, ids({&a, &b}));
    }
    static M mask_or(const M& a, const M& b) {
        return make_m(a.text + " || " + b.text, ids({&a, &b}));
    }
    static M mask_not(const M& a) { return make_m("!" + a.text, ids({&a})); }
    // A branch on a value is decided at run time, not at generation time: a law that branches
    // on one cannot be recorded.
    [[noreturn]] static bool any(const M&) { throw unrecordable(); }
    [[noreturn]] static bool all(const M&) { throw unrecordable(); }

  private:
    static std::logic_error unrecordable() {
        return std::logic_error(
            "C export: the law branches on a lane value (L::any/L::all); use L::select");
    }
};

// Sets the recorder for one function body.
class Recording {
  public:
    explicit Recording(Recorder& r) { g_recorder = &r; }
    ~Recording() { g_recorder = nullptr; }
    Recording(const Recording&) = delete;
    Recording& operator=(const Recording&) = delete;
};

// The live statements (those the roots read, transitively), in order, as C lines.
std::string body(const Recorder& r, const std::vector<int>& roots) {
    std::vector<bool> live(r.statements.size(), false);
    std::vector<int> stack = roots;
    while (!stack.empty()) {
        const int id = stack.back();
        stack.pop_back();
        if (live[static_cast<std::size_t>(id)]) continue;
        live[static_cast<std::size_t>(id)] = true;
        for (int u : r.statements[static_cast<std::size_t>(id)].uses) stack.push_back(u);
    }
    std::string out;
    for (std::size_t i = 0; i < r.statements.size(); ++i)
        if (live[i]) {
            const Statement& s = r.statements[i];
            out += fmt::format("    const {} {} = {};\n", s.type, s.name, s.text);
        }
    return out;
}

// ---- the files ----------------------------------------------------------------------------

// The project's sine (core/sine.hpp: fdlibm's reduction and kernels, libm's sin off the fast
// path), in C, operation for operation.
constexpr const char* kSineC =
    R"(/* sin(x) as pendulum-tuner computes it (fdlibm's reduction and kernels; libm's sin off its
   fast path), operation for operation, so the law sees the same bits. */
static double pt_sine(double x) {
    const double z0 = 0.0;
    const double shifted = x * 0x1.45f306dc9c883p-1 + 0x1.8p52;
    const double n = shifted - 0x1.8p52;
    const uint64_t quadrant = pt_bits(shifted);
    const double r = x - n * 0x1.921fb54400000p+0;
    const double w0 = n * 0x1.0b4611a626331p-34;
    const double y = r - w0;
    const double tail = (r - y) - w0;
    const double z = y * y, w = z * z;
    double result;
    if (quadrant & 1) {
        const double p = (0x1.555555555554cp-5 + z * -0x1.6c16c16c15177p-10) +
                         w * (0x1.a01a019cb1590p-16 + z * -0x1.27e4f809c52adp-22) +
                         (w * w) * (0x1.1ee9ebdb4b1c4p-29 + z * -0x1.8fae9be8838d4p-37);
        const double hz = 0.5 * z;
        const double u = 1.0 - hz;
        result = u + (((1.0 - u) - hz) + (w * p - y * tail));
    } else {
        const double p = (-0x1.5555555555549p-3 + z * 0x1.111111110f8a6p-7) +
                         w * (-0x1.a01a019c161d5p-13 + z * 0x1.71de357b1fe7dp-19) +
                         (w * w) * (-0x1.ae5e68a2b9cebp-26 + z * 0x1.5d93a5acfd57cp-33);
        result = y - ((z0 - tail * (1.0 - 0.5 * z)) - (z * y) * p);
    }
    result = pt_from_bits(pt_bits(result) ^ ((quadrant & 2) << 62));
    if (!(fabs(y) >= fabs(n) * 0x1p-15)) result = sin(x);
    return result;
}
)";

constexpr const char* kBitsC = R"(static uint64_t pt_bits(double x) {
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    return b;
}

static double pt_from_bits(uint64_t b) {
    double x;
    memcpy(&x, &b, sizeof x);
    return x;
}
)";

std::string upper(std::string s) {
    for (char& c : s)
        c = static_cast<char>(c >= 'a' && c <= 'z' ? c - 'a' + 'A' : (c == '-' ? '_' : c));
    return s;
}

std::string c_identifier(std::string_view name) {
    std::string s(name);
    for (char& c : s)
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9'))) c = '_';
    return s;
}

// A comment line's text: no "*/" can end the comment early.
std::string comment_text(std::string s) {
    for (std::size_t p; (p = s.find("*/")) != std::string::npos;) s.replace(p, 2, "* /");
    return s;
}

// A recorded C function body, and whether it needs the bit helpers.
struct RecordedBody {
    std::string text;
    bool uses_bits = false;
    bool needs_sine = false;
};

// init: the law's states at t = 0.
template <class Law>
RecordedBody record_init(const RolloutSetup& setup) {
    using L = CodeLanes;
    const int states = Law::states;
    Recorder init_rec;
    std::string init_body;
    {
        Recording on(init_rec);
        const typename Law::template State<L> x0 = Law::template initial<L>(setup);
        std::vector<int> roots;
        std::string stores;
        for (int i = 0; i < states; ++i) {
            if (x0.v[i].id >= 0) roots.push_back(x0.v[i].id);
            stores += fmt::format("    s->x[{}] = {};\n", i, x0.v[i].text);
        }
        if (states == 0) stores = "    s->x[0] = 0.0;\n";
        init_body = body(init_rec, roots) + stores;
    }
    return {init_body, init_rec.uses_bits, false};
}

// step: the coefficients from the gains, the law, the clip, the states' update.
template <class Law>
RecordedBody record_step(const RolloutSetup& setup, std::span<const double> gains,
                         const std::string& stem) {
    using L = CodeLanes;
    const int states = Law::states;
    Recorder step_rec;
    std::string step_body;
    bool needs_sine = simd::kNeedsSine<Law>;
    {
        Recording on(step_rec);
        simd::Packs<L, kMaxGains> g;
        for (int i = 0; i < kMaxGains; ++i)
            g.v[i] = static_cast<std::size_t>(i) < gains.size()
                         ? D(fmt::format("{}_gains[{}]", stem, i), -1)
                         : constant(0.0);
        typename Law::template State<L> x;
        for (int i = 0; i < states; ++i) x.v[i] = D(fmt::format("s->x[{}]", i), -1);
        const simd::Measurement<L> m{D("theta", -1), D("theta_dot", -1), D("sin_theta", -1)};
        const simd::RefSample r{reference_marker(0), reference_marker(1), reference_marker(2)};
        const auto kc = Law::template coefficients<L>(setup, g);
        const auto out = Law::template law<L>(setup, kc, x, m, r);
        const D u = simd::clip<L>(setup, out.u);
        const typename Law::template State<L> next =
            Law::template zoh_update<L>(setup, kc, x, m, r, out, u);
        std::vector<int> roots;
        if (u.id >= 0) roots.push_back(u.id);
        std::string stores;
        for (int i = 0; i < states; ++i) {
            if (next.v[i].id >= 0) roots.push_back(next.v[i].id);
            if (next.v[i].text != x.v[i].text)
                stores += fmt::format("    s->x[{}] = {};\n", i, next.v[i].text);
        }
        step_body = body(step_rec, roots);
        needs_sine = needs_sine && step_body.find("sin_theta") != std::string::npos;
        std::string head =
            "    (void)s;\n    (void)theta;\n    (void)theta_dot;\n    (void)theta_d;\n"
            "    (void)theta_dot_d;\n    (void)theta_ddot_d;\n    (void)" +
            stem + "_gains;\n";
        if (needs_sine) head += "    const double sin_theta = pt_sine(theta);\n";
        step_body = head + step_body + stores + fmt::format("    return {};\n", u.text);
    }
    return {step_body, step_rec.uses_bits, needs_sine};
}

template <class Law>
CFiles generate_law(const ControllerInfo& info, std::span<const double> gains,
                    const Scenario& scenario) {
    const RolloutProblem problem(scenario);
    const RolloutSetup setup = problem.setup();
    const std::string stem = "pendulum_" + c_identifier(info.name);
    const std::string P = upper(stem);
    const int states = Law::states;
    const int room = states > 0 ? states : 1;

    const RecordedBody init = record_init<Law>(setup);
    const std::string& init_body = init.text;
    const RecordedBody step = record_step<Law>(setup, gains, stem);
    const std::string& step_body = step.text;
    const bool needs_sine = step.needs_sine;
    const bool uses_bits = needs_sine || step.uses_bits || init.uses_bits;

    const PlantParams& pl = scenario.plant;
    auto both = [](double v) { return fmt::format("{:.17g} ({:a})", v, v); };
    std::string gains_text;
    for (std::size_t i = 0; i < gains.size(); ++i)
        gains_text += fmt::format("   {} = {}\n", info.gain_names[i], both(gains[i]));
    const std::string umax_text =
        setup.clip ? fmt::format("{} V", both(setup.u_max)) : std::string("none (no clip)");

    CFiles f;
    f.stem = stem;
    f.header = fmt::format(
        R"(/* {stem}.h: the {name} controller ({desc}),
   exported by pendulum-tuner {ver} (tuner export) for scenario "{scen}".
   Generated: edit the tuning, not this file.

   Gains:
{gains}   Nominal plant: J = {J} kg m^2, km = {km} N m/V, C = {C} N m s/rad,
   m = {m} kg, d = {d} m, g = {g} m/s^2.
   Sample time dt = {dt} s; u_max = {umax}.

   Call {stem}_init once, then {stem}_step once every dt seconds with the
   measured angle theta (rad) and rate theta_dot (rad/s) of this sample and the reference
   theta_d (rad), theta_dot_d (rad/s), theta_ddot_d (rad/s^2); apply the returned voltage u (V)
   at once and hold it until the next sample. Compile with -ffp-contract=off (no fused
   multiply-add) for the tuner's bits. README.md has the details. */
#ifndef {P}_H
#define {P}_H

#ifdef __cplusplus
extern "C" {{
#endif

#define {P}_DT {dthex} /* s, {dtdec} */
#define {P}_STATES {states}
{umaxdef}
typedef struct {{
    double x[{room}]; /* the law's states ({states}; x[0] unused when there are none) */
}} {stem}_state;

/* The law's states at t = 0. */
void {stem}_init({stem}_state *s);

/* One sample: u (V), already clipped to +-u_max where the scenario sets one. */
double {stem}_step({stem}_state *s, double theta, double theta_dot, double theta_d,
    double theta_dot_d, double theta_ddot_d);

#ifdef __cplusplus
}}
#endif

#endif
)",
        fmt::arg("stem", stem), fmt::arg("name", info.name),
        fmt::arg("desc", comment_text(std::string(info.description))), fmt::arg("ver", kVersion),
        fmt::arg("scen", comment_text(scenario.name)), fmt::arg("gains", gains_text),
        fmt::arg("J", both(pl.J)), fmt::arg("km", both(pl.km)), fmt::arg("C", both(pl.C)),
        fmt::arg("m", both(pl.m)), fmt::arg("d", both(pl.d)), fmt::arg("g", both(pl.g)),
        fmt::arg("dt", both(setup.h)), fmt::arg("umax", umax_text), fmt::arg("P", P),
        fmt::arg("dthex", literal(setup.h)), fmt::arg("dtdec", fmt::format("{:.17g}", setup.h)),
        fmt::arg("states", states),
        fmt::arg("umaxdef", setup.clip ? fmt::format("#define {}_U_MAX {} /* V, {:.17g} */\n", P,
                                                     literal(setup.u_max), setup.u_max)
                                       : std::string()),
        fmt::arg("room", room));

    std::string gains_init;
    for (std::size_t i = 0; i < gains.size(); ++i)
        gains_init += fmt::format("    {}{} /* {} = {:.17g} */\n", literal(gains[i]),
                                  i + 1 < gains.size() ? "," : "", info.gain_names[i], gains[i]);
    f.source = fmt::format(
        R"(/* {stem}.c: generated by pendulum-tuner {ver} (tuner export); see {stem}.h. */
/* No fused multiply-adds (with GCC: -ffp-contract=off, which -std=c99 implies). */
#if defined(__clang__) || !defined(__GNUC__)
#pragma STDC FP_CONTRACT OFF
#endif
#include "{stem}.h"

#include <math.h>
#include <stdint.h>
#include <string.h>

static const double {stem}_gains[{n}] = {{
{gains}}};

{bits}{sine}void {stem}_init({stem}_state *s) {{
{init}}}

double {stem}_step({stem}_state *s, double theta, double theta_dot, double theta_d,
    double theta_dot_d, double theta_ddot_d) {{
{step}}}
)",
        fmt::arg("stem", stem), fmt::arg("ver", kVersion), fmt::arg("n", gains.size()),
        fmt::arg("gains", gains_init),
        fmt::arg("bits", uses_bits ? std::string(kBitsC) + "\n" : ""),
        fmt::arg("sine", needs_sine ? std::string(kSineC) + "\n" : ""), fmt::arg("init", init_body),
        fmt::arg("step", step_body));

    f.readme = fmt::format(
        R"(# {stem}: the {name} controller for the rig

Exported by pendulum-tuner {ver} (`tuner export`) from scenario "{scen}"
({src}). Plain C99, no dependencies beyond the C library (`<math.h>`: sqrt{sinnote}).

| file | what |
|---|---|
| `{stem}.h` | the state struct, `{stem}_init`, `{stem}_step`, `{P}_DT`{umaxrow} |
| `{stem}.c` | the law with its gains and the nominal plant's constants baked in as hex-float literals (every bit of the tuned doubles) |

## Calling it

```c
{stem}_state s;
{stem}_init(&s);
every {dt} s:          /* {rate} Hz, the scenario's sample rate */
    u = {stem}_step(&s, theta, theta_dot, theta_d, theta_dot_d, theta_ddot_d);
    apply u and hold it until the next sample
```

Units: theta in rad (0 where the pendulum hangs at rest, positive the way a positive u turns
it), theta_dot in rad/s;
theta_d, theta_dot_d, theta_ddot_d the reference angle (rad) and its first two derivatives
(rad/s, rad/s^2; 0 for a constant set point); u in volts across the motor. u_max = {umax}:
the returned u is already clipped there.

The tuner's model of this loop (its docs/model.md §5.2): at each sample t_k the law reads the
measurements of that sample and its u drives the plant over [t_k, t_k + dt), so the step should
run right after the sensors are read, with the voltage applied at once. The states in `s` (the
integrators and estimators of the law) advance inside `{stem}_step`: call it exactly once per
sample. The scenario's sensor model, if it has one, stands for your sensor: give the step what
the sensor reads, nothing more.

Gains:
{gains}
Nominal plant the law was tuned for: J = {J} kg m^2, km = {km} N m/V,
C = {C} N m s/rad, m = {m} kg, d = {d} m, g = {g} m/s^2.

## Building

    cc -std=c99 -O2 -ffp-contract=off -c {stem}.c    # link with -lm

`-ffp-contract=off` (no fused multiply-adds) keeps every operation rounded as in the tuner:
then this code returns the tuner's u bit for bit on the same inputs (the project's test
compiles it with `-std=c99 -Wall -Wextra -Werror -ffp-contract=off` and checks it in closed
loop). Without it, or with `-ffast-math`, the controller is the same law but its last bits may
differ.
)",
        fmt::arg("stem", stem), fmt::arg("name", info.name), fmt::arg("ver", kVersion),
        fmt::arg("scen", scenario.name), fmt::arg("src", scenario.source),
        fmt::arg("sinnote", needs_sine ? ", sin, fabs" : ""), fmt::arg("P", P),
        fmt::arg("umaxrow", setup.clip ? ", `" + P + "_U_MAX`" : ""),
        fmt::arg("dt", fmt::format("{}", setup.h)),
        fmt::arg("rate", fmt::format("{:.10g}", 1.0 / setup.h)), fmt::arg("umax", umax_text),
        fmt::arg("gains", gains_text), fmt::arg("J", both(pl.J)), fmt::arg("km", both(pl.km)),
        fmt::arg("C", both(pl.C)), fmt::arg("m", both(pl.m)), fmt::arg("d", both(pl.d)),
        fmt::arg("g", both(pl.g)));
    return f;
}

}  // namespace

CFiles generate_c(ControllerKind controller, std::span<const double> gains,
                  const Scenario& scenario) {
    validate_gains(controller, gains, "", "gains");
    if (scenario.mode != SimulationMode::zoh)
        throw InputError(scenario.source, "mode",
                         "the C export needs a zoh scenario (a sampled controller at dt); this "
                         "one is continuous");
    const ControllerInfo& info = controller_info(controller);
    CFiles files;
    bool found = false;
    simd::visit_law(controller, [&]<class Law>() {
        files = generate_law<Law>(info, gains, scenario);
        found = true;
    });
    if (!found) throw std::logic_error("C export: no law for this controller");
    return files;
}

void write_c_files(const std::string& dir, const CFiles& files) {
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw InputError(dir, "", "cannot create the folder: " + ec.message());
    write_file_atomically(dir + "/" + files.stem + ".h", files.header);
    write_file_atomically(dir + "/" + files.stem + ".c", files.source);
    write_file_atomically(dir + "/README.md", files.readme);
}

}  // namespace pendulum::exporter
