#!/usr/bin/env python3
"""Writes the small hand-made Gmsh MSH 4.1 meshes of the fracture verification cases
(cases/verify/joint_*.toml). Run from anywhere: python3 cases/verify/meshes/make_meshes.py

joint_diamonds.msh: two separate "diamonds" (pairs of triangles) whose shared edges lie on
x = 0, of lengths 4 mm and 6 mm (total joint length L = 10 mm). In each pair the left
triangle's two outer edges belong to the physical line "left", the right triangle's to "right",
so every node of the mesh is on a loaded boundary: the opening of the two joints is exactly the
prescribed motion (no inertia), and the reaction on "right" is the joint force. Two pairs, not
one, so that the case runs on 3 ranks (at least one triangle per rank).

joint_block.msh: a 40 mm x 10 mm block of four triangles with one joint on x = 0 (L = 10 mm):
pulled by its ends, the joint is opened through the elastic triangles (free nodes: damping
keeps it quasi-static).

disk_diameter_r8.msh, disk_diameter_r12.msh: disks of R = 25 mm, h = R/8 and R/12, with a
straight line of edges on the vertical diameter (Brazilian test).

Contact verification meshes (cases/verify/contact_*.toml): several separate bodies, one physical
surface (region) each, sharing no nodes (no cohesive joint between bodies: they interact by
contact only). Each body is a structured rectangle of nx x ny cells, each cell split into two
counter-clockwise triangles, the diagonal alternating in a checkerboard (no preferred
direction). Every outer edge of a body is in the physical line "<body>_<side>", side = bottom,
right, top, left. Units metres. The mesh check (src/mesh/quality.rs) rejects two vertices closer
than 1e-9 of the bounding-box diagonal, even of different bodies, so bodies that rest on each
other touch exactly with their nodes offset along the interface (GAP is kept for meshes
that need coincident outlines).

contact_blocks.msh: two blocks colliding head-on. "left_block" = [-0.102, -0.002] x [0, 0.05],
"right_block" = [0.002, 0.102] x [0, 0.05], 8 x 4 cells each (64 triangles each, 128 in all;
h = 12.5 mm); a gap of 4 mm between left_block_right and right_block_left. Boundaries
left_block_{bottom,right,top,left}, right_block_{bottom,right,top,left}.

contact_incline.msh: a block on a plane (the gravity is tilted, not the geometry). "base" =
[0, 0.4] x [-0.04, 0], 16 x 2 cells (64 triangles, h = 25 mm x 20 mm); "block" = [0.0625,
0.1425] x [0, 0.04], 4 x 2 cells (16 triangles, h = 20 mm): block_bottom lies on base_top, its
nodes half a base cell from the base's. Boundaries base_{bottom,right,top,left}, block_{bottom,right,top,left}. 80 triangles.

contact_heat.msh: one body "rock" = [0, 0.1] x [0, 0.04], 10 x 4 cells (80 triangles, h = 10
mm), with a straight line of edges on x = 0.05 for a pre-crack. Boundaries rock_{bottom,right,
top,left}.

contact_stack.msh: a stack at rest under gravity. "base" = [0, 0.1] x [-0.04, 0], and "block1",
"block2", "block3", each 0.1 wide and 0.04 high, stacked from y = 0 up, touching: block k =
[0.01 (k mod 2), 0.1 + 0.01 (k mod 2)] x [(k - 1) 0.04, k 0.04] (odd blocks shifted 10 mm, so
no vertices coincide). 5 x 2 cells each
(20 triangles each, 80 in all; h = 20 mm). Boundaries <body>_{bottom,right,top,left} for
base, block1, block2, block3.
"""
import math
import os


def write_msh(path, nodes, triangles, groups, region="rock"):
    """nodes: [(x, y)], triangles: [(a, b, c)] (0-based), groups: {name: [(a, b)]} boundary
    edges. One curve entity per group, one surface entity (physical surface `region`)."""
    write_msh_regions(path, nodes, {region: triangles}, groups)


def write_msh_regions(path, nodes, regions, groups):
    """nodes: [(x, y)], regions: {name: [(a, b, c)]} triangles (0-based) of each physical
    surface, groups: {name: [(a, b)]} boundary edges. One curve entity per group, one surface
    entity per region (in order). The nodes are written in one block per surface when the
    regions use consecutive, disjoint ranges of the node list in region order (separate
    bodies), else in one block on the first surface. Every entity gets the mesh's bounding box."""
    names = list(groups)
    rnames = list(regions)
    nc, ns = len(names), len(rnames)
    out = ["$MeshFormat", "4.1 0 8", "$EndMeshFormat", "$PhysicalNames", str(nc + ns)]
    for i, n in enumerate(names):
        out.append(f'1 {i + 1} "{n}"')
    for k, r in enumerate(rnames):
        out.append(f'2 {nc + k + 1} "{r}"')
    out += ["$EndPhysicalNames", "$Entities", f"0 {nc} {ns} 0"]
    xs = [p[0] for p in nodes]
    ys = [p[1] for p in nodes]
    box = f"{min(xs)!r} {min(ys)!r} 0 {max(xs)!r} {max(ys)!r} 0"
    for i, _ in enumerate(names):
        out.append(f"{i + 1} {box} 1 {i + 1} 0")
    for k, _ in enumerate(rnames):
        out.append(f"{k + 1} {box} 1 {nc + k + 1} 0")
    # Node blocks: (surface tag, first node, end).
    blocks = [(1, 0, len(nodes))]
    if ns > 1:
        ranges, start = [], 0
        for k, r in enumerate(rnames):
            used = sorted({v for t in regions[r] for v in t})
            if not used or used != list(range(start, start + len(used))):
                break
            ranges.append((k + 1, start, start + len(used)))
            start += len(used)
        else:
            if start == len(nodes):
                blocks = ranges
    out += ["$EndEntities", "$Nodes", f"{len(blocks)} {len(nodes)} 1 {len(nodes)}"]
    for s, a, b in blocks:
        out.append(f"2 {s} 0 {b - a}")
        out += [str(i + 1) for i in range(a, b)]
        out += [f"{x!r} {y!r} 0" for x, y in nodes[a:b]]
    out.append("$EndNodes")
    n_tri = sum(len(t) for t in regions.values())
    n_el = sum(len(e) for e in groups.values()) + n_tri
    out += ["$Elements", f"{nc + ns} {n_el} 1 {n_el}"]
    tag = 1
    for i, n in enumerate(names):
        out.append(f"1 {i + 1} 1 {len(groups[n])}")
        for a, b in groups[n]:
            out.append(f"{tag} {a + 1} {b + 1}")
            tag += 1
    for k, r in enumerate(rnames):
        out.append(f"2 {k + 1} 2 {len(regions[r])}")
        for a, b, c in regions[r]:
            out.append(f"{tag} {a + 1} {b + 1} {c + 1}")
            tag += 1
    out.append("$EndElements")
    with open(path, "w") as f:
        f.write("\n".join(out) + "\n")


def diamonds(lengths, gap):
    nodes, tris, left, right = [], [], [], []
    y0 = 0.0
    for l in lengths:
        a = 0.5 * math.sqrt(3.0) * l
        k = len(nodes)
        nodes += [(0.0, y0), (0.0, y0 + l), (-a, y0 + 0.5 * l), (a, y0 + 0.5 * l)]
        bot, top, w, e = k, k + 1, k + 2, k + 3
        tris += [(bot, top, w), (bot, e, top)]  # counter-clockwise
        left += [(bot, w), (w, top)]
        right += [(bot, e), (e, top)]
        y0 += l + gap
    return nodes, tris, {"left": left, "right": right}


def block(length, width):
    """Rectangle [-width, width] x [0, length] of four triangles: two on each side of the
    joint on x = 0, point-symmetric about (0, length / 2) (so the joint opens uniformly under
    symmetric loading). Boundaries "left" (x = -width), "right" (x = width), "bottom", "top"."""
    w, l = width, length
    nodes = [(-w, 0.0), (0.0, 0.0), (w, 0.0), (-w, l), (0.0, l), (w, l)]
    tris = [(0, 1, 4), (0, 4, 3), (1, 2, 5), (1, 5, 4)]
    groups = {"left": [(3, 0)], "right": [(2, 5)], "bottom": [(0, 1), (1, 2)],
              "top": [(5, 4), (4, 3)]}
    return nodes, tris, groups


def delaunay(pts):
    """Bowyer-Watson triangulation of points in general position (small sets only)."""
    xs = [p[0] for p in pts]
    ys = [p[1] for p in pts]
    cx, cy = 0.5 * (min(xs) + max(xs)), 0.5 * (min(ys) + max(ys))
    big = 20.0 * max(max(xs) - min(xs), max(ys) - min(ys))
    allp = list(pts) + [(cx - big, cy - big), (cx + big, cy - big), (cx, cy + big)]
    n = len(pts)

    def circ(t):
        (ax, ay), (bx, by), (qx, qy) = (allp[i] for i in t)
        d = 2.0 * (ax * (by - qy) + bx * (qy - ay) + qx * (ay - by))
        ux = ((ax * ax + ay * ay) * (by - qy) + (bx * bx + by * by) * (qy - ay)
              + (qx * qx + qy * qy) * (ay - by)) / d
        uy = ((ax * ax + ay * ay) * (qx - bx) + (bx * bx + by * by) * (ax - qx)
              + (qx * qx + qy * qy) * (bx - ax)) / d
        return ux, uy, (ax - ux) ** 2 + (ay - uy) ** 2

    tris = {(n, n + 1, n + 2): circ((n, n + 1, n + 2))}
    for i in range(n):
        px, py = allp[i]
        bad = [t for t, (ux, uy, r2) in tris.items()
               if (px - ux) ** 2 + (py - uy) ** 2 < r2 * (1.0 - 1e-12)]
        edges = {}
        for t in bad:
            for e in ((t[0], t[1]), (t[1], t[2]), (t[2], t[0])):
                k = tuple(sorted(e))
                edges[k] = None if k in edges else e
            del tris[t]
        for k, e in edges.items():
            if e is not None:
                t = (e[0], e[1], i)
                tris[t] = circ(t)
    out = []
    for t in tris:
        if max(t) >= n:
            continue
        (ax, ay), (bx, by), (qx, qy) = (pts[i] for i in t)
        if (bx - ax) * (qy - ay) - (qx - ax) * (by - ay) < 0:
            t = (t[0], t[2], t[1])
        out.append(t)
    return out


def disk_with_diameter(radius, n_div, jitter, seed):
    """Disk of `radius`, element size h = radius / n_div, with a straight line of edges on the
    vertical diameter x = 0 (nodes at y = k h) and a jittered hexagonal lattice elsewhere
    (columns at x = k sqrt(3)/2 h, offsets of +-jitter h). The diameter edges are Gabriel edges
    (the nearest off-axis nodes lie farther than h/2 from them), so the Delaunay triangulation
    contains them. Boundary "outer": the arc edges."""
    import random
    rnd = random.Random(seed)
    h = radius / n_div
    n_arc = 4 * round(2.0 * math.pi * n_div / 4.0)
    arc = [(radius * math.cos(2.0 * math.pi * j / n_arc), radius * math.sin(2.0 * math.pi * j / n_arc))
           for j in range(n_arc)]
    arc = [(0.0 if abs(x) < 1e-15 * radius else x, y) for x, y in arc]
    pts = list(arc)
    pts += [(0.0, k * h) for k in range(-n_div + 1, n_div)]
    dx = 0.5 * math.sqrt(3.0) * h
    for c in range(1, n_div + 2):
        for k in range(-n_div - 2, n_div + 3):
            y = (k + 0.5 * (c % 2)) * h
            for s in (1.0, -1.0):
                x = s * c * dx + jitter * h * (2.0 * rnd.random() - 1.0)
                yy = y + jitter * h * (2.0 * rnd.random() - 1.0)
                if math.hypot(x, yy) < radius - 0.6 * h:
                    pts.append((x, yy))
    tris = delaunay(pts)
    outer = [(j, (j + 1) % n_arc) for j in range(n_arc)]
    return pts, tris, {"outer": outer}


GAP = 1e-6  # lift of a body resting on another (the mesh check rejects coincident vertices)


def rect_body(name, x0, x1, y0, y1, nx, ny):
    """Rectangle [x0, x1] x [y0, y1] of nx x ny cells, two counter-clockwise triangles per cell,
    the diagonal alternating in a checkerboard: cell (i, j) with i + j even is cut from its
    lower-left to its upper-right corner, odd ones from lower-right to upper-left. Returns
    nodes, triangles and the boundaries "<name>_bottom", "_right", "_top", "_left" (edges
    counter-clockwise around the body)."""
    def c(a, b, k, n):
        return round(a + (b - a) * k / n, 12) + 0.0

    nodes = [(c(x0, x1, i, nx), c(y0, y1, j, ny)) for j in range(ny + 1) for i in range(nx + 1)]

    def v(i, j):
        return j * (nx + 1) + i

    tris = []
    for j in range(ny):
        for i in range(nx):
            a, b, cc, d = v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)
            if (i + j) % 2 == 0:
                tris += [(a, b, cc), (a, cc, d)]
            else:
                tris += [(a, b, d), (b, cc, d)]
    groups = {
        f"{name}_bottom": [(v(i, 0), v(i + 1, 0)) for i in range(nx)],
        f"{name}_right": [(v(nx, j), v(nx, j + 1)) for j in range(ny)],
        f"{name}_top": [(v(i + 1, ny), v(i, ny)) for i in reversed(range(nx))],
        f"{name}_left": [(v(0, j + 1), v(0, j)) for j in reversed(range(ny))],
    }
    return nodes, tris, groups


def bodies(specs):
    """specs: [(name, x0, x1, y0, y1, nx, ny)]. Separate bodies (no shared nodes), one region
    each: nodes, {region: triangles}, {boundary: edges}."""
    nodes, regions, groups = [], {}, {}
    for name, *args in specs:
        n, t, g = rect_body(name, *args)
        k = len(nodes)
        nodes += n
        regions[name] = [(a + k, b + k, c + k) for a, b, c in t]
        for gn, edges in g.items():
            groups[gn] = [(a + k, b + k) for a, b in edges]
    return nodes, regions, groups


def quality(nodes, tris):
    amin = 180.0
    for t in tris:
        p = [nodes[i] for i in t]
        for k in range(3):
            o, a, b = p[k], p[(k + 1) % 3], p[(k + 2) % 3]
            u = (a[0] - o[0], a[1] - o[1])
            w = (b[0] - o[0], b[1] - o[1])
            ang = math.degrees(math.atan2(abs(u[0] * w[1] - u[1] * w[0]), u[0] * w[0] + u[1] * w[1]))
            amin = min(amin, ang)
    return amin


if __name__ == "__main__":
    here = os.path.dirname(os.path.abspath(__file__))
    n, t, g = diamonds([0.004, 0.006], 0.002)
    write_msh(os.path.join(here, "joint_diamonds.msh"), n, t, g)
    n, t, g = block(0.01, 0.02)
    write_msh(os.path.join(here, "joint_block.msh"), n, t, g)
    for n_div in (8, 12):
        n, t, g = disk_with_diameter(0.025, n_div, 0.15, 7)
        write_msh(os.path.join(here, f"disk_diameter_r{n_div}.msh"), n, t, g)
        print(f"disk_diameter_r{n_div}.msh: {len(n)} nodes, {len(t)} triangles, "
              f"min angle {quality(n, t):.1f} deg")
    h, gap = 0.04, GAP
    contact = {
        "contact_blocks.msh": [("left_block", -0.102, -0.002, 0.0, 0.05, 8, 4),
                               ("right_block", 0.002, 0.102, 0.0, 0.05, 8, 4)],
        # resting bodies touch exactly, their nodes offset along the interface (no coincident
        # vertices): they start in contact, without a drop that would set them bouncing
        "contact_incline.msh": [("base", 0.0, 0.4, -0.04, 0.0, 16, 2),
                                ("block", 0.0625, 0.1425, 0.0, h, 4, 2)],
        # one body with a vertical line of edges at x = 0.05 (the pre-crack of contact_heat)
        "contact_heat.msh": [("rock", 0.0, 0.1, 0.0, 0.04, 10, 4)],
        "contact_stack.msh": [("base", 0.0, 0.1, -0.04, 0.0, 5, 2)]
        + [(f"block{k}", 0.01 * (k % 2), 0.1 + 0.01 * (k % 2), (k - 1) * h, k * h, 5, 2)
           for k in (1, 2, 3)],
    }
    for fname, specs in contact.items():
        n, r, g = bodies(specs)
        write_msh_regions(os.path.join(here, fname), n, r, g)
        t = [tri for ts in r.values() for tri in ts]
        print(f"{fname}: {len(n)} nodes, {len(t)} triangles, min angle {quality(n, t):.1f} deg, "
              f"regions {', '.join(r)}")
