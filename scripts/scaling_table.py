#!/usr/bin/env python3
"""Scaling of the main job's quasi-static step with the mesh (issue 9): the main case at
several element sizes over its first seconds of heating (before the first crack at ~21 s:
the thermoelastic part of the step), on 1 rank x 2 threads and 2 ranks x 1 thread.

    python3 scripts/scaling_table.py                               # h = 2, 1, 0.5, 0.25 mm
    python3 scripts/scaling_table.py --sizes 0.002 0.001 --end 16 --layouts 1x2

Writes WORK/<layout>_h<size>/summary.json per run and WORK/scaling.json, and prints a Markdown
table: triangles, unknowns, linear solver, heat steps, Newton iterations per heat step, linear
iterations per Newton iteration, seconds per heat step, seconds per heat step per triangle,
the equilibrium's share, peak memory per rank. Needs the release build, `source
scripts/env.sh` (mpirun) and numpy.
"""

import argparse
import json
import os
import resource
import subprocess
from pathlib import Path

from mesh_convergence import ROOT, case_at


def run(size, end, layout, work, exe, linear_solver):
    ranks, threads = (int(v) for v in layout.split("x"))
    out = work / f"{layout}_h{size}"
    out.mkdir(parents=True, exist_ok=True)
    case = out / "case.toml"
    text = case_at(size, out, end)
    if linear_solver:
        text = text.replace("[mechanics]\n", f'[mechanics]\nlinear_solver = "{linear_solver}"\n', 1)
    case.write_text(text)
    summary = out / "summary.json"
    cmd = [str(exe), "run", str(case), "--quiet", "--no-plots", "--summary-json", str(summary)]
    if ranks > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    print("running:", " ".join(cmd), f"(RAYON_NUM_THREADS={threads})", flush=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    subprocess.run(cmd, check=True, env=env)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    s = json.loads(summary.read_text())
    steps = max(s["heat_steps"], 1)
    its = max(s["newton_iterations"], 1)
    return {
        "layout": layout,
        "element_size_m": size,
        "end_s": end,
        "triangles": s["triangles"],
        "unknowns": 6 * s["triangles"],
        "linear_solver": s["linear_solver"],
        "heat_steps": s["heat_steps"],
        "newton_per_heat_step": s["newton_iterations"] / steps,
        "linear_per_newton": s["linear_iterations"] / its,
        "s_per_heat_step": s["wall_s"] / steps,
        "s_per_heat_step_per_triangle": s["wall_s"] / steps / s["triangles"],
        "equilibrium_share": s["phases_s"]["equilibrium"] / s["wall_s"],
        "crack_events": s["crack_events"],
        "unconverged": s["unconverged"],
        "wall_s": s["wall_s"],
        # ru_maxrss of the children is the largest so far (kB): exact where it grew
        "peak_rss_gb": max(peak, before) / 1e6 if peak > before else None,
    }


def table(rows):
    lines = [
        "| layout | triangles | unknowns | linear solver | heat steps | Newton its / heat "
        "step | linear its / Newton it | s / heat step | s / heat step / triangle | "
        "equilibrium share | crack events | unconverged | peak RSS per rank (GB) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        rss = f"{r['peak_rss_gb']:.2f}" if r["peak_rss_gb"] else "-"
        lines.append(
            f"| {r['layout']} | {r['triangles']:,} | {r['unknowns']:,} | {r['linear_solver']} "
            f"| {r['heat_steps']} | {r['newton_per_heat_step']:.2f} | "
            f"{r['linear_per_newton']:.1f} | {r['s_per_heat_step']:.3g} | "
            f"{r['s_per_heat_step_per_triangle']:.3g} | {100 * r['equilibrium_share']:.0f}% | "
            f"{r['crack_events']} | {r['unconverged']} | {rss} |"
        )
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=[0.002, 0.001, 0.0005, 0.00025])
    ap.add_argument("--end", type=float, default=16.0, help="simulated seconds (default 16)")
    ap.add_argument("--layouts", nargs="+", default=["1x2", "2x1"], help="RANKSxTHREADS")
    ap.add_argument("--work", type=Path, default=ROOT / "out" / "scaling")
    ap.add_argument("--linear-solver", choices=["auto", "direct", "krylov"], default=None,
                    help="mechanics.linear_solver for every run (default: the case's, auto)")
    ap.add_argument("--exe", type=Path, default=ROOT / "target" / "release" / "fdemtm")
    a = ap.parse_args()
    rows = []
    for h in sorted(a.sizes, reverse=True):
        for layout in a.layouts:
            rows.append(run(h, a.end, layout, a.work, a.exe, a.linear_solver))
            (a.work / "scaling.json").write_text(json.dumps(rows, indent=1))
            print(table(rows[-1:]).splitlines()[-1], flush=True)
    print(table(rows))


if __name__ == "__main__":
    main()
