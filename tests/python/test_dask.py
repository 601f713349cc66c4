"""``client=`` on ``sins.statistics`` and ``sins.run_batch``, and ``sins.study`` on a Dask
``LocalCluster`` (issue 12): the numbers are those of one process bit for bit (``np.array_equal``,
never a tolerance), a failed row keeps its index, a worker killed mid-run is replaced and its work
done again, Ctrl-C keeps the finished cases. CI installs dask (requirements-dev.txt)."""

from __future__ import annotations

import importlib
import os
import signal
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from dask.distributed import Client, LocalCluster

import sins
from conftest import flight_dict

study_module = importlib.import_module("sins.study")

STATISTICS_ARRAYS = ("t", "sigma", "mean", "mc_mean", "mc_sigma", "samples", "nl_mean", "nl_sigma", "nl_samples")
BATCH_ARRAYS = ("t", "dr", "dv", "dangles", "phi", "ok", "params", "r", "v", "angles", "accel", "rate")

UNCERTAINTY: dict[str, Any] = {
    "distribution": "normal",
    "gyro": {"bias_deg_h": [1.0, 1.0, 1.0], "scale": [1e-3, 1e-3, 1e-3]},
    "accelerometer": {"bias_m_s2": [0.01, 0.01, 0.01]},
    "initial_errors": {"attitude_deg": [0.05, 0.05, 0.05]},
}
NOISE = {
    "angle_random_walk_deg_rt_h": [0.2, 0.2, 0.2],
    "bias_instability_deg_h": [1.0, 1.0, 1.0],
    "bias_correlation_s": [50.0, 50.0, 50.0],
}


def uncertain(noise: bool = False) -> sins.Scenario:
    d = flight_dict(uncertainty=UNCERTAINTY)
    d["uncertainty"] = {**UNCERTAINTY, "gyro": {**UNCERTAINTY["gyro"], **(NOISE if noise else {})}}
    return sins.Scenario.from_dict(d)


@pytest.fixture(scope="module")
def client() -> Iterator[Client]:
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as c:
            yield c


def assert_same_statistics(a: Any, b: Any) -> None:
    for name in STATISTICS_ARRAYS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.dtype == y.dtype and np.array_equal(x, y), name
    assert (a.runs, a.nonlinear_runs, a.seed, a.at, a.warnings) == (b.runs, b.nonlinear_runs, b.seed, b.at, b.warnings)


@pytest.mark.parametrize("noise", [False, True])
@pytest.mark.parametrize("at", ["all", "end", 1.5])
def test_statistics_with_a_client_are_the_local_ones_bit_for_bit(client: Client, noise: bool, at: Any) -> None:
    s = uncertain(noise)
    # More than one linear chunk without noise (2048 samples), several blocks of every kind.
    runs = 150 if noise else 2500
    local = sins.statistics(s, runs, 11, 40, at=at)
    seen: list[tuple[str, int, int]] = []
    distributed = sins.statistics(s, runs, 11, 40, at=at, client=client, progress=lambda *a: seen.append(a))
    assert_same_statistics(local, distributed)
    assert seen[-1] == ("nonlinear", 40, 40) and ("linear", runs, runs) in seen
    # Not a vacuous equality: another seed differs.
    assert not np.array_equal(sins.statistics(s, runs, 12, 0, at=at, client=client).mc_sigma, local.mc_sigma)


def test_statistics_with_a_client_refuse_what_the_local_call_refuses(client: Client) -> None:
    with pytest.raises(sins.SinsError, match="runs = 1 is invalid"):
        sins.statistics(uncertain(), 1, client=client)
    with pytest.raises(sins.SinsError, match="uncertainty"):
        sins.statistics(sins.Scenario.from_dict(flight_dict()), 10, client=client)
    with pytest.raises(TypeError, match="runs must be an integer"):
        sins.statistics(uncertain(), 2.5, client=client)


@pytest.mark.parametrize(
    ("method", "final_only"), [("linear", True), ("linear", False), ("nonlinear", True), ("nonlinear", False)]
)
def test_run_batch_with_a_client_is_the_local_one_bit_for_bit(client: Client, method: str, final_only: bool) -> None:
    s = sins.Scenario.from_dict(flight_dict())
    rng = np.random.default_rng(3)
    params = np.tile(s.sensor_parameters(), (37, 1)) * rng.uniform(0.5, 2.0, (37, 24))
    params[5, 3] = np.nan  # a bad row keeps its index in the whole batch
    params[30, 14] = 1e9  # a scale the run refuses: a failure of the run itself
    local = sins.run_batch(s, params, method=method, final_only=final_only, on_error="report")
    done: list[int] = []
    distributed = sins.run_batch(
        s,
        params,
        method=method,
        final_only=final_only,
        on_error="report",
        client=client,
        progress=lambda d, _: done.append(d),
    )
    for name in BATCH_ARRAYS:
        x, y = getattr(local, name), getattr(distributed, name)
        assert x.shape == y.shape and np.array_equal(x, y, equal_nan=True), name
    assert distributed.errors == local.errors and [r for r, _ in local.errors] == [5, 30]
    assert (distributed.engine, distributed.warnings, distributed.method) == (local.engine, local.warnings, method)
    assert done[-1] == 37 and len(done) > 1
    with pytest.raises(sins.SinsError) as e:
        sins.run_batch(s, params, method=method, final_only=final_only, client=client)
    with pytest.raises(sins.SinsError) as local_e:
        sins.run_batch(s, params, method=method, final_only=final_only)
    assert str(e.value) == str(local_e.value) and "params row 5" in str(e.value)


def write_study(folder: Path, runs: int = 200, nonlinear_runs: int = 20) -> Path:
    base = sins.Scenario.from_dict(flight_dict(uncertainty=UNCERTAINTY))
    base.to_toml(folder / "base.toml")
    (folder / "study.toml").write_text(
        f"""[study]
runs = {runs}
nonlinear_runs = {nonlinear_runs}
seed = 3

[[study.scenario]]
name = "plain"
path = "base.toml"

[[study.scenario]]
name = "missing"
path = "no_such_scenario.toml"

[grid]
base = "base.toml"
name = "grid"
[grid.alternatives.gyro.good]
bias_deg_h = [0.1, 0.1, 0.1]
[grid.alternatives.gyro.bad_key]
bias_deg_hh = [0.1, 0.1, 0.1]
[grid.alternatives."uncertainty.accelerometer".tight]
bias_m_s2 = [0.001, 0.001, 0.001]
[grid.alternatives.uncertainty.accelerometer.loose]
bias_m_s2 = [0.05, 0.05, 0.05]

[[requirement]]
name = "final position"
quantity = "position_error_norm"
limit = 5.0
basis = "3sigma"

[[requirement]]
quantity = "dtheta"
at = "max"
limit = 0.5
""",
        encoding="utf-8",
    )
    return folder / "study.toml"


def without_seconds(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "seconds"} for r in rows]


def test_a_study_on_a_local_cluster_is_the_in_process_one_bit_for_bit(client: Client, tmp_path: Path) -> None:
    path = write_study(tmp_path)
    local = sins.study(path)
    finished: list[tuple[str, int, int]] = []
    distributed = sins.study(
        path, client=client, progress=lambda row, done, total: finished.append((row["case"], done, total))
    )
    assert local.engine == "in-process" and distributed.engine.startswith("dask: ")
    names = [r["case"] for r in local.rows]
    assert names == [
        "plain",
        "missing",
        "grid/gyro=good/uncertainty.accelerometer=tight",
        "grid/gyro=good/uncertainty.accelerometer=loose",
        "grid/gyro=bad_key/uncertainty.accelerometer=tight",
        "grid/gyro=bad_key/uncertainty.accelerometer=loose",
    ]
    # Floats compared by ==: the same bits (no NaN among them).
    assert without_seconds(distributed.rows) == without_seconds(local.rows)
    assert sorted(f[0] for f in finished) == sorted(names) and finished[-1][1:] == (6, 6)
    status = {r["case"]: r for r in local.rows}
    assert status["missing"]["status"] == "error" and "no_such_scenario.toml" in status["missing"]["error"]
    bad = status["grid/gyro=bad_key/uncertainty.accelerometer=tight"]
    assert bad["status"] == "error" and "bias_deg_hh" in bad["error"]
    good = status["grid/gyro=good/uncertainty.accelerometer=loose"]
    assert good["status"] == "ok" and good["final position_verdict"] in ("met", "not met")
    # The alternatives reached the scenario: the looser accelerometer spreads the position more.
    tight = status["grid/gyro=good/uncertainty.accelerometer=tight"]
    assert good["3sigma_dx"] > tight["3sigma_dx"] and good["nl_3sigma_dx"] > tight["nl_3sigma_dx"]
    stats = sins.statistics(sins.Scenario.from_toml(str(tmp_path / "base.toml")), 200, 3, 20, at="end")
    assert status["plain"]["mc_3sigma_dvx"] == 3.0 * float(stats.mc_sigma[-1][3])


def test_ctrl_c_during_a_study_cancels_the_cases_and_keeps_the_finished_rows(client: Client, tmp_path: Path) -> None:
    path = write_study(tmp_path)

    def stop(row: dict[str, Any], done: int, total: int) -> None:
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(sins.StudyInterrupted) as e:
        sins.study(path, client=client, progress=stop)
    assert len(e.value.result.rows) == 2 and e.value.result.cases == 6
    # Nothing of the cancelled study is left on the cluster.
    deadline = time.monotonic() + 10
    while client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert client.run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks)) == 0


def test_a_worker_killed_mid_run_is_replaced_and_the_result_is_the_local_one() -> None:
    s = uncertain(noise=True)
    nonlinear_runs = 800  # 50 blocks in 8 tasks, each long enough to be running when killed
    local = sins.statistics(s, 0, 5, nonlinear_runs, at="end")
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        with Client(cluster) as c:
            killed: list[tuple[int, int]] = []
            progress: list[int] = []

            def on_progress(stage: str, done: int, total: int) -> None:
                progress.append(done)
                if killed:
                    return
                # A worker with a task running (or queued on it): its process killed.
                busy = [address for address, keys in c.processing().items() if keys]
                if busy:
                    pid = c.run(os.getpid, workers=[busy[0]])[busy[0]]
                    killed.append((pid, len(c.processing()[busy[0]])))
                    os.kill(pid, signal.SIGKILL)

            result: dict[str, Any] = {}
            thread = threading.Thread(
                target=lambda: result.update(
                    stats=sins.statistics(s, 0, 5, nonlinear_runs, at="end", client=c, progress=on_progress)
                )
            )
            thread.start()
            thread.join(timeout=120)
            assert not thread.is_alive()
            assert killed and killed[0][1] > 0, "no worker was busy when the first task finished"
            assert progress[0] < nonlinear_runs and progress[-1] == nonlinear_runs
            # The nanny started a new worker process for the one killed.
            c.wait_for_workers(2, timeout=30)
            assert killed[0][0] not in set(c.run(os.getpid).values())
    assert_same_statistics(local, result["stats"])


def test_a_study_with_workers_starts_and_closes_its_own_cluster(tmp_path: Path) -> None:
    path = write_study(tmp_path, runs=0, nonlinear_runs=0)
    own = sins.study(path, workers=2)
    assert own.engine.startswith("dask: ") and len(own) == 6
    assert without_seconds(own.rows) == without_seconds(sins.study(path).rows)
    assert "3sigma_dx" in own.rows[0] and "nl_3sigma_dx" not in own.columns


def test_sins_stats_on_a_cluster_writes_the_numbers_of_this_process(tmp_path: Path, client: Client) -> None:
    import subprocess
    import sys

    uncertain(noise=True).to_toml(tmp_path / "s.toml")
    command = [sys.executable, "-m", "sins", "stats", str(tmp_path / "s.toml"), "--runs", "300"]
    command += ["--nonlinear-runs", "20", "--at", "end", "--no-plot", "--out"]
    where = {
        "local": [],
        "scheduler": ["--scheduler", client.scheduler.address],
        "workers": ["--workers", "2"],
    }
    written = {}
    for name, extra in where.items():
        proc = subprocess.run(
            command + [str(tmp_path / name)] + extra, capture_output=True, text=True, timeout=300, check=False
        )
        assert proc.returncode == 0, proc.stderr
        assert ("runs on the Dask" in proc.stderr or "runs on a Dask" in proc.stderr) == (name != "local"), proc.stderr
        written[name] = (tmp_path / name / "stats.csv").read_text()
    assert written["scheduler"] == written["local"] == written["workers"]
    # Both options at once are refused by the parser.
    proc = subprocess.run(
        command + [str(tmp_path / "both"), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.returncode == 2 and "not allowed with argument" in proc.stderr
