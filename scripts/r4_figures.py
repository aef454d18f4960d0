#!/usr/bin/env python3
"""Figures and numbers for the section-3.1 reruns (docs/runs/r4-*).

Usage:
    scripts/r4_figures.py [--runs docs/runs] [--figures docs/figures] [--json FILE] [--no-plots]

Reads docs/runs/r4-<preset>/ (the long runs at dt = 1.6667e-6 s) and, where
present, docs/runs/r4-half-<preset>/ (dt/2, 30 ms). For each preset it
computes, from history.csv (first body) and shapes.csv:

  * height (y_um) and inclination over the last 5 ms (mean, range) and the
    height range over the first 5 ms; the inclination is made continuous
    modulo 180 deg before any of this (history.csv wraps it into (-90, 90]);
  * the final outline's long/short axis and up-down asymmetry (as in
    analyse_runs.py); node 0's phase round the membrane relative to the long
    axis over the last 10 ms of snapshots, and the membrane rotation
    int(omega dt)/(2 pi) over the last 10 ms from angular_velocity_rad_s
    (node-averaged rotation rate, so it counts tank-treading);
  * the decay factor per half-cycle of the inclination (the extrema logic of
    decay_factor.py, applied to the continuous angle) and the period (twice
    the mean spacing of the extrema), over 1-30 ms and over 1 ms-end;
  * for a half-* run: the same over 1-30 ms and y, angle at 30 ms for both.

Writes (unless --no-plots) r4-center-history.png, r4-center-shapes.png,
r4-wide-history.png, r4-offcenter-history.png, r4-offcenter-shapes.png into
--figures. Needs matplotlib (use /usr/bin/python3 if `python3` lacks it).
"""
import argparse
import bisect
import csv
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import decay_factor  # noqa: E402  (extrema, drop_wiggles)
from analyse_runs import asymmetry, axes  # noqa: E402

CENTER = [
    "rbc-center-s0.481-kb0.1", "rbc-center-s0.481-kb1", "rbc-center-s0.9-kb1",
    "rbc-center-s0.9-kb0.1", "rbc-center-s0.481-kb10", "rbc-center-s0.9-kb10",
    "rbc-center-s0.481-kb100", "rbc-center-s0.9-kb100",
]
WIDE = ["rbc-wide-s0.481-kb100", "rbc-wide-s0.9-kb100"]
OFFCENTER = [
    "rbc-offcenter-s0.481-kb0.1", "rbc-offcenter-s0.9-kb0.1", "rbc-offcenter-s0.481-kb1",
    "rbc-offcenter-s0.9-kb1", "rbc-offcenter-s0.481-kb10", "rbc-offcenter-s0.9-kb10",
    "rbc-offcenter-s0.481-kb100", "rbc-offcenter-s0.9-kb100",
]


def load_history(d):
    cols = {}
    body = None
    with open(os.path.join(d, "history.csv")) as f:
        for r in csv.DictReader(f):
            body = body or r["body"]
            if r["body"] != body:
                continue
            for k in ("time_ms", "x_um", "y_um", "angle_deg", "area_um2", "angular_velocity_rad_s"):
                cols.setdefault(k, []).append(float(r[k]))
    a = cols["angle_deg"]
    for i in range(1, len(a)):
        while a[i] - a[i - 1] > 90.0:
            a[i] -= 180.0
        while a[i] - a[i - 1] < -90.0:
            a[i] += 180.0
    return cols


def load_shapes(d):
    shapes = {}
    with open(os.path.join(d, "shapes.csv")) as f:
        body = None
        for r in csv.DictReader(f):
            body = body or r["body"]
            if r["body"] == body:
                shapes.setdefault(float(r["time_ms"]), []).append((float(r["x_um"]), float(r["y_um"])))
    return shapes


def window(t, v, t0, t1):
    return [vi for ti, vi in zip(t, v) if t0 - 1e-9 <= ti <= t1 + 1e-9]


def interp(t, v, tq):
    i = bisect.bisect_left(t, tq)
    if i <= 0:
        return v[0]
    if i >= len(t):
        return v[-1]
    w = (tq - t[i - 1]) / (t[i] - t[i - 1])
    return v[i - 1] + w * (v[i] - v[i - 1])


def fold(a):
    """An axis angle into (-90, 90]."""
    a = math.fmod(a, 180.0)
    if a > 90.0:
        a -= 180.0
    if a <= -90.0:
        a += 180.0
    return a


def decay(t, a, t0, t1):
    ex = decay_factor.drop_wiggles(decay_factor.extrema(t, a, t0, t1))
    amps = [abs(ex[k + 1][2] - ex[k][2]) / 2 for k in range(len(ex) - 1)]
    out = {"extrema": len(ex), "window_ms": [t0, t1]}
    if len(amps) >= 2:
        out["factor"] = (amps[-1] / amps[0]) ** (1.0 / (len(amps) - 1))
        out["first_half_amp_deg"] = amps[0]
        out["last_half_amp_deg"] = amps[-1]
    else:
        out["factor"] = None
    if len(ex) >= 2:
        out["period_ms"] = 2 * (ex[-1][1] - ex[0][1]) / (len(ex) - 1)
        out["first_extremum_ms"] = ex[0][1]
        out["last_extremum_ms"] = ex[-1][1]
    return out


def node0_phase(pts):
    """Angle (deg) of node 0 about the centroid, relative to the outline's long axis."""
    cx = sum(p[0] for p in pts) / len(pts)
    cy = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - cx) ** 2 for p in pts)
    syy = sum((p[1] - cy) ** 2 for p in pts)
    sxy = sum((p[0] - cx) * (p[1] - cy) for p in pts)
    th = 0.5 * math.atan2(2 * sxy, sxx - syy)
    ph = math.atan2(pts[0][1] - cy, pts[0][0] - cx)
    return math.degrees(ph - th)


def summarise(d):
    h = load_history(d)
    t, y, a = h["time_ms"], h["y_um"], h["angle_deg"]
    end = t[-1]
    ys1, as1 = window(t, y, end - 5, end), window(t, a, end - 5, end)
    ys0 = window(t, y, 0, 5)
    shapes = load_shapes(d)
    times = sorted(shapes)
    last = shapes[times[-1]]
    la, sa = axes(last)
    asym, _, _ = asymmetry(last)
    # node 0 relative to the long axis at the snapshots of the last 10 ms
    ph = [(tm, node0_phase(shapes[tm])) for tm in times if tm >= end - 10 - 1e-9]
    dph = []
    for (_, p0), (_, p1) in zip(ph, ph[1:]):
        dp = (p1 - p0 + 180) % 360 - 180
        dph.append(dp)
    om = window(t, h["angular_velocity_rad_s"], end - 10, end)
    dt_out = t[1] - t[0]
    turns = sum(om) * dt_out * 1e-3 / (2 * math.pi)
    area = h["area_um2"]
    res = {
        "case": os.path.basename(os.path.normpath(d)),
        "end_ms": end,
        "x_end_um": h["x_um"][-1],
        "y_first5_range": max(ys0) - min(ys0),
        "y_last5_mean": sum(ys1) / len(ys1),
        "y_last5_range": max(ys1) - min(ys1),
        "y_last5_min": min(ys1),
        "y_last5_max": max(ys1),
        "a_last5_mean": fold(sum(as1) / len(as1)),
        "a_last5_range": max(as1) - min(as1),
        "a_last5_min": min(as1),
        "a_last5_max": max(as1),
        "long_um": la,
        "short_um": sa,
        "asym": asym,
        "node0_phase_steps_deg": [round(v, 1) for v in dph],
        "membrane_turns_last10": turns,
        "omega_mean_last5": sum(window(t, h["angular_velocity_rad_s"], end - 5, end)) / len(ys1),
        "area_change_max_pct": max(abs(v - area[0]) for v in area) / area[0] * 100,
        "y_min": min(y),
        "y_max": max(y),
        "decay_1_30": decay(t, a, 1.0, min(30.0, end)),
        "decay_whole": decay(t, a, 1.0, end),
        "settled": (max(ys1) - min(ys1)) < 0.01 and (max(as1) - min(as1)) < 0.5,
        "y_30": interp(t, y, 30.0),
        "a_30": interp(t, a, 30.0),
    }
    return res


def summarise_half(d):
    h = load_history(d)
    t, y, a = h["time_ms"], h["y_um"], h["angle_deg"]
    ys = window(t, y, 25, 30)
    return {
        "case": os.path.basename(os.path.normpath(d)),
        "decay_1_30": decay(t, a, 1.0, 30.0),
        "y_30": interp(t, y, 30.0),
        "a_30": interp(t, a, 30.0),
        "y_25_30_range": max(ys) - min(ys),
    }


def plot_history(runs, names, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    for n in names:
        h = load_history(os.path.join(runs, "r4-" + n))
        lab = n.replace("rbc-", "")
        ax[0].plot(h["time_ms"], h["y_um"], lw=0.9, label=lab)
        ax[1].plot(h["time_ms"], h["angle_deg"], lw=0.9, label=lab)
    ax[0].set_ylabel("centre height y (um)")
    ax[1].set_ylabel("inclination (deg, continuous mod 180)")
    ax[1].set_xlabel("time (ms)")
    ax[0].set_title(title, fontsize=9)
    for a in ax:
        a.grid(alpha=0.3)
    # legend outside the axes, so it covers no data
    ax[0].legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_shapes(runs, names, path, height_um=10.0, nsnap=8):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axs = plt.subplots(len(names), 1, figsize=(11, 1.25 * len(names) + 0.6), squeeze=False)
    for k, n in enumerate(names):
        shapes = load_shapes(os.path.join(runs, "r4-" + n))
        times = sorted(shapes)
        pick = [times[round(i * (len(times) - 1) / (nsnap - 1))] for i in range(nsnap)]
        axk = axs[k][0]
        gap = 9.0
        ticks, labels = [], []
        for j, tm in enumerate(pick):
            pts = shapes[tm]
            cx = sum(p[0] for p in pts) / len(pts)
            off = gap * j - cx
            xs = [p[0] + off for p in pts] + [pts[0][0] + off]
            ys = [p[1] for p in pts] + [pts[0][1]]
            axk.plot(xs, ys, "k-", lw=0.8)
            axk.plot([pts[0][0] + off], [pts[0][1]], "r*", ms=6)
            axk.text(gap * j, height_um + 0.4, f"{tm:.0f} ms", ha="center", fontsize=6.5)
            ticks.append(gap * j)
            labels.append(f"{cx:.0f}")
        axk.axhline(0, color="0.5", lw=0.6)
        axk.axhline(height_um, color="0.5", lw=0.6)
        axk.axhline(height_um / 2, color="0.8", lw=0.5, ls="--")
        axk.set_xlim(-gap / 2, gap * (nsnap - 0.5))
        axk.set_ylim(-0.3, height_um + 1.3)
        axk.set_aspect("equal")
        axk.set_yticks([0, height_um / 2, height_um])
        axk.set_xticks(ticks)
        axk.set_xticklabels(labels, fontsize=6.5)
        axk.tick_params(axis="y", labelsize=6.5)
        axk.set_ylabel(n.replace("rbc-", "") + "\ny (um)", fontsize=6.5)
    axs[-1][0].set_xlabel("centroid x (um, lab frame); outlines drawn 9 um apart at true aspect; red star = node 0")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0], epilog=__doc__.split("\n", 2)[2],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--runs", default="docs/runs")
    p.add_argument("--figures", default="docs/figures")
    p.add_argument("--json", help="write the numbers to this file (default: stdout)")
    p.add_argument("--no-plots", action="store_true")
    args = p.parse_args()
    out = {}
    for n in CENTER + WIDE + OFFCENTER:
        d = os.path.join(args.runs, "r4-" + n)
        if not os.path.isdir(d):
            continue
        r = summarise(d)
        hd = os.path.join(args.runs, "r4-half-" + n)
        if os.path.isdir(hd):
            r["half"] = summarise_half(hd)
        out[n] = r
    s = json.dumps(out, indent=1)
    if args.json:
        open(args.json, "w").write(s)
    else:
        print(s)
    if not args.no_plots:
        f = args.figures
        plot_history(args.runs, CENTER, os.path.join(f, "r4-center-history.png"),
                     "centred start (5, 5) um at 45 deg, 100 x 10 um channel, dt = 1.67e-6 s")
        plot_shapes(args.runs, CENTER, os.path.join(f, "r4-center-shapes.png"))
        plot_history(args.runs, WIDE, os.path.join(f, "r4-wide-history.png"),
                     "20 um channel, start (5, 10) um at 45 deg, 100 k_b, dt = 1.67e-6 s")
        plot_history(args.runs, OFFCENTER, os.path.join(f, "r4-offcenter-history.png"),
                     "off-centre start (5, 3) um at 0 deg, 100 x 10 um channel, dt = 1.67e-6 s")
        plot_shapes(args.runs, OFFCENTER, os.path.join(f, "r4-offcenter-shapes.png"))


if __name__ == "__main__":
    main()
