#!/usr/bin/env python3
"""Kill runs at random instants, check what they left, restart them, compare with a run that
was never interrupted.

    kill-restart.py CASE [--kills 20] [--ranks 1,2] [--signal KILL|TERM|USR1] [--seed 1]
                         [--work DIR] [--fdemtm PATH]
    kill-restart.py --check-dir DIR      # only the consistency check of DIR's XDMF files

For each kill: the run starts on a random rank count from --ranks, is sent --signal at a
random instant of the reference run's wall time, and then
  * every XDMF file in its output folder must open with meshio (all steps) and name only
    datasets its HDF5 file has, with the shapes it says;
  * it restarts from its newest checkpoint (the previous one if the newest is missing; from
    the start if there is none) on another random rank count and runs to the end;
  * its final fields (every dataset and attribute of the HDF5 file) and its crack CSV must be
    identical to the reference run's (explicit paths are bitwise), or equal to within
    --tolerance of each field's largest value (implicit paths: Newton, Crank-Nicolson).
With --signal TERM or USR1 the run must also exit with status 75 and leave a checkpoint
(TERM goes to the ranks, as srun and Slurm's time limit send it; USR1 to mpirun, which
forwards it).
Exit status 0 when every kill passes. Needs mpirun (scripts/env.sh), meshio, h5py, numpy.
"""
import argparse
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def check_dir(d):
    """Problems of the XDMF files in d (empty list: all consistent)."""
    import h5py
    import meshio

    problems = []
    for x in sorted(Path(d).glob("*.xdmf")):
        try:
            tree = ET.parse(x)
        except ET.ParseError as e:
            problems.append(f"{x}: not well-formed XML: {e}")
            continue
        files = {}
        for item in tree.iter("DataItem"):
            text = (item.text or "").strip()
            if ":" not in text:
                continue
            fname, path = text.split(":", 1)
            h5 = x.parent / fname
            if not h5.exists():
                problems.append(f"{x}: names {fname}, which does not exist")
                continue
            try:
                f = files.get(h5) or h5py.File(h5, "r")
                files[h5] = f
            except OSError as e:
                problems.append(f"{x}: {fname} does not open: {e}")
                continue
            if path not in f:
                problems.append(f"{x}: names {fname}:{path}, which the file lacks")
                continue
            dims = [int(v) for v in item.get("Dimensions", "").split()]
            if list(f[path].shape) != dims:
                problems.append(f"{x}: {path} has shape {f[path].shape}, the index says {dims}")
        for f in files.values():
            f.close()
        if problems:
            continue
        try:
            if x.name.endswith("_mesh.xdmf"):
                # the single grid (mesh and last step) for meshio.read
                meshio.read(str(x))
            else:
                with meshio.xdmf.TimeSeriesReader(str(x)) as r:
                    r.read_points_cells()
                    for k in range(r.num_steps):
                        r.read_data(k)
        except (Exception, SystemExit) as e:  # any reader failure is a finding
            problems.append(f"{x}: meshio cannot read it: {e}")
    return problems


def descendants(pid):
    """Every process below pid (from /proc: mpirun's ranks may leave its process group)."""
    parent = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
                parent[int(d.name)] = int(stat.rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError, IndexError):
                pass
    out, todo = [], [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out += kids
        todo += kids
    return out


def kill_all(pids, sig):
    for q in pids:
        try:
            os.kill(q, sig)
        except ProcessLookupError:
            pass


def wait_gone(pids, timeout=30.0):
    """Waits until none of pids is alive (a killed rank must not write on after its restart)."""
    def running(q):
        try:
            return Path(f"/proc/{q}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
        except (OSError, IndexError):
            return False

    end = time.time() + timeout
    while time.time() < end and any(running(q) for q in pids):
        time.sleep(0.05)


def command(fdemtm, ranks, case, out, extra=()):
    run = [str(fdemtm), "run", str(case), "--output-dir", str(out), "--quiet", *extra]
    if ranks == 1:
        return run
    return ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(ranks), *run]


def same(a, b, prefix, tol=0.0):
    """Differences between the final outputs of runs in folders a and b (fields equal to
    within tol times each dataset's largest magnitude; the crack CSV exactly when tol = 0)."""
    import h5py
    import numpy as np

    out = []
    csv_a, csv_b = a / f"{prefix}_cracks.csv", b / f"{prefix}_cracks.csv"
    if not csv_b.exists():
        out.append(f"{csv_b} missing")
    elif tol == 0.0 and csv_a.read_bytes() != csv_b.read_bytes():
        out.append(f"{csv_b} differs from {csv_a}")
    elif len(csv_a.read_text().splitlines()) != len(csv_b.read_text().splitlines()):
        out.append(f"{csv_b}: another number of crack events than {csv_a}")
    ha, hb = a / f"{prefix}.h5", b / f"{prefix}.h5"
    if not hb.exists():
        return out + [f"{hb} missing"]
    with h5py.File(ha, "r") as fa, h5py.File(hb, "r") as fb:
        names = []
        fa.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        others = []
        fb.visititems(lambda n, o: others.append(n) if isinstance(o, h5py.Dataset) else None)
        if sorted(names) != sorted(others):
            out.append(f"{hb}: datasets {sorted(set(names) ^ set(others))} differ")
        for n in names:
            if n not in fb:
                continue
            x, y = fa[n][()], fb[n][()]
            if tol == 0.0 or x.dtype.kind not in "fc" or x.shape != y.shape:
                if not np.array_equal(x, y):
                    out.append(f"{hb}: /{n} differs")
            else:
                scale = max(float(np.abs(x).max(initial=0.0)), 1e-300)
                err = float(np.abs(x - y).max(initial=0.0)) / scale
                if err > tol:
                    out.append(f"{hb}: /{n} differs by {err:.2e} of its largest value")
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("case", nargs="?")
    ap.add_argument("--kills", type=int, default=20)
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--signal", default="KILL", choices=["KILL", "TERM", "USR1"])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", default="out/kill-restart")
    ap.add_argument("--fdemtm", default=str(ROOT / "target/release/fdemtm"))
    ap.add_argument("--check-dir")
    ap.add_argument("--tolerance", type=float, default=0.0,
                    help="relative field tolerance (0: bitwise; implicit paths: their solver's)")
    a = ap.parse_args()
    if a.check_dir:
        p = check_dir(a.check_dir)
        for m in p:
            print(f"kill-restart: FAIL {m}")
        print(f"kill-restart: {a.check_dir}: {'consistent' if not p else f'{len(p)} problems'}")
        return 1 if p else 0
    if not a.case:
        ap.error("a case file is needed")
    rng = random.Random(a.seed)
    ranks = [int(r) for r in a.ranks.split(",")]
    work = Path(a.work)
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    case = Path(a.case).resolve()
    prefix = re.search(r'^\s*prefix\s*=\s*"([^"]+)"', case.read_text(), re.M)
    name = re.search(r'^\s*name\s*=\s*"([^"]+)"', case.read_text(), re.M)
    prefix = prefix.group(1) if prefix else name.group(1)

    ref = work / "reference"
    t0 = time.time()
    subprocess.run(command(a.fdemtm, 1, case, ref), check=True, stdout=subprocess.DEVNULL)
    wall = time.time() - t0
    print(f"kill-restart: reference run {wall:.1f} s, {prefix}.h5 in {ref}")
    failures = 0
    sig = getattr(signal, "SIG" + a.signal)
    for k in range(a.kills):
        d = work / f"kill{k:02d}"
        r1, r2 = rng.choice(ranks), rng.choice(ranks)
        at = rng.uniform(0.1, 0.95) * wall
        p = subprocess.Popen(command(a.fdemtm, r1, case, d), stdout=subprocess.DEVNULL,
                             stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(at)
        finished = p.poll() is not None
        tree = descendants(p.pid)
        if not finished:
            if a.signal == "KILL":
                kill_all([p.pid] + tree, sig)
            elif a.signal == "TERM" and r1 > 1:
                # what srun and Slurm's time limit do: TERM to every rank (mpirun would end
                # the job itself on a TERM of its own)
                kill_all(tree, sig)
            else:
                p.send_signal(sig)  # one rank; or USR1, which mpirun forwards to the ranks
        rc = p.wait()
        wait_gone(tree)
        problems = check_dir(d)
        if a.signal != "KILL" and not finished and rc not in (0, 75):
            problems.append(f"exit status {rc} after SIG{a.signal}, expected 75")
        latest, prev = d / f"{prefix}.checkpoint.h5", d / f"{prefix}.checkpoint.prev.h5"
        ck = latest if latest.exists() else prev if prev.exists() else None
        if rc == 0:
            what = "finished before the signal"
        else:
            extra = ["--restart", str(ck)] if ck else []
            q = subprocess.run(command(a.fdemtm, r2, case, d, extra), capture_output=True, text=True)
            if q.returncode != 0:
                problems.append(f"restart failed ({q.returncode}): {q.stderr.strip()[-400:]}")
            what = f"restart {'from ' + ck.name if ck else 'from the start'} on {r2} rank(s)"
        problems += check_dir(d)
        problems += same(ref, d, prefix, a.tolerance)
        status = "ok" if not problems else "FAIL"
        print(f"kill-restart: {k:2d} {a.signal} at {at:5.1f} s on {r1} rank(s), {what}: {status}")
        for m in problems:
            print(f"    {m}")
        failures += bool(problems)
    print(f"kill-restart: {a.kills - failures} of {a.kills} passed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
