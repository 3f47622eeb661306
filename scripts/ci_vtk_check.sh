#!/usr/bin/env bash
# Round trip of every kind of VTK file the tool writes through Kitware's VTK reader:
# .vtp frames and their .pvd series (eval and run), legacy .vtk in binary and ASCII (export).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -c "import vtk" 2>/dev/null || python3 -m pip install --quiet vtk
bin=target/release/sloshing-opt
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
$bin run designs/scenes/cube-drop.toml --quiet --out "$tmp/cube"
python3 scripts/vtk_roundtrip.py "$tmp/cube/frames/cube-drop.pvd" 2452 velocity density pressure id
$bin eval designs/rajagounder-no-baffle.toml --dim 2 --end-time 0.05 --vtk-every 4 --quiet --out "$tmp/eval"
python3 scripts/vtk_roundtrip.py "$tmp/eval/frames/rajagounder-no-baffle.pvd" 1166 velocity density pressure id
$bin export designs/rajagounder-no-baffle.toml --dim 2 --out "$tmp/best.vtk" > /dev/null
python3 scripts/vtk_roundtrip.py "$tmp/best.vtk" 1166 velocity density pressure id
$bin export designs/rajagounder-no-baffle.toml --dim 2 --ascii --out "$tmp/best_ascii.vtk" > /dev/null
python3 scripts/vtk_roundtrip.py "$tmp/best_ascii.vtk" 1166 velocity density pressure id
