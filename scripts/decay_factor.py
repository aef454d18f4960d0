#!/usr/bin/env python3
"""Decay factor per half-cycle of a cell's inclination oscillation.

Reads one or more `history.csv` files (columns `time_ms`, `angle_deg`; the
first body when there are several) and, over a time window (default 1-12 ms):

1. finds the extrema of the inclination: interior samples that are strictly
   larger (smaller) than both neighbours, each refined by the parabola
   through it and its two neighbours;
2. drops extrema that do not alternate max/min (a plateau or noise at the
   output resolution: of two successive maxima the larger is kept, of two
   minima the smaller);
   then drops wiggles: a pair of successive extrema closer than 10 % of the
   median swing (a ripple on the slope, not a turn of the oscillation);
3. half-amplitudes A_k = |theta_{k+1} - theta_k| / 2 of successive extrema
   (a slow drift of the mean cancels to first order);
4. factor = geometric mean of the successive ratios A_{k+1}/A_k
   = (A_last / A_first)^(1/(K-1)) over the K half-amplitudes.

Prints one line per file: the factor, the number of extrema, the first and
last half-amplitudes and the extrema times. With --json, a JSON object.
"""
import argparse
import csv
import json
import math
import sys


def read(path):
    t, a = [], []
    body = None
    with open(path) as f:
        for row in csv.DictReader(f):
            if body is None:
                body = row.get("body")
            if row.get("body") != body:
                continue
            t.append(float(row["time_ms"]))
            x = float(row["angle_deg"])
            # A cell's inclination is written in (-90, 90]: make it
            # continuous modulo 180 deg, so that a cell swinging through
            # the vertical is not read as jumping (no effect otherwise).
            if a:
                x += 180.0 * round((a[-1] - x) / 180.0)
            a.append(x)
    return t, a


def extrema(t, a, t0, t1):
    out = []
    for i in range(1, len(a) - 1):
        if not (t0 <= t[i] <= t1):
            continue
        kind = None
        if a[i] > a[i - 1] and a[i] >= a[i + 1]:
            kind = 1
        elif a[i] < a[i - 1] and a[i] <= a[i + 1]:
            kind = -1
        if kind is None:
            continue
        # parabola through the three samples (uniform spacing assumed locally)
        h = t[i + 1] - t[i]
        den = a[i - 1] - 2 * a[i] + a[i + 1]
        if den != 0:
            s = 0.5 * (a[i - 1] - a[i + 1]) / den
            s = max(-1.0, min(1.0, s))
            tv = t[i] + s * h
            av = a[i] - 0.25 * (a[i - 1] - a[i + 1]) * s
        else:
            tv, av = t[i], a[i]
        if out and out[-1][0] == kind:
            # not alternating: keep the more extreme one
            if (kind == 1 and av > out[-1][2]) or (kind == -1 and av < out[-1][2]):
                out[-1] = (kind, tv, av)
            continue
        out.append((kind, tv, av))
    return out


def drop_wiggles(ex, frac=0.1):
    while len(ex) > 2:
        sw = sorted(abs(ex[k + 1][2] - ex[k][2]) for k in range(len(ex) - 1))
        med = sw[len(sw) // 2]
        k = min(range(len(ex) - 1), key=lambda k: abs(ex[k + 1][2] - ex[k][2]))
        if abs(ex[k + 1][2] - ex[k][2]) >= frac * med:
            break
        del ex[k : k + 2]
        # re-merge non-alternating neighbours
        out = []
        for e in ex:
            if out and out[-1][0] == e[0]:
                if (e[0] == 1 and e[2] > out[-1][2]) or (e[0] == -1 and e[2] < out[-1][2]):
                    out[-1] = e
                continue
            out.append(e)
        ex = out
    return ex


def factor(path, t0, t1):
    t, a = read(path)
    ex = drop_wiggles(extrema(t, a, t0, t1))
    amps = [abs(ex[k + 1][2] - ex[k][2]) / 2 for k in range(len(ex) - 1)]
    if len(amps) < 2:
        return {"file": path, "factor": None, "extrema": len(ex)}
    f = (amps[-1] / amps[0]) ** (1.0 / (len(amps) - 1))
    ratios = [amps[k + 1] / amps[k] for k in range(len(amps) - 1)]
    return {
        "file": path,
        "factor": f,
        "extrema": len(ex),
        "first_half_amplitude_deg": amps[0],
        "last_half_amplitude_deg": amps[-1],
        "min_ratio": min(ratios),
        "max_ratio": max(ratios),
        "extrema_ms": [round(e[1], 4) for e in ex],
    }


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("history", nargs="+")
    p.add_argument("--from-ms", type=float, default=1.0)
    p.add_argument("--to-ms", type=float, default=12.0)
    p.add_argument("--json", action="store_true")
    args = p.parse_args()
    rows = [factor(h, args.from_ms, args.to_ms) for h in args.history]
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    for r in rows:
        if r["factor"] is None:
            print(f"{r['file']}: too few extrema ({r['extrema']})")
            continue
        print(
            f"{r['file']}: factor {r['factor']:.4f} over {r['extrema']} extrema "
            f"(half-amplitude {r['first_half_amplitude_deg']:.3f} -> "
            f"{r['last_half_amplitude_deg']:.3f} deg; ratios {r['min_ratio']:.3f}..{r['max_ratio']:.3f})"
        )


if __name__ == "__main__":
    sys.exit(main())
