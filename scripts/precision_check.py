#!/usr/bin/env python3
"""Mixed precision against f64 on the shipped designs (issue 16, "precision where it pays").

Runs `sloshing-opt eval DESIGN --dim D --precision P` for the three shipped designs, in 2D and
in 3D (the designs' own dx = 5 mm, the whole 2.5 s run; the seed's perforated design in 2D
at 3 mm), with P = f64 and mixed, and writes a
markdown table of peak H/L, integrated sloshing, peak surface height, peak sloshing force and
volume drift with the relative differences, plus the wall times (which are only comparable
when the machine was quiet: the command says so in the table).

    python3 scripts/precision_check.py BIN OUT_DIR [--dims 2,3] [--ensemble N] [--designs a,b]

With --ensemble N the f64 run is repeated N times with dx multiplied by 1 + k 1e-7
(k = 1..N): a perturbation of the size of f32 rounding. The spread of those runs is how far a
figure moves under any change of rounding (the free phase's breaking waves amplify it), the
yardstick for the mixed run's difference.

Each run's folder is OUT_DIR/<design>-<dim>d-<precision>; a run whose metrics.json exists is
not run again (delete the folder to redo it).
"""
import json
import subprocess
import sys
from pathlib import Path

DESIGNS = ["rajagounder-no-baffle", "rajagounder-two-baffles", "seed-three-perforated"]
FIGURES = [
    ("peak_h_over_l", "peak H/L"),
    ("integrated_sloshing", "integrated sloshing"),
    ("peak_surface_over_l", "peak surface / L"),
    ("peak_sloshing_force", "peak sloshing force (N)"),
]


# the seed's perforated baffles cannot be built in 2D at 5 mm (their holes become a slot
# thinner than dx): its 2D runs are at 3 mm, as elsewhere in results/
DX_2D = {"seed-three-perforated": "0.003"}


def run(binary, design, dim, precision, out, k=0):
    folder = out / (f"{design}-{dim}d-{precision}" + (f"-p{k}" if k else ""))
    metrics = folder / "metrics.json"
    if not metrics.exists():
        cmd = [binary, "eval", f"designs/{design}.toml", "--dim", str(dim),
               "--precision", precision, "--out", str(folder), "--quiet"]
        dx = float(DX_2D.get(design, "0.005")) if dim == 2 else 0.005
        if k or (dim == 2 and design in DX_2D):
            cmd += ["--dx", repr(dx * (1 + k * 1e-7))]
        print("running:", " ".join(cmd), flush=True)
        subprocess.run(cmd, check=True)
    return json.loads(metrics.read_text())


def main():
    if len(sys.argv) < 3:
        print(__doc__)
        return 2
    binary, out = sys.argv[1], Path(sys.argv[2])
    dims = [2, 3]
    if "--dims" in sys.argv:
        dims = [int(d) for d in sys.argv[sys.argv.index("--dims") + 1].split(",")]
    designs = DESIGNS
    if "--designs" in sys.argv:
        designs = sys.argv[sys.argv.index("--designs") + 1].split(",")
    ensemble = 0
    if "--ensemble" in sys.argv:
        ensemble = int(sys.argv[sys.argv.index("--ensemble") + 1])
    out.mkdir(parents=True, exist_ok=True)
    lines = [
        "| design | dim | figure | f64 | mixed | difference |"
        + (f" f64 spread under 1e-7 perturbations (std of {ensemble + 1} runs) | mixed off the f64 mean |" if ensemble else ""),
        "|---|---|---|---|---|---|" + ("---|---|" if ensemble else ""),
    ]
    worst = 0.0
    times = []
    for dim in dims:
        for design in designs:
            a = run(binary, design, dim, "f64", out)
            b = run(binary, design, dim, "mixed", out)
            ens = [a] + [run(binary, design, dim, "f64", out, k) for k in range(1, ensemble + 1)]
            for key, name in FIGURES:
                x, y = a[key], b[key]
                rel = (y - x) / abs(x) if x else 0.0
                if key in ("peak_h_over_l", "integrated_sloshing"):
                    worst = max(worst, abs(rel))
                row = f"| {design} | {dim}D | {name} | {x:.5g} | {y:.5g} | {100 * rel:+.3f} % |"
                if ensemble:
                    vals = [e[key] for e in ens]
                    mean = sum(vals) / len(vals)
                    std = (sum((v - mean) ** 2 for v in vals) / (len(vals) - 1)) ** 0.5
                    z = (y - mean) / std if std > 0 else float("inf") if y != mean else 0.0
                    row += f" {100 * std / abs(mean):.3f} % | {z:+.1f} std |"
                lines.append(row)
            x, y = a["max_volume_drift"], b["max_volume_drift"]
            lines.append(
                f"| {design} | {dim}D | max volume drift (fraction of the liquid) | {x:.3e} | {y:.3e} | {y - x:+.1e} of the volume |"
                + (" | |" if ensemble else "")
            )
            times.append(
                f"| {design} | {dim}D | {a['steps']} | {a['wall_seconds']:.1f} | {b['wall_seconds']:.1f} | {a['wall_seconds'] / b['wall_seconds']:.2f}x |"
            )
    text = "\n".join(lines)
    text += f"\n\nLargest difference in peak H/L or integrated sloshing: {100 * worst:.3f} %.\n\n"
    text += "| design | dim | steps | f64 wall (s) | mixed wall (s) | speed-up |\n|---|---|---|---|---|---|\n"
    text += "\n".join(times) + "\n"
    (out / "check.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
