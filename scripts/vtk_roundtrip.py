#!/usr/bin/env python3
"""Read files written by sloshing-opt with Kitware's own VTK reader and check them.

usage: vtk_roundtrip.py FILE POINTS ARRAY [ARRAY ...]

FILE is a .vtp frame, a .pvd series (every frame it lists is read) or a legacy .vtk file
(binary or ASCII). POINTS is the expected number of particles; each ARRAY must exist as point
data. Exits non-zero with a message on the first mismatch.
"""
import sys
import os
import xml.etree.ElementTree as ET

import vtk  # Kitware's package: pip install vtk


def read(path):
    if path.endswith(".vtp"):
        r = vtk.vtkXMLPolyDataReader()
    elif path.endswith(".vtk"):
        r = vtk.vtkGenericDataObjectReader()
        # legacy files hold several SCALARS sections; by default VTK's reader keeps only the
        # first, while ParaView reads them all: ask for all, as ParaView does
        r.ReadAllScalarsOn()
        r.ReadAllVectorsOn()
    else:
        raise SystemExit(f"{path}: unknown extension")
    r.SetFileName(path)
    r.Update()
    out = r.GetOutput()
    if out is None or out.GetNumberOfPoints() == 0:
        raise SystemExit(f"{path}: VTK read no points")
    return out


def check(path, points, arrays):
    d = read(path)
    n = d.GetNumberOfPoints()
    if n != points:
        raise SystemExit(f"{path}: {n} points, expected {points}")
    pd = d.GetPointData()
    names = [pd.GetArrayName(i) for i in range(pd.GetNumberOfArrays())]
    for a in arrays:
        if a not in names:
            raise SystemExit(f"{path}: no point array {a!r} (has {names})")
    return n


def main():
    if len(sys.argv) < 3:
        raise SystemExit(__doc__)
    path, points, arrays = sys.argv[1], int(sys.argv[2]), sys.argv[3:]
    if path.endswith(".pvd"):
        files = [ds.get("file") for ds in ET.parse(path).getroot().iter("DataSet")]
        if not files:
            raise SystemExit(f"{path}: no DataSet entries")
        for f in files:
            check(os.path.join(os.path.dirname(path), f), points, arrays)
        print(f"{path}: {len(files)} frames, {points} points each, arrays {arrays}: ok")
    else:
        check(path, points, arrays)
        print(f"{path}: {points} points, arrays {arrays}: ok")


main()
