#!/usr/bin/env python3
"""Summarise and plot rbcflow runs (history.csv, shapes.csv) for the README.

Usage: scripts/analyse_runs.py OUT_DIR [OUT_DIR ...] [--plot PREFIX] [--turns]

Prints one markdown table row per run: the mass-centre height and the
inclination over the first and the last 5 ms (mean and range), the final
shape's axes and its up-down asymmetry (0 for a shape symmetric about the
horizontal line through its centroid, such as a parachute), and the number of
sign changes of the height oscillation about its running mean. With --plot it
writes PREFIX-history.png (height and angle histories) and PREFIX-shapes.png
(outlines at a few times, the marked node 0 as a star). Needs numpy and
matplotlib (not needed by the simulator itself). --turns plots, instead of
the inclination, the number of turns (unwrapped angle / 360 degrees; for
tumbling particles, whose angle runs to tens of thousands of degrees and
whose turns are faster than the output interval can resolve).
"""
import csv
import math
import os
import sys


def load_history(d):
    rows = list(csv.DictReader(open(os.path.join(d, "history.csv"))))
    t = [float(r["time_ms"]) for r in rows]
    y = [float(r["y_um"]) for r in rows]
    a = [float(r["angle_deg"]) for r in rows]
    # The inclination of an axis is defined modulo 180 degrees: make it continuous.
    for i in range(1, len(a)):
        while a[i] - a[i - 1] > 90.0:
            a[i] -= 180.0
        while a[i] - a[i - 1] < -90.0:
            a[i] += 180.0
    x = [float(r["x_um"]) for r in rows]
    return t, x, y, a


def load_shapes(d):
    shapes = {}
    for r in csv.DictReader(open(os.path.join(d, "shapes.csv"))):
        shapes.setdefault(float(r["time_ms"]), []).append((float(r["x_um"]), float(r["y_um"])))
    return shapes


def window(t, v, t0, t1):
    return [vi for ti, vi in zip(t, v) if t0 <= ti <= t1]


def asymmetry(pts):
    """Mean distance from each node mirrored about y = y_c to the outline, per long axis."""
    cx = sum(p[0] for p in pts) / len(pts)
    cy = sum(p[1] for p in pts) / len(pts)
    span = max(p[0] for p in pts) - min(p[0] for p in pts)
    span = max(span, max(p[1] for p in pts) - min(p[1] for p in pts))
    tot = 0.0
    for (px, py) in pts:
        mx, my = px, 2 * cy - py
        tot += min(math.hypot(mx - qx, my - qy) for (qx, qy) in pts)
    return tot / len(pts) / span, cx, cy


def axes(pts):
    cx = sum(p[0] for p in pts) / len(pts)
    cy = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - cx) ** 2 for p in pts)
    syy = sum((p[1] - cy) ** 2 for p in pts)
    sxy = sum((p[0] - cx) * (p[1] - cy) for p in pts)
    th = 0.5 * math.atan2(2 * sxy, sxx - syy)
    c, s = math.cos(th), math.sin(th)
    u = [(p[0] - cx) * c + (p[1] - cy) * s for p in pts]
    v = [-(p[0] - cx) * s + (p[1] - cy) * c for p in pts]
    return max(u) - min(u), max(v) - min(v)


def crossings(t, y, t0):
    ys = window(t, y, t0, t[-1])
    if len(ys) < 3:
        return 0
    m = sum(ys) / len(ys)
    return sum(1 for a, b in zip(ys, ys[1:]) if (a - m) * (b - m) < 0)


def summarise(d):
    t, x, y, a = load_history(d)
    end = t[-1]
    first = (0.0, min(5.0, end))
    last = (max(0.0, end - 5.0), end)
    shapes = load_shapes(d)
    tl = max(shapes)
    asym, _, _ = asymmetry(shapes[tl])
    la, sa = axes(shapes[tl])
    ys0, ys1 = window(t, y, *first), window(t, y, *last)
    as0, as1 = window(t, a, *first), window(t, a, *last)
    speed = (x[-1] - x[0]) / (t[-1] - t[0]) * 1e-3  # um/ms -> m/s
    return {
        "case": os.path.basename(os.path.normpath(d)),
        "end_ms": end,
        "y_first_range": max(ys0) - min(ys0),
        "y_last_mean": sum(ys1) / len(ys1),
        "y_last_range": max(ys1) - min(ys1),
        "a_first_range": max(as0) - min(as0),
        "a_last_mean": sum(as1) / len(as1),
        "a_last_range": max(as1) - min(as1),
        "long": la,
        "short": sa,
        "asym": asym,
        "speed": speed,
        "crossings_last": crossings(t, y, last[0]),
    }


def table(rows):
    print(
        "| case | t_end (ms) | y range, first 5 ms (um) | y mean / range, last 5 ms (um) "
        "| angle range, first 5 ms (deg) | angle mean / range, last 5 ms (deg) "
        "| final long / short axis (um) | up-down asymmetry | mean speed (m/s) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['case']} | {r['end_ms']:.0f} | {r['y_first_range']:.3f} | "
            f"{r['y_last_mean']:.3f} / {r['y_last_range']:.3f} | {r['a_first_range']:.1f} | "
            f"{r['a_last_mean']:.1f} / {r['a_last_range']:.1f} | {r['long']:.2f} / {r['short']:.2f} | "
            f"{r['asym']:.3f} | {r['speed']:.4f} |"
        )


def plot(dirs, prefix, wrap=False):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for d in dirs:
        t, x, y, a = load_history(d)
        name = os.path.basename(os.path.normpath(d))
        ax[0].plot(t, y, label=name, lw=1)
        if wrap:
            # The particle's angle in history.csv is already unwrapped (the
            # continuity fix of load_history would undo turns faster than
            # 90 degrees per output).
            rows = list(csv.DictReader(open(os.path.join(d, "history.csv"))))
            a = [float(r["angle_deg"]) / 360.0 for r in rows]
        ax[1].plot(t, a, label=name, lw=1)
    ax[0].set_ylabel("centre height (um)")
    ax[1].set_ylabel("turns (angle / 360 deg)" if wrap else "inclination (deg)")
    ax[1].set_xlabel("time (ms)")
    ax[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "-history.png", dpi=110)
    plt.close(fig)

    fig, axs = plt.subplots(len(dirs), 1, figsize=(9, 1.4 * len(dirs) + 0.4), squeeze=False)
    for k, d in enumerate(dirs):
        shapes = load_shapes(d)
        times = sorted(shapes)
        pick = [times[int(i * (len(times) - 1) / 7)] for i in range(8)]
        axk = axs[k][0]
        for j, tm in enumerate(pick):
            pts = shapes[tm]
            cx = sum(p[0] for p in pts) / len(pts)
            off = 9.0 * j - cx
            xs = [p[0] + off for p in pts] + [pts[0][0] + off]
            ys = [p[1] for p in pts] + [pts[0][1]]
            axk.plot(xs, ys, "k-", lw=0.8)
            axk.plot([pts[0][0] + off], [pts[0][1]], "r*", ms=6)
            axk.text(9.0 * j, 9.3, f"{tm:.0f}", ha="center", fontsize=7)
        axk.set_ylim(0, 10)
        axk.set_aspect("equal")
        axk.set_yticks([0, 5, 10])
        axk.set_xticks([])
        axk.set_ylabel(os.path.basename(os.path.normpath(d)).replace("rbc-", ""), fontsize=7)
    fig.tight_layout()
    fig.savefig(prefix + "-shapes.png", dpi=110)
    plt.close(fig)


def main():
    import argparse

    ap = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0],
        epilog="Reads each OUT_DIR's history.csv and shapes.csv.",
    )
    ap.add_argument("dirs", nargs="+", metavar="OUT_DIR", help="run folders")
    ap.add_argument("--plot", metavar="PREFIX", help="write PREFIX-history.png and PREFIX-shapes.png")
    ap.add_argument("--turns", action="store_true", help="plot turns instead of the inclination")
    a = ap.parse_args()
    missing = [d for d in a.dirs if not os.path.isfile(os.path.join(d, "history.csv"))]
    if missing:
        ap.error("no history.csv in: " + ", ".join(missing))
    rows = [summarise(d) for d in a.dirs]
    table(rows)
    if a.plot:
        plot(a.dirs, a.plot, a.turns)


if __name__ == "__main__":
    main()
