"""Cost of a trade study on Dask (issue 12; a benchmark, not a test).

Reports, with the load average (``os.getloadavg``) before and after each measurement:

- the study of python/examples/study/study.toml (3 flights x 3 IMU grades, each case the
  covariance, a requirements check with its allocation, 2 000 linear and 2 000 exact-error samples
  with noise at the end of the flight): its wall time in this process (``sins.study(path)``, each
  case on every core) and on a ``LocalCluster`` of ``--workers`` one-thread worker processes
  (``sins.study(path, client=...)``; the cluster's start-up timed apart), and whether the rows are
  the same (they must be, bit for bit);
- the scheduler's overhead per task: the wall time of ``--tasks`` tasks that do nothing, one after
  the other (a round trip each) and all at once (the throughput), on the same cluster;
- the overhead per chunk of a Monte Carlo: ``sins.statistics`` of one case's 2 000 exact-error
  samples (125 blocks of 16) with ``client=`` in as many tasks as blocks (one block a task), against
  the same call in this process; the difference over the tasks is what a task costs beside its work.

Run:  python python/bench_study.py [--workers N] [--tasks N]
"""

from __future__ import annotations

import argparse
import importlib
import os
import time
from pathlib import Path
from typing import Any

import numpy as np

import sins
from sins import _distributed

STUDY = Path(__file__).resolve().parent / "examples" / "study" / "study.toml"
study_module = importlib.import_module("sins.study")


def load() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def timed(label: str, call: Any) -> tuple[Any, float]:
    before = load()
    started = time.perf_counter()
    out = call()
    seconds = time.perf_counter() - started
    print(f"{label}: {seconds:.2f} s (load before {before}, after {load()})", flush=True)
    return out, seconds


def noop(x: int) -> int:
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--tasks", type=int, default=500)
    args = parser.parse_args()
    from dask.distributed import Client, wait

    print(f"sins {sins.__version__}, {os.cpu_count()} cores; {STUDY.name}: 3 flights x 3 IMU grades")
    local, local_s = timed("study in this process", lambda: sins.study(STUDY))
    cluster, start_s = timed(
        f"LocalCluster({args.workers} workers, 1 thread each) started", lambda: study_module.local_cluster(args.workers)
    )
    with cluster, Client(cluster) as client:
        distributed, dask_s = timed("study on the LocalCluster", lambda: sins.study(STUDY, client=client))
        same = [{k: v for k, v in r.items() if k != "seconds"} for r in local.rows] == [
            {k: v for k, v in r.items() if k != "seconds"} for r in distributed.rows
        ]
        print(
            f"  rows the same bit for bit: {same}; cases {len(local.rows)}, failed "
            f"{sum(r['status'] != 'ok' for r in local.rows)}"
        )
        case_s = [r["seconds"] for r in local.rows]
        print(f"  per case in this process: {min(case_s):.2f} .. {max(case_s):.2f} s")

        client.submit(noop, 0, pure=False).result()  # warm
        started = time.perf_counter()
        for i in range(args.tasks // 5):
            client.submit(noop, i, pure=False).result()
        round_trip = (time.perf_counter() - started) / (args.tasks // 5)
        started = time.perf_counter()
        futures = [client.submit(noop, i, pure=False) for i in range(args.tasks)]
        wait(futures)
        throughput = (time.perf_counter() - started) / args.tasks
        del futures
        print(
            f"no-op task: {1e3 * round_trip:.2f} ms a round trip, {1e3 * throughput:.2f} ms a task when "
            f"{args.tasks} are submitted at once (load {load()})"
        )

        case = study_module.load(STUDY).cases[4]
        scenario = case.scenario
        _, in_process_s = timed(
            "statistics of one case, 2 000 exact-error samples, this process",
            lambda: sins.statistics(scenario, 0, 1, 2000, at="end"),
        )
        units, _ = sins._sins._monte_carlo_units(scenario, "nonlinear", 2000)
        old = _distributed.TASKS_PER_THREAD
        _distributed.TASKS_PER_THREAD = units  # one block a task
        try:
            stats, chunked_s = timed(
                f"the same with client=, {units} tasks of one block (16 samples)",
                lambda: sins.statistics(scenario, 0, 1, 2000, at="end", client=client),
            )
        finally:
            _distributed.TASKS_PER_THREAD = old
        reference = sins.statistics(scenario, 0, 1, 2000, at="end")
        print(f"  the same numbers bit for bit: {np.array_equal(stats.nl_sigma, reference.nl_sigma)}")
        # Each task also sets its Monte Carlo up again (the noise plan, the exact engine, the mean
        # run): part of what a task costs beside its 16 samples.
        print(f"  per task beyond the work: {1e3 * (chunked_s - in_process_s) / units:.1f} ms of wall time")
    print(
        f"summary: study {local_s:.1f} s in-process, {dask_s:.1f} s on {args.workers} workers "
        f"(+{start_s:.1f} s to start the cluster); no-op task {1e3 * throughput:.2f} ms"
    )


if __name__ == "__main__":
    main()
