#!/usr/bin/env python3
"""Writes the two flat meshes of the LIGGGHTS silo: the base annulus with the
orifice, and the plug disc that closes the orifice until the settling ends.

LIGGGHTS has no analytic plate-with-hole wall, so the Granary base wall (a plane
at z with a circular orifice) becomes a triangulated annulus here. The orifice
rim is a polygon of `segments` sides; with 128 sides its sagitta is
R (1 - cos(pi/128)) = 3e-4 R = 1.5 um for D = 10 mm, below the typical grain
overlap (2.6 um at 0.1 m/s), so the rim is close to a circle for the grains.
The cost of LIGGGHTS' mesh walls grows with the number of triangles near each
grain (256 sides in 14 rings made the wall four times dearer than the 128 sides
in 2 rings used by default), so the triangles are as large as the rim allows;
the plug shares the rim's vertices, so the two meshes meet edge to edge.

Usage: make_meshes.py OUT_DIR [orifice_radius outer_radius segments rings]  (SI units)
"""
import math
import os
import sys


def ring_points(radius, segments):
    return [(radius * math.cos(2 * math.pi * k / segments),
             radius * math.sin(2 * math.pi * k / segments)) for k in range(segments)]


def write_stl(path, name, triangles):
    # ASCII STL; every facet's normal points up (+z), the side the grains are on.
    with open(path, "w") as f:
        f.write("solid %s\n" % name)
        for tri in triangles:
            f.write("  facet normal 0 0 1\n    outer loop\n")
            for (x, y) in tri:
                f.write("      vertex %.9e %.9e 0\n" % (x, y))
            f.write("    endloop\n  endfacet\n")
        f.write("endsolid %s\n" % name)


def annulus(r_in, r_out, segments, rings):
    radii = [r_in + (r_out - r_in) * k / rings for k in range(rings + 1)]
    tris = []
    for a, b in zip(radii[:-1], radii[1:]):
        pa, pb = ring_points(a, segments), ring_points(b, segments)
        for k in range(segments):
            k1 = (k + 1) % segments
            # counter-clockwise seen from above: normal +z
            tris.append((pa[k], pb[k], pb[k1]))
            tris.append((pa[k], pb[k1], pa[k1]))
    return tris


def disc(radius, segments):
    # Fan around the centre: thin slivers, fine for a wall that only holds the
    # grains until the discharge starts.
    rim = ring_points(radius, segments)
    return [((0.0, 0.0), rim[k], rim[(k + 1) % segments]) for k in range(segments)]


def main():
    if len(sys.argv) not in (2, 6):
        sys.exit(__doc__)
    out = sys.argv[1]
    r_in, r_out, segments, rings = 0.005, 0.0105, 128, 2
    if len(sys.argv) == 6:
        r_in, r_out = float(sys.argv[2]), float(sys.argv[3])
        segments, rings = int(sys.argv[4]), int(sys.argv[5])
    if not (0 < r_in < r_out) or segments < 16:
        sys.exit("make_meshes.py: need 0 < orifice_radius < outer_radius and segments >= 16")
    os.makedirs(out, exist_ok=True)
    write_stl(os.path.join(out, "base.stl"), "base", annulus(r_in, r_out, segments, rings))
    write_stl(os.path.join(out, "plug.stl"), "plug", disc(r_in, segments))


if __name__ == "__main__":
    main()
