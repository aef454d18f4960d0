#!/usr/bin/env python3
"""Copy the reproduction's generated section-3 tables into the README.

`rbcflow reproduce` writes `docs/reproduction/tables.md`: one `### <group>`
heading and its table per figure group, then a `Verdicts: ...;` line. The
README carries each group block unchanged (`tests/readme_tables.rs` checks
it). This script replaces, for every group of tables.md, the README's block
from the `### <group>` line through the last line of the table under it
(consecutive lines starting with `|`); a group the README lacks is inserted
after the previous group's block. The README's `Verdicts: ...; wall time
... s.` line start is replaced by tables.md's; README text after it is kept.

Run `rbcflow reproduce --out docs/reproduction --report-only` first (without
`--only`), then this script. Exit status: 0 when the README is (now) in
sync, 1 with `--check` when it is not, 2 on bad input.
"""

import argparse
import pathlib
import re
import sys


def groups_of(tables: str):
    """[(title line, block text)] and the verdict count of tables.md."""
    body, sep, verdicts = tables.partition("\nVerdicts:")
    if not sep:
        raise ValueError("tables.md has no `Verdicts:` line")
    out = []
    for chunk in body.split("\n### ")[1:]:
        block = "### " + chunk.rstrip()
        out.append((block.splitlines()[0], block))
    line = ("Verdicts:" + verdicts).strip().splitlines()[0]
    return out, line.rstrip()


def block_span(lines, start):
    """Index one past the table that follows the heading at `start`."""
    i = start + 1
    while i < len(lines) and not lines[i].startswith("|"):
        i += 1
    while i < len(lines) and lines[i].startswith("|"):
        i += 1
    return i


def sync(readme: str, tables: str) -> str:
    groups, count = groups_of(tables)
    lines = readme.split("\n")
    prev_end = None
    for title, block in groups:
        new = block.split("\n")
        if title in lines:
            start = lines.index(title)
            end = block_span(lines, start)
            lines[start:end] = new
            prev_end = start + len(new)
        else:
            if prev_end is None:
                raise ValueError(f"README lacks the first group `{title}`: add its heading by hand")
            lines[prev_end:prev_end] = [""] + new
            prev_end += 1 + len(new)
    text = "\n".join(lines)
    # The count and the wall time, through the first "s." (README text after it is kept).
    text, n = re.subn(r"Verdicts:[^\n]*? s\.", lambda _: count, text, count=1)
    if n == 0:
        raise ValueError("README has no `Verdicts:` line")
    return text


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--readme", default="README.md", help="the README to update (default README.md)")
    ap.add_argument("--tables", default="docs/reproduction/tables.md", help="the generated tables")
    ap.add_argument("--check", action="store_true", help="change nothing; exit 1 if out of sync")
    a = ap.parse_args()
    try:
        readme = pathlib.Path(a.readme).read_text()
        tables = pathlib.Path(a.tables).read_text()
        new = sync(readme, tables)
    except (OSError, ValueError) as e:
        print(f"sync_readme_tables: {e}", file=sys.stderr)
        return 2
    if new == readme:
        print(f"{a.readme}: in sync with {a.tables}")
        return 0
    if a.check:
        print(f"{a.readme}: out of sync with {a.tables}")
        return 1
    pathlib.Path(a.readme).write_text(new)
    print(f"{a.readme}: updated from {a.tables}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
