"""`sins.run_batch`: equal to N single runs, the interpreter released, bad rows named or reported,
final values only, progress, and a refusal of batches too large for memory."""

from __future__ import annotations

import os
import signal
import threading
import time
from typing import Any

import numpy as np
import pytest

import sins
from conftest import counts_during, flight_dict, random_sensor_dicts, still_dict

ERRORS = ("dr", "dv", "dangles", "phi")
NOMINAL = ("r", "v", "angles", "accel", "rate")


def singles_and_params(n: int, method: Any = "linear") -> tuple[list[sins.Result], np.ndarray]:
    """N single runs of the flight scenario with N sensor sets, and the same sets as batch rows."""
    scenarios = [sins.Scenario.from_dict(flight_dict(**sensors)) for sensors in random_sensor_dicts(n)]
    params = np.stack([s.sensor_parameters() for s in scenarios])
    return [sins.run(s, method=method) for s in scenarios], params


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_batch_equals_single_runs(method: Any, flight_scenario: sins.Scenario) -> None:
    singles, params = singles_and_params(7, method)
    batch = sins.run_batch(flight_scenario, params, method=method)
    assert len(batch) == 7
    assert batch.method == method
    assert not batch.final_only
    assert batch.t.shape == (61,)
    np.testing.assert_array_equal(batch.t, singles[0].t)
    for name in ERRORS + NOMINAL:
        stacked = getattr(batch, name)
        assert stacked.shape == (7, 61, 3), name
        assert stacked.dtype == np.float64, name
        for i, single in enumerate(singles):
            np.testing.assert_array_equal(stacked[i], getattr(single, name), err_msg=f"{name} row {i}")
    assert batch.ok.dtype == np.bool_ and batch.ok.all()
    assert batch.errors == []
    np.testing.assert_array_equal(batch.params, params)
    # The nominal flight is shared: a read-only view, not N copies; the errors are read-only too
    # (the result's record: to_csv and to_pandas read it).
    assert not batch.r.flags.writeable
    assert not batch.dr.flags.writeable


def test_batch_rows_differ_and_the_scenario_sensors_are_replaced(flight_scenario: sins.Scenario) -> None:
    params = np.zeros((2, 24))
    params[1, 0] = 0.01  # accelerometer.bias.x
    batch = sins.run_batch(flight_scenario, params)
    np.testing.assert_array_equal(batch.dr[0], 0.0)  # the scenario's own sensor errors are not used
    assert np.abs(batch.dr[1]).max() > 0


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_final_only_matches_the_last_row_of_full_runs(method: Any, flight_scenario: sins.Scenario) -> None:
    _, params = singles_and_params(5)
    full = sins.run_batch(flight_scenario, params, method=method)
    final = sins.run_batch(flight_scenario, params, method=method, final_only=True)
    assert final.final_only
    np.testing.assert_array_equal(final.t, full.t[-1:])
    assert full.engine.startswith("lanes/")
    # Linear final values are superposed from the sensitivities: equal to rounding, not to the bit.
    assert final.engine.startswith("sensitivities/" if method == "linear" else "lanes/")
    for name in ERRORS + NOMINAL:
        assert getattr(final, name).shape == (5, 3), name
        expected = getattr(full, name)[:, -1]
        if method == "linear" and name in ERRORS:
            scale = np.abs(getattr(full, name)).max(axis=(1, 2), keepdims=True)[:, 0]
            assert (np.abs(getattr(final, name) - expected) <= 2e-12 * scale).all(), name
        else:
            np.testing.assert_array_equal(getattr(final, name), expected, err_msg=name)


def test_params_of_other_dtypes_and_layouts_are_accepted(flight_scenario: sins.Scenario) -> None:
    _, params = singles_and_params(4)
    reference = sins.run_batch(flight_scenario, params)
    fortran = sins.run_batch(flight_scenario, np.asfortranarray(params))
    strided = sins.run_batch(flight_scenario, np.repeat(params, 2, axis=0)[::2])
    listed = sins.run_batch(flight_scenario, params.tolist())
    for other in (fortran, strided, listed):
        np.testing.assert_array_equal(other.dr, reference.dr)
    ints = sins.run_batch(flight_scenario, np.zeros((3, 24), dtype=np.int64))
    np.testing.assert_array_equal(ints.dr, 0.0)
    assert ints.params.dtype == np.float64


def test_a_bad_row_raises_naming_the_row_and_parameter(flight_scenario: sins.Scenario) -> None:
    params = np.zeros((10, 24))
    params[7, 1] = np.nan
    with pytest.raises(sins.SinsError, match=r"params row 7: accelerometer\.bias\.y \(column 1\) is not finite"):
        sins.run_batch(flight_scenario, params)
    params[7, 1] = 0.0
    params[4, 20] = np.inf
    with pytest.raises(sins.SinsError, match=r"params row 4: gyro\.nonorthogonality\.phi3"):
        sins.run_batch(flight_scenario, params)


def test_a_row_with_an_absurd_error_raises_naming_the_row_and_the_parameter(flight_scenario: sins.Scenario) -> None:
    params = np.zeros((6, 24))
    params[5, 3] = 1e300  # accelerometer.scale.x: no sensor has that error (it used to overflow the run)
    with pytest.raises(sins.SinsError, match=r"params row 5: accelerometer\.scale\.x \(column 3\) = 1e300 is invalid"):
        sins.run_batch(flight_scenario, params)


def test_on_error_report_keeps_the_good_rows(flight_scenario: sins.Scenario) -> None:
    singles, params = singles_and_params(6)
    params[2, 13] = np.nan  # gyro.bias.y
    params[4, 3] = 1e300  # refused: no sensor has that error
    batch = sins.run_batch(flight_scenario, params, on_error="report")
    np.testing.assert_array_equal(batch.ok, [True, True, False, True, False, True])
    assert [row for row, _ in batch.errors] == [2, 4]
    assert "gyro.bias.y" in batch.errors[0][1]
    assert "accelerometer.scale.x (column 3)" in batch.errors[1][1]
    for name in ERRORS:
        stacked = getattr(batch, name)
        assert np.isnan(stacked[[2, 4]]).all(), name
        for i in (0, 1, 3, 5):
            np.testing.assert_array_equal(stacked[i], getattr(singles[i], name))
    assert np.isfinite(batch.r).all()  # the nominal flight is there for every row


def test_bad_arguments_are_named(flight_scenario: sins.Scenario) -> None:
    p = np.zeros((4, 24))
    cases: list[tuple[dict[str, Any], str]] = [
        ({"params": np.zeros((4, 23))}, r"params has shape \(4, 23\); expected \(N, 24\)"),
        ({"params": np.zeros(24)}, r"params has shape \(24,\); expected \(N, 24\)"),
        ({"params": np.full((4, 24), "a")}, r"params must be an array of numbers"),
        ({"params": p, "method": "exact"}, "method"),
        ({"params": p, "on_error": "ignore"}, "on_error"),
    ]
    for kwargs, match in cases:
        with pytest.raises(sins.SinsError, match=match):
            sins.run_batch(flight_scenario, **kwargs)
    with pytest.raises(TypeError, match="progress must be a callable"):
        sins.run_batch(flight_scenario, p, progress=3)  # type: ignore[arg-type]
    with pytest.raises(sins.SinsError, match="step_s"):
        sins.run_batch(flight_dict(step_s=-1.0), p)


def test_empty_batch(flight_scenario: sins.Scenario) -> None:
    calls: list[tuple[int, int]] = []
    batch = sins.run_batch(flight_scenario, np.zeros((0, 24)), progress=lambda d, t: calls.append((d, t)))
    assert batch.dr.shape == (0, 61, 3)
    assert batch.r.shape == (0, 61, 3)
    assert calls == [(0, 0)]


def test_progress_is_called_with_increasing_done_up_to_total() -> None:
    scenario = sins.Scenario.from_dict(still_dict(duration_s=10.0, accel_m_s2=(1.0, 0.0, 0.0)))
    calls: list[tuple[int, int]] = []
    n = 3000
    sins.run_batch(scenario, np.zeros((n, 24)), progress=lambda done, total: calls.append((done, total)))
    done = [d for d, _ in calls]
    assert all(total == n for _, total in calls)
    assert done == sorted(set(done))  # strictly increasing
    assert done[-1] == n
    assert len(calls) >= 2


def test_an_exception_in_progress_stops_the_batch(flight_scenario: sins.Scenario) -> None:
    def fail(done: int, total: int) -> None:
        raise RuntimeError(f"stop at {done}")

    with pytest.raises(RuntimeError, match="stop at"):
        sins.run_batch(flight_scenario, np.zeros((10, 24)), progress=fail)


def test_the_interpreter_is_released_during_a_batch() -> None:
    scenario = sins.Scenario.from_dict(still_dict(duration_s=100.0, accel_m_s2=(1.0, 0.0, 0.0)))
    params = np.zeros((20_000, 24))  # about a second of work
    assert counts_during(lambda: sins.run_batch(scenario, params, method="nonlinear", final_only=True)) > 1000


@pytest.mark.skipif(not hasattr(signal, "SIGINT") or os.name != "posix", reason="needs POSIX signals")
def test_ctrl_c_interrupts_a_batch_promptly() -> None:
    scenario = sins.Scenario.from_dict(still_dict(duration_s=1000.0, accel_m_s2=(1.0, 0.0, 0.0)))
    params = np.zeros((200_000, 24))  # a minute of work (each row integrated: nonlinear)
    timer = threading.Timer(0.3, os.kill, (os.getpid(), signal.SIGINT))
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sins.run_batch(scenario, params, method="nonlinear", final_only=True)
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 3.0


def test_a_batch_too_large_for_memory_is_refused_before_allocating(flight_scenario: sins.Scenario) -> None:
    # 10^9 rows x 61 times x 4 series x 3 x 8 bytes = 5.9 TB; the params view itself takes no memory.
    huge = np.broadcast_to(np.zeros(24), (10**9, 24))
    started = time.perf_counter()
    with pytest.raises(sins.SinsError, match=r"would need .* GiB.*final_only=True"):
        sins.run_batch(flight_scenario, huge)
    assert time.perf_counter() - started < 1.0
