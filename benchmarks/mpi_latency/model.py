#!/usr/bin/env python3
"""The README's per-batch model beside benchmarks/mpi_latency/measured.csv.

T(N, L) = W/N + 2 (L + L0) + (N - 1) o   for N >= 2 ranks (W for one rank), where W is one rank's
time for the whole batch (measured, N = 1), L the emulated one-way latency, L0 the transport's
own one-way latency and o rank 0's cost per extra rank. L0 and o come from the one-step batches
at L = 0 only (N = 2 and the largest N; N = 2 alone if that fit goes negative, as on a loaded
machine); every other point is a prediction. Writes model.csv
(mode,latency_us,ranks,model_us) and prints the parameters and each point's error.
"""
import csv
import sys
from pathlib import Path

here = Path(__file__).resolve().parent
rows = list(csv.DictReader(open(here / "measured.csv")))
t = {(r["mode"], int(r["ranks"]), float(r["latency_us"])): float(r["batch_us"]) for r in rows}
ranks = sorted({int(r["ranks"]) for r in rows})
lats = sorted({float(r["latency_us"]) for r in rows})
big = max(ranks)
if big < 3:
    sys.exit("model.py: need one-step points at N = 2 and some N >= 3")

w = {m: t[(m, 1, 0.0)] for m in ("full", "one_step")}
d2 = t[("one_step", 2, 0.0)] - w["one_step"] / 2
dm = t[("one_step", big, 0.0)] - w["one_step"] / big
o = (dm - d2) / (big - 2)
l0 = (d2 - o) / 2
# On a loaded machine the fit can come out negative, which no link has: a negative term is set
# to zero and the other taken from the N = 2 point alone (2 L0 + o = d2), and that is said.
if o < 0 or l0 < 0:
    print(f"fit gave L0 = {l0:.1f} us, o = {o:.1f} us: the negative one set to 0 (noise)")
    if o < 0:
        o, l0 = 0.0, d2 / 2
    else:
        l0, o = 0.0, d2
print(f"W = {w['full']:.1f} us (full batch, 1 rank), {w['one_step']:.1f} us (one-step)")
print(f"L0 = {l0:.1f} us one way, o = {o:.1f} us per extra rank (from one-step, L = 0)")


def model(mode, n, lat):
    if n == 1:
        return w[mode]
    return w[mode] / n + 2 * (lat + l0) + (n - 1) * o


with open(here / "model.csv", "w", newline="") as f:
    out = csv.writer(f)
    out.writerow(["mode", "latency_us", "ranks", "model_us"])
    for mode in ("full", "one_step"):
        for lat in lats:
            for n in range(1, big + 1):
                out.writerow([mode, lat, n, f"{model(mode, n, lat):.2f}"])
print("mode      N  L[us]  measured  model  error")
for (mode, n, lat), v in sorted(t.items()):
    m = model(mode, n, lat)
    print(f"{mode:8s} {n:2d} {lat:6.0f} {v:9.1f} {m:7.1f} {100 * (v - m) / m:+6.1f}%")
