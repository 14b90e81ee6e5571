#!/usr/bin/env python3
"""Independent pure-Python reference implementation of the model reference: docs/model.md and
docs/scenarios.md, with the output of docs/cli.md §2.

Written from the contract alone (the text docs/ holds; no C++ was read). Standard library only.

CLI (mirrors `simulate --json`, docs/cli.md §2):
    spec_reference.py --controller smc|stsmc|astsmc --gains G1,G2,.. --scenario FILE
                      [--mode zoh|continuous] [--reassociate]

Arithmetic convention (docs/model.md §9.1, "reference arithmetic"): every formula is evaluated as
the model reference writes it, strictly left to right, with the usual precedence (products before sums,
powers before products).  Python floats are IEEE doubles and CPython never fuses multiply-adds,
so this is the "-ffp-contract=off" arithmetic.  Constants such as C/J or (m*d)*g/J are hoisted
out of the loops; that does not change any bit because the same operation is done on the same
operands.  Comments marked "model:" name an interpretation.
"""
import argparse
import json
import math
import sys

METRIC_NAMES = ("itae", "iae", "ise", "itse", "rmse", "steady_state_error_deg",
                "settling_time", "overshoot_pct", "chattering", "control_energy", "peak_u")

# docs/model.md §1.2, the paper's Table 2.
TABLE2 = {"m": 0.36, "d": 0.03, "J": 0.0106, "g": 9.81, "C": 0.0076, "km": 0.0296}

# docs/model.md §3.8: gain names, default bounds, paper's Table 3 gains.
GAIN_NAMES = {"smc": ("c", "k"), "stsmc": ("c", "k1", "k2"), "astsmc": ("c", "k3", "k4", "n")}
DEFAULT_BOUNDS = {
    "smc": [(0.1, 20.0), (0.1, 50.0)],
    "stsmc": [(0.1, 20.0), (0.1, 50.0), (0.1, 50.0)],
    "astsmc": [(0.1, 20.0), (0.1, 50.0), (0.1, 50.0), (0.0, 0.1)],
}
PAPER_GAINS = {"smc": [9.9379, 37.1658], "stsmc": [6.8089, 4.9999, 3.7992],
               "astsmc": [18.0941, 47.4657, 17.1689, 0.0009]}

TWO_PI = 2 * math.pi          # model: "2*pi*F" is evaluated as (2*pi)*F
RAD2DEG = 180 / math.pi       # model: degrees = (mean |e|) * (180/pi)


def sgn(x):
    """sgn(0) = 0 (docs/model.md §3.1). NaN maps to 0 as (x>0)-(x<0) would."""
    return 1.0 if x > 0 else (-1.0 if x < 0 else 0.0)


# --------------------------------------------------------------------------- scenario
def load_scenario(src, mode=None):
    """Scenario dict with docs/scenarios.md §2 defaults filled in (no validation: files assumed valid).

    `src` is a path or an already-parsed dict; `mode` overrides the scenario's mode."""
    if isinstance(src, str):
        with open(src) as f:
            raw = json.load(f)          # json keeps key order: the cost is summed in it
    else:
        raw = src
    plant = dict(TABLE2)
    plant.update(raw.get("plant") or {})
    init = {"theta": 0.0, "omega": 0.0, "phihat": 0.01}
    init.update(raw.get("initial") or {})
    return {
        "name": raw.get("name", ""),
        "plant": {k: float(v) for k, v in plant.items()},
        "reference": raw["reference"],
        "initial": {k: float(v) for k, v in init.items()},
        "horizon": float(raw["horizon"]),
        "dt": float(raw["dt"]),
        "mode": mode or raw.get("mode") or "zoh",
        "u_max": None if raw.get("u_max") is None else float(raw["u_max"]),
        "disturbance": list(raw.get("disturbance") or []),
        "plant_variants": list(raw.get("plant_variants") or []),
        "aggregate": raw.get("aggregate") or "mean",
        "cost": dict(raw.get("cost") or {"itae": 1}),
    }


def make_reference(ref):
    """Return f(t) -> (theta_d, thetadot_d, thetaddot_d)."""
    if ref["kind"] == "step":
        R = float(ref["value"])
        return lambda t: (R, 0.0, 0.0)
    O, A, F = float(ref["offset"]), float(ref["amplitude"]), float(ref["frequency"])
    w = TWO_PI * F
    Aw = A * w
    Aww = Aw * w

    def sine_ref(t):
        wt = w * t
        # theta_d = O + A*sin(w t), thd_dot = (A*w)*cos(w t), thd_ddot = -((A*w)*w)*sin(w t)
        return O + A * math.sin(wt), Aw * math.cos(wt), -Aww * math.sin(wt)
    return sine_ref


def make_disturbance(items):
    """phi(t): the entries summed in list order starting from 0.0, using absolute time t."""
    terms = []
    for d in items:
        t0 = float(d.get("start", 0.0))     # start is required for steps, defaults to 0 for sines
        if d["kind"] == "step":
            terms.append(("step", t0, float(d["value"]), 0.0))
        else:
            terms.append(("sine", t0, float(d["amplitude"]), TWO_PI * float(d["frequency"])))
    if not terms:
        return lambda t: 0.0

    def phi(t):
        p = 0.0
        for kind, t0, a, w in terms:
            if t >= t0:                       # model: "for t >= t0" (inclusive)
                p = p + (a if kind == "step" else a * math.sin(w * t))   # A*sin(((2*pi)*F)*t)
        return p
    return phi


# --------------------------------------------------------------------------- control laws
def make_law(controller, gains, P, ref, u_max):
    """u(theta, omega, z, phihat, t) -> (u, s, e, sgn(s)) using the NOMINAL plant P."""
    J = P["J"]
    C_J = P["C"] / J
    mdg_J = ((P["m"] * P["d"]) * P["g"]) / J
    J_km = J / P["km"]
    c = gains[0]

    def equivalent(th, om, t):
        thd, thd1, thd2 = ref(t)
        e = thd - th
        ed = thd1 - om
        s = ed + c * e
        # a = thdd_ref + (C/J)*omega + (m*d*g/J)*sin(theta) + c*edot, left to right
        a = ((thd2 + C_J * om) + mdg_J * math.sin(th)) + c * ed
        return a, s, e

    if controller == "smc":
        k = gains[1]

        def v_of(th, om, z, ph, t):
            a, s, e = equivalent(th, om, t)
            sg = sgn(s)
            return a + k * sg, s, e, sg
    elif controller == "stsmc":
        k1, k2 = gains[1], gains[2]

        def v_of(th, om, z, ph, t):
            a, s, e = equivalent(th, om, t)
            sg = sgn(s)
            return (a + (k1 * math.sqrt(abs(s))) * sg) + k2 * z, s, e, sg
    else:  # astsmc
        k3, k4 = gains[1], gains[2]

        def v_of(th, om, z, ph, t):
            a, s, e = equivalent(th, om, t)
            sg = sgn(s)
            return ((a - ph / J) + (k3 * math.sqrt(abs(s))) * sg) + k4 * z, s, e, sg

    if u_max is None:
        def law(th, om, z, ph, t):
            v, s, e, sg = v_of(th, om, z, ph, t)
            return J_km * v, s, e, sg
    else:
        lo = -u_max

        def law(th, om, z, ph, t):
            v, s, e, sg = v_of(th, om, z, ph, t)
            u = J_km * v
            # model: clip after the law, no anti-windup
            u = u_max if u > u_max else (lo if u < lo else u)
            return u, s, e, sg
    return law


# --------------------------------------------------------------------------- rollout
def rollout(sc, controller, gains, factors=None, reassociate=False):
    """Simulate one plant (nominal plant times `factors`).  Returns (e_list, u_list) or None
    if diverged (docs/model.md §6)."""
    Pn = sc["plant"]
    Ps = dict(Pn)
    for key, f in (factors or {}).items():
        Ps[key] = Pn[key] * float(f)        # variants: multiplicative, simulated plant only
    J, C, km = Ps["J"], Ps["C"], Ps["km"]
    mdg = (Ps["m"] * Ps["d"]) * Ps["g"]

    def acc(th, om, u, phi):
        # thetadd = (km*u + phi - C*omega - m*d*g*sin(theta)) / J, left to right
        return (((km * u + phi) - C * om) - mdg * math.sin(th)) / J

    ref = make_reference(sc["reference"])
    dist = make_disturbance(sc["disturbance"])
    law = make_law(controller, gains, Pn, ref, sc["u_max"])
    nJ = (gains[3] if controller == "astsmc" else 0.0) / Pn["J"]   # n/J with nominal J
    neg_nJ = -nJ
    h = sc["dt"]
    N = int(math.floor(sc["horizon"] / h + 0.5))
    h2, h6 = h / 2, h / 6
    h_nJ = h * nJ
    continuous = sc["mode"] == "continuous"
    th, om = sc["initial"]["theta"], sc["initial"]["omega"]
    z, ph = 0.0, sc["initial"]["phihat"]
    isfinite = math.isfinite
    es, us = [], []

    def upd(x, a, b, c, d):
        """RK4 combination; --reassociate moves h/6 (docs/model.md §9.3)."""
        if reassociate:
            return x + (h * (((a + 2 * b) + 2 * c) + d)) / 6
        return x + h6 * (((a + 2 * b) + 2 * c) + d)

    try:
        for k in range(N + 1):
            if not (isfinite(th) and isfinite(om)) or abs(th) > 1000:
                return None
            t = k * h                          # t_k = k*h, never accumulated
            u, s, e, sg = law(th, om, z, ph, t)
            es.append(e)
            us.append(u)
            if k == N:
                break
            ta = t + h2                        # stage times t_k + h/2 and t_k + h
            tb = t + h
            pa, pm, pb = dist(t), dist(ta), dist(tb)
            if not continuous:
                # zoh: u held at u_k over the step; only (theta, omega) integrated.
                k1t, k1o = om, acc(th, om, u, pa)
                t2, o2 = th + h2 * k1t, om + h2 * k1o
                k2t, k2o = o2, acc(t2, o2, u, pm)
                t3, o3 = th + h2 * k2t, om + h2 * k2o
                k3t, k3o = o3, acc(t3, o3, u, pm)
                t4, o4 = th + h * k3t, om + h * k3o
                k4t, k4o = o4, acc(t4, o4, u, pb)
                th, om = upd(th, k1t, k2t, k3t, k4t), upd(om, k1o, k2o, k3o, k4o)
                z = z + h * sg                 # z_{k+1} = z_k + h*sgn(s_k)
                ph = ph - h_nJ * s             # phihat_{k+1} = phihat_k - (h*(n/J))*s_k
            else:
                # continuous: RK4 on (theta, omega, z, phihat), u recomputed (and clipped)
                # at every stage from that stage's state and time.
                k1t, k1o, k1z, k1p = om, acc(th, om, u, pa), sg, neg_nJ * s
                t2, o2, z2, p2 = th + h2 * k1t, om + h2 * k1o, z + h2 * k1z, ph + h2 * k1p
                u2, s2, _, sg2 = law(t2, o2, z2, p2, ta)
                k2t, k2o, k2z, k2p = o2, acc(t2, o2, u2, pm), sg2, neg_nJ * s2
                t3, o3, z3, p3 = th + h2 * k2t, om + h2 * k2o, z + h2 * k2z, ph + h2 * k2p
                u3, s3, _, sg3 = law(t3, o3, z3, p3, ta)
                k3t, k3o, k3z, k3p = o3, acc(t3, o3, u3, pm), sg3, neg_nJ * s3
                t4, o4, z4, p4 = th + h * k3t, om + h * k3o, z + h * k3z, ph + h * k3p
                u4, s4, _, sg4 = law(t4, o4, z4, p4, tb)
                k4t, k4o, k4z, k4p = o4, acc(t4, o4, u4, pb), sg4, neg_nJ * s4
                th, om, z, ph = (upd(th, k1t, k2t, k3t, k4t), upd(om, k1o, k2o, k3o, k4o),
                                 upd(z, k1z, k2z, k3z, k4z), upd(ph, k1p, k2p, k3p, k4p))
    except (ValueError, OverflowError):
        # math.sin(inf) raises in Python where C gives NaN; a non-finite stage state always
        # makes the next sample non-finite, so this is the same divergence verdict.
        return None
    return es, us


# --------------------------------------------------------------------------- metrics
def metrics(sc, es, us):
    """docs/model.md §7, over samples k = 0..N."""
    h = sc["dt"]
    N = len(es) - 1
    ts = [k * h for k in range(N + 1)]

    def trap(y):
        acc = 0.0
        for k in range(N):
            acc = acc + (h * (y[k] + y[k + 1])) / 2
        return acc

    ae = [abs(e) for e in es]
    e2 = [e * e for e in es]
    m = {
        "itae": trap([t * a for t, a in zip(ts, ae)]),
        "iae": trap(ae),
        "ise": trap(e2),
        "itse": trap([t * q for t, q in zip(ts, e2)]),   # model: t*e^2 read as t*(e*e)
    }
    acc = 0.0
    for q in e2:
        acc = acc + q
    m["rmse"] = math.sqrt(acc / (N + 1))
    thr = (sc["horizon"] - 0.5) - 1e-9
    acc, cnt = 0.0, 0
    for t, a in zip(ts, ae):
        if t >= thr:
            acc = acc + a
            cnt += 1
    m["steady_state_error_deg"] = (acc / cnt) * RAD2DEG
    ref = sc["reference"]
    m["settling_time"] = m["overshoot_pct"] = None
    if ref["kind"] == "step":
        R = float(ref["value"])
        delta = R - sc["initial"]["theta"]
        if delta != 0:
            band = 0.02 * abs(delta)
            kstar = None
            for k in range(N, -1, -1):
                if ae[k] > band:
                    kstar = k
                    break
            if kstar is None:
                m["settling_time"] = 0.0
            elif kstar < N:
                m["settling_time"] = (kstar + 1) * h     # t_{k*+1}
            # k* == N: never settled -> null
            sd = 1.0 if delta > 0 else -1.0
            # theta_k - theta_d == -(theta_d - theta_k) == -e_k bit for bit (IEEE rounding of
            # a subtraction is symmetric), so e_k is reused.
            mx = max(sd * (-e) for e in es)
            m["overshoot_pct"] = (100 * max(0.0, mx)) / abs(delta)
    acc = 0.0
    for k in range(N):
        acc = acc + abs(us[k + 1] - us[k])
    m["chattering"] = acc
    acc = 0.0
    for u in us:
        acc = acc + h * (u * u)
    m["control_energy"] = acc
    m["peak_u"] = max(abs(u) for u in us)
    return {name: m[name] for name in METRIC_NAMES}


def weighted(cost_w, m):
    """Sum weight*metric in the JSON's key order, starting from 0.0."""
    acc = 0.0
    for name, w in cost_w.items():
        v = m[name]
        # model gap: overshoot_pct is null when Delta = 0; we count it as 0 then.
        acc = acc + float(w) * (0.0 if v is None else v)
    return acc


def evaluate(sc, controller, gains, reassociate=False, cost_only=False):
    """Scenario evaluation: {"cost", "diverged", "metrics"} as `simulate --json` reports."""
    gains = [float(g) for g in gains]
    variants = sc["plant_variants"]
    nominal = None
    costs = []
    diverged = False
    for f in (variants or [None]):
        r = rollout(sc, controller, gains, f, reassociate)
        if r is None:
            diverged = True
            break                         # any diverged variant: the scenario is diverged
        mv = metrics(sc, *r)
        if not variants:
            nominal = mv
        costs.append(weighted(sc["cost"], mv))
    cost = None
    if not diverged:
        if sc["aggregate"] == "max":
            cost = max(costs)
        else:
            acc = 0.0
            for c in costs:
                acc = acc + c
            cost = acc / len(costs)
    if not cost_only and variants:
        r = rollout(sc, controller, gains, None, reassociate)
        nominal = None if r is None else metrics(sc, *r)
    # model: "diverged" is the scenario's flag (any simulated plant); with variants the nominal
    # plant can diverge on its own, which only nulls the metrics.
    return {"cost": cost, "diverged": diverged, "metrics": None if cost_only else nominal}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--controller", required=True, choices=sorted(GAIN_NAMES))
    ap.add_argument("--gains", required=True)
    ap.add_argument("--scenario", required=True)
    ap.add_argument("--mode", choices=("zoh", "continuous"))
    ap.add_argument("--reassociate", action="store_true")
    a = ap.parse_args(argv)
    gains = [float(x) for x in a.gains.split(",")]
    if len(gains) != len(GAIN_NAMES[a.controller]):
        ap.error("--gains: %s takes %d gains" % (a.controller, len(GAIN_NAMES[a.controller])))
    sc = load_scenario(a.scenario, a.mode)
    r = evaluate(sc, a.controller, gains, a.reassociate)
    out = {"controller": a.controller, "gains": gains, "scenario": sc["name"]}
    out.update(r)
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
