#!/usr/bin/env python3
"""The README's regime-map table from a sweep's `table.csv` (rbcflow sweep --collect).

Usage: scripts/regime_table.py docs/sweeps/regime-map-local/table.csv [--rows KEY --cols KEY]

One row per value of --rows (default cell.0.bending_multiple), one column
per value of --cols (default cell.0.swelling_ratio); each cell the outcome,
"(s)" when settled. Prints GitHub Markdown.
"""
import argparse
import collections
import csv

p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
p.add_argument("table")
p.add_argument("--rows", default="cell.0.bending_multiple")
p.add_argument("--cols", default="cell.0.swelling_ratio")
a = p.parse_args()
rows = list(csv.DictReader(open(a.table)))
grid = collections.defaultdict(dict)
for r in rows:
    o = r["outcome"] or r["status"]
    if r.get("settled") == "true":
        o += " (s)"
    grid[r[a.rows]][r[a.cols]] = o
cols = sorted({r[a.cols] for r in rows}, key=float)
print(f"| {a.rows.split('.')[-1]} \\ {a.cols.split('.')[-1]} | " + " | ".join(cols) + " |")
print("|---|" + "---|" * len(cols))
for k in sorted(grid, key=float):
    print(f"| {k} | " + " | ".join(grid[k].get(c, "") for c in cols) + " |")
