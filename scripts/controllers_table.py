#!/usr/bin/env python3
"""The README's 'Comparing controllers' table from a `compare` run of benchmarks/suites/controllers.json.

For every problem (scenario/controller) of runs.csv: the median, 10th and 90th percentile of the
final cost over the seeds, and the metrics of the median run's gains (`simulate --json`, the
scenario's nominal plant). Usage:

    python3 scripts/controllers_table.py --runs out/controllers/runs.csv --simulate build/bin/simulate
"""
import argparse
import csv
import json
import statistics
import subprocess


def percentile(sorted_xs, p):
    # Linear interpolation between closest ranks (numpy's default), p in [0, 100].
    k = (len(sorted_xs) - 1) * p / 100.0
    lo = int(k)
    hi = min(lo + 1, len(sorted_xs) - 1)
    return sorted_xs[lo] + (sorted_xs[hi] - sorted_xs[lo]) * (k - lo)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", required=True)
    ap.add_argument("--simulate", required=True)
    a = ap.parse_args()
    problems = {}
    with open(a.runs, newline="") as f:
        for row in csv.DictReader(f):
            if row["best_cost"] == "":
                continue
            problems.setdefault(row["problem"], []).append(row)
    print("| scenario | controller | median cost (10-90 %) | median run's gains | ITAE | chattering (V/s) | control energy (V²·s) | peak u (V) | overshoot (%) | settling (s) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for pid, rows in problems.items():
        rows.sort(key=lambda r: float(r["best_cost"]))
        costs = [float(r["best_cost"]) for r in rows]
        med = rows[(len(rows) - 1) // 2]  # the lower median: a run that exists
        scenario, controller = pid.split("/", 1)
        gains = med["best_gains"].split()
        out = subprocess.run([a.simulate, "--controller", controller, "--gains", ",".join(gains),
                              "--scenario", scenario, "--json"], check=True, capture_output=True, text=True)
        m = json.loads(out.stdout)["metrics"]
        st = m["settling_time"]
        print(f"| {scenario} | `{controller}` | {statistics.median(costs):.4g} ({percentile(costs, 10):.4g}-{percentile(costs, 90):.4g}) "
              f"| {', '.join(f'{float(g):.4g}' for g in gains)} | {m['itae']:.4g} | {m['chattering']:.4g} | {m['control_energy']:.4g} "
              f"| {m['peak_u']:.3g} | {m['overshoot_pct']:.3g} | {'—' if st is None else f'{st:.3g}'} |")


if __name__ == "__main__":
    main()
