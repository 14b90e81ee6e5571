"""The Python module's per-evaluation overhead against the C++ call (README "Python").

Times CostEngine.evaluate on a 30-vector stsmc batch on one thread through pendulum_tuner, on
paper-nominal cut to 10 steps (where the call's own cost shows) and on the whole 5000 steps,
and runs rollout_bench's BM_EngineBatch30 (the same batches in C++) in the same session for the
ratio. The machine's load moves both alike; quote ratios, not times.

usage: PYTHONPATH=build/python python3 benchmarks/python_overhead.py build/bin/rollout_bench
"""
import json
import os
import subprocess
import sys
import timeit

import numpy as np

import pendulum_tuner as pt

HERE = os.path.dirname(os.path.abspath(__file__))


def scenario(steps):
    with open(os.path.join(HERE, "..", "data", "scenarios", "paper-nominal.json")) as f:
        d = json.load(f)
    d["horizon"] = steps * d["dt"]
    return d


def batch():
    c = next(c for c in pt.list_controllers() if c["name"] == "stsmc")
    lo, hi = np.array(c["lower"]), np.array(c["upper"])
    return np.array([lo + (hi - lo) * (i + 0.5) / 30.0 for i in range(30)])


def python_us(steps):
    engine = pt.CostEngine("stsmc", scenario(steps), threads=1)
    X = batch()
    number = 2000 if steps < 100 else 20
    runs = sorted(timeit.repeat(lambda: engine.evaluate(X), number=number, repeat=5))
    return runs[2] / number * 1e6  # the median, as Google Benchmark's aggregate


def cpp_us(bench):
    out = subprocess.run([bench, "--benchmark_filter=BM_EngineBatch30",
                          "--benchmark_format=json", "--benchmark_repetitions=5",
                          "--benchmark_report_aggregates_only=true"],
                         capture_output=True, text=True, check=True).stdout
    res = {}
    for b in json.loads(out)["benchmarks"]:
        if b.get("aggregate_name") == "median":
            steps = int(b["run_name"].split("/")[1])
            scale = {"us": 1.0, "ms": 1e3, "ns": 1e-3}[b["time_unit"]]
            res[steps] = b["real_time"] * scale
    return res


def main():
    cpp = cpp_us(sys.argv[1])
    for steps in (10, 5000):
        py = python_us(steps)
        print(f"{steps:5d} steps: C++ {cpp[steps]:9.2f} us/batch, Python {py:9.2f} us/batch, "
              f"ratio {py / cpp[steps]:.3f}, overhead {(py - cpp[steps]) / 30 * 1e3:.0f} ns "
              f"per evaluation")


if __name__ == "__main__":
    main()
