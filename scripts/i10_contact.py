#!/usr/bin/env python3
"""The off-centre particle's height while it tumbles (issue 10, contact study).

For each run folder (history.csv, summary.json): how far it ran and how it
ended, the mean, smallest and largest centre height over each window [t0, t1]
(ms; the mean over the history's rows, which are equally spaced) and the
half-turns made there (change of angle / 180 deg), the smallest
outline-wall gap of the whole run (`min_wall_gap_um`, -1 or less: it
crossed a wall) and the end field's `relative_divergence`.

Usage: scripts/i10_contact.py [--windows 10-20,20-40 --body particle0] DIR [DIR ...]
"""
import argparse
import csv
import json
import os


def window(rows, t0, t1):
    """`mean (min–max), N half-turns` of the centre height over [t0, t1]."""
    w = [r for r in rows if t0 <= float(r["time_ms"]) <= t1]
    if len(w) < 2:
        return ""
    y = [float(r["y_um"]) for r in w]
    turns = abs(float(w[-1]["angle_deg"]) - float(w[0]["angle_deg"])) / 180.0
    t_hi = float(w[-1]["time_ms"])
    note = "" if t_hi >= t1 - 0.6 else f", to {t_hi:.1f} ms"
    return f"{sum(y) / len(y):.3f} ({min(y):.3f}–{max(y):.3f}), {turns:.1f}{note}"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("dirs", nargs="+")
    ap.add_argument("--windows", default="10-20,20-40",
                    help="comma-separated t0-t1 windows (ms)")
    ap.add_argument("--body", default="particle0")
    a = ap.parse_args()
    wins = [tuple(float(x) for x in w.split("-")) for w in a.windows.split(",")]
    head = " | ".join(f"{t0:g}–{t1:g} ms: y mean (min–max) um, half-turns" for t0, t1 in wins)
    print(f"| run | end (ms), status | {head} | smallest gap (um) | divergence |")
    print("| --- | --- | " + "--- | " * len(wins) + "--- | --- |")
    for d in a.dirs:
        rows = [r for r in csv.DictReader(open(os.path.join(d, "history.csv")))
                if r.get("body", a.body) == a.body]
        s = json.load(open(os.path.join(d, "summary.json")))
        end = float(rows[-1]["time_ms"])
        name = os.path.basename(os.path.normpath(d))
        gap = s.get("min_wall_gap_um")
        div = s.get("relative_divergence")
        status = s.get("status", "?")
        gap_s = f"{gap:.3f}" if isinstance(gap, (int, float)) else "?"
        div_s = f"{div:.1e}" if isinstance(div, (int, float)) and status != "running" else "?"
        cols = " | ".join(window(rows, t0, t1) for t0, t1 in wins)
        print(f"| {name} | {end:.1f}, {status} | {cols} | {gap_s} | {div_s} |")


if __name__ == "__main__":
    main()
