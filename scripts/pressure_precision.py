#!/usr/bin/env python3
"""Is the 3D dam-break pressure's difference between mixed precision and f64 precision, or the
flow's own sensitivity? An ensemble of the pressure-3d scene in each precision.

The scene (designs/validation/pressure-3d.toml, Fourtakas's diffusion: the default) is run with
`[solver] precision = P` and `c0_factor = 15 (1 + k 1e-7)`, k = 0..N-1, for P = f64 and mixed.
(c0 rather than dx is perturbed: a dx change moves the scene's box lattice, a c0 change of 1e-7
only the rounding of every step.) Each run's P1 and P2 curves are reduced to the figures
`sloshing-opt validate pressure-3d` reports (src/studies/validation/pressure.rs, same windows and
definitions): the arrival (first t* with p* >= 0.1), the first impact (the highest P1 for t* in
[2, 3.5]) and its time, the mean of P1 over [3.5, 5] (the plateau after the impact), the noise
(RMS of successive 2 kHz differences of P1 over [3.5, 5]), the second impact (highest P1 in
[5.5, 6.5]) and P2's run-up peak (highest P2 in [4, 6.5]). t* = t sqrt(g/H), p* = p/(rho0 g H).
The table gives each precision's mean and sample standard deviation, and the difference of the
means in units of the pooled standard deviation.

    python3 scripts/pressure_precision.py BIN OUT_DIR [--ensemble N] [--threads T]

Each run's folder is OUT_DIR/<precision>-p<k>; a run whose summary.json exists is not run again
(delete the folder to redo it). The table goes to OUT_DIR/ensemble.md and stdout.
"""
import csv
import json
import math
import statistics
import subprocess
import sys
from pathlib import Path

from ensemble_tools import arg, spread, write_table

SCENE = Path("designs/validation/pressure-3d.toml")
H, G, RHO0 = 0.6, 9.81, 1000.0
IMPACT, AFTER, RUNUP, SECOND = (2.0, 3.5), (3.5, 5.0), (4.0, 6.5), (5.5, 6.5)
PRECISIONS = ("f64", "mixed")


def interpolate(curve, t):
    """Linear interpolation of a sorted curve at t (None outside it), as common.rs does."""
    for (t0, p0), (t1, p1) in zip(curve, curve[1:]):
        if t0 <= t <= t1:
            return p0 if t1 == t0 else p0 + (p1 - p0) * (t - t0) / (t1 - t0)
    return None


def figures(curve, peak_window, mean_window):
    """Arrival at 0.1, the peak in peak_window and its time, the mean over mean_window."""
    arrival = next((a[0] + (b[0] - a[0]) * (0.1 - a[1]) / (b[1] - a[1])
                    for a, b in zip(curve, curve[1:]) if a[1] < 0.1 <= b[1]), math.nan)
    inside = [p for p in curve if peak_window[0] <= p[0] <= peak_window[1]]
    peak_time, peak = max(inside, key=lambda p: p[1]) if inside else (math.nan, math.nan)
    n = 200
    vals = [v for v in (interpolate(curve, mean_window[0] + (mean_window[1] - mean_window[0])
                                    * k / n) for k in range(n + 1)) if v is not None]
    return arrival, peak, peak_time, statistics.mean(vals) if vals else math.nan


def noise(curve, window):
    v = [p[1] for p in curve if window[0] <= p[0] <= window[1]]
    if len(v) < 2:
        return math.nan  # a run that stopped before the window
    return math.sqrt(sum((b - a) ** 2 for a, b in zip(v, v[1:])) / (len(v) - 1))


def run(binary, out, precision, k, threads):
    folder = out / f"{precision}-p{k}"
    if not (folder / "summary.json").exists():
        text = SCENE.read_text()
        c0 = repr(15.0 * (1.0 + k * 1e-7))
        assert "\nc0_factor = 15\n" in text, "the scene's c0_factor line changed"
        text = text.replace("\nc0_factor = 15\n", f"\nc0_factor = {c0}\nprecision = \"{precision}\"\n")
        folder.mkdir(parents=True, exist_ok=True)
        scene = folder / "scene.toml"
        scene.write_text(text)
        cmd = [binary, "run", str(scene), "--out", str(folder), "--quiet"]
        if threads:
            cmd += ["--threads", threads]
        subprocess.run(cmd, check=True)
    summary = json.loads((folder / "summary.json").read_text())
    # summary.json names the precision since session 21 (older runs: the scene file says it)
    ran = summary.get("precision", precision)
    if ran != precision:
        raise SystemExit(f"{folder}: ran in {ran}, not {precision}")
    tn, pn = math.sqrt(G / H), RHO0 * G * H
    rows = list(csv.DictReader(open(folder / "sensors.csv")))
    c1 = [(float(r["t"]) * tn, float(r["P1"]) / pn) for r in rows]
    c2 = [(float(r["t"]) * tn, float(r["P2"]) / pn) for r in rows]
    arrival, peak, peak_time, after = figures(c1, IMPACT, AFTER)
    _, second, second_time, _ = figures(c1, SECOND, SECOND)
    _, p2, p2_time, _ = figures(c2, RUNUP, RUNUP)
    return {
        "arrival": arrival, "first impact": peak, "first impact t*": peak_time,
        "after the impact": after, "noise": noise(c1, AFTER), "second impact": second,
        "second impact t*": second_time, "P2 peak": p2, "P2 peak t*": p2_time,
        "steps": summary["steps"], "wall s": summary["wall_seconds"],
        "status": summary["status"],
    }


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    binary, out = sys.argv[1], Path(sys.argv[2])
    n = int(arg("--ensemble", "4"))
    threads = arg("--threads", None)
    runs = {p: [] for p in PRECISIONS}
    for k in range(n):  # interleaved, so that a partial ensemble holds both precisions
        for p in PRECISIONS:
            runs[p].append(run(binary, out, p, k, threads))
    keys = [k for k in runs["f64"][0] if k != "status"]
    lines = [
        f"The pressure-3d scene ({SCENE}, Fourtakas, dx = H/40) in each precision with c0_factor "
        f"= 15 (1 + k 1e-7), k = 0..{n - 1}. Reproduce: `python3 scripts/pressure_precision.py "
        f"BIN {out} --ensemble {n}` (BIN: target/release/sloshing-opt).",
        "",
        "Each run (t* = t sqrt(g/H), p* = p/(rho0 g H); wall times as measured, with other work "
        "sharing the cores at times: not a speed comparison):",
        "",
        "| precision | k | " + " | ".join(keys) + " | status |",
        "|---|---|" + "---|" * (len(keys) + 1),
    ]
    for p in PRECISIONS:
        for k, r in enumerate(runs[p]):
            cells = [f"{r[key]:.4g}" if isinstance(r[key], float) else str(r[key]) for key in keys]
            lines.append(f"| {p} | {k} | " + " | ".join(cells) + f" | {r['status']} |")
    lines += [
        "",
        "Mean (sample standard deviation) per precision; the difference of the means (mixed - "
        "f64) in units of the pooled standard deviation:",
        "",
        "| figure | f64 | mixed | mixed - f64 | in pooled std |",
        "|---|---|---|---|---|",
    ]
    for key in keys[:9]:
        a = [r[key] for r in runs["f64"]]
        b = [r[key] for r in runs["mixed"]]
        (ma, sa), (mb, sb) = spread(a), spread(b)
        pooled = math.sqrt((sa * sa + sb * sb) / 2)
        z = f"{(mb - ma) / pooled:+.1f}" if pooled > 0 else "-"
        lines.append(f"| {key} | {ma:.4g} ({sa:.2g}) | {mb:.4g} ({sb:.2g}) | {mb - ma:+.3g} | {z} |")
    write_table(out / "ensemble.md", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
