"""J2 gravity from Python: the dict and TOML forms convert and round-trip, bad settings are named,
and `sins.run_batch` on a J2 scenario (in the batch engine's lanes) equals one run per row."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

import sins
from conftest import flight_dict, random_sensor_dicts

J2 = {"model": "j2", "polar_axis": [0.0, 0.6, 0.8]}


def j2_dict(**sensors: Any) -> dict[str, Any]:
    d = flight_dict(**sensors)
    d["gravity"] = dict(J2)
    return d


def test_a_j2_scenario_round_trips_through_dict_and_toml() -> None:
    s = sins.Scenario.from_dict(j2_dict())
    assert s.to_dict()["gravity"]["model"] == "j2"
    assert s.to_dict()["gravity"]["polar_axis"] == [0.0, 0.6, 0.8]
    assert sins.Scenario.from_dict(s.to_dict()).to_dict() == s.to_dict()
    assert sins.Scenario.from_toml_str(s.to_toml()).to_dict() == s.to_dict()


def test_j2_changes_the_run_and_point_mass_named_does_not() -> None:
    j2 = sins.run(sins.Scenario.from_dict(j2_dict()))
    plain = sins.run(sins.Scenario.from_dict(flight_dict()))
    named = flight_dict()
    named["gravity"] = {"model": "point_mass"}
    np.testing.assert_array_equal(sins.run(sins.Scenario.from_dict(named)).dr, plain.dr)
    assert not np.array_equal(j2.r, plain.r)


@pytest.mark.parametrize(
    "gravity",
    [{"model": "j2"}, {"model": "j2", "polar_axis": [0.0, 1.0, 0.1]}, {"polar_axis": [0.0, 0.0, 1.0]}],
)
def test_bad_j2_settings_name_the_polar_axis(gravity: dict[str, Any]) -> None:
    d = flight_dict()
    d["gravity"] = gravity
    with pytest.raises(sins.SinsError, match=r"gravity\.polar_axis"):
        sins.run(sins.Scenario.from_dict(d))


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
@pytest.mark.parametrize("final_only", [False, True])
def test_a_j2_batch_equals_single_runs(method: Any, final_only: bool) -> None:
    scenarios = [sins.Scenario.from_dict(j2_dict(**sensors)) for sensors in random_sensor_dicts(5)]
    params = np.stack([s.sensor_parameters() for s in scenarios])
    singles = [sins.run(s, method=method) for s in scenarios]
    batch = sins.run_batch(sins.Scenario.from_dict(j2_dict()), params, method=method, final_only=final_only)
    assert batch.ok.all()
    superposed = method == "linear" and final_only
    # The batch engine takes J2: lanes equal to the single runs to the bit; linear final values
    # superposed from the sensitivities, to rounding (as for the point mass).
    assert batch.engine.startswith("sensitivities/" if superposed else "lanes/"), batch.engine
    for name in ("dr", "dv", "dangles", "phi"):
        for i, single in enumerate(singles):
            expected = getattr(single, name)
            got = getattr(batch, name)[i]
            if superposed:
                scale = np.abs(expected[-1]).max()
                np.testing.assert_allclose(got, expected[-1], rtol=0, atol=2e-12 * scale, err_msg=f"{name} row {i}")
            else:
                np.testing.assert_array_equal(got, expected if not final_only else expected[-1], err_msg=name)
