#!/usr/bin/env python3
"""Compare two evaluations.csv files of the same search: every column but wall_seconds must be
identical, text for text (objectives to the last digit). Exit 1 naming the first differences.

    python3 scripts/compare_evaluations.py A/evaluations.csv B/evaluations.csv
"""
import csv
import sys


def main() -> int:
    a_path, b_path = sys.argv[1], sys.argv[2]
    with open(a_path, newline="") as f:
        a = list(csv.DictReader(f))
    with open(b_path, newline="") as f:
        b = list(csv.DictReader(f))
    bad = []
    if len(a) != len(b):
        bad.append(f"{len(a)} rows against {len(b)}")
    for x, y in zip(a, b):
        for k in x:
            if k != "wall_seconds" and x[k] != y.get(k):
                bad.append(f"row {x['index']} column {k}: {x[k]!r} against {y.get(k)!r}")
    if bad:
        print(f"{a_path} and {b_path} differ:", *bad[:20], sep="\n  ")
        return 1
    print(f"{b_path}: the same {len(a)} rows as {a_path} (wall times aside)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
