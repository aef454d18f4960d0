#!/usr/bin/env python3
"""Growth of the envelope of a particle's height oscillation (issue 10).

Method: from history.csv (time_ms, y_um) of one body, split the record at
the crossings of the centreline y_c (H/2, default 5 um); the peak of each
half-cycle is max |y - y_c| between two crossings (the last, unfinished
half-cycle is left out; so are half-cycles under 1e-3 um, which are
rounding wiggles of a settled particle); with --refine the peak is the vertex of
the parabola through the largest sample and its two neighbours; with
--sample-ms only the rows at multiples of that time are used (runs written
at 0.05 and 0.1 ms are then compared on the same samples: at the 1e-5 um
level the peaks' sampling error is otherwise the whole difference). Fit a straight line A(t) = A0 + s t to the amplitudes over
[t0, t1] (least squares). The envelope growth over the window is
s (t1 - t0) (um). Also printed: the first and last peak amplitudes, and
the exponential rate sigma (1/ms) of a least-squares fit ln A = c + sigma t
(negative: the oscillation decays; e-folding time -1/sigma).

With three runs at dt, dt/2, dt/4 (--order), the observed order is
p = log2((g1 - g2) / (g2 - g3)) and the Richardson limit g3 + (g3 - g2) / (2^p - 1).

Usage: scripts/i10_envelope.py [--t0 0 --t1 60 --yc 5 --body particle0 --digits 4 --refine --sample-ms 0.1] DIR [DIR ...] [--order]
"""
import argparse
import csv
import math
import os


def load(d, body, sample_ms=None):
    path = os.path.join(d, "history.csv") if os.path.isdir(d) else d
    t, y, a = [], [], []
    seen = set()
    with open(path) as f:
        for r in csv.DictReader(f):
            if r.get("body", body) != body:
                continue
            if sample_ms:
                # Keep the first row of each multiple of sample_ms (a row is
                # written at the first step past its output time).
                q = float(r["time_ms"]) / sample_ms
                k = round(q)
                if abs(q - k) > 0.1 or k in seen:
                    continue
                seen.add(k)
            t.append(float(r["time_ms"]))
            y.append(float(r["y_um"]))
            a.append(float(r["angle_deg"]))
    return t, y, a


def refined(t, y, yc, k):
    """The vertex of the parabola through samples k-1, k, k+1 of |y - yc|
    (equal spacing assumed; the sample itself where that fails)."""
    if k < 1 or k + 1 >= len(y):
        return t[k], abs(y[k] - yc)
    a0, a1, a2 = (abs(y[j] - yc) for j in (k - 1, k, k + 1))
    den = a0 - 2.0 * a1 + a2
    if den >= 0.0:
        return t[k], a1
    s = 0.5 * (a0 - a2) / den
    if abs(s) > 1.0:
        return t[k], a1
    return t[k] + s * (t[k + 1] - t[k]), a1 - 0.25 * (a0 - a2) * s


def peaks(t, y, yc, t0, t1, refine=False):
    out = []
    best = None
    for k in range(1, len(y)):
        if not (t0 <= t[k] <= t1):
            continue
        if (y[k - 1] - yc) * (y[k] - yc) < 0:
            if best is not None and best[1] > 1e-3:
                out.append(refined(t, y, yc, best[2])[:2] if refine else best[:2])
            best = None
            continue
        a = abs(y[k] - yc)
        if best is None or a > best[1]:
            best = (t[k], a, k)
    return out


def growth(t, y, yc, t0, t1, refine=False):
    p = peaks(t, y, yc, t0, t1, refine)
    if len(p) < 2:
        return None, p
    n = len(p)
    mt = sum(q[0] for q in p) / n
    ma = sum(q[1] for q in p) / n
    sxx = sum((q[0] - mt) ** 2 for q in p)
    sxy = sum((q[0] - mt) * (q[1] - ma) for q in p)
    s = sxy / sxx
    return s * (t1 - t0), p


def rate(p):
    if len(p) < 2:
        return None
    n = len(p)
    mt = sum(q[0] for q in p) / n
    ml = sum(math.log(q[1]) for q in p) / n
    sxx = sum((q[0] - mt) ** 2 for q in p)
    return sum((q[0] - mt) * (math.log(q[1]) - ml) for q in p) / sxx


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--t0", type=float, default=0.0)
    ap.add_argument("--t1", type=float, default=60.0)
    ap.add_argument("--yc", type=float, default=5.0)
    ap.add_argument("--body", default="particle0")
    ap.add_argument("--order", action="store_true")
    ap.add_argument("--refine", action="store_true",
                    help="each peak from the parabola through its sample and the two neighbours "
                         "(the sampled maximum is low by up to about A (pi dt_out / T)^2 / 2)")
    ap.add_argument("--sample-ms", type=float, default=None,
                    help="use only the rows at multiples of this (ms), so that runs written at "
                         "different cadences are sampled alike (the peaks' sampling error cancels)")
    ap.add_argument("--digits", type=int, default=4,
                    help="decimals of the amplitudes, growth and limit (history.csv has 6 in um)")
    a = ap.parse_args()
    nd = max(1, min(a.digits, 6))
    gs = []
    print("| run | reached (ms) | peaks | first / last peak amplitude (um) | envelope growth over the window (um) | rate sigma (1/ms) | height range (um) | angle range (deg) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for d in a.dirs:
        t, y, ang = load(d, a.body, a.sample_ms)
        t1 = min(a.t1, t[-1])
        g, p = growth(t, y, a.yc, a.t0, t1, a.refine)
        gs.append(g)
        sel = [k for k in range(len(t)) if a.t0 <= t[k] <= t1]
        yr = (min(y[k] for k in sel), max(y[k] for k in sel))
        ar = (min(ang[k] for k in sel), max(ang[k] for k in sel))
        fl = f"{p[0][1]:.{nd}f} / {p[-1][1]:.{nd}f}" if p else "-"
        gtxt = f"{g:+.{nd}f}" if g is not None else "-"
        r = rate(p)
        rtxt = f"{r:+.4f}" if r is not None else "-"
        print(f"| {os.path.basename(os.path.normpath(d))} | {t[-1]:.1f} | {len(p)} | {fl} | {gtxt} | {rtxt} | {yr[0]:.4f}-{yr[1]:.4f} | {ar[0]:.1f}-{ar[1]:.1f} |")
    if a.order and len(gs) == 3 and None not in gs:
        g1, g2, g3 = gs
        if (g2 - g3) != 0 and (g1 - g2) / (g2 - g3) > 1:
            p = math.log2((g1 - g2) / (g2 - g3))
            lim = g3 + (g3 - g2) / (2 ** p - 1)
            print(f"\nobserved order p = {p:.2f}, Richardson limit {lim:+.{nd}f} um")
        else:
            print(f"\nno convergence read (the differences do not shrink monotonically): "
                  f"{g1 - g2:+.{nd}e}, {g2 - g3:+.{nd}e}")


if __name__ == "__main__":
    main()
