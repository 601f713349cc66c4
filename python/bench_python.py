"""Speed of the `sins` wheel from Python (a benchmark, not a test).

Reports: one `sins.run` of the article's example (linear and nonlinear), and `sins.run_batch`
throughput for N = 4 000 runs of the same flight (issue 10's case), linear and nonlinear, full
histories and final values only, in nanoseconds per run-step, each beside the numpy batch RK4 of
the same flight measured in the same run (python/numpy_batch.py, on the same rows unless
`--numpy-rows` says fewer, scaled per run-step; with full histories it keeps dR and dV at the
output times) and their ratio numpy/sins; then, beside one run, the statistics of the same flight
with a tactical IMU's noise (python/examples/noise_example.py): the covariance with noise, a
10 000-sample Monte Carlo of the final errors with the noise sampled per RK4 step, the variance
budget, and a requirements check with two 3-sigma requirements (one `max`, over every RK4 step);
and one run beside a 64-row `run_batch` of the launch example under J2 (python/examples/launch.toml).
With `--million`, also `run_batch` linear final values for 1 000 000 rows (wall seconds, the load
average before and after). A run-step is one RK4 step of one run (of the joint nominal + error state (8), or of the
two navigation solutions for the nonlinear error); each batch row names the engine that ran it
(`BatchResult.engine`): with `sensitivities/...` (linear final values) the rows are superposed from
the 39 sensitivities, not integrated one by one, so its ns per run-step is the batch's time over
N x steps, not the cost of an RK4 step.

numpy runs with one BLAS thread unless OPENBLAS_NUM_THREADS (OMP_, MKL_) says otherwise: its
products are small (15 x 15 by 15 x N), and on the shared 2-core machine it was written on a
threaded BLAS was several times slower (5 500 against 960 ns per run-step for the linear model at
N = 4 000, 660 steps, two BLAS threads against one, load average about 3.7). Fewer numpy rows
make numpy look slower: its Python loop costs some 150-230 us a step whatever the rows (measured
at 40 rows), 0.4-0.6 us a run-step at 400 rows and a tenth of that at 4 000.

Run:  python python/bench_python.py [N] [--numpy-rows R] [--million]
"""

from __future__ import annotations

import os

for _variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")  # before numpy is imported: see the docstring

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from collections.abc import Callable  # noqa: E402

import numpy as np  # noqa: E402

import sins  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import numpy_batch  # noqa: E402


def timed(f: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Median wall time and median CPU time (all threads) of `repeat` calls, s."""
    wall, cpu = [], []
    for _ in range(repeat):
        started, started_cpu = time.perf_counter(), time.process_time()
        f()
        wall.append(time.perf_counter() - started)
        cpu.append(time.process_time() - started_cpu)
    return statistics.median(wall), statistics.median(cpu)


def load_average() -> float:
    """The one-minute load average (NaN where the system has none)."""
    return os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")


def number(x: float) -> str:
    """Three significant digits below 100 (a superposed batch costs a fraction of a ns per run-step),
    whole numbers above; NaN: blank."""
    if x != x:
        return ""
    return f"{x:.0f}" if abs(x) >= 100 else f"{x:.3g}"


#: A row: case, wall s, wall ns/run-step, CPU ns/run-step, numpy wall ns/run-step (NaN: none).
Row = tuple[str, float, float, float, float]


def main(n: int = 4_000, numpy_rows: int | None = None, million: bool = False) -> None:
    load_start = load_average()
    scenario = sins.article_example()
    steps = round(scenario.duration_s / scenario.step_s)
    rng = np.random.default_rng(1)
    params = rng.normal(0.0, 1.0, size=(n, 24)) * scenario.sensor_parameters()
    numpy_rows = n if numpy_rows is None else numpy_rows
    numpy_params = (
        params[:numpy_rows]
        if numpy_rows <= n
        else rng.normal(0.0, 1.0, size=(numpy_rows, 24)) * scenario.sensor_parameters()
    )
    sins.run(scenario)  # warm up
    nan = float("nan")

    rows: list[Row] = []
    for method in ("linear", "nonlinear"):
        wall, cpu = timed(lambda method=method: sins.run(scenario, method=method), 20)
        rows.append((f"run, {method} (1 x {steps} steps)", wall, wall / steps * 1e9, cpu / steps * 1e9, nan))
    baselines = {"linear": numpy_batch.linear_batch, "nonlinear": numpy_batch.exact_batch}
    for method in ("linear", "nonlinear"):
        for final_only in (False, True):
            engine: list[str] = []
            wall, cpu = timed(
                lambda method=method, final_only=final_only, engine=engine: engine.append(
                    sins.run_batch(scenario, params, method=method, final_only=final_only).engine
                ),
                1,
            )
            numpy_wall, _ = timed(
                lambda method=method, final_only=final_only: baselines[method](
                    scenario, numpy_params, history=not final_only
                ),
                1,
            )
            what = "final values" if final_only else "full histories"
            rows.append(
                (
                    f"run_batch, {method}, {what} ({n} x {steps}, {engine[0]})",
                    wall,
                    wall / (n * steps) * 1e9,
                    cpu / (n * steps) * 1e9,
                    numpy_wall / (numpy_rows * steps) * 1e9,
                )
            )

    # A launch from a site under J2 (python/examples/launch.toml): the batch engine's lanes take J2.
    launch = sins.Scenario.from_toml(
        os.path.join(os.path.dirname(os.path.abspath(__file__)), "examples", "launch.toml")
    )
    launch_steps, launch_rows = round(launch.duration_s / launch.step_s), 64
    launch_params = rng.normal(1.0, 0.3, size=(launch_rows, 24)) * launch.sensor_parameters()
    for method in ("linear", "nonlinear"):
        wall, cpu = timed(lambda method=method: sins.run(launch, method=method), 5)
        rows.append(
            (
                f"run, {method}, launch example, J2 (1 x {launch_steps})",
                wall,
                wall / launch_steps * 1e9,
                cpu / launch_steps * 1e9,
                nan,
            )
        )
        engine = []
        wall, cpu = timed(
            lambda method=method, engine=engine: engine.append(
                sins.run_batch(launch, launch_params, method=method).engine
            ),
            3,
        )
        rows.append(
            (
                f"run_batch, {method}, launch example, J2, full histories ({launch_rows} x {launch_steps}, "
                f"{engine[0]})",
                wall,
                wall / (launch_rows * launch_steps) * 1e9,
                cpu / (launch_rows * launch_steps) * 1e9,
                nan,
            )
        )

    sys.path.insert(0, os.path.join(os.path.dirname(__file__), "examples"))
    from noise_example import scenario_with_noise

    noisy = scenario_with_noise()
    one_run, _ = timed(lambda: sins.run(noisy), 20)
    requirements = (
        '[[requirement]]\nquantity = "position_error_norm"\nbasis = "3sigma"\nlimit = 500.0\n'
        '[[requirement]]\nquantity = "dtheta"\nat = "max"\nbasis = "3sigma"\nlimit = 1.0\n'
    )
    # The same flight with GNSS position fixes at 1 Hz (issue 20): beside the free statistics.
    aided_dict = noisy.to_dict()
    aided_dict["aiding"] = [{"kind": "position", "every_s": 1.0, "sigma_m": [3.0, 3.0, 3.0]}]
    aided = sins.Scenario.from_dict(aided_dict)
    free_statistics, _ = timed(lambda: sins.statistics(noisy), 5)
    aided_statistics, _ = timed(lambda: sins.statistics(aided), 5)
    rows.append(
        (
            f"statistics with noise and position fixes at 1 Hz, covariance only "
            f"({aided_statistics / free_statistics:.2f} x the free statistics)",
            aided_statistics,
            nan,
            nan,
            nan,
        )
    )
    free_mc, _ = timed(lambda: sins.statistics(noisy, runs=2000, at="end"), 1)
    filter_mc, _ = timed(lambda: sins.statistics(aided, runs=2000, at="end"), 1)
    rows.append(
        (
            f"filter Monte Carlo, 2000 samples at the end ({filter_mc / free_mc:.2f} x the free noise Monte Carlo's "
            f"{free_mc:.2f} s)",
            filter_mc,
            nan,
            nan,
            nan,
        )
    )
    for name, call, repeat in (
        ("statistics with noise, covariance only", lambda: sins.statistics(noisy), 5),
        ("statistics with noise, 10 000 samples at the end", lambda: sins.statistics(noisy, runs=10_000, at="end"), 1),
        ("variance budget, 51 sources", lambda: sins.variance_budget(noisy), 3),
        ("check, two 3-sigma requirements with noise", lambda: sins.check(noisy, requirements), 1),
    ):
        wall, cpu = timed(call, repeat)
        rows.append((f"{name} ({wall / one_run:.0f} runs)", wall, nan, nan, nan))

    if million:
        big = 1_000_000
        before = load_average()
        big_params = rng.normal(0.0, 1.0, size=(big, 24)) * scenario.sensor_parameters()
        engine = []
        wall, cpu = timed(lambda: engine.append(sins.run_batch(scenario, big_params, final_only=True).engine), 1)
        del big_params
        rows.append(
            (
                f"run_batch linear final_only, 1 000 000 rows ({engine[0]}, load {before:.1f} -> {load_average():.1f})",
                wall,
                wall / (big * steps) * 1e9,
                cpu / (big * steps) * 1e9,
                nan,
            )
        )

    print(
        f"sins {sins.__version__}, {os.cpu_count()} cores (load average {load_start:.1f} at start, "
        f"{load_average():.1f} at end), article example: {scenario.duration_s:.0f} s at step {scenario.step_s} s, "
        f"output every {scenario.output_every} steps"
    )
    print(
        "ns/run-step: wall time, and CPU time of all threads, per RK4 step of one run; numpy ns: the numpy "
        f"batch RK4 of the same flight (python/numpy_batch.py), {numpy_rows} rows, wall, "
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; numpy/sins: the ratio of the wall ns"
    )
    print()
    print(f"{'case':86s} {'wall time':>10s} {'wall ns':>8s} {'CPU ns':>8s} {'numpy ns':>9s} {'numpy/sins':>10s}")
    print("-" * 136)
    for name, seconds, ns, cpu_ns, numpy_ns in rows:
        wall = f"{seconds * 1e3:.2f} ms" if seconds < 1 else f"{seconds:.2f} s"
        ns_text, cpu_text, numpy_text = (number(x) for x in (ns, cpu_ns, numpy_ns))
        ratio = "" if numpy_ns != numpy_ns else number(numpy_ns / ns)
        print(f"{name:86s} {wall:>10s} {ns_text:>8s} {cpu_text:>8s} {numpy_text:>9s} {ratio:>10s}")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description="Speed of the sins wheel from Python.")
    parser.add_argument("n", nargs="?", type=int, default=4_000, help="rows of the run_batch cases (4000)")
    parser.add_argument("--numpy-rows", type=int, default=None, help="rows of the numpy baseline (default: N)")
    parser.add_argument(
        "--million", action="store_true", help="also run_batch linear final values for 1 000 000 rows (slow)"
    )
    arguments = parser.parse_args()
    main(arguments.n, arguments.numpy_rows, arguments.million)
