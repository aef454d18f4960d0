#!/usr/bin/env python3
"""Largest differences of two cells' histories (`history.csv`) over a window.

At the reference's output times within [--from-ms, --to-ms] (the other
history linearly interpolated to them: its output times need not be the
same when its dt does not divide the output interval), prints the largest |d angle| (deg) and |d y| and |d x|
(um) of the first body, and where they occur. Usage:
    compare_histories.py REFERENCE.csv OTHER.csv [--to-ms 2]
"""
import argparse
import csv


def read(path):
    out = {}
    body = None
    with open(path) as f:
        for r in csv.DictReader(f):
            body = body or r["body"]
            if r["body"] == body:
                out[round(float(r["time_ms"]), 6)] = (
                    float(r["x_um"]),
                    float(r["y_um"]),
                    float(r["angle_deg"]),
                )
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("reference")
    p.add_argument("other")
    p.add_argument("--from-ms", type=float, default=0.0)
    p.add_argument("--to-ms", type=float, default=2.0)
    a = p.parse_args()
    r, o = read(a.reference), read(a.other)
    ot = sorted(o)

    def interp(t):
        import bisect

        j = bisect.bisect_left(ot, t)
        if j < len(ot) and abs(ot[j] - t) < 1e-9:
            return o[ot[j]]
        if j == 0 or j == len(ot):
            return None
        t0, t1 = ot[j - 1], ot[j]
        w = (t - t0) / (t1 - t0)
        return tuple((1 - w) * p + w * q for p, q in zip(o[t0], o[t1]))

    o = {t: interp(t) for t in r}
    o = {t: v for t, v in o.items() if v is not None}
    ts = sorted(t for t in r if t in o and a.from_ms <= t <= a.to_ms)
    best = {"x": (0, 0), "y": (0, 0), "angle": (0, 0)}
    for t in ts:
        for i, k in enumerate(["x", "y", "angle"]):
            d = abs(r[t][i] - o[t][i])
            if d > best[k][0]:
                best[k] = (d, t)
    print(
        f"{a.other} vs {a.reference} over {len(ts)} times: "
        f"max |d angle| {best['angle'][0]:.3f} deg at {best['angle'][1]} ms, "
        f"max |d y| {best['y'][0]:.4f} um at {best['y'][1]} ms, "
        f"max |d x| {best['x'][0]:.4f} um at {best['x'][1]} ms"
    )


if __name__ == "__main__":
    main()
