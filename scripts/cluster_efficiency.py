#!/usr/bin/env python3
"""How many pairs a cluster-pair force loop would compute, against the pairs it needs, at the
tank's kernel support (issue 16, results/bench/README.md).

A cluster-pair loop (GROMACS's, Pall and Hess 2013, Comput. Phys. Commun. 184) groups a few
particles that are close in space into a cluster stored contiguously, lists cluster pairs whose
bounding boxes are closer than the list radius, and computes every particle pair of a listed
cluster pair in SIMD lanes with vector loads (no gather), masking the pairs beyond the support.
It pays when the lanes' extra pairs cost less than the gather and sift they save; the fraction
of computed pairs that are needed (the efficiency) falls as the support holds fewer particles.

This counts it on a cubic lattice of spacing dx = 1 (the liquid at rest, the best case: a
moving liquid's clusters are less compact), with the shipped designs' kernel: h = 1.2 dx,
support 2h = 2.4 dx, list radius 2.4 (1 + skin) with the default skin 0.1. Clusters are compact
lattice blocks (the best a sort within cells could make). For each cluster shape it prints the
needed pairs per particle (both directions, within the support), the computed ones (every pair
of every cluster pair whose boxes are closer than the list radius) and their ratio, and the
same for today's per-particle lists (partners within the list radius, sifted to the support).

    python3 scripts/cluster_efficiency.py [--h 1.2] [--skin 0.1] [--n 16]
"""
import itertools
import sys


def arg(name, default):
    return float(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


def main():
    h, skin, n = arg("--h", 1.2), arg("--skin", 0.1), int(arg("--n", 16))
    r, rl = 2.0 * h, 2.0 * h * (1.0 + skin)
    pts = list(itertools.product(range(n), repeat=3))

    def d2(p, q):
        return sum((p[a] - q[a]) ** 2 for a in range(3))

    # today's lists: partners of an interior particle within the list radius, and within r
    c = (n // 2,) * 3
    listed = sum(1 for q in pts if q != c and d2(c, q) < rl * rl)
    needed = sum(1 for q in pts if q != c and d2(c, q) < r * r)
    print(f"h = {h} dx, support {r:.2f} dx, list radius {rl:.2f} dx")
    print(f"per-particle lists: needed {needed}, listed {listed}, "
          f"efficiency {needed / listed:.2f} (the rest is sifted out)")
    for shape in [(2, 1, 1), (2, 2, 1), (2, 2, 2), (4, 1, 1), (4, 2, 1)]:
        clusters = {}
        for p in pts:
            clusters.setdefault(tuple(p[a] // shape[a] for a in range(3)), []).append(p)
        box = {k: ([min(p[a] for p in v) for a in range(3)], [max(p[a] for p in v) for a in range(3)])
               for k, v in clusters.items()}
        margin = int(rl) + 2
        inner = [k for k, (lo, hi) in box.items()
                 if all(margin <= lo[a] and hi[a] < n - margin for a in range(3))]
        need = comp = 0
        for i in inner:
            lo, hi = box[i]
            for j, (l2, h2) in box.items():
                gap2 = sum(max(0, l2[a] - hi[a], lo[a] - h2[a]) ** 2 for a in range(3))
                if gap2 < rl * rl:
                    comp += len(clusters[i]) * len(clusters[j])
                    need += sum(1 for p in clusters[i] for q in clusters[j]
                                if p != q and d2(p, q) < r * r)
        per = len(inner) * len(clusters[inner[0]])
        print(f"clusters of {shape[0]}x{shape[1]}x{shape[2]}: needed {need / per:.0f}, "
              f"computed {comp / per:.0f} per particle, efficiency {need / comp:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
