#!/usr/bin/env python3
"""Wall time of one sweep grid: local loopdetect.sweep beside loopdetect_dask.sweep on 1, 2, 4 workers.

    PYTHONPATH=build/python LOOPDETECT_NO_PROGRESS=1 /usr/bin/python3 python/examples/dask_speedup.py

Every configuration runs `--runs` times, round-robin (local, then 1, 2, 4 workers, then again), so
that a change of the machine's load hits all of them alike; the table gives the median and the
range, and the ratio of the 1-worker median to each median. Each Dask run gets a fresh
LocalCluster (loopback, one thread per worker process): a worker keeps a sequence's replay cache
between sweeps, so a second sweep on the same cluster would verify nothing. The cluster's start is
not timed; the sweep's prepare tasks (loading the sequence from the cache) are, as the local
sweep's own load is. The feature / vocabulary cache is filled once before any timed run. The load
average (uptime) is printed before and after every run, and beside the wall time the CPU seconds
the run used (time.process_time of this process, plus every worker process's during the sweep):
on a machine shared with other jobs the wall time says more about the others than about the
sweep, the CPU time is the work (and a Dask run's extra CPU its overhead).
"""
import argparse
import os
import pathlib
import statistics
import tempfile
import time

import distributed

import loopdetect
import loopdetect_dask

root = pathlib.Path(__file__).resolve().parents[2]
parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
parser.add_argument("--config", default=str(root / "config" / "sample.yaml"))
# verification.seed: every setting verifies afresh (a replay cache answers only the same
# verification options), so the settings are independent work of equal size, as a robustness
# study of RANSAC's seed over thresholds would be.
parser.add_argument("--seeds", default="1:12:1")
parser.add_argument("--thresholds", default="1,2,3,4", help="verification.ransac_threshold_px values")
parser.add_argument("--workers", default="1,2,4")
parser.add_argument("--local-threads", default="1,2", help="loopdetect.sweep threads= of the local baselines")
parser.add_argument("--runs", type=int, default=3)
args = parser.parse_args()

grid = {"verification.ransac_threshold_px": args.thresholds.split(","), "verification.seed": args.seeds}
# One verification on one thread: a task is one core's work, as in the README's recommendation.
overrides = {"verification.num_threads": 1}


def load():
    return "%.2f %.2f %.2f" % os.getloadavg()


def local_run(threads, cache):
    with tempfile.TemporaryDirectory() as out:
        start, cpu = time.monotonic(), time.process_time()
        result = loopdetect.sweep(config=args.config, params=grid, out=out, set=overrides, cache=cache, threads=threads)
        return time.monotonic() - start, time.process_time() - cpu, result


def dask_run(workers, cache):
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        client.wait_for_workers(workers)
        with tempfile.TemporaryDirectory() as out:
            workers_cpu = client.run(time.process_time)
            start, cpu = time.monotonic(), time.process_time()
            [result] = loopdetect_dask.sweep(client, config=args.config, grid=grid, out=out, set=overrides, cache=cache)
            seconds, cpu = time.monotonic() - start, time.process_time() - cpu
            cpu += sum(t - workers_cpu[w] for w, t in client.run(time.process_time).items())
            return seconds, cpu, result


if __name__ == "__main__":
    names = [f"local threads={t}" for t in args.local_threads.split(",")] + [f"dask {w} worker(s)" for w in args.workers.split(",")]
    times = {n: [] for n in names}
    cpus = {n: [] for n in names}
    pr = {}
    with tempfile.TemporaryDirectory() as cache:
        _, _, first = local_run(1, cache)  # fills the cache (features, nothing trained: the config has its vocabulary)
        print(f"grid: {first['settings']} settings, {first['verifications']} verifications (local), load {load()}", flush=True)
        for run in range(args.runs):
            for name in names:
                before = load()
                kind, n = name.split()[0], int(name.split()[1].split("=")[-1])
                seconds, cpu, result = local_run(n, cache) if kind == "local" else dask_run(n, cache)
                times[name].append(seconds)
                cpus[name].append(cpu)
                pr[name] = [(p["tp"], p["fp"]) for p in result["points"]]
                print(f"run {run + 1} {name:22s} {seconds:7.2f} s  cpu {cpu:7.2f} s  verifications {result['verifications']:6d}  "
                      f"load before {before}, after {load()}", flush=True)
    reference = statistics.median(times[f"dask {args.workers.split(',')[0]} worker(s)"])
    print("\n| run | wall s, median | min - max | 1-worker median / median | CPU s, median |\n|---|---|---|---|---|")
    for name in names:
        m = statistics.median(times[name])
        print(f"| {name} | {m:.2f} | {min(times[name]):.2f} - {max(times[name]):.2f} | {reference / m:.2f}x | "
              f"{statistics.median(cpus[name]):.2f} |")
    assert all(pr[n] == pr[names[0]] for n in names), "the PR points differ between runs"
