#!/usr/bin/python3
"""Generates the closed link meshes of the bundled cranes (models/<crane>/meshes).

Every mesh is written in its link frame, in meters, as binary STL. The shapes follow the parts of
a knuckle-boom crane: a pedestal, a slewing column, box-section booms, a telescopic extension, a
swing link, a rotator and a two-claw grabber. Each part is a union of closed shells (boxes,
cylinders, swept plates), so the whole mesh is watertight.

    /usr/bin/python3 scripts/generate_crane_meshes.py [--crane hiab_xs033|patu655] [OUTPUT_DIR]

hiab_xs033 is the XS 033-like loader crane of the paper; patu655 a PATU 655-like forestry crane
(longer booms, a larger log grapple). Where each number comes from: each model's README.md.
"""
import argparse
import os
import struct
import sys

import numpy as np


class Mesh:
    def __init__(self):
        self.triangles = []  # list of (3, 3) arrays, counter-clockwise seen from outside

    def add(self, other):
        self.triangles.extend(other.triangles)
        return self

    def quad(self, a, b, c, d):
        self.triangles.append(np.array([a, b, c]))
        self.triangles.append(np.array([a, c, d]))

    def write_stl(self, path):
        with open(path, "wb") as f:
            f.write(b"craneguard generated crane mesh, meters".ljust(80, b" "))
            f.write(struct.pack("<I", len(self.triangles)))
            for t in self.triangles:
                n = np.cross(t[1] - t[0], t[2] - t[0])
                n = n / (np.linalg.norm(n) or 1.0)
                f.write(struct.pack("<12fH", *n, *t[0], *t[1], *t[2], 0))


def box(lo, hi):
    """Axis-aligned box between corners lo and hi."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    c = [np.array([hi[0] if i & 1 else lo[0], hi[1] if i & 2 else lo[1], hi[2] if i & 4 else lo[2]]) for i in range(8)]
    m = Mesh()
    for a, b, cc, d in [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]:
        m.quad(c[a], c[b], c[cc], c[d])
    return m


def tapered_box(x0, x1, half_y0, half_z0, half_y1, half_z1):
    """A box section along x whose cross-section shrinks from x0 to x1 (booms taper to the tip)."""
    def corners(x, hy, hz):
        return [np.array([x, -hy, -hz]), np.array([x, hy, -hz]), np.array([x, hy, hz]), np.array([x, -hy, hz])]
    a, b = corners(x0, half_y0, half_z0), corners(x1, half_y1, half_z1)
    m = Mesh()
    m.quad(a[0], a[3], a[2], a[1])  # x0 cap, normal -x
    m.quad(b[0], b[1], b[2], b[3])  # x1 cap, normal +x
    for i in range(4):
        j = (i + 1) % 4
        m.quad(a[i], a[j], b[j], b[i])
    return m


def cylinder(center, axis, radius, length, segments=24):
    """Closed cylinder; axis is 'x', 'y' or 'z'."""
    center = np.asarray(center, float)
    perm = {"x": (1, 2, 0), "y": (2, 0, 1), "z": (0, 1, 2)}[axis]

    def place(u, v, w):
        p = np.zeros(3)
        p[perm[0]], p[perm[1]], p[perm[2]] = u, v, w
        return center + p

    m = Mesh()
    h = length / 2
    ring = [(radius * np.cos(2 * np.pi * k / segments), radius * np.sin(2 * np.pi * k / segments)) for k in range(segments)]
    bottom_c, top_c = place(0, 0, -h), place(0, 0, h)
    for k in range(segments):
        (u0, v0), (u1, v1) = ring[k], ring[(k + 1) % segments]
        b0, b1, t0, t1 = place(u0, v0, -h), place(u1, v1, -h), place(u0, v0, h), place(u1, v1, h)
        m.triangles.append(np.array([bottom_c, b1, b0]))
        m.triangles.append(np.array([top_c, t0, t1]))
        m.quad(b0, b1, t1, t0)
    return m


def swept_plate(path_xz, thickness, half_width):
    """A plate of the given thickness swept along a polyline in the x-z plane, width along y."""
    path = [np.asarray(p, float) for p in path_xz]
    normals = []
    for i in range(len(path)):
        d = path[min(i + 1, len(path) - 1)] - path[max(i - 1, 0)]
        d = d / np.linalg.norm(d)
        normals.append(np.array([-d[1], d[0]]))
    rings = []
    for p, n in zip(path, normals):
        inner, outer = p - n * thickness / 2, p + n * thickness / 2
        rings.append([np.array([inner[0], -half_width, inner[1]]), np.array([outer[0], -half_width, outer[1]]),
                      np.array([outer[0], half_width, outer[1]]), np.array([inner[0], half_width, inner[1]])])
    m = Mesh()
    for a, b in zip(rings[:-1], rings[1:]):
        for i in range(4):
            j = (i + 1) % 4
            m.quad(a[i], b[i], b[j], a[j])
    s, e = rings[0], rings[-1]
    m.quad(s[0], s[3], s[2], s[1])
    m.quad(e[0], e[1], e[2], e[3])
    # The winding depends on which way the path runs: make the shell's signed volume positive.
    volume = sum(np.dot(t[0], np.cross(t[1], t[2])) for t in m.triangles) / 6.0
    if volume < 0:
        m.triangles = [t[::-1].copy() for t in m.triangles]
    return m


def claw(side, scale=1.0, half_width=0.15):
    """One claw: a curved plate from the grabber head out to ±0.31 m (× scale) and back under it."""
    s = 1.0 if side > 0 else -1.0
    arc = []
    for k in range(9):
        a = np.pi * 0.8 * k / 8  # from near-horizontal outwards, then curling under
        arc.append((s * scale * (0.10 + 0.20 * np.sin(a)), scale * (-0.58 - 0.38 * (1 - np.cos(a)) / 1.7)))
    return swept_plate(arc, 0.025 * scale, half_width)


def hiab_xs033_meshes():
    parts = {}
    # Pedestal on the carrier: the crane base frame sits on the ground, slew bearing at z = 0.5 m.
    parts["base"] = box([-0.40, -0.40, 0.0], [0.40, 0.40, 0.44]).add(cylinder([0, 0, 0.47], "z", 0.30, 0.06))
    # Slewing column, 1.15 m, lift pivot 0.10 m ahead of the slew axis at 1.10 m.
    parts["column"] = (box([-0.16, -0.16, 0.0], [0.16, 0.16, 1.02])
                       .add(cylinder([0, 0, 0.06], "z", 0.26, 0.12))
                       .add(box([-0.02, -0.20, 1.02], [0.20, 0.20, 1.18]))
                       .add(cylinder([-0.10, 0, 0.55], "y", 0.07, 0.42)))
    # Inner (lift) boom: box section 2.0 m between pivots, tapering towards the fold pivot.
    parts["boom"] = (tapered_box(-0.16, 2.10, 0.10, 0.12, 0.085, 0.095)
                     .add(cylinder([0.0, 0, 0], "y", 0.075, 0.26))
                     .add(cylinder([2.0, 0, 0], "y", 0.07, 0.24)))
    # Jib (outer boom): 1.60 m box section; the extension runs inside it.
    parts["jib"] = (tapered_box(-0.22, 1.60, 0.085, 0.10, 0.075, 0.085)
                    .add(box([-0.30, -0.06, 0.10], [0.05, 0.06, 0.22])))
    # Telescopic extension: 1.35 m inner section, then the hanger lug carrying the TCP pin.
    parts["extension"] = (tapered_box(0.0, 1.35, 0.06, 0.07, 0.06, 0.07)
                          .add(box([1.35, -0.045, -0.06], [1.56, 0.045, 0.06])))
    # Swing link between the two free hinges.
    parts["swing_link"] = box([-0.04, -0.05, -0.12], [0.04, 0.05, -0.02])
    # Rotator: a hydraulic motor hanging below the link.
    parts["rotator"] = cylinder([0, 0, -0.27], "z", 0.075, 0.26).add(box([-0.03, -0.05, -0.15], [0.03, 0.05, -0.13]))
    # Grabber: head and two claws, about 0.62 m wide open; centre of mass ~0.6 m under the TCP.
    parts["grabber"] = (box([-0.13, -0.16, -0.60], [0.13, 0.16, -0.42])
                        .add(claw(+1)).add(claw(-1)))
    return parts


def patu655_meshes():
    """A PATU 655-like forestry crane: 1.426 m column to the lift pivot, 2.88 m lift boom, outer
    boom plus extension 2.58 m at zero extension (the published LUT PATU geometry)."""
    parts = {}
    # Pedestal on the forwarder's frame; slew bearing at z = 0.40 m.
    parts["base"] = box([-0.45, -0.45, 0.0], [0.45, 0.45, 0.34]).add(cylinder([0, 0, 0.37], "z", 0.34, 0.06))
    # Slewing column; the lift pivot 1.426 m above the slew bearing, 0.12 m ahead of the axis.
    parts["column"] = (box([-0.18, -0.18, 0.0], [0.18, 0.18, 1.33])
                       .add(cylinder([0, 0, 0.07], "z", 0.30, 0.14))
                       .add(box([-0.04, -0.22, 1.33], [0.24, 0.22, 1.52]))
                       .add(cylinder([-0.12, 0, 0.70], "y", 0.08, 0.46)))
    # Lift boom: box section 2.88 m between pivots; the lift cylinder (100 mm bore) under it.
    parts["lift_boom"] = (tapered_box(-0.18, 3.00, 0.11, 0.14, 0.095, 0.11)
                     .add(cylinder([0.0, 0, 0], "y", 0.085, 0.28))
                     .add(cylinder([2.88, 0, 0], "y", 0.08, 0.26))
                     .add(box([0.55, -0.07, -0.26], [0.85, 0.07, -0.13])))
    # Outer boom: 1.95 m box section; the extension slides inside it.
    parts["outer_boom"] = (tapered_box(-0.25, 1.95, 0.095, 0.115, 0.085, 0.10)
                    .add(box([-0.34, -0.07, 0.115], [0.06, 0.07, 0.25])))
    # Extension: 1.90 m inner section, then the hanger lug carrying the TCP pin at 2.08 m.
    parts["extension"] = (tapered_box(0.0, 1.90, 0.07, 0.08, 0.07, 0.08)
                          .add(box([1.90, -0.05, -0.07], [2.14, 0.05, 0.07])))
    parts["swing_link"] = box([-0.05, -0.06, -0.15], [0.05, 0.06, -0.02])
    parts["rotator"] = cylinder([0, 0, -0.33], "z", 0.09, 0.30).add(box([-0.04, -0.06, -0.18], [0.04, 0.06, -0.16]))
    # Log grapple: head and two claws, about 0.93 m wide open, reaching 1.2 m below the TCP.
    parts["grapple"] = (box([-0.16, -0.20, -0.72], [0.16, 0.20, -0.50])
                        .add(box([-0.04, -0.20, -0.50], [0.04, 0.20, -0.48]))
                        .add(claw(+1, scale=1.2, half_width=0.18)).add(claw(-1, scale=1.2, half_width=0.18)))
    return parts


CRANES = {"hiab_xs033": hiab_xs033_meshes, "patu655": patu655_meshes}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--crane", choices=sorted(CRANES), default="hiab_xs033")
    parser.add_argument("output_dir", nargs="?")
    args = parser.parse_args()
    out = args.output_dir or os.path.normpath(
        os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "models", args.crane, "meshes"))
    os.makedirs(out, exist_ok=True)
    for name, mesh in CRANES[args.crane]().items():
        path = os.path.join(out, name + ".stl")
        mesh.write_stl(path)
        print(f"{path}: {len(mesh.triangles)} triangles")


if __name__ == "__main__":
    main()
