#!/usr/bin/env bash
# The runs of results/tank-3d/report.md: the three shipped designs in 3D and 2D at each dx given
# (default 0.005; the issue also asks for 0.0035, about 40 minutes per 3D design on 2 cores).
# Usage: scripts/tank_3d_runs.sh [DX ...]; then python3 scripts/tank_3d_report.py
# DESIGNS="a b" limits the run to those designs (default: the three shipped ones).
# PRECISION=f64 or mixed in the environment runs the 3D evaluations with `--precision P`
# (unset: the solver's default, mixed in 3D since session 18, the f32 force loop, about 1.7x
# faster in 3D: results/bench/precision.md; the report prints each run's precision).
# DESIGN_DIR (default designs, mDBC walls since session 27) is where the design files are read,
# OUT_DIR (default results/tank-3d, the mDBC runs under measurement v6 since session 28) where
# the runs go: DESIGN_DIR=designs/dbc OUT_DIR=results/tank-3d-dbc runs the same designs with DBC
# walls (results/tank-3d-dbc, measurement v5, sessions 19 and 21, results/tank-3d until
# session 28).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${SLOSHING_OPT:-target/release/sloshing-opt}
for dx in "${@:-0.005}"; do
  mm=$(python3 -c "print(f'{float(\"$dx\") * 1000:g}mm')")
  for d in ${DESIGNS:-rajagounder-no-baffle rajagounder-two-baffles seed-three-perforated}; do
    for dim in 3 2; do
      # a design the generator cannot build at this dx (the seed's holes in 2D at 5 mm) is
      # refused with the reason and left out of the report
      extra=()
      if [ "$dim" = 3 ] && [ -n "${PRECISION:-}" ]; then extra=(--precision "$PRECISION"); fi
      "$bin" eval "${DESIGN_DIR:-designs}/$d.toml" --dim "$dim" --dx "$dx" --quiet "${extra[@]}" --out "${OUT_DIR:-results/tank-3d}/$d-${dim}d-$mm" ||
        echo "$d ${dim}D at dx = $dx: refused (exit $?), not in the report"
    done
  done
done
