#!/usr/bin/env python3
"""Which runs' whole-run peaks are read at a jump of the gauge, not at liquid that got there?

A run's peak (the highest value of a height column of its timeseries.csv, `h_right` for peak H/L
or `h_surface` for peak_surface_over_l) is flagged when its last rise, from the sample before,
is faster than JUMP_FACTOR times the fastest particle of either sample (`max_speed`). A face
height moves at most twice as fast as the near gauge line it is extrapolated from (h_near +
(h_near - h_far) gauge_near / (gauge_far - gauge_near), 15 and 30 mm, bounded since measurement
v6 by the mid line's extrapolation), and a line's reading moves with
the liquid times the surface's slope, about 1 on a steep crest; beyond 3x, liquid above a gap
has joined the column a line reads, or (before v6) the extrapolation has run past a crest that
stands off the face (docs/experiments/README.md, "The no-baffle tank's free-phase jump").

    python3 scripts/reading_jumps.py [--column h_right|h_surface] CSV_OR_FOLDER...

A folder stands for its timeseries.csv, or for every *.csv in it when it has none (a search's
runs/ folder). Prints one line per flagged run and a count; exit code 0 either way.
"""
import argparse
import csv
import glob
import os

JUMP_FACTOR = 3.0


def reading_jump(path, column="h_right"):
    """(t, peak height, rise in m, seconds, fastest particle in m/s) when the peak of `column`
    in the timeseries at `path` is read at a jump, else None."""
    with open(path) as f:
        return jump_at_peak([(float(r["t"]), float(r[column]), float(r["max_speed"]))
                             for r in csv.DictReader(f)])


def jump_at_peak(rows):
    """`reading_jump` of samples (t, height, max_speed) already read."""
    if len(rows) < 2:
        return None
    k = max(range(len(rows)), key=lambda i: rows[i][1])
    if k == 0:
        return None
    (t0, h0, v0), (t1, h1, v1) = rows[k - 1], rows[k]
    fastest = max(v0, v1)
    if h1 - h0 > JUMP_FACTOR * fastest * (t1 - t0):
        return t1, h1, h1 - h0, t1 - t0, fastest
    return None


def files(args):
    for a in args:
        if os.path.isdir(a):
            ts = os.path.join(a, "timeseries.csv")
            yield from [ts] if os.path.exists(ts) else sorted(glob.glob(os.path.join(a, "*.csv")))
        else:
            yield a


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--column", default="h_right", choices=["h_right", "h_surface"])
    ap.add_argument("paths", nargs="+")
    a = ap.parse_args()
    n = flagged = 0
    for path in files(a.paths):
        n += 1
        j = reading_jump(path, a.column)
        if j:
            flagged += 1
            t, h, dh, dt, v = j
            print(f"{path}: {a.column} peak {h:.4f} m at t = {t:.4f} s, +{dh * 1000:.1f} mm in "
                  f"{dt * 1000:.1f} ms, the fastest particle at {v:.2f} m/s")
    print(f"{flagged} of {n} runs read their {a.column} peak at a jump")


if __name__ == "__main__":
    main()
