#!/usr/bin/env python3
"""What plates and holes can do for the peak in the shipped search's tank (2D screening runs).

Runs `sloshing-opt eval` on the seed's tank and excitation (designs/seed-three-perforated.toml:
Rajagounder tank, 25 % fill, a = 1.6 m/s^2 for 1 s, then 1.5 s free) with two families of baffles,
equally spaced floor plates of the search space's thinnest thickness (7.5 mm):

1. solid plates, count 3-6, heights from the fill height (35 mm) up, against the linear estimate
   of a step's first overshoot in a closed compartment of length l = L/(n+1):
   h0 + 2 (a/g) l/2 (an undamped oscillator under a step reaches twice its static rise);
2. three 55 mm plates with one row of four holes centred at mid-depth, the open area growing
   (2D: one slot of the same open area per width, 0-12 mm high), and lower plates with large holes.

Usage: python3 scripts/plate_ladder.py [--dx 0.003] [--dim 2] [--boundary B] [--out results/plate-ladder]
(--boundary B: the designs' walls, a `[solver] boundary` value, e.g. fixed-particles; unset: the
tool's default, mDBC since session 27: results/plate-ladder is the default's record, and
results/plate-ladder-dbc is made by `--boundary fixed-particles --out results/plate-ladder-dbc`;
about 20 s a run in 2D at 3 mm on one core; 24 runs). It writes OUT/report.md and
OUT/summary.csv; the runs' own folders go to a temporary directory. The report's first line
gives the command with its --out, the walls and the measurement version of the runs.
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
import tomllib

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SEED = os.path.join(ROOT, "designs", "seed-three-perforated.toml")
# the tank and excitation come from the seed's design file, so the estimate follows it
with open(SEED, "rb") as _f:
    _SEED = tomllib.load(_f)
G = _SEED["excitation"].get("gravity", 9.81)
A = _SEED["excitation"]["acceleration"]
L = _SEED["tank"]["length"]
H0 = _SEED["tank"]["fill"] * _SEED["tank"]["height"]
W = _SEED["tank"]["width"]
# the search space's thinnest plate (designs/designs.toml, [space] thickness)
T = 0.0075

CLOSED = [(n, h) for n, hs in [
    (3, [0.04, 0.05, 0.055, 0.07]),
    (4, [0.035, 0.04, 0.045, 0.05, 0.06]),
    (5, [0.04, 0.045, 0.05]),
    (6, [0.04, 0.045, 0.05]),
] for h in hs]

# (name, height, holes, rows, hole length, hole height, centre height); 2D slot = holes x length x
# hole height / W
HOLED = [
    ("3 x 55 mm, slot 3 mm at 17.5 mm", 0.055, 4, 1, 0.0225, 0.01, 0.0175),
    ("3 x 55 mm, slot 6 mm at 17.5 mm", 0.055, 4, 1, 0.045, 0.01, 0.0175),
    ("3 x 55 mm, slot 9 mm at 17.5 mm", 0.055, 4, 1, 0.0675, 0.01, 0.0175),
    ("3 x 55 mm, slot 12 mm at 17.5 mm", 0.055, 4, 1, 0.06, 0.015, 0.0175),
    ("3 x 60 mm, slot 18.7 mm at 15 mm", 0.06, 4, 1, 0.07, 0.02, 0.015),
    ("3 x 80 mm, slot 18.7 mm at 12 mm", 0.08, 4, 1, 0.07, 0.02, 0.012),
    ("3 x 80 mm, two slots 18.7 mm at 12 and 52 mm", 0.08, 4, 2, 0.07, 0.02, 0.012),
]


def design_text(name, count, height, holes=None):
    with open(SEED) as f:
        head = f.read().split("[baffles]")[0]
    lines = [l for l in head.splitlines() if not l.startswith("name = ")]
    text = f'name = "{name}"\n' + "\n".join(lines) + "\n[baffles]\n"
    text += f"count = {count}\nheight = {height}\nthickness = {T}\n"
    if holes:
        n, rows, hl, hh, hc = holes
        text += (f"holes = {n}\nhole_rows = {rows}\nhole_length = {hl}\nhole_height = {hh}\n"
                 f"hole_centre_height = {hc}\n")
    return text


def run(binary, tmp, name, text, dx, dim, threads=None, boundary=None):
    if boundary:
        text += f'\n[solver]\nboundary = "{boundary}"\n'
    path = os.path.join(tmp, name + ".toml")
    with open(path, "w") as f:
        f.write(text)
    out = os.path.join(tmp, name)
    cmd = [binary, "eval", path, "--dim", str(dim), "--dx", str(dx), "--quiet", "--out", out]
    if threads:
        cmd += ["--threads", str(threads)]
    subprocess.run(cmd, check=True)
    with open(os.path.join(out, "metrics.json")) as f:
        return json.load(f)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--dx", type=float, default=0.003)
    p.add_argument("--dim", type=int, default=2)
    p.add_argument("--out", default=os.path.join(ROOT, "results", "plate-ladder"))
    p.add_argument("--bin", default=os.path.join(ROOT, "target", "release", "sloshing-opt"))
    p.add_argument("--threads", type=int, help="worker threads per run (default: all cores)")
    p.add_argument("--boundary", help="walls and baffles (a [solver] boundary value; default: the tool's)")
    a = p.parse_args()
    os.makedirs(a.out, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        seed = run(a.bin, tmp, "seed", open(SEED).read().replace(
            'name = "seed-three-perforated"', 'name = "seed"'), a.dx, a.dim, a.threads, a.boundary)
        rows.append(("seed's three perforated baffles", None, None, seed, None))
        for n, h in CLOSED:
            m = run(a.bin, tmp, f"closed-{n}-{h}", design_text(f"closed-{n}-{h}", n, h), a.dx, a.dim, a.threads, a.boundary)
            l = L / (n + 1)
            est = (H0 + 2 * (A / G) * l / 2) / L
            rows.append((f"{n} x {1e3 * h:g} mm solid", n, h, m, est))
            print(f"{n} x {h}: {m['peak_h_over_l']:.4f} (estimate {est:.4f})", file=sys.stderr)
        for label, h, n, r, hl, hh, hc in HOLED:
            name = "holed-" + label.split(",")[0].replace(" ", "") + f"-{hl}-{hh}-{r}"
            m = run(a.bin, tmp, name, design_text(name, 3, h, (n, r, hl, hh, hc)), a.dx, a.dim, a.threads, a.boundary)
            rows.append((label, 3, h, m, None))
            print(f"{label}: {m['peak_h_over_l']:.4f}", file=sys.stderr)
    ref = seed["peak_h_over_l"]
    cmd = f"python3 scripts/plate_ladder.py --dx {a.dx} --dim {a.dim}"
    if a.boundary:
        cmd += f" --boundary {a.boundary}"
    out_rel = os.path.relpath(os.path.abspath(a.out), ROOT)
    if out_rel != os.path.join("results", "plate-ladder"):
        cmd += f" --out {out_rel}"
    walls = seed.get("boundary", "fixed-particles")
    measurement = seed.get("measurement", "unrecorded")
    lines = [
        "# What plates and holes can do for the peak (the shipped search's tank)",
        "",
        f"Made by `{cmd}` ({a.dim}D, dx = {a.dx} m, walls `{walls}`, measurement {measurement}; the seed's tank and excitation, equally spaced",
        f"floor plates {1e3 * T:g} mm thick as designed; realised thicknesses and heights snap to",
        "the lattice, see each run's metrics). The estimate is the first overshoot of a step in a",
        "closed compartment of length l = L/(n+1), h0 + 2 (a/g) l/2, over L.",
        "",
        "The 3D volume is that of the plates as the search's verification builds them (3D, dx = 5 mm:",
        "two 5 mm layers, 10 mm, and whole 5 mm rows of height; the seed's design: 4.77e-4 m^3), for",
        "solid plates only.",
        "",
        "| layout | peak H/L at the right wall | peak anywhere / L | its tau | integrated sloshing | baffle volume (m^3, as run) | 3D 5 mm volume (m^3) | against the seed | step estimate |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    with open(os.path.join(a.out, "summary.csv"), "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["layout", "count", "height", "peak_h_over_l", "peak_surface_over_l",
                    "peak_tau", "integrated_sloshing", "baffle_volume_m3", "volume_3d_5mm_m3",
                    "step_estimate"])
        for label, n, h, m, est in rows:
            # solid plates as the verification builds them: two 5 mm layers, whole 5 mm rows
            v3 = "" if est is None else f"{n * round(h / 0.005) * 0.005 * 0.010 * W:.3e}"
            w.writerow([label, "" if n is None else n, "" if h is None else h,
                        m["peak_h_over_l"], m["peak_surface_over_l"], m["peak_tau"],
                        m["integrated_sloshing"], m["baffle_volume_m3"], v3,
                        "" if est is None else est])
            lines.append(
                f"| {label} | {m['peak_h_over_l']:.4f} | {m['peak_surface_over_l']:.4f} | "
                f"{m['peak_tau']:.2f} | {m['integrated_sloshing']:.4f} | {m['baffle_volume_m3']:.3e} | {v3} | "
                f"{100 * (m['peak_h_over_l'] / ref - 1):+.1f} % | "
                f"{'' if est is None else f'{est:.4f}'} |")
    target = 0.85 * ref
    solid = [(m["peak_h_over_l"], label) for label, _, _, m, est in rows if est is not None]
    best = min(solid)
    need = next(n for n in range(1, 100) if (H0 + (A / G) * L / (n + 1)) / L <= target)
    lines += [
        "",
        f"Target of the search issue: 0.85 x the seed's peak = {target:.4f}. Lowest solid layout "
        f"here: {best[1]}, {best[0]:.4f} ({100 * (best[0] / ref - 1):+.1f} %). The step estimate "
        f"reaches the target from n = {need} plates (compartments of {1e3 * L / (need + 1):.0f} mm).",
        "",
    ]
    with open(os.path.join(a.out, "report.md"), "w") as f:
        f.write("\n".join(lines))


if __name__ == "__main__":
    main()
