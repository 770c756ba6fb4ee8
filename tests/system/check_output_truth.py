#!/usr/bin/env python3
"""The twin's named outputs (tire forces and slips, spring travel) against the simulated
truth: an estimate CSV (twinctl estimate / twin-observer --out: out:<name>, out:<name>.std)
against truth.csv of twinctl observer-session (truth.out.<name>), on the rows at or after
--after seconds. Each named output must be in the estimate, and within --sigmas of its
standard deviation of the truth on at least --fraction of the rows; prints the RMSE, the
mean standard deviation and the fraction per output. Exit 1 naming the failures."""
import argparse
import csv
import math
import sys


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("estimate")
    ap.add_argument("truth")
    ap.add_argument("outputs", nargs="+")
    ap.add_argument("--after", type=float, default=0.5)
    ap.add_argument("--sigmas", type=float, default=3.0)
    ap.add_argument("--fraction", type=float, default=0.95)
    a = ap.parse_args()
    with open(a.truth, newline="") as f:
        truth = {round(float(r["t"]), 6): r for r in csv.DictReader(f)}
    with open(a.estimate, newline="") as f:
        rows = [r for r in csv.DictReader(f) if float(r["t"]) >= a.after]
    if not rows:
        sys.exit(f"{a.estimate}: no rows at or after t = {a.after} s")
    failed = []
    for name in a.outputs:
        col, std_col, truth_col = "out:" + name, "out:" + name + ".std", "truth.out." + name
        if col not in rows[0] or std_col not in rows[0]:
            failed.append(f"{name}: not among the estimate's columns")
            continue
        n = inside = 0
        err2 = std_sum = 0.0
        for r in rows:
            x = truth.get(round(float(r["t"]), 6))
            if x is None:
                continue
            if truth_col not in x:
                sys.exit(f"{a.truth}: no column {truth_col}")
            d = float(r[col]) - float(x[truth_col])
            s = float(r[std_col])
            n += 1
            err2 += d * d
            std_sum += s
            inside += abs(d) <= a.sigmas * s
        if n == 0:
            failed.append(f"{name}: no row at a truth instant")
            continue
        frac = inside / n
        print(f"{name}: rmse {math.sqrt(err2 / n):.4g}, mean std {std_sum / n:.4g}, within {a.sigmas:g} std {frac:.3f} of {n} rows")
        if frac < a.fraction:
            failed.append(f"{name}: within {a.sigmas:g} std on {frac:.3f} of the rows (want >= {a.fraction})")
    for f in failed:
        print("FAIL " + f, file=sys.stderr)
    sys.exit(1 if failed else 0)


main()
