#!/usr/bin/env python3
"""Writes the test meshes: cube_with_hole.obj (a 40 mm cube with a 10 mm
square through-hole along z, one closed, manifold, outward-oriented,
non-convex mesh) and box.stl (an ASCII STL of a 30 x 20 x 10 mm box).
Metres. Run from this folder: python3 make_meshes.py"""

H, R = 0.02, 0.005  # half sizes of the cube and of the hole


def ring(r, z):
    return [(-r, -r, z), (r, -r, z), (r, r, z), (-r, r, z)]


verts = ring(H, H) + ring(R, H) + ring(H, -H) + ring(R, -H)
OT, IT, OB, IB = 0, 4, 8, 12  # outer/inner rings, top/bottom


def sub(a, b):
    return [a[i] - b[i] for i in range(3)]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def dot(a, b):
    return sum(x * y for x, y in zip(a, b))


tris = []


def quad(a, b, c, d, want):
    """Two triangles of quad a-b-c-d, turned so their normal is along want."""
    for t in ((a, b, c), (a, c, d)):
        n = cross(sub(verts[t[1]], verts[t[0]]), sub(verts[t[2]], verts[t[0]]))
        tris.append(t if dot(n, want) > 0 else (t[0], t[2], t[1]))


for k in range(4):
    j = (k + 1) % 4
    quad(OT + k, OT + j, IT + j, IT + k, (0, 0, 1))  # top annulus
    quad(OB + k, OB + j, IB + j, IB + k, (0, 0, -1))  # bottom annulus
    mid = [(verts[OT + k][i] + verts[OT + j][i]) / 2 for i in range(2)]
    quad(OT + k, OT + j, OB + j, OB + k, (mid[0], mid[1], 0))  # outer side
    quad(IT + k, IT + j, IB + j, IB + k, (-mid[0], -mid[1], 0))  # hole wall

with open("cube_with_hole.obj", "w") as f:
    f.write("# 40 mm cube with a 10 mm square through-hole along z (metres); made by make_meshes.py\n")
    for v in verts:
        f.write("v %.6f %.6f %.6f\n" % v)
    for t in tris:
        f.write("f %d %d %d\n" % tuple(i + 1 for i in t))

# A box 0.03 x 0.02 x 0.01 centred at the origin, as an ASCII STL.
bx = [(x, y, z) for z in (-0.005, 0.005) for y in (-0.01, 0.01) for x in (-0.015, 0.015)]
faces = []
for axis in range(3):
    for s in (-1, 1):
        idx = [i for i, v in enumerate(bx) if (v[axis] > 0) == (s > 0)]
        # order the four corners around the face
        o = [a for a in range(3) if a != axis]
        c = sorted(idx, key=lambda i: __import__("math").atan2(bx[i][o[1]], bx[i][o[0]]))
        want = [0, 0, 0]
        want[axis] = s
        for t in ((c[0], c[1], c[2]), (c[0], c[2], c[3])):
            n = cross(sub(bx[t[1]], bx[t[0]]), sub(bx[t[2]], bx[t[0]]))
            faces.append((want, t if dot(n, want) > 0 else (t[0], t[2], t[1])))
with open("box.stl", "w") as f:
    f.write("solid box\n")
    for n, t in faces:
        f.write("  facet normal %d %d %d\n    outer loop\n" % tuple(n))
        for i in t:
            f.write("      vertex %.6f %.6f %.6f\n" % bx[i])
        f.write("    endloop\n  endfacet\n")
    f.write("endsolid box\n")
