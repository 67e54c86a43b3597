"""read_pd0 against dolfyn.read on the same PD0 file: best wall time of
several runs of each, in one process when both import, and their ratio.

    python python/bench/bench_read_pd0.py [FILE] [--runs N] [--only ladcp|dolfyn]

With --only, one reader is timed and its best time printed as JSON, so the
two can run in separate virtual environments when their numpy pins clash
(the recorded results in docs/benchmarks.md say which was done).
"""

import argparse
import json
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ROOT.parent / "shared" / "data" / "casts" / "AB1705_004" / "AB1705_004_01m.000"


def best(fn, runs):
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def time_ladcp(path, runs):
    import ladcp

    ds = ladcp.read_pd0(path)  # warm-up (imports, page cache)
    return best(lambda: ladcp.read_pd0(path), runs), ds.sizes["time"]


def time_dolfyn(path, runs):
    import dolfyn

    ds = dolfyn.read(str(path))
    return best(lambda: dolfyn.read(str(path)), runs), ds.sizes["time"]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("file", nargs="?", default=str(DEFAULT))
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--dolfyn-runs", type=int, default=3)
    ap.add_argument("--only", choices=["ladcp", "dolfyn"])
    args = ap.parse_args()
    path = Path(args.file)
    if args.only == "ladcp":
        t, n = time_ladcp(path, args.runs)
        print(json.dumps({"reader": "ladcp", "best_s": t, "ensembles": n}))
        return
    if args.only == "dolfyn":
        t, n = time_dolfyn(path, args.dolfyn_runs)
        print(json.dumps({"reader": "dolfyn", "best_s": t, "ensembles": n}))
        return
    tl, nl = time_ladcp(path, args.runs)
    td, nd = time_dolfyn(path, args.dolfyn_runs)
    print(f"machine: {platform.machine()} {platform.processor() or ''} python {sys.version.split()[0]}")
    print(f"file: {path.name} ({path.stat().st_size} bytes)")
    print(f"ladcp.read_pd0: {tl * 1e3:.2f} ms best of {args.runs} ({nl} ensembles)")
    print(f"dolfyn.read:    {td * 1e3:.2f} ms best of {args.dolfyn_runs} ({nd} ensembles)")
    print(f"ratio: {td / tl:.0f}x")


if __name__ == "__main__":
    main()
