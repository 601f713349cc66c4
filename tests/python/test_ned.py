"""The errors of a geodetic (aircraft) flight in the local level from Python and the command line:
``Result.ned``, ``errors_ned.csv`` and ``errors_ned.png`` (docs/METHOD.md section 9, "Errors in the
local level (aircraft)"), and their statistics ``Statistics.ned``. The flight is a geodetic trajectory
at rest (inline arrays); the math is tested in Rust (tests/ned.rs)."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins
from sins import cli

HEADER = [
    "t",
    "dnorth_m",
    "deast_m",
    "ddown_m",
    "dvn_m_s",
    "dve_m_s",
    "dvd_m_s",
    "droll_deg",
    "dpitch_deg",
    "dheading_deg",
]


def aircraft_on_the_ground(azimuth_deg: float = 60.0) -> dict[str, Any]:
    """A geodetic trajectory at rest, level on the ground at 52 N, 10 E, 100 m, heading the azimuth
    (so the site is the first sample's, its azimuth the heading), with errors in every group."""
    t = np.arange(0.0, 61.0)
    flight = {"t_s": t, "lat_deg": np.full_like(t, 52.0), "lon_deg": np.full_like(t, 10.0)}
    flight |= {"alt_m": np.full_like(t, 100.0), "roll_deg": np.zeros_like(t), "pitch_deg": np.zeros_like(t)}
    flight |= {"heading_deg": np.full_like(t, azimuth_deg)}
    return {
        "duration_s": 60.0,
        "step_s": 0.1,
        "output_every": 50,
        "flight": flight,
        "initial_errors": {"position_m": [30.0, -5.0, 20.0], "attitude_deg": [0.05, 0.02, -0.03]},
        "accelerometer": {"bias_m_s2": [1e-3, -2e-3, 5e-4]},
        "gyro": {"bias_deg_h": [1.0, -0.5, 2.0]},
    }


def on_the_pad(azimuth_deg: float = 60.0) -> dict[str, Any]:
    """The same errors held on a launch pad at the same place: a site, but not a geodetic flight."""
    d = aircraft_on_the_ground(azimuth_deg)
    d["launch"] = {"latitude_deg": 52.0, "longitude_deg": 10.0, "height_m": 100.0, "azimuth_deg": azimuth_deg}
    d["flight"] = {"segment": [{"duration_s": 60.0, "hold": True}]}
    return d


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_result_ned_has_the_columns_and_the_values_of_the_csv(tmp_path: Path, method: str) -> None:
    result = sins.run(aircraft_on_the_ground(), method=method)
    ned = result.ned
    assert ned is not None and len(ned) == len(result) > 2
    assert list(sins.NedErrors.columns) == HEADER == list(ned.columns)
    np.testing.assert_array_equal(ned.t, result.t)
    ned.to_csv(tmp_path / "errors_ned.csv")
    header, values = read_csv(tmp_path / "errors_ned.csv")
    assert header == HEADER
    for i, column in enumerate(HEADER):
        array = getattr(ned, column)
        assert array.shape == (len(result),) and not array.flags.writeable
        np.testing.assert_array_equal(values[:, i], array)
    # On the ground: level, heading the azimuth, at the site's height.
    np.testing.assert_allclose(ned.attitude, np.tile([0.0, 0.0, math.radians(60.0)], (len(ned), 1)), atol=1e-9)
    np.testing.assert_allclose(ned.height, 100.0, atol=1e-6)
    # The position error is the Earth-fixed one in north, east and down (up negated).
    earth = result.earth
    assert earth is not None
    np.testing.assert_allclose(ned.dnorth_m, earth.dnorth, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ned.deast_m, earth.deast, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ned.ddown_m, -np.asarray(earth.dup), rtol=1e-9, atol=1e-12)
    # The heading error in (-180, 180].
    assert np.all((ned.dheading_deg > -180.0) & (ned.dheading_deg <= 180.0))
    pandas = pytest.importorskip("pandas")
    frame = ned.to_pandas()
    assert isinstance(frame, pandas.DataFrame) and list(frame.columns) == HEADER
    np.testing.assert_array_equal(frame["droll_deg"].to_numpy(), ned.droll_deg)


def test_no_ned_without_a_geodetic_flight_or_without_a_site() -> None:
    assert sins.run(on_the_pad()).ned is None
    assert sins.run(on_the_pad(), method="nonlinear").ned is None
    assert sins.run(sins.article_example()).ned is None


def test_the_cli_writes_errors_ned_and_its_figure(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    sins.Scenario.from_dict(aircraft_on_the_ground()).to_toml(tmp_path / "s.toml")
    sins.Scenario.from_dict(on_the_pad()).to_toml(tmp_path / "pad.toml")
    out = tmp_path / "out"
    assert cli.main(["run", str(tmp_path / "s.toml"), "--out", str(out), "--plots"]) == 0
    header, values = read_csv(out / "errors_ned.csv")
    assert header == HEADER
    ned = sins.run(aircraft_on_the_ground()).ned
    assert ned is not None
    for i, column in enumerate(HEADER):
        np.testing.assert_array_equal(values[:, i], getattr(ned, column))
    assert (out / "errors_ned.png").stat().st_size > 10_000
    manifest = json.loads((out / ".sins-run.json").read_text())["files"]
    assert {"errors_ned.csv", "errors_ned.png", "errors_earth.csv", "errors.csv"} <= set(manifest)
    # The same folder run again as a flight that is not geodetic: the files it no longer writes go.
    assert cli.main(["run", str(tmp_path / "pad.toml"), "--out", str(out), "--plots"]) == 0
    assert not (out / "errors_ned.csv").exists() and not (out / "errors_ned.png").exists()
    assert "errors_ned.csv" not in json.loads((out / ".sins-run.json").read_text())["files"]
    assert (out / "errors_earth.csv").exists()


def test_the_cli_will_not_overwrite_a_foreign_errors_ned(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    sins.Scenario.from_dict(aircraft_on_the_ground()).to_toml(tmp_path / "s.toml")
    out = tmp_path / "out"
    out.mkdir()
    (out / "errors_ned.csv").write_text("mine\n")
    assert cli.main(["run", str(tmp_path / "s.toml"), "--out", str(out)]) == 2
    assert "errors_ned.csv exists (not written by sins)" in capsys.readouterr().err
    assert (out / "errors_ned.csv").read_text() == "mine\n"
    assert not (out / "errors.csv").exists()


def test_statistics_in_the_local_level_map_the_covariance_as_the_runs_do() -> None:
    d = aircraft_on_the_ground()
    d["uncertainty"] = {
        "distribution": "normal",
        "accelerometer": {"bias_m_s2": [1e-3, 1e-3, 1e-3]},
        "gyro": {"bias_deg_h": [0.5, 0.5, 0.5]},
        "initial_errors": {"position_m": [5.0, 5.0, 5.0], "velocity_m_s": [0.1, 0.1, 0.1]},
    }
    stats = sins.statistics(d, runs=2000, seed=1)
    ned = stats.ned
    assert ned is not None and stats.earth is not None and len(ned) == len(stats)
    assert list(ned.columns) == HEADER[1:]
    # The local-level errors are one linear map of the components, so their sigma is that of the
    # Earth-fixed ones where they coincide: north, east, and down = -up.
    earth = np.asarray(stats.earth.sigma)
    sigma = np.asarray(ned.sigma)
    np.testing.assert_allclose(sigma[:, :3], earth[:, 6:9], rtol=1e-9, atol=1e-12)
    # The mean is the run at the present values in the local level.
    run = sins.run(d).ned
    assert run is not None
    for k, column in enumerate(HEADER[1:]):
        values = np.asarray(getattr(run, column))
        scale = math.pi / 180.0 if column.endswith("_deg") else 1.0
        np.testing.assert_allclose(np.asarray(ned.mean)[:, k], values * scale, rtol=1e-9, atol=1e-12)
    # The Monte Carlo's own spread within its sampling band (the initial row has none to compare).
    assert ned.mc_sigma is not None
    ratio = np.asarray(ned.mc_sigma)[-1] / sigma[-1]
    assert np.all(np.abs(ratio - 1.0) < 4.0 / math.sqrt(2.0 * 1999)), ratio
    assert sins.statistics(on_the_pad() | {"uncertainty": d["uncertainty"]}).ned is None
