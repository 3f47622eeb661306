#!/usr/bin/env python3
"""How far a search's verified objectives move under a change of rounding: an ensemble of each
verified design's verification run.

The free phase's breaking waves and the jets over the baffles amplify any change of rounding
(results/bench/README.md: the integrated sloshing moves by about 1 % under a 1e-7 change of dx),
so two verified designs whose J differ by less than that spread are not ranked by one run each.
This script reruns each named design of a finished search as it was verified
(`SEARCH_DIR/verified/<name>.toml`, written by `sloshing-opt search`) with dx multiplied by
1 + k 1e-7 (k = 1..N), takes the search's own verification row as k = 0, computes each run's J
with the search's objective against the search's verification no-baffle row (held fixed: a
perturbed reference would scale every J alike), and writes a markdown table of the mean and
standard deviation of J and its parts per design.

    python3 scripts/verify_ensemble.py BIN SEARCH_DIR OUT_DIR --designs a,b [--ensemble N]

Each run's folder is OUT_DIR/<design>-p<k>; a run whose metrics.json exists is not run again
(delete the folder to redo it). The table goes to OUT_DIR/ensemble.md and stdout.
"""
import csv
import json
import subprocess
import sys
import tomllib
from pathlib import Path

from ensemble_tools import arg, spread, write_table


def main():
    if len(sys.argv) < 4 or "--designs" not in sys.argv:
        print(__doc__)
        return 2
    binary, search_dir, out = sys.argv[1], Path(sys.argv[2]), Path(sys.argv[3])
    names = arg("--designs", "").split(",")
    n = int(arg("--ensemble", "3"))
    record = json.loads((search_dir / "search.json").read_text())
    obj = record["search"]["objective"]
    t = record["search"]["space"]["thickness"]
    t_max = max(t) if isinstance(t, list) else t  # a range or one fixed value
    rows = list(csv.DictReader(open(search_dir / "evaluations.csv")))
    ver = [r for r in rows if r["role"] == "verification"]
    ref = next(r for r in ver if r["design"].endswith("-no-baffle"))
    peak_key = "peak_surface_over_l" if obj["peak_at"] == "anywhere" else "peak_h_over_l"
    p0, rest0, s0, f0 = (float(ref[k]) for k in
                         (peak_key, "rest_h_over_l", "integrated_sloshing", "peak_sloshing_force"))
    out.mkdir(parents=True, exist_ok=True)

    def parts(m, volume, v1):
        """J and its parts for a run's figures (as src/search/evaluator.rs computes them)."""
        peak = obj["peak_weight"] * (m[peak_key] - m["rest_h_over_l"]) / (p0 - rest0)
        slosh = obj["sloshing_weight"] * m["integrated_sloshing"] / s0
        vol = obj["volume_weight"] * volume / v1
        force = obj["force_weight"] * m["peak_sloshing_force"] / f0 if f0 else 0.0
        return peak + slosh + vol + force, peak, slosh

    lines = [
        f"Search `{record['search']['name']}` ({search_dir}), measurement "
        f"{record.get('measurement', '?')}, verification precision "
        f"{record.get('precision', ['?', '?'])[1]}; each design's verification row (k = 0) and "
        f"{n} runs with dx (1 + k 1e-7), k = 1..{n}; J against the verification no-baffle row "
        f"(row {ref['index']}). Reproduce: `python3 scripts/verify_ensemble.py BIN {search_dir} "
        f"{out} --designs {','.join(names)} --ensemble {n}`.",
        "",
        "| design | J of the row | J mean | J std (% of mean) | J min..max | peak part mean (std %) "
        "| sloshing part mean (std %) | runs |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name in names:
        row = next(r for r in ver if r["design"] == name)
        design = search_dir / "verified" / f"{name}.toml"
        tank = tomllib.loads(design.read_text())["tank"]
        v1 = t_max * tank["height"] * tank["width"]
        dx = float(row["dx"])
        volume = float(row["final_volume_m3"])
        figures = [{k: float(row[k]) for k in
                    (peak_key, "rest_h_over_l", "integrated_sloshing", "peak_sloshing_force")}]
        for k in range(1, n + 1):
            folder = out / f"{name}-p{k}"
            metrics = folder / "metrics.json"
            if not metrics.exists():
                cmd = [binary, "eval", str(design), "--dx", repr(dx * (1 + k * 1e-7)),
                       "--out", str(folder), "--quiet"]
                print("running:", " ".join(cmd), flush=True)
                subprocess.run(cmd, check=True)
            figures.append(json.loads(metrics.read_text()))
        js = [parts(m, volume, v1) for m in figures]
        j = [x[0] for x in js]
        mean, std = spread(j)
        pk = [x[1] for x in js]
        sl = [x[2] for x in js]

        def ms(v):
            m, s = spread(v)
            return f"{m:.4f} ({100 * s / m:.1f} %)"

        lines.append(
            f"| {name} | {float(row['objective']):.4f} (recomputed {j[0]:.4f}) | {mean:.4f} | "
            f"{std:.4f} ({100 * std / mean:.1f} %) | {min(j):.4f}..{max(j):.4f} | {ms(pk)} | "
            f"{ms(sl)} | {len(j)} |"
        )
    write_table(out / "ensemble.md", lines)
    return 0


if __name__ == "__main__":
    sys.exit(main())
