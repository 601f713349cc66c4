"""Shared scenarios for the Python tests: small (a few seconds, step 0.01) so the suite stays fast.

`still` is the analytic case: no gravity, no rotation, constant body acceleration, where the
error model has closed forms (dv = b t, dr = b t^2 / 2 for an accelerometer bias b). `flight` is a
generic case: gravity on, two segments with rotation about every axis, every sensor error.
"""

from __future__ import annotations

import copy
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import sins

#: One degree per hour and one arc-minute in SI (rad/s, rad), computed here, not taken from sins.
DEG_PER_H = math.pi / 180.0 / 3600.0
ARCMIN = math.pi / 180.0 / 60.0


def still_dict(
    *,
    duration_s: Any = 2.0,
    step_s: Any = 0.01,
    accel_m_s2: tuple[float, float, float] = (0.0, 0.0, 0.0),
    **sections: Any,
) -> dict[str, Any]:
    """A vehicle at rest (or under a constant body acceleration), gravity off, zero angles."""
    d: dict[str, Any] = {
        "duration_s": duration_s,
        "step_s": step_s,
        "gravity": {"mu_m3_s2": 0.0},
        "initial": {"attitude_deg": [0.0, 0.0, 0.0]},
        "flight": {"segment": [{"duration_s": duration_s, "accel_m_s2": list(accel_m_s2)}]},
    }
    d.update(sections)
    return d


ARTICLE_SENSORS: dict[str, Any] = {
    "accelerometer": {"bias_m_s2": [0.01] * 3, "scale": [0.01] * 3, "nonorthogonality_arcmin": [1.0] * 6},
    "gyro": {"bias_deg_h": [1.0] * 3, "scale": [0.01] * 3, "nonorthogonality_arcmin": [1.0] * 6},
}


def flight_dict(**overrides: Any) -> dict[str, Any]:
    """Gravity on, a climbing turn in two segments, the article's sensor table; 3 s, step 0.01."""
    d: dict[str, Any] = {
        "duration_s": 3.0,
        "step_s": 0.01,
        "output_every": 5,
        "initial": {"attitude_deg": [10.0, 60.0, 5.0], "velocity_m_s": [100.0, 150.0, 0.0]},
        "flight": {
            "segment": [
                {"duration_s": 1.5, "accel_m_s2": [25.0, 1.0, -0.5], "rate_deg_s": [2.0, -1.0, -3.0]},
                {"duration_s": 1.5, "accel_m_s2": [18.0, -0.5, 1.0], "rate_deg_s": [-1.0, 2.0, -2.0]},
            ]
        },
        **copy.deepcopy(ARTICLE_SENSORS),
    }
    d.update(overrides)
    return d


@pytest.fixture
def still() -> dict[str, Any]:
    return still_dict()


@pytest.fixture
def flight() -> dict[str, Any]:
    return flight_dict()


@pytest.fixture
def flight_scenario() -> sins.Scenario:
    return sins.Scenario.from_dict(flight_dict())


def random_sensor_dicts(n: int, seed: int = 7) -> list[dict[str, Any]]:
    """N sensor sections in engineering units, drawn around the article's table."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append(
            {
                "accelerometer": {
                    "bias_m_s2": rng.normal(0.0, 0.01, 3).tolist(),
                    "scale": rng.normal(0.0, 0.01, 3).tolist(),
                    "nonorthogonality_arcmin": rng.normal(0.0, 1.0, 6).tolist(),
                },
                "gyro": {
                    "bias_deg_h": rng.normal(0.0, 1.0, 3).tolist(),
                    "scale": rng.normal(0.0, 0.01, 3).tolist(),
                    "nonorthogonality_arcmin": rng.normal(0.0, 1.0, 6).tolist(),
                },
            }
        )
    return out


def counts_during(call: Callable[[], object]) -> int:
    """How far a Python thread counts while `call` runs: in the thousands only if `call` releases
    the interpreter (a call holding it lets the thread run for a few switch intervals at most)."""
    counter = [0]
    stop = threading.Event()

    def count() -> None:
        while not stop.is_set():
            counter[0] += 1

    thread = threading.Thread(target=count)
    thread.start()
    try:
        time.sleep(0.05)
        before = counter[0]
        call()
        return counter[0] - before
    finally:
        stop.set()
        thread.join()
