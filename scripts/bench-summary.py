#!/usr/bin/env python3
"""Prints every criterion result under target/criterion as a Markdown table (median and
95% interval of the median), and the ratios BENCHMARKS.md quotes, all from the same run."""
import json
import os
import sys

root = sys.argv[1] if len(sys.argv) > 1 else "target/criterion"
rows = {}
for d, _, files in os.walk(root):
    if os.path.basename(d) == "new" and "estimates.json" in files:
        with open(os.path.join(d, "estimates.json")) as f:
            e = json.load(f)["median"]
        bench_id = os.path.relpath(os.path.dirname(d), root)
        rows[bench_id] = (e["point_estimate"], e["confidence_interval"]["lower_bound"],
                          e["confidence_interval"]["upper_bound"])


def fmt(ns):
    for unit, scale in (("s", 1e9), ("ms", 1e6), ("µs", 1e3)):
        if ns >= scale:
            return f"{ns / scale:.3g} {unit}"
    return f"{ns:.3g} ns"


print("| bench | median | 95% CI of median |")
print("| --- | --: | --: |")
for k in sorted(rows):
    m, lo, hi = rows[k]
    print(f"| {k} | {fmt(m)} | {fmt(lo)} – {fmt(hi)} |")


def ratio(a, b, label):
    if a in rows and b in rows:
        print(f"| {label} | {rows[a][0] / rows[b][0]:.2f} |")


print()
print("| ratio | value |")
print("| --- | --: |")
ratio("rhs/generated_rhs", "rhs/hand_rhs", "generated rhs / hand-written rhs")
ratio("rhs/generated_accelerations", "rhs/hand_accelerations",
      "generated accelerations / hand-written accelerations")
ratio("rhs/interpreter_evaluate", "rhs/generated_rhs", "interpreter / generated rhs")
ratio("rhs/interpreter_evaluate", "rhs/generated_accelerations",
      "interpreter / generated accelerations")
ratio("simulate/RKF45/1e-8", "simulate/Rkf45_hand_1e-8", "RKF45 1e-8: generated / hand model")
prev = None
for r in (1, 2, 3, 4, 8, 16, 32):
    k = f"generate/{r}"
    if prev and k in rows:
        ratio(k, prev, f"generate r={r} / r={prev.split('/')[-1]}")
    prev = k if k in rows else prev
