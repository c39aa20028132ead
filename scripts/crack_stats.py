#!/usr/bin/env python3
"""Crack statistics of an fdemtm run from its outputs alone (pandas + matplotlib).

Reads the crack event table (PREFIX_cracks.csv, or /cracks of PREFIX.h5 with h5py) and the
output history (PREFIX_history.csv beside it, or the temperature fields of PREFIX.h5), prints
counts per mode and orientation bins, and draws

  PREFIX_stats_rose.png         rose diagram of crack orientations (10 degree bins, mirrored)
  PREFIX_stats_cumulative.png   cumulative crack events against time and against the
                                driving temperature (the body's largest temperature)

    python3 scripts/crack_stats.py out/hollow_cylinder_cracking_cracks.csv
    python3 scripts/crack_stats.py out/hollow_cylinder_cracking.h5 --out plots/ --json

--json prints the numbers as one JSON object (for scripts and tests) instead of the table.
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd


def load(path):
    """The crack table, the history (or None) and the run prefix from a CSV or an HDF5 file."""
    path = Path(path)
    if path.suffix == ".h5":
        import h5py

        with h5py.File(path, "r") as f:
            cols = [c.decode() if isinstance(c, bytes) else c for c in f["cracks"].attrs["columns"]]
            cracks = pd.DataFrame(f["cracks"][()].reshape(-1, len(cols)), columns=cols)
            mode_names = {0: "I", 1: "II", 2: "mixed"}
            cracks["mode"] = cracks["mode"].astype(int).map(mode_names)
            pts = f["mesh/points"][()].reshape(-1, 3, 2)
            area = 0.5 * np.abs(
                (pts[:, 1, 0] - pts[:, 0, 0]) * (pts[:, 2, 1] - pts[:, 0, 1])
                - (pts[:, 2, 0] - pts[:, 0, 0]) * (pts[:, 1, 1] - pts[:, 0, 1])
            )
            rows = []
            for k in sorted(f["steps"], key=int):
                g = f["steps"][k]
                t = g["temperature"][()] if "temperature" in g else None
                rows.append(
                    {
                        "time": float(g.attrs["time"]),
                        "max_temperature": np.nan if t is None else float(t.max()),
                        "mean_temperature": np.nan
                        if t is None
                        else float((t.reshape(-1, 3).mean(axis=1) * area).sum() / area.sum()),
                    }
                )
        return cracks, pd.DataFrame(rows), path.stem
    # the CSV: columns carry their units (time_s, angle_deg, ...): strip them
    cracks = pd.read_csv(path)
    cracks.columns = [c.rsplit("_", 1)[0] if c.endswith(("_s", "_m", "_deg", "_K", "_Pa")) else c
                      for c in cracks.columns]
    prefix = path.name[: -len("_cracks.csv")] if path.name.endswith("_cracks.csv") else path.stem
    hist_path = path.with_name(f"{prefix}_history.csv")
    history = None
    if hist_path.exists():
        history = pd.read_csv(hist_path).rename(
            columns={
                "time_s": "time",
                "max_temperature_K": "max_temperature",
                "mean_temperature_K": "mean_temperature",
            }
        )
    return cracks, history, prefix


def rose_counts(angles):
    """Counts in 18 bins of 10 degrees over [0, 180)."""
    bins = np.minimum((np.asarray(angles, dtype=float) // 10).astype(int), 17)
    return np.bincount(bins, minlength=18)


def driving_temperature(history, times):
    """The largest temperature at `times`, linear between outputs (NaN without history)."""
    if history is None or history["max_temperature"].isna().all():
        return np.full(len(times), np.nan)
    return np.interp(times, history["time"], history["max_temperature"])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("table", help="PREFIX_cracks.csv or PREFIX.h5")
    ap.add_argument("--out", help="folder for the PNGs (default: beside the input)")
    ap.add_argument("--json", action="store_true", help="print the numbers as JSON")
    ap.add_argument("--no-plots", action="store_true", help="only the numbers")
    a = ap.parse_args()
    if not Path(a.table).exists():
        sys.exit(f"crack_stats: {a.table}: no such file")
    cracks, history, prefix = load(a.table)
    cracks = cracks.sort_values("time", kind="stable").reset_index(drop=True)
    counts = rose_counts(cracks["angle"]) if len(cracks) else np.zeros(18, dtype=int)
    drive = driving_temperature(history, cracks["time"].to_numpy())
    stats = {
        "events": int(len(cracks)),
        "modes": {m: int(n) for m, n in cracks["mode"].value_counts().sort_index().items()},
        "rose_10deg": [int(c) for c in counts],
        "total_length_m": float(cracks["length"].sum()) if len(cracks) else 0.0,
        "first_time_s": float(cracks["time"].min()) if len(cracks) else None,
        "driving_temperature_at_first_K": None
        if not len(cracks) or np.isnan(drive[0])
        else float(drive[0]),
        "mean_temperature_at_breaking_K": float(cracks["temperature"].mean())
        if len(cracks)
        else None,
    }
    out = Path(a.out) if a.out else Path(a.table).parent
    if not a.no_plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        out.mkdir(parents=True, exist_ok=True)
        fig = plt.figure(figsize=(6, 6))
        ax = fig.add_subplot(projection="polar")
        width = np.radians(10)
        theta = np.radians(np.arange(18) * 10)
        for mirror in (0, np.pi):
            ax.bar(theta + mirror, counts, width=width, align="edge", edgecolor="k", color="C0")
        ax.set_title(f"{prefix}: crack orientations ({len(cracks)} events)")
        fig.savefig(out / f"{prefix}_stats_rose.png", dpi=100)
        plt.close(fig)
        fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4.5))
        n = np.arange(1, len(cracks) + 1)
        a1.step(cracks["time"], n, where="post")
        a1.set_xlabel("time [s]")
        a1.set_ylabel("cumulative crack events")
        if not np.isnan(drive).all() and len(cracks):
            a2.step(drive, n, where="post")
            a2.set_xlabel("largest temperature in the body [K]")
        else:
            a2.step(cracks["temperature"], n, where="post")
            a2.set_xlabel("temperature at breaking [K]")
        a2.set_ylabel("cumulative crack events")
        fig.suptitle(prefix)
        fig.tight_layout()
        fig.savefig(out / f"{prefix}_stats_cumulative.png", dpi=100)
        plt.close(fig)
        stats["plots"] = [str(out / f"{prefix}_stats_rose.png"),
                          str(out / f"{prefix}_stats_cumulative.png")]
    if a.json:
        print(json.dumps(stats))
        return
    print(f"{prefix}: {stats['events']} crack events, total length {stats['total_length_m']:.4e} m")
    for m, k in stats["modes"].items():
        print(f"  mode {m}: {k}")
    print("  orientation (10 degree bins from 0):", " ".join(str(c) for c in counts))
    for p in stats.get("plots", []):
        print(f"  wrote {p}")


if __name__ == "__main__":
    main()
