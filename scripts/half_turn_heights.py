#!/usr/bin/env python3
"""Half-turn-mean heights of tumbling particles, and how other runs differ.

A point-symmetric body's height repeats every half-turn, with a swing of
0.3-1 um within it; its mean over each whole half-turn (the pieces where
floor(|angle - angle0| / 180) is constant, the last partial one dropped; the
classifier's `period_means`) is the height that settles or drifts. The
first run is the reference; each other run is sampled at the reference's
times (nearest row within 0.02 ms, so runs written every 0.05 and 0.1 ms
compare on the same samples) and its half-turn means are compared piece by
piece: the largest difference, the mean difference after 10 ms and the last;
and each run's mean of the half-turn means centred in the last 40 % of
END_MS (the settled height, where it has settled).

With --all, every run's half-turn means are listed too (centre time, mean).

Usage: scripts/half_turn_heights.py [--all] END_MS REF_DIR [DIR ...]
"""
import bisect
import csv
import math
import sys


def load(d, tmax):
    rows=list(csv.DictReader(open(d+'/history.csv')))
    return [(float(r['time_ms']),float(r['angle_deg']),float(r['y_um'])) for r in rows if float(r['time_ms'])<=tmax+1e-9]
def htm(rows, period=180.0):
    """(centre time, time mean of y) of each whole piece: the classifier's
    `period_means`, ends interpolated between samples, trapezoidal sums."""
    a0 = rows[0][1]
    out = []
    start, acc, nxt = rows[0][0], 0.0, period
    for (t0, a0_, y0), (t1, a1_, y1) in zip(rows, rows[1:]):
        p, q = abs(a0_ - a0), abs(a1_ - a0)
        if q < p:
            return []
        tl, yl = t0, y0
        while q >= nxt:
            f = (nxt - p) / (q - p)
            tc, yc = t0 + f * (t1 - t0), y0 + f * (y1 - y0)
            acc += 0.5 * (yl + yc) * (tc - tl)
            if tc > start:
                out.append((0.5 * (start + tc), acc / (tc - start)))
            start, acc, nxt = tc, 0.0, nxt + period
            tl, yl = tc, yc
        acc += 0.5 * (yl + y1) * (t1 - tl)
    return out


if len(sys.argv) > 1 and sys.argv[1] in ('-h', '--help'):
    print(__doc__)
    sys.exit(0)
show_all = '--all' in sys.argv[1:]
sys.argv = [a for a in sys.argv if a != '--all']
if len(sys.argv) < 3:
    print(__doc__)
    sys.exit(2)
tmax=float(sys.argv[1]); refrows=load(sys.argv[2],tmax); ref=htm(refrows)
rt=[r[0] for r in refrows]
def late_mean(h):
    """Mean of the half-turn means centred in the last 40 % of END_MS."""
    v = [y for t, y in h if t >= 0.6 * tmax]
    return sum(v) / len(v) if v else float("nan")
def listing(name, h):
    if show_all:
        print("  " + name + ":", " ".join("%.1f:%.4f" % x for x in h))
print("ref", sys.argv[2], len(ref), "half-turns; last", ["%.1f ms %.4f"%x for x in ref[-2:]], "late mean %.4f" % late_mean(ref))
listing(sys.argv[2], ref)
for d in sys.argv[3:]:
    rows=load(d,tmax); ts=[r[0] for r in rows]
    sub=[]
    for t in rt:
        i=bisect.bisect_left(ts,t); best=None
        for j in (i-1,i):
            if 0<=j<len(ts) and abs(ts[j]-t)<0.02: best=rows[j]
        if best: sub.append(best)
    o=htm(sub); n=min(len(o),len(ref))
    listing(d, o)
    diffs=[o[i][1]-ref[i][1] for i in range(n)]
    late=[x for i,x in enumerate(diffs) if ref[i][0]>=10]
    if not diffs:
        # No whole half-turn in common (one run rocks or turns the other
        # way): nothing to compare piece by piece.
        print(d, len(o), "half-turns, none in common with the reference; late mean %.4f" % late_mean(o))
        continue
    print(d, n, "max|diff| %.4f, after 10 ms mean diff %+.4f, last %+.4f" % (max(abs(x) for x in diffs), sum(late)/max(1,len(late)), diffs[-1]), "last", ["%.1f %.4f"%x for x in o[n-2:n]], "late mean %.4f" % late_mean(o))
