#!/usr/bin/env python3
"""List the particles of a VTK frame (a .vtp written by `sloshing-opt eval --vtk-every N` or
`run`) that lie in a box, highest first: what a gauge line sees, particle by particle.

    python3 scripts/frame_particles.py FRAME.vtp X0 X1 Z0 Z1 [--group G] [--top N]

X is the first coordinate and Z the vertical one (the frame's third: 2D frames are written in the
x-z plane, y = 0). Each line: particle index, group (the frame's `id` array: 0 the liquid, then the
wall and body parts in the order the scene builds them), x, z (m), vx, vz (m/s), density
(kg/m^3). `--group G` keeps one group (default: all), `--top N` prints the N highest (default:
all). Needs only the standard library: the frame's arrays are inline base64 with a UInt64 byte
count in front (vtkio's XML binary format).
"""
import argparse
import base64
import re
import struct
import sys

TYPES = {"Float64": "d", "Float32": "f", "Int64": "q", "UInt64": "Q", "Int32": "i",
         "UInt32": "I", "Int8": "b", "UInt8": "B"}
ARRAY = re.compile(
    r'<DataArray type="(\w+)"(?: Name="(\w+)")? format="binary"'
    r'(?: NumberOfComponents="(\d+)")?>([^<]*)</DataArray>')


def read_frame(path):
    """The frame's arrays by name (`points` for the coordinates), each a list of tuples or
    numbers."""
    text = open(path, encoding="ascii").read()
    arrays = {}
    for ty, name, comps, data in ARRAY.findall(text):
        raw = base64.b64decode(data.strip())
        nbytes = struct.unpack("<Q", raw[:8])[0]
        fmt = TYPES[ty]
        values = struct.unpack("<%d%s" % (nbytes // struct.calcsize(fmt), fmt), raw[8:8 + nbytes])
        comps = int(comps or 1)
        if comps > 1:
            values = [values[i:i + comps] for i in range(0, len(values), comps)]
        arrays[name or "points"] = values
    missing = {"points", "velocity", "density", "id", "particle"} - arrays.keys()
    if missing:
        sys.exit(f"{path}: not a sloshing-opt frame (no {', '.join(sorted(missing))} array)")
    return arrays


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("frame")
    for k in ("x0", "x1", "z0", "z1"):
        ap.add_argument(k, type=float)
    ap.add_argument("--group", type=int)
    ap.add_argument("--top", type=int)
    a = ap.parse_args()
    f = read_frame(a.frame)
    rows = [(p[2], k, g, p[0], v[0], v[2], rho)
            for p, v, rho, g, k in zip(f["points"], f["velocity"], f["density"], f["id"],
                                       f["particle"])
            if a.x0 <= p[0] <= a.x1 and a.z0 <= p[2] <= a.z1
            and (a.group is None or g == a.group)]
    rows.sort(reverse=True)
    print("particle group x z vx vz density")
    for z, k, g, x, vx, vz, rho in rows[:a.top]:
        print(f"{k} {g} {x:.4f} {z:.4f} {vx:.3f} {vz:.3f} {rho:.1f}")


if __name__ == "__main__":
    main()
