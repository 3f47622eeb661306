#!/usr/bin/env python3
"""Assemble results/tank-3d/report.md and its H/L-against-tau plots from `sloshing-opt eval` runs.

Every figure comes from the runs' metrics.json and timeseries.csv; the runs are made by
`scripts/tank_3d_runs.sh` (the eval commands are listed in the report). Python 3 standard
library only.

Usage: python3 scripts/tank_3d_report.py [RESULTS_DIR]   (default results/tank-3d)

The walls are named from each run's metrics.json (`boundary`; runs made before it was recorded,
session 23, are DBC's, the default then): results/tank-3d holds the mDBC runs, the default
since session 27 (`scripts/tank_3d_runs.sh DX`, measurement v6 since session 28),
results/tank-3d-dbc the same designs with DBC walls (`DESIGN_DIR=designs/dbc
OUT_DIR=results/tank-3d-dbc scripts/tank_3d_runs.sh DX`, measurement v5).
"""

import csv
import json
import os
import sys

from reading_jumps import JUMP_FACTOR, jump_at_peak

DESIGNS = [
    ("rajagounder-no-baffle", "no baffle", "no baffle"),
    ("rajagounder-two-baffles", "two full-height baffles", "two baffles"),
    ("seed-three-perforated", "the seed's three perforated baffles", "seed's"),
]

# The seed thesis's 3D figures over the accelerated second (issue 14): peak H/L, tau of the peak,
# the area under its curve (its definition is not given) and, for the perforated design, its
# baffle volume in dm^3.
SEED = {
    "rajagounder-two-baffles": "peak 0.1464 at tau 0.37, area 0.054",
    "seed-three-perforated": "peak 0.1367, area 0.0521, 0.4499 dm^3",
}


def load(folder):
    mpath = os.path.join(folder, "metrics.json")
    if not os.path.exists(mpath):
        return None
    with open(mpath) as f:
        m = json.load(f)
    with open(os.path.join(folder, "timeseries.csv")) as f:
        series = list(csv.DictReader(f))
    rows = [(float(r["tau"]), float(r["h_over_l"])) for r in series]
    jump = jump_at_peak([(float(r["t"]), float(r["h_right"]), float(r["max_speed"])) for r in series])
    return m, rows, jump


# how the report names each boundary model of metrics.json's `boundary`, and the runs' command
WALLS = {
    "fixed-particles": (
        "DBC walls (`[solver] boundary = \"fixed-particles\"`, the default until session 27: the "
        "shipped designs as copied into designs/dbc/, nothing else changed)",
        "designs/dbc",
        "the DBC wall's gap (the liquid stands about half a dx off it)",
    ),
    "mdbc": (
        "mDBC walls, the default since session 27 (`[solver] boundary = \"mdbc\"`)",
        "designs",
        "the mDBC wall layer (the liquid takes its density at the ghost nodes and comes closer "
        "to the face than with DBC)",
    ),
}


def walls_of(root):
    """The boundary model of every run under root (metrics.json's `boundary`, DBC if absent)."""
    found = set()
    for name in sorted(os.listdir(root)):
        mpath = os.path.join(root, name, "metrics.json")
        if os.path.exists(mpath):
            with open(mpath) as f:
                found.add(json.load(f).get("boundary", "fixed-particles"))
    if len(found) != 1 or next(iter(found)) not in WALLS:
        sys.exit(f"{root}: the runs' walls are {sorted(found)}; one report takes one model of {sorted(WALLS)}")
    return next(iter(found))


def phase(m, name):
    for p in m["phases"]:
        if p["phase"] == name:
            return p
    return None


def svg_plot(curves, title, path):
    """curves: [(label, colour, dash, [(tau, h_over_l)])] -> a plain SVG line chart."""
    w, h, ml, mr, mt, mb = 640, 400, 60, 170, 30, 45
    taus = [t for _, _, _, c in curves for t, _ in c]
    hs = [v for _, _, _, c in curves for _, v in c]
    if not taus:
        return
    x0, x1 = 0.0, max(taus)
    y0, y1 = 0.0, max(hs) * 1.05
    sx = lambda t: ml + (t - x0) / (x1 - x0) * (w - ml - mr)
    sy = lambda v: h - mb - (v - y0) / (y1 - y0) * (h - mt - mb)
    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<text x="{ml}" y="18">{title}</text>',
        f'<line x1="{ml}" y1="{h - mb}" x2="{w - mr}" y2="{h - mb}" stroke="black"/>',
        f'<line x1="{ml}" y1="{mt}" x2="{ml}" y2="{h - mb}" stroke="black"/>',
        f'<text x="{(ml + w - mr) / 2}" y="{h - 8}" text-anchor="middle">tau = t sqrt(a/L)</text>',
        f'<text x="14" y="{(mt + h - mb) / 2}" transform="rotate(-90 14 {(mt + h - mb) / 2})" text-anchor="middle">H/L at the right wall</text>',
    ]
    for k in range(6):
        t = x0 + (x1 - x0) * k / 5
        v = y0 + (y1 - y0) * k / 5
        out.append(f'<text x="{sx(t):.1f}" y="{h - mb + 15}" text-anchor="middle">{t:.2f}</text>')
        out.append(f'<text x="{ml - 5}" y="{sy(v) + 4:.1f}" text-anchor="end">{v:.3f}</text>')
        out.append(f'<line x1="{ml}" y1="{sy(v):.1f}" x2="{w - mr}" y2="{sy(v):.1f}" stroke="#ddd"/>')
    for i, (label, colour, dash, c) in enumerate(curves):
        pts = " ".join(f"{sx(t):.1f},{sy(v):.1f}" for t, v in c)
        out.append(f'<polyline fill="none" stroke="{colour}" stroke-width="1.5" stroke-dasharray="{dash}" points="{pts}"/>')
        ly = mt + 15 + 18 * i
        out.append(f'<line x1="{w - mr + 10}" y1="{ly}" x2="{w - mr + 35}" y2="{ly}" stroke="{colour}" stroke-width="1.5" stroke-dasharray="{dash}"/>')
        out.append(f'<text x="{w - mr + 40}" y="{ly + 4}">{label}</text>')
    out.append("</svg>")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")

# Which measurement (src/tank/gauge.rs MEASUREMENT; results/README.md lists what each changed) and
# which session made each dx's runs, for runs made before metrics.json recorded its measurement
# (session 20); where every run of a dx records it, the report reads it from there instead.
MADE = {
    "5mm": "measurement v5, session 19; 3D in mixed precision, the default since session 18",
    "3.5mm": "measurement v5, session 21; 3D in mixed precision, the default since session 18",
}


def rel(a, b):
    """(a - b) / b in percent, as text."""
    return f"{100.0 * (a - b) / b:+.1f} %" if b else "-"


def comparison(runs, dxs, walls):
    """The 3D-against-2D and the 5-against-3.5 mm differences, from the runs' metrics."""
    out = ["## 3D against 2D\n"]
    out.append(
        "| design | dx | whole peak H/L, 3D vs 2D | accel. integral | free integral | "
        "peak sloshing force |"
    )
    out.append("|---|---|---|---|---|---|")
    for design, label, _ in DESIGNS:
        for dx in dxs:
            r = runs.get((design, dx), {})
            if 3 not in r or 2 not in r:
                continue
            m3, m2 = r[3], r[2]
            a3, a2 = phase(m3, "acceleration"), phase(m2, "acceleration")
            f3, f2 = phase(m3, "free"), phase(m2, "free")
            out.append(
                f"| {label} | {dx} | {rel(m3['peak_h_over_l'], m2['peak_h_over_l'])} | "
                f"{rel(a3['integrated_sloshing'], a2['integrated_sloshing'])} | "
                f"{rel(f3['integrated_sloshing'], f2['integrated_sloshing']) if f3 and f2 else '-'} | "
                f"{rel(m3['peak_sloshing_force'], m2['peak_sloshing_force'])} |"
            )
    out.append(
        "\nWhere they differ and why: the 2D model has no side walls (an infinitely wide tank), "
        f"the 3D one has two, each with {WALLS[walls][2]} "
        "and the shear of its wall layer, which the table's differences include; and holes "
        "are real only in 3D: in 2D a row of holes is a "
        "slot of the same open area per width, which the generator refuses below dx (the seed's "
        "perforated baffles at 5 and 3.5 mm), so that design has no 2D counterpart here.\n"
    )
    if len(dxs) > 1:
        fine, coarse = dxs[0], dxs[-1]
        out.append(f"## 3D: {fine} against {coarse}\n")
        out.append(
            "| design | whole peak H/L | whole integral | accel. peak H/L | volume drift | "
            "baffle volume (m^3) |"
        )
        out.append("|---|---|---|---|---|---|")
        for design, label, _ in DESIGNS:
            a = runs.get((design, fine), {}).get(3)
            b = runs.get((design, coarse), {}).get(3)
            if a is None or b is None:
                continue
            out.append(
                f"| {label} | {a['peak_h_over_l']:.4f} vs {b['peak_h_over_l']:.4f} "
                f"({rel(a['peak_h_over_l'], b['peak_h_over_l'])}) | "
                f"{a['integrated_sloshing']:.4f} vs {b['integrated_sloshing']:.4f} "
                f"({rel(a['integrated_sloshing'], b['integrated_sloshing'])}) | "
                f"{phase(a, 'acceleration')['peak_h_over_l']:.4f} vs "
                f"{phase(b, 'acceleration')['peak_h_over_l']:.4f} | "
                f"{a['max_volume_drift']:.1e} vs {b['max_volume_drift']:.1e} | "
                f"{a['baffle_volume_m3']:.3e} vs {b['baffle_volume_m3']:.3e} |"
            )
        out.append(
            "\nThe baffles are built on each dx's lattice (thickness, height and holes in whole "
            "particle rows), so the realised baffle volume differs between the two dx (last "
            "column): part of each change is the geometry's, not the resolution's. The "
            "integrated sloshing also carries the free phase, which moves by about 1 % under a "
            "1e-7 change of dx (results/bench/precision.md).\n"
        )
    return out


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "results/tank-3d"
    walls = walls_of(root)
    wall_text, design_dir, _ = WALLS[walls]
    env = (
        ""
        if (design_dir, root) == ("designs", "results/tank-3d")
        else f"DESIGN_DIR={design_dir} OUT_DIR={root} "
    )
    report_arg = "" if root == "results/tank-3d" else f" {root}"
    dxs = sorted(
        {
            name.rsplit("-", 1)[1]
            for name in os.listdir(root)
            if os.path.isdir(os.path.join(root, name)) and name.endswith("mm")
        }
    )
    md = ["# The tank in 3D against 2D\n"]
    md.append(
        "The three shipped designs (Rajagounder tank 0.370 x 0.140 x 0.30 m, 25 % fill, "
        "a = 1.6 m/s^2 for 1 s, then 1.5 s free: end 2.5 s) run by `sloshing-opt eval` in 3D and in "
        "2D at the same dx (heights at the wall faces extrapolated from gauge lines 15 and 30 mm off "
        "them, each reading the liquid column standing on the floor; the exact tank at every dx; "
        f"Fourtakas diffusion; {wall_text}; each dx's section names the measurement "
        f"version that made it). Runs: `{env}scripts/tank_3d_runs.sh {' '.join(f'{float(d[:-2]) / 1000:g}' for d in reversed(dxs))}` (each line is "
        f"`sloshing-opt eval {design_dir}/<design>.toml --dim D --dx DX --out "
        f"{root}/<design>-<D>d-<DX>`); this report: `python3 scripts/tank_3d_report.py{report_arg}`. "
        "A dim marked `mixed` ran the f32 force loop (the 3D default), which reproduces the "
        "f64 peak H/L and volume drift of these designs within 0.5 % at 5 mm, and the integrated "
        "sloshing within its sensitivity to a 1e-7 change of dx (results/bench/precision.md). "
        "Wall times are of this 2-core machine (the DBC runs of sessions 19 and 21 were measured "
        "while other work, tests and builds, shared the cores at times: upper bounds).\n"
    )
    colours = ["#1f77b4", "#d62728", "#2ca02c"]
    runs = {}
    for dxs_name in dxs:
        md.append(f"## dx = {dxs_name}\n")
        recorded = set()
        for design, _, _ in DESIGNS:
            for dim in (3, 2):
                mpath = os.path.join(root, f"{design}-{dim}d-{dxs_name}", "metrics.json")
                if os.path.exists(mpath):
                    with open(mpath) as f:
                        recorded.add(json.load(f).get("measurement"))
        if recorded and None not in recorded:
            md.append(
                f"Made with measurement {', '.join(sorted(recorded))} (as each run's "
                "metrics.json records it).\n"
            )
        elif dxs_name in MADE:
            md.append(f"Made with {MADE[dxs_name]}.\n")
        md.append(
            "| design | dim | baffle volume (m^3) | particles | steps | wall time (s) | status | accel.: peak H/L | tau | "
            "integral | free: peak H/L | integral | whole: peak H/L | integral | peak surface / L | "
            "peak sloshing force (N) | volume drift | seed (3D, 1 s) |"
        )
        md.append("|" + "---|" * 18)
        curves = []
        jumps = []
        for k, (design, label, short) in enumerate(DESIGNS):
            have_3d = False
            for dim in (3, 2):
                run = load(os.path.join(root, f"{design}-{dim}d-{dxs_name}"))
                have_3d = have_3d or (run is not None and dim == 3)
                if run is None:
                    if dim == 2 and have_3d:
                        md.append(
                            f"| {label} | 2D | refused by the generator at this dx "
                            "(`sloshing-opt eval` prints why) |" + " |" * 15
                        )
                    continue
                m, rows, jump = run
                acc, free = phase(m, "acceleration"), phase(m, "free")
                fr = (
                    (f"{free['peak_h_over_l']:.4f}", f"{free['integrated_sloshing']:.4f}")
                    if free
                    else ("-", "-")
                )
                mixed = " mixed" if m.get("precision") == "mixed" else ""
                runs.setdefault((design, dxs_name), {})[dim] = m
                md.append(
                    f"| {label} | {dim}D{mixed} | {m['baffle_volume_m3']:.3e} | {m['fluid_particles'] + m['boundary_particles']:,} | "
                    f"{m['steps']:,} | {m['wall_seconds']:.0f} | {m['status']} | "
                    f"{acc['peak_h_over_l']:.4f} | {acc['peak_tau']:.3f} | "
                    f"{acc['integrated_sloshing']:.4f} | {fr[0]} | {fr[1]} | "
                    f"{m['peak_h_over_l']:.4f} | {m['integrated_sloshing']:.4f} | "
                    f"{m['peak_surface_over_l']:.4f} | {m['peak_sloshing_force']:.2f} | "
                    f"{m['max_volume_drift']:.1e} | {SEED.get(design, '-') if dim == 3 else '-'} |"
                )
                curves.append(
                    (f"{short} {dim}D", colours[k], "" if dim == 3 else "5,3", rows)
                )
                if jump:
                    t, _, dh, dt, v = jump
                    jumps.append(
                        f"{label} {dim}D, {m['peak_h_over_l']:.4f} at t = {t:.3f} s: +{dh * 1000:.1f} mm "
                        f"in {dt * 1000:.1f} ms, the fastest particle at {v:.2f} m/s"
                    )
        md.append(
            "\nWhole-run peaks read at a jump of the right wall's height (its last rise faster than "
            f"{JUMP_FACTOR:g}x the fastest particle: liquid above a gap joining the column a gauge "
            "line reads, and the face extrapolation running past a crest that stands off the wall, "
            "docs/experiments/README.md, \"The no-baffle tank's free-phase jump\"): "
            + ("; ".join(jumps) if jumps else "none")
            + "."
        )
        plot = f"hl_tau_{dxs_name}.svg"
        svg_plot(curves, f"H/L against tau, dx = {dxs_name} (solid 3D, dashed 2D)", os.path.join(root, plot))
        md.append(f"\n![H/L against tau at dx = {dxs_name}]({plot})\n")
    md.extend(comparison(runs, dxs, walls))
    with open(os.path.join(root, "report.md.tmp"), "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(root, "report.md.tmp"), os.path.join(root, "report.md"))


if __name__ == "__main__":
    main()
