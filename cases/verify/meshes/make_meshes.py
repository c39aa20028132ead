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
"""
import math
import os


def write_msh(path, nodes, triangles, groups, region="rock"):
    """nodes: [(x, y)], triangles: [(a, b, c)] (0-based), groups: {name: [(a, b)]} boundary
    edges. One curve entity per group, one surface entity."""
    names = list(groups)
    out = ["$MeshFormat", "4.1 0 8", "$EndMeshFormat", "$PhysicalNames", str(len(names) + 1)]
    for i, n in enumerate(names):
        out.append(f'1 {i + 1} "{n}"')
    out.append(f'2 {len(names) + 1} "{region}"')
    out += ["$EndPhysicalNames", "$Entities", f"0 {len(names)} 1 0"]
    xs = [p[0] for p in nodes]
    ys = [p[1] for p in nodes]
    box = f"{min(xs)!r} {min(ys)!r} 0 {max(xs)!r} {max(ys)!r} 0"
    for i, _ in enumerate(names):
        out.append(f"{i + 1} {box} 1 {i + 1} 0")
    out.append(f"1 {box} 1 {len(names) + 1} 0")
    out += ["$EndEntities", "$Nodes", f"1 {len(nodes)} 1 {len(nodes)}", f"2 1 0 {len(nodes)}"]
    out += [str(i + 1) for i in range(len(nodes))]
    out += [f"{x!r} {y!r} 0" for x, y in nodes]
    out.append("$EndNodes")
    n_el = sum(len(e) for e in groups.values()) + len(triangles)
    out += ["$Elements", f"{len(names) + 1} {n_el} 1 {n_el}"]
    tag = 1
    for i, n in enumerate(names):
        out.append(f"1 {i + 1} 1 {len(groups[n])}")
        for a, b in groups[n]:
            out.append(f"{tag} {a + 1} {b + 1}")
            tag += 1
    out.append(f"2 1 2 {len(triangles)}")
    for a, b, c in triangles:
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
