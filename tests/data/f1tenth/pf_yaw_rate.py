#!/usr/bin/env python3
"""The particle filter's yaw rate, the reference the twin's yaw rate is compared with.

The PF pose (pfPoseData.csv, ~39 Hz) carries the heading as a planar quaternion; its rate is
the slope of the unwrapped heading by least squares over a centred window (default
+-0.1 s, about 8 samples), which keeps the PF's heading jitter (~0.5 deg) from turning into
~0.2 rad/s of noise, as a two-sample difference would (and flattens the yaw rate above
~2 Hz). Writes source_time_ns (ns, the session's clock, as twinctl estimate's column) and
pf_yaw_rate (rad/s, CCW +) for `twinctl validate --measured FILE --measured-unit rad/s`.

  tests/data/f1tenth/pf_yaw_rate.py tests/data/f1tenth/DS1/pfPoseData.csv /tmp/DS1_pf_yaw_rate.csv
"""
import csv
import math
import sys


def main(argv):
    if len(argv) not in (3, 4):
        sys.exit(__doc__)
    half = float(argv[3]) if len(argv) == 4 else 0.1
    t, yaw = [], []
    with open(argv[1], newline="") as f:
        for line, row in enumerate(csv.DictReader(f), start=2):
            try:
                tn = int(row["s"]) * 1_000_000_000 + int(row["ns"])
                qz, qw = float(row["q.z"]), float(row["q.w"])
            except (KeyError, ValueError) as e:
                sys.exit(f"{argv[1]}:{line}: {e}")
            if t and tn <= t[-1]:
                sys.exit(f"{argv[1]}:{line}: time does not increase")
            psi = 2.0 * math.atan2(qz, qw)  # planar: q.x = q.y = 0
            if yaw:  # unwrapped
                psi += 2.0 * math.pi * round((yaw[-1] - psi) / (2.0 * math.pi))
            t.append(tn)
            yaw.append(psi)
    with open(argv[2], "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["source_time_ns", "pf_yaw_rate"])
        lo = 0
        for i, ti in enumerate(t):
            while t[lo] < ti - half * 1e9:
                lo += 1
            hi = i
            while hi + 1 < len(t) and t[hi + 1] <= ti + half * 1e9:
                hi += 1
            if hi - lo < 2 or t[lo] > ti - 0.5 * half * 1e9 or t[hi] < ti + 0.5 * half * 1e9:
                continue  # (the ends, and gaps: no centred window)
            xs = [(t[k] - ti) * 1e-9 for k in range(lo, hi + 1)]
            ys = yaw[lo:hi + 1]
            mx, my = sum(xs) / len(xs), sum(ys) / len(ys)
            sxx = sum((x - mx) ** 2 for x in xs)
            slope = sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx
            w.writerow([ti, f"{slope:.6f}"])


if __name__ == "__main__":
    main(sys.argv)
