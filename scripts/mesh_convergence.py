#!/usr/bin/env python3
"""Mesh convergence of the main job's crack result (issue 9): the main case at several element
sizes, each run to its end with the default quasi-static Newton coupling, then one table and
one figure of the three crack patterns side by side.

    python3 scripts/mesh_convergence.py                      # h = 8, 4, 2 mm (~15 min alone)
    python3 scripts/mesh_convergence.py --sizes 0.008 0.004  # a quick pair
    python3 scripts/mesh_convergence.py --reuse              # table and figure from the runs
                                                             # already in --work

Writes WORK/h<size>/ (each run's outputs and summary JSON), WORK/mesh_convergence.json (one
row per mesh) and FIGURE (default docs/figures/mesh_convergence.png). Prints a Markdown table:
triangles, crack events, total broken-joint length, distinct cracks (connected sets of broken
joints), first crack time, heat steps, Newton iterations, fallbacks, unconverged, wall time, and
the length's change against the next finer mesh. Needs the release build (cargo build
--release), `source scripts/env.sh`, numpy and matplotlib.
"""

import argparse
import json
import re
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CASE = ROOT / "cases" / "hollow_cylinder_cracking.toml"


def case_at(size, out_dir, end=None):
    """The main case's text with the element size, output directory and (given) end time
    replaced."""
    text = CASE.read_text()
    if end is not None:
        text, n = re.subn(r"(?m)^end = .*$", f"end = {end}", text)
        if n != 1:
            sys.exit(f"{CASE}: expected one `end = ` line, found {n}")
    text, n = re.subn(r"(?m)^element_size = .*$", f"element_size = {size}", text)
    if n != 1:
        sys.exit(f"{CASE}: expected one `element_size = ` line, found {n}")
    text, n = re.subn(r'(?m)^directory = ".*"$', f'directory = "{out_dir}"', text)
    if n != 1:
        sys.exit(f"{CASE}: expected one `directory = ` line, found {n}")
    return text


def distinct_cracks(csv):
    """Connected sets of broken joints (joints sharing an end point belong to one crack)."""
    if not csv.exists():
        return 0
    rows = np.atleast_1d(
        np.genfromtxt(csv, delimiter=",", names=True, dtype=None, encoding="utf-8")
    )
    if rows.size == 0:
        return 0
    ends = {}
    parent = list(range(rows.size))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for k, r in enumerate(rows):
        for x, y in ((r["x0_m"], r["y0_m"]), (r["x1_m"], r["y1_m"])):
            key = (round(x / 1e-7), round(y / 1e-7))
            if key in ends:
                parent[find(k)] = find(ends[key])
            else:
                ends[key] = k
    return len({find(k) for k in range(rows.size)})


def run(size, work, exe):
    """Runs the main case at one element size (unless its summary exists with --reuse)."""
    out = work / f"h{size}"
    out.mkdir(parents=True, exist_ok=True)
    case = work / f"h{size}.toml"
    case.write_text(case_at(size, out))
    summary = out / "summary.json"
    cmd = [str(exe), "run", str(case), "--quiet", "--summary-json", str(summary)]
    print("running:", " ".join(cmd), flush=True)
    subprocess.run(cmd, check=True)
    return out


def row(size, out):
    s = json.loads((out / "summary.json").read_text())
    return {
        "element_size_m": size,
        "triangles": s["triangles"],
        "crack_events": s["crack_events"],
        "broken_length_m": s["broken_length_m"],
        "distinct_cracks": distinct_cracks(out / "hollow_cylinder_cracking_cracks.csv"),
        "first_crack_time_s": s["first_crack_time"],
        "heat_steps": s["heat_steps"],
        "newton_iterations": s["newton_iterations"],
        "fallbacks": s["fallbacks"],
        "unconverged": s["unconverged"],
        "wall_s": s["wall_s"],
        "pattern": str(out / "hollow_cylinder_cracking_crack_pattern.png"),
    }


def table(rows):
    lines = [
        "| h (mm) | triangles | crack events | broken length (m) | distinct cracks | first "
        "crack (s) | heat steps | Newton iterations | fallbacks | unconverged | wall (s) | "
        "length against the next finer |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for i, r in enumerate(rows):
        finer = rows[i + 1]["broken_length_m"] if i + 1 < len(rows) else None
        change = (
            f"{100 * abs(r['broken_length_m'] - finer) / finer:.1f}%" if finer else "(finest)"
        )
        lines.append(
            f"| {1e3 * r['element_size_m']:g} | {r['triangles']:,} | {r['crack_events']} | "
            f"{r['broken_length_m']:.4f} | {r['distinct_cracks']} | "
            f"{r['first_crack_time_s']:.1f} | {r['heat_steps']} | {r['newton_iterations']:,} "
            f"| {r['fallbacks']} | {r['unconverged']} | {r['wall_s']:.0f} | {change} |"
        )
    return "\n".join(lines)


def figure(rows, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.image as mpimg
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(rows), figsize=(6 * len(rows), 5.2))
    for ax, r in zip(np.atleast_1d(axes), rows):
        img = mpimg.imread(r["pattern"])
        # the pattern without its colour bar (the right ~12% of the plot)
        ax.imshow(img[:, : int(img.shape[1] * 0.87)])
        ax.set_axis_off()
        ax.set_title(
            f"h = {1e3 * r['element_size_m']:g} mm, {r['triangles']:,} triangles\n"
            f"{r['crack_events']} broken joints, {r['broken_length_m']:.3f} m, "
            f"{r['distinct_cracks']} cracks"
        )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=80)
    print(f"figure: {path}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.008, 0.004, 0.002])
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "mesh_convergence")
    ap.add_argument("--figure", type=Path, default=ROOT / "docs" / "figures" / "mesh_convergence.png")
    ap.add_argument("--reuse", action="store_true", help="no runs: read WORK/h<size>/")
    ap.add_argument("--exe", type=Path, default=ROOT / "target" / "release" / "fdemtm")
    a = ap.parse_args()
    sizes = sorted(a.sizes, reverse=True)
    rows = []
    for h in sizes:
        out = a.work / f"h{h}" if a.reuse else run(h, a.work, a.exe)
        if not (out / "summary.json").exists():
            sys.exit(f"{out / 'summary.json'}: missing (run without --reuse first)")
        rows.append(row(h, out))
    (a.work / "mesh_convergence.json").write_text(json.dumps(rows, indent=1))
    print(table(rows))
    figure(rows, a.figure)


if __name__ == "__main__":
    main()
