"""Speed of the `sins` wheel from Python (a benchmark, not a test).

Reports: one `sins.run` of the article's example (linear and nonlinear), and `sins.run_batch`
throughput for N = 10 000 runs of the same flight, full histories and final values only, in
nanoseconds per run-step; then, beside one run, the statistics of the same flight with a tactical
IMU's noise (python/examples/noise_example.py): the covariance with noise, a 10 000-sample Monte
Carlo of the final errors with the noise sampled per RK4 step, the variance budget, and a
requirements check with two 3-sigma requirements (one `max`, over every RK4 step). A run-step is
one RK4 step of one run (of the joint nominal + error state (8), or of the two navigation solutions
for the nonlinear error).

Run:  python python/bench_python.py [N]
"""

from __future__ import annotations

import os
import statistics
import sys
import time
from collections.abc import Callable

import numpy as np

import sins


def timed(f: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Median wall time and median CPU time (all threads) of `repeat` calls, s."""
    wall, cpu = [], []
    for _ in range(repeat):
        started, started_cpu = time.perf_counter(), time.process_time()
        f()
        wall.append(time.perf_counter() - started)
        cpu.append(time.process_time() - started_cpu)
    return statistics.median(wall), statistics.median(cpu)


def main(n: int = 10_000) -> None:
    scenario = sins.article_example()
    steps = round(scenario.duration_s / scenario.step_s)
    rng = np.random.default_rng(1)
    params = rng.normal(0.0, 1.0, size=(n, 24)) * scenario.sensor_parameters()
    sins.run(scenario)  # warm up

    rows: list[tuple[str, float, float, float]] = []
    for method in ("linear", "nonlinear"):
        wall, cpu = timed(lambda method=method: sins.run(scenario, method=method), 20)
        rows.append((f"run, {method} (1 x {steps} steps)", wall, wall / steps * 1e9, cpu / steps * 1e9))
    for final_only in (False, True):
        wall, cpu = timed(lambda final_only=final_only: sins.run_batch(scenario, params, final_only=final_only), 1)
        what = "final values" if final_only else "full histories"
        rows.append((f"run_batch, linear, {what} ({n} x {steps})", wall, wall / (n * steps) * 1e9,
                     cpu / (n * steps) * 1e9))

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "examples"))
    from noise_example import scenario_with_noise

    noisy = scenario_with_noise()
    one_run, _ = timed(lambda: sins.run(noisy), 20)
    requirements = (
        '[[requirement]]\nquantity = "position_error_norm"\nbasis = "3sigma"\nlimit = 500.0\n'
        '[[requirement]]\nquantity = "dtheta"\nat = "max"\nbasis = "3sigma"\nlimit = 1.0\n'
    )
    for name, call, repeat in (
        ("statistics with noise, covariance only", lambda: sins.statistics(noisy), 5),
        ("statistics with noise, 10 000 samples at the end", lambda: sins.statistics(noisy, runs=10_000, at="end"), 1),
        ("variance budget, 51 sources", lambda: sins.variance_budget(noisy), 3),
        ("check, two 3-sigma requirements with noise", lambda: sins.check(noisy, requirements), 1),
    ):
        wall, cpu = timed(call, repeat)
        rows.append((f"{name} ({wall / one_run:.0f} runs)", wall, float("nan"), float("nan")))

    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"sins {sins.__version__}, {os.cpu_count()} cores (load average {load:.1f}), article example: "
          f"{scenario.duration_s:.0f} s at step {scenario.step_s} s, output every {scenario.output_every} steps")
    print("ns/run-step: wall time, and CPU time of all threads, per RK4 step of one run")
    print()
    print(f"{'case':60s} {'wall time':>10s} {'wall ns':>8s} {'CPU ns':>8s}")
    print("-" * 89)
    for name, seconds, ns, cpu_ns in rows:
        wall = f"{seconds * 1e3:.2f} ms" if seconds < 1 else f"{seconds:.2f} s"
        print(f"{name:60s} {wall:>10s} {ns:8.0f} {cpu_ns:8.0f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 10_000)
