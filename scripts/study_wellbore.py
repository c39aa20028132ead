#!/usr/bin/env python3
"""Figures and numbers of the cooled-wellbore study (cases/studies/wellbore_network.toml) from
a finished run's outputs: the new cracks, their connection to the pre-existing fracture
network, and a connectivity measure of the bore.

    python3 scripts/study_wellbore.py out/studies/wellbore_network docs/studies

Connectivity: the joints on the network's segments (/mesh/fractures, found through a grid of
the joints' midpoints) and the broken joints (/cracks, in the order they broke) are edges of a
graph over the mesh vertices, joined by one union-find over the run; the measure is the length
of that graph's part connected to the bore (the `hole` boundary's vertices), network and new cracks
counted apart, and whether it reaches the outer edges. Before the run it is the network's own
(the bore's connection through the fractures that cut it).

Writes wellbore_network_cracks.png (network grey, new cracks red, at the end),
wellbore_network_connectivity.png (crack events and the connected length against time: at
every output, marked, and at up to 200 crack events between them) and
wellbore_network_result.json."""

import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_plots import open_run, summary_numbers  # noqa: E402

PREFIX = "wellbore_network"

# crack events at which the connectivity is measured besides the outputs, at most
EVENT_SAMPLES = 200


def vertex_ids(points, scale):
    """Ids of `points` ([x, y] rows) as mesh vertices: points within `scale` of each other
    (rounded to it) share one. Returns the ids and their count."""
    keys = np.round(np.asarray(points, float).reshape(-1, 2) / scale).astype(np.int64)
    if not len(keys):
        return np.zeros(0, np.int64), 0
    uniq, inv = np.unique(keys, axis=0, return_inverse=True)
    return inv.reshape(-1), len(uniq)


def network_joints(joints, fractures, tol):
    """Rows of `joints` ([gid, x0, y0, x1, y1]) whose midpoints lie within `tol` of a fracture
    segment. The midpoints are binned on a grid of about a joint's length, and each segment is
    tested against the bins along it only: O(joints + network length / bin), not joints x
    segments."""
    if not len(fractures) or not len(joints):
        return joints[:0]
    mid = 0.5 * (joints[:, 1:3] + joints[:, 3:5])
    cell = max(float(np.median(np.hypot(joints[:, 3] - joints[:, 1],
                                        joints[:, 4] - joints[:, 2]))), 4.0 * tol)
    lo = mid.min(axis=0)
    ij = np.floor((mid - lo) / cell).astype(np.int64)
    width = int(ij[:, 0].max()) + 3
    key = (ij[:, 1] + 1) * width + (ij[:, 0] + 1)
    order = np.argsort(key, kind="stable")
    sorted_keys = key[order]
    on = np.zeros(len(joints), bool)
    for x0, y0, x1, y1 in fractures:
        a, d = np.array([x0, y0]), np.array([x1 - x0, y1 - y0])
        length = float(np.hypot(*d))
        # the bins along the segment (samples half a bin apart) and their neighbours
        n = int(np.ceil(length / (0.5 * cell))) + 1
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * d
        c = np.floor((pts - lo) / cell).astype(np.int64)
        near = np.unique(np.concatenate([
            (c[:, 1] + 1 + dy) * width + (c[:, 0] + 1 + dx)
            for dx in (-1, 0, 1) for dy in (-1, 0, 1)]))
        first = np.searchsorted(sorted_keys, near, "left")
        last = np.searchsorted(sorted_keys, near, "right")
        cand = np.concatenate([order[f:l] for f, l in zip(first, last)] or [np.zeros(0, int)])
        if not len(cand):
            continue
        L2 = d @ d
        t = np.clip(((mid[cand] - a) @ d) / L2, 0.0, 1.0) if L2 > 0 else np.zeros(len(cand))
        dist = np.linalg.norm(mid[cand] - (a + t[:, None] * d), axis=1)
        on[cand[dist < tol]] = True
    return joints[on]


class Connectivity:
    """Union-find over the mesh vertices, fed edge by edge in time order: the network's
    segments first, then the cracks as they broke. `measure` gives, for the edges fed so far,
    which are connected to the bore and whether the bore reaches an outer edge (vectorised
    over the vertices: O(V log V) per output time, the unions O(E) in all)."""

    def __init__(self, ends, bore, outer, n):
        self.parent = np.arange(n)
        self.ends, self.bore, self.outer = ends, bore, outer
        self.fed = 0

    def find(self, i):
        p = self.parent
        while p[i] != i:
            p[i] = p[p[i]]
            i = p[i]
        return i

    def feed(self, upto):
        """Unions the edges `fed..upto`."""
        for a, b in self.ends[self.fed:upto]:
            ra, rb = self.find(a), self.find(b)
            if ra != rb:
                self.parent[ra] = rb
        self.fed = max(self.fed, upto)

    def measure(self):
        """Which fed edges are connected to the bore, and whether an outer vertex is."""
        r = self.parent.copy()
        while True:  # pointer jumping to the roots
            nr = r[r]
            if np.array_equal(nr, r):
                break
            r = nr
        bore_roots = np.unique(r[self.bore])
        on = np.isin(r[self.ends[:self.fed, 0]], bore_roots)
        reaches = bool(np.isin(r[self.outer], bore_roots).any())
        return on, reaches


def main():
    run, out = open_run(__doc__, PREFIX)
    import h5py

    with h5py.File(run.folder / f"{PREFIX}.h5", "r") as f:
        joints = f["mesh/joints"][()]
        edges = f["mesh/boundary_edges"][()]
        fractures = f["mesh/fractures"][()] if "mesh/fractures" in f else np.zeros((0, 4))
        names = [n.decode() if isinstance(n, bytes) else str(n) for n in f.attrs["boundary_names"]]
    h = float(np.median(np.hypot(joints[:, 3] - joints[:, 1], joints[:, 4] - joints[:, 2])))
    scale = 1e-4 * h  # far below an edge, far above the CSV's 9 digits
    net = network_joints(joints, fractures, 1e-3 * h)[:, 1:5]
    hole = names.index("hole")
    bore = np.concatenate([edges[edges[:, 0] == hole, 1:3], edges[edges[:, 0] == hole, 3:5]])
    outer = np.concatenate([edges[edges[:, 0] != hole, 1:3], edges[edges[:, 0] != hole, 3:5]])
    c = run.cracks.sort_values("time", kind="stable")
    cracks = c[["x0", "y0", "x1", "y1"]].to_numpy()
    crack_times = c["time"].to_numpy()
    outputs = np.unique(np.concatenate([[0.0], run.history["time"].to_numpy()]))
    # the measure at every output and at up to EVENT_SAMPLES crack events between them (each
    # measure costs O(vertices): at every event of a large run it would grow as their product)
    sampled = crack_times[::max(1, -(-len(crack_times) // EVENT_SAMPLES))]  # ceil: <= EVENT_SAMPLES
    times = np.unique(np.concatenate([outputs, sampled]))
    segs = np.concatenate([net, cracks])
    lengths = np.hypot(segs[:, 2] - segs[:, 0], segs[:, 3] - segs[:, 1])
    ids, n = vertex_ids(np.concatenate([segs.reshape(-1, 2), bore, outer]), scale)
    m = 2 * len(segs)
    graph = Connectivity(ids[:m].reshape(-1, 2), ids[m:m + len(bore)], ids[m + len(bore):], n)
    series = []
    for t in times:
        graph.feed(len(net) + int(np.searchsorted(crack_times, t, "right")))
        on, reaches = graph.measure()
        is_net = np.arange(graph.fed) < len(net)
        series.append({
            "output": bool(np.isin(t, outputs)),
            "time_s": float(t),
            "crack_events": int((crack_times <= t).sum()),
            "connected_network_m": float(lengths[:graph.fed][on & is_net].sum()),
            "connected_cracks_m": float(lengths[:graph.fed][on & ~is_net].sum()),
            "bore_reaches_outer_edge": bool(reaches),
        })
    s = run.summary
    res = summary_numbers(run)
    res.update({
        "network_length_m": float(np.hypot(fractures[:, 2] - fractures[:, 0],
                                           fractures[:, 3] - fractures[:, 1]).sum()),
        "crack_events": int(len(c)),
        "crack_length_m": float(c["length"].sum()),
        "first_crack_time_s": float(c["time"].min()) if len(c) else None,
        "series": [r for r in series if r["output"]],
        "series_at_events": [r for r in series if not r["output"]],
    })
    (out / f"{PREFIX}_result.json").write_text(json.dumps(res, indent=1) + "\n")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection

    fig, ax = plt.subplots(figsize=(6.5, 6.5))
    seg = lambda r: np.stack([r[:, 0:2], r[:, 2:4]], axis=1)  # noqa: E731
    ax.add_collection(LineCollection(seg(edges[:, 1:5]), colors="k", linewidths=0.8))
    ax.add_collection(LineCollection(seg(fractures), colors="0.55", linewidths=1.0))
    ax.add_collection(LineCollection(seg(cracks), colors="r", linewidths=1.2))
    ax.set_xlim(edges[:, [1, 3]].min(), edges[:, [1, 3]].max())
    ax.set_ylim(edges[:, [2, 4]].min(), edges[:, [2, 4]].max())
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    last = series[-1]
    ax.set_title(f"cooled wellbore after {last['time_s']:.0f} s: network grey, {len(c)} new cracks red"
                 f"\n{s.get('triangles')} triangles, {s.get('ranks')} rank(s), "
                 f"{s.get('wall_s', 0):.0f} s", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / f"{PREFIX}_cracks.png", dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(7, 4.2))
    t = [r["time_s"] for r in series]
    at_out = [r for r in series if r["output"]]
    for key, colour, label in [("connected_network_m", "0.4", "network connected to the bore [m]"),
                               ("connected_cracks_m", "r", "new cracks connected to the bore [m]")]:
        ax.plot(t, [r[key] for r in series], "-", color=colour, label=label)
        ax.plot([r["time_s"] for r in at_out], [r[key] for r in at_out], "o", color=colour)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("length [m]")
    ax2 = ax.twinx()
    end = float(max(t[-1], crack_times[-1] if len(crack_times) else 0.0))
    ax2.step(np.concatenate([[0.0], crack_times, [end]]),
             np.concatenate([[0], np.arange(1, len(crack_times) + 1), [len(crack_times)]]),
             "k--", where="post", label="crack events")
    ax2.set_ylabel("crack events")
    ax.legend(loc="upper left", fontsize=8)
    ax2.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / f"{PREFIX}_connectivity.png", dpi=110)
    plt.close(fig)
    print(json.dumps({k: v for k, v in res.items() if k != "series"}, indent=1))
    print("time_s crack_events connected_network_m connected_cracks_m reaches_outer")
    for r in at_out:
        print(f"{r['time_s']:8.0f} {r['crack_events']:6d} {r['connected_network_m']:8.3f} "
              f"{r['connected_cracks_m']:8.3f} {r['bore_reaches_outer_edge']}")


if __name__ == "__main__":
    main()
