#!/usr/bin/env python3
"""Check an fdemtm field output (XDMF index + HDF5 file) with real readers.

    check_output.py RUN.xdmf --points N3 --cells N --steps K [--smoke] [--vectors NAME ...]
                    [--same-as OTHER.xdmf ...]

Checks, exiting 1 on any mismatch (0 when all pass, 2 on usage errors):
  * meshio.xdmf.TimeSeriesReader reads the file: `--points` points (3 per triangle),
    `--cells` triangles, `--steps` time steps; every node attribute has one row per point,
    every cell attribute one row per triangle; times increase and equal the HDF5 /time;
    every node vector has 3 components with z = 0 (what ParaView's filters need).
  * with --vectors: these node vectors are in every step.
  * the fdemtm layout: triangle t has the private nodes [3t, 3t+1, 3t+2].
  * with --smoke: the values io_smoke writes (points of the unit-square strip, region t % 3,
    T = x + t, u = (t x, -t y), damage = t x_centroid at every step).
  * with --same-as: the HDF5 file behind each OTHER.xdmf holds exactly the same datasets,
    attributes, shapes, types and values (e.g. the 1-, 2- and 3-rank runs of one case).
Needs python3 with meshio, h5py and numpy.
"""

import argparse
import pathlib
import sys
import xml.etree.ElementTree as ET

import h5py
import meshio
import numpy as np


def h5_of(xdmf: pathlib.Path) -> pathlib.Path:
    """The HDF5 file referenced by the first HDF DataItem of the XDMF file."""
    root = ET.parse(xdmf).getroot()
    for item in root.iter("DataItem"):
        if item.get("Format") == "HDF":
            return xdmf.resolve().parent / item.text.strip().split(":")[0]
    raise ValueError(f"{xdmf}: no HDF DataItem")


def check_counts(xdmf, n_points, n_cells, n_steps, errors, vectors=()):
    with meshio.xdmf.TimeSeriesReader(str(xdmf)) as reader:
        points, cells = reader.read_points_cells()
        if points.shape != (n_points, 2):
            errors.append(f"points shape {points.shape}, expected ({n_points}, 2)")
        total = sum(len(c.data) for c in cells)
        if total != n_cells or [c.type for c in cells] != ["triangle"]:
            errors.append(
                f"cells {[(c.type, len(c.data)) for c in cells]}, expected {n_cells} triangles"
            )
        elif not np.array_equal(
            cells[0].data, np.arange(3 * n_cells, dtype=cells[0].data.dtype).reshape(-1, 3)
        ):
            errors.append("connectivity is not [3t, 3t+1, 3t+2]")
        if reader.num_steps != n_steps:
            errors.append(f"{reader.num_steps} time steps, expected {n_steps}")
        times = []
        for k in range(reader.num_steps):
            t, point_data, cell_data = reader.read_data(k)
            times.append(t)
            for name, a in point_data.items():
                if a.shape[0] != n_points:
                    errors.append(f"step {k}: node field {name} has {a.shape[0]} rows")
                if not np.all(np.isfinite(a)):
                    errors.append(f"step {k}: node field {name} has non-finite values")
                if a.ndim == 2 and (a.shape[1] != 3 or np.any(a[:, 2] != 0.0)):
                    errors.append(f"step {k}: node vector {name} is {a.shape}, not (n, 3) with z = 0")
            for name in vectors:
                a = point_data.get(name)
                if a is None or a.ndim != 2:
                    errors.append(f"step {k}: no node vector {name} (has {sorted(point_data)})")
            for name, blocks in cell_data.items():
                rows = sum(b.shape[0] for b in blocks)
                if rows != n_cells:
                    errors.append(f"step {k}: cell field {name} has {rows} rows")
            if not point_data and not cell_data:
                errors.append(f"step {k}: no fields")
    if any(b <= a for a, b in zip(times, times[1:])):
        errors.append(f"times do not increase: {times}")
    with h5py.File(h5_of(xdmf), "r") as f:
        stored = list(f["time"][()]) if "time" in f else None
        if stored is None or len(stored) != len(times) or not np.allclose(stored, times, 0, 0):
            errors.append(f"/time {stored} differs from the XDMF times {times}")
    return times


def check_smoke(xdmf, errors):
    """The analytic content written by src/bin/io_smoke.rs."""
    with h5py.File(h5_of(xdmf), "r") as f:
        n = int(f.attrs["n_triangles"])
        pts = f["mesh/points"][()]
        t = np.arange(n)
        corners = np.where(
            (t % 2 == 0)[:, None, None],
            np.array([[0, 0], [1, 0], [1, 1]], float)[None],
            np.array([[0, 0], [1, 1], [0, 1]], float)[None],
        )
        corners[:, :, 0] += (t // 2)[:, None]
        if not np.array_equal(pts, corners.reshape(-1, 2)):
            errors.append("smoke: /mesh/points differ from the strip")
        if not np.array_equal(f["mesh/region"][()], (t % 3).astype(np.uint32)):
            errors.append("smoke: /mesh/region differs from t % 3")
        x, y = pts[:, 0], pts[:, 1]
        for k in f["steps"]:
            g = f["steps"][k]
            time = float(g.attrs["time"])
            want = {
                "T": x + time,
                "u": np.stack([time * x, -time * y, 0.0 * x], 1),
                "damage": time * x.reshape(-1, 3).sum(1) / 3.0,
            }
            for name, w in want.items():
                if name not in g or not np.allclose(g[name][()], w, rtol=0, atol=1e-12):
                    errors.append(f"smoke: /steps/{k}/{name} differs from the expected values")


def flatten(f):
    """{path: (kind, dtype, shape, value)} for every dataset and attribute of an HDF5 file
    (the root's `case` attribute apart)."""
    out = {}

    def visit(name, obj):
        for key, val in obj.attrs.items():
            out[f"{name}@{key}"] = ("attr", np.asarray(val))
        if isinstance(obj, h5py.Dataset):
            out[name] = ("dataset", obj[()])

    for key, val in f.attrs.items():
        # the case file's text names each run's output folder: not compared
        if key != "case":
            out[f"/@{key}"] = ("attr", np.asarray(val))
    f.visititems(visit)
    return out


def compare(a_path, b_path, errors):
    with h5py.File(a_path, "r") as fa, h5py.File(b_path, "r") as fb:
        a, b = flatten(fa), flatten(fb)
    if sorted(a) != sorted(b):
        errors.append(
            f"{b_path}: objects differ from {a_path}: "
            f"only in first {sorted(set(a) - set(b))}, only in second {sorted(set(b) - set(a))}"
        )
        return
    for key in sorted(a):
        va, vb = a[key][1], b[key][1]
        if va.dtype != vb.dtype or va.shape != vb.shape:
            errors.append(f"{b_path}:{key}: {vb.dtype}{vb.shape} vs {va.dtype}{va.shape}")
        elif not np.array_equal(va, vb):
            n = int(np.sum(va != vb)) if va.shape else 1
            errors.append(f"{b_path}:{key}: {n} values differ from {a_path}")


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("xdmf", type=pathlib.Path)
    p.add_argument("--points", type=int, required=True, help="expected points (3 x triangles)")
    p.add_argument("--cells", type=int, required=True, help="expected triangles")
    p.add_argument("--steps", type=int, required=True, help="expected time steps")
    p.add_argument("--smoke", action="store_true", help="check the io_smoke binary's values")
    p.add_argument("--vectors", nargs="*", default=[], help="node vectors every step must have")
    p.add_argument("--same-as", type=pathlib.Path, nargs="*", default=[],
                   help="other XDMF files whose HDF5 data must be identical")
    args = p.parse_args()

    errors = []
    try:
        times = check_counts(args.xdmf, args.points, args.cells, args.steps, errors, args.vectors)
    except Exception as e:  # a reader failure is a check failure
        errors.append(f"reading {args.xdmf}: {type(e).__name__}: {e}")
        times = []
    if args.smoke:
        try:
            check_smoke(args.xdmf, errors)
        except Exception as e:
            errors.append(f"smoke check: {type(e).__name__}: {e}")
    for other in args.same_as:
        try:
            compare(h5_of(args.xdmf), h5_of(other), errors)
        except Exception as e:
            errors.append(f"comparing with {other}: {type(e).__name__}: {e}")
    if errors:
        for e in errors:
            print(f"check_output: FAIL {args.xdmf}: {e}", file=sys.stderr)
        sys.exit(1)
    print(
        f"check_output: OK {args.xdmf}: {args.points} points, {args.cells} triangles, "
        f"{len(times)} steps (t = {times}), identical to {[str(o) for o in args.same_as]}"
    )


if __name__ == "__main__":
    main()
