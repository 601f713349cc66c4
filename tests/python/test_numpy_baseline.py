"""The numpy baseline of the benchmark (python/numpy_batch.py) against `sins.run_batch`.

Both integrate the same equations by the same RK4 on the same steps (split at segment boundaries),
so they agree to rounding: about 1e-16 of the error's norm for the linear model (8), 1e-14 for the
exact error (a difference of two solutions some 1e5 times larger than it). The tolerance is 1e-9 of
each row's norm.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np
import pytest

import sins
from conftest import flight_dict

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "python"))
import numpy_batch  # noqa: E402

RELATIVE = 1e-9
BASELINES = {"linear": numpy_batch.linear_batch, "nonlinear": numpy_batch.exact_batch}


def random_rows(scenario: sins.Scenario, n: int, seed: int) -> np.ndarray:
    """N parameter rows: each of the scenario's sensor errors times a standard normal draw."""
    return np.random.default_rng(seed).normal(0.0, 1.0, size=(n, 24)) * scenario.sensor_parameters()


def assert_rows_agree(mine: np.ndarray, reference: np.ndarray, what: str) -> None:
    """Each row within RELATIVE of that row's norm (the last axis is the vector)."""
    norm = np.linalg.norm(reference, axis=-1, keepdims=True)
    assert np.all(np.linalg.norm(reference, axis=-1) > 0), what
    worst = float(np.max(np.abs(mine - reference) / norm))
    assert worst <= RELATIVE, f"{what}: {worst:.3e} of the row's norm"


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_article_example_final_values_agree_with_run_batch(method: Any) -> None:
    scenario = sins.article_example()
    params = random_rows(scenario, 8, seed=11)
    dr, dv = BASELINES[method](scenario, params)
    batch = sins.run_batch(scenario, params, method=method, final_only=True)
    assert dr.shape == dv.shape == batch.dr.shape == (8, 3)
    assert_rows_agree(dr, batch.dr, f"{method} dR")
    assert_rows_agree(dv, batch.dv, f"{method} dV")


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_histories_agree_at_every_output_time(method: Any) -> None:
    scenario = sins.Scenario.from_dict(flight_dict())
    params = random_rows(scenario, 3, seed=12)
    t, dr, dv = BASELINES[method](scenario, params, history=True)
    batch = sins.run_batch(scenario, params, method=method)
    np.testing.assert_array_equal(t, batch.t)
    assert dr.shape == batch.dr.shape == (3, len(batch.t), 3)
    # The first row is the initial error, zero here: compare from the first step on.
    assert_rows_agree(dr[:, 1:], batch.dr[:, 1:], f"{method} dR history")
    assert_rows_agree(dv[:, 1:], batch.dv[:, 1:], f"{method} dV history")


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
@pytest.mark.parametrize("attitude_error", [{"attitude_deg": [0.05, -0.1, 0.2]}, {"rotation_rad": [1e-3, -2e-3, 5e-4]}])
def test_split_steps_short_last_step_and_initial_errors(method: Any, attitude_error: dict[str, Any]) -> None:
    # A step of 0.007 s puts the segment boundary at 1.5 s inside a step (split there into two RK4
    # steps) and ends the 3 s with a shorter step; the initial errors are the scenario's own.
    initial_errors = {"position_m": [3.0, -2.0, 1.0], "velocity_m_s": [0.1, 0.2, -0.3], **attitude_error}
    scenario = sins.Scenario.from_dict(flight_dict(step_s=0.007, output_every=7, initial_errors=initial_errors))
    params = random_rows(scenario, 4, seed=13)
    dr, dv = BASELINES[method](scenario, params)
    batch = sins.run_batch(scenario, params, method=method, final_only=True)
    assert_rows_agree(dr, batch.dr, f"{method} dR")
    assert_rows_agree(dv, batch.dv, f"{method} dV")
    # 429 grid steps, one of them split: 430 RK4 steps, three of them shorter than 0.007 s. (Without
    # the split the numpy errors differ from run_batch's by 2e-5 of their norm, measured.)
    setup = numpy_batch.Setup(scenario)
    assert len(setup.h) == 430 and np.count_nonzero(np.abs(setup.h - 0.007) > 1e-12) == 3


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_a_tabulated_flight_is_interpolated_as_by_sins(method: Any) -> None:
    # Samples every 0.13 s, off the 0.01 s grid and its midpoints: the inputs are interpolated.
    t = np.arange(0.0, 3.0 + 1e-9, 0.13)
    t[-1] = 3.0
    accel = np.stack([20.0 + 3.0 * np.sin(t), 1.0 + 0.5 * t, -0.3 * np.cos(2.0 * t)], axis=1)
    rate = np.stack([0.01 * t, -0.02 + 0.005 * t, 0.03 * np.sin(t)], axis=1)
    d = flight_dict(flight={"t_s": t, "accel_m_s2": accel, "rate_rad_s": rate})
    scenario = sins.Scenario.from_dict(d)
    params = random_rows(scenario, 3, seed=14)
    dr, dv = BASELINES[method](scenario, params)
    batch = sins.run_batch(scenario, params, method=method, final_only=True)
    assert_rows_agree(dr, batch.dr, f"{method} dR")
    assert_rows_agree(dv, batch.dv, f"{method} dV")


def test_the_baseline_refuses_j2_gravity() -> None:
    # It has the point mass written out; a J2 scenario computed without J2 would be silently wrong.
    d = flight_dict()
    d["gravity"] = {"model": "j2", "polar_axis": [0.0, 0.0, 1.0]}
    with pytest.raises(NotImplementedError, match="point-mass gravity only"):
        numpy_batch.linear_batch(sins.Scenario.from_dict(d), np.zeros((1, 24)))
