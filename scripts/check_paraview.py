#!/usr/bin/env pvpython
"""Open an fdemtm field output with ParaView's default reader and warp it by each vector.

    pvpython check_paraview.py RUN.xdmf --vectors displacement [velocity ...] [--steps K]

What a user does first in ParaView: File > Open on the XDMF index (the reader ParaView picks
for .xdmf, Xdmf3ReaderS in 5.9 to 5.11), then Warp By Vector on the displacement. Checks,
exiting 1 on a failure: the reader gives `--steps` time steps, each named vector is a point
array of 3 components, and Warp By Vector on it runs at the last time and moves the points by
exactly that vector (scale factor 1). A 2-component array makes vtkWarpVector fail.
"""

import argparse
import sys

from paraview import servermanager as sm
from paraview import simple as ps
from vtk.numpy_interface import dataset_adapter as dsa
import numpy as np


def fail(msg):
    print(f"check_paraview: FAIL {msg}", file=sys.stderr)
    sys.exit(1)


def points_and(data, name):
    d = dsa.WrapDataObject(data)
    pts = np.asarray(d.Points) if d.Points is not None else None
    arr = d.PointData[name]
    return pts, (None if arr is None or isinstance(arr, dsa.VTKNoneArray) else np.asarray(arr))


def merged(source):
    """The reader's output as one unstructured grid (it may be a multiblock)."""
    m = ps.MergeBlocks(Input=source)
    m.UpdatePipeline(source.TimestepValues[-1] if source.TimestepValues else 0.0)
    return sm.Fetch(m)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("xdmf")
    p.add_argument("--vectors", nargs="+", required=True)
    p.add_argument("--steps", type=int)
    a = p.parse_args()
    reader = ps.OpenDataFile(a.xdmf)
    if reader is None:
        fail(f"{a.xdmf}: ParaView found no reader")
    rname = reader.GetXMLName()
    times = list(reader.TimestepValues or [])
    if a.steps is not None and len(times) != a.steps:
        fail(f"{a.xdmf}: {rname} gives {len(times)} time steps, expected {a.steps}")
    t_last = times[-1] if times else 0.0
    base = merged(reader)
    for name in a.vectors:
        info = reader.PointData.GetArray(name)
        if info is None:
            fail(f"{a.xdmf}: {rname} has no point array {name}")
        if info.GetNumberOfComponents() != 3:
            fail(f"{a.xdmf}: {rname}: {name} has {info.GetNumberOfComponents()} components")
        warp = ps.WarpByVector(Input=reader)
        warp.Vectors = ["POINTS", name]
        warp.ScaleFactor = 1.0
        warp.UpdatePipeline(t_last)
        m = ps.MergeBlocks(Input=warp)
        m.UpdatePipeline(t_last)
        out = sm.Fetch(m)
        p0, v = points_and(base, name)
        p1, _ = points_and(out, name)
        if p1 is None or v is None or p1.shape != p0.shape:
            fail(f"{a.xdmf}: Warp By Vector on {name} gave no points")
        err = float(np.max(np.abs(p1 - (p0 + v)))) if len(p0) else 0.0
        scale = float(np.max(np.abs(v))) if len(v) else 0.0
        if not err <= 1e-12 * max(1.0, float(np.max(np.abs(p0)))) + 1e-9 * scale:
            fail(f"{a.xdmf}: Warp By Vector on {name} moved the points wrongly (error {err:.3e})")
        print(f"check_paraview: {name}: {len(p0)} points warped, |v| up to {scale:.3e}")
    print(f"check_paraview: OK {a.xdmf}: reader {rname}, {len(times)} steps, vectors {a.vectors}")


if __name__ == "__main__":
    main()
