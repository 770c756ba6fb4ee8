#!/usr/bin/env python3
"""compare_estimates.py LIVE.csv OFFLINE.csv: twin-observer's --out against twinctl estimate's,
row by row and column by column (the same header, the same rows; every value within 1e-9 of
its scale, NaN where the other is NaN). Exit 1 on the first kind of difference, with where."""
import csv
import math
import sys

live = list(csv.reader(open(sys.argv[1])))
off = list(csv.reader(open(sys.argv[2])))
if live[0] != off[0]:
    sys.exit("headers differ")
print(f"rows: live {len(live) - 1}, offline {len(off) - 1}")
if len(live) != len(off):
    sys.exit("row counts differ")
worst, where = 0.0, ""
for r, (a, b) in enumerate(zip(live[1:], off[1:]), 1):
    if a[0] != b[0]:
        sys.exit(f"row {r}: t {a[0]} against {b[0]}")
    for h, x, y in zip(live[0][1:], a[1:], b[1:]):
        x, y = float(x), float(y)
        if math.isnan(x) and math.isnan(y):
            continue
        d = abs(x - y) / max(1.0, abs(y))
        if not d <= worst:
            worst, where = d, f"row {r} column {h}: {x} against {y}"
print(f"largest difference {worst:.3g} ({where})")
sys.exit(0 if worst <= 1e-9 else 1)
