"""A launch site on the rotating Earth from Python and the command line: ``result.earth``,
``errors_earth.csv``, ``summary.json``'s ``earth``, the pad hold, the sensor increments, and the bad
inputs (docs/METHOD.md section 9)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import sins

EARTH_RATE_RAD_S = 7.292115e-5
EXAMPLE = Path(__file__).resolve().parents[2] / "python" / "examples" / "launch.toml"


def launch(latitude_deg: float = 28.5, azimuth_deg: float = 90.0, **extra: Any) -> dict[str, Any]:
    """A minute on the pad, then a climb with a turn, with errors in every group."""
    d: dict[str, Any] = {
        "duration_s": 120.0,
        "step_s": 0.02,
        "output_every": 25,
        "launch": {"latitude_deg": latitude_deg, "longitude_deg": -80.6, "height_m": 3.0, "azimuth_deg": azimuth_deg},
        "flight": {
            "segment": [
                {"duration_s": 60.0, "hold": True},
                {"duration_s": 60.0, "accel_m_s2": [5.0, 14.0, 0.0], "rate_deg_s": [0.0, 0.5, -0.2]},
            ]
        },
        "initial_errors": {"position_m": [2.0, -1.0, 3.0], "attitude_deg": [0.02, 0.01, -0.01]},
        "accelerometer": {"bias_m_s2": [1e-3, -2e-3, 1e-3]},
        "gyro": {"bias_deg_h": [1.0, 2.0, -1.0]},
    }
    d.update(extra)
    return d


def earth_rate(latitude_deg: float, azimuth_deg: float) -> np.ndarray:
    b, a = np.radians(latitude_deg), np.radians(azimuth_deg)
    return EARTH_RATE_RAD_S * np.array([np.cos(b) * np.cos(a), np.sin(b), -np.cos(b) * np.sin(a)])


def test_earth_fixed_errors_are_the_inertial_ones_turned_back_with_the_earth() -> None:
    result = sins.run(launch())
    earth = result.earth
    assert earth is not None and len(earth) == len(result)
    assert list(sins.EarthErrors.columns) == ["t", "dx", "dy", "dz", "dvx", "dvy", "dvz", "dnorth", "deast", "dup"]
    np.testing.assert_array_equal(earth.t, result.t)
    # C(t) by scipy's rotation vectors: dr_e = C dR, dv_e = C (dV - omega_E x dR).
    w = earth_rate(28.5, 90.0)
    c = Rotation.from_rotvec(-np.outer(result.t - result.t[0], w))
    dr_e = c.apply(np.array(result.dr))  # scipy takes writable arrays only
    dv_e = c.apply(result.dv - np.cross(w, result.dr))
    np.testing.assert_allclose(np.column_stack([earth.dx, earth.dy, earth.dz]), dr_e, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(np.column_stack([earth.dvx, earth.dvy, earth.dvz]), dv_e, rtol=1e-12, atol=1e-14)
    # Due east at t0: X is east, Z south; up is Y.
    np.testing.assert_allclose([earth.dnorth[0], earth.deast[0], earth.dup[0]], [-3.0, 2.0, -1.0], atol=1e-12)
    # The norm is the same in every frame.
    np.testing.assert_allclose(
        np.linalg.norm(np.column_stack([earth.dnorth, earth.deast, earth.dup]), axis=1),
        np.linalg.norm(result.dr, axis=1),
        rtol=1e-12,
    )
    assert set(earth.final) >= {"downrange_m", "crossrange_m", "up_m", "latitude_error_rad", "longitude_error_rad"}
    assert earth.final["downrange_m"] == earth.dx[-1] and earth.final["height_error_m"] == earth.dup[-1]
    assert abs(np.degrees(earth.latitude[0]) - 28.5) < 1e-12 and abs(earth.height[0] - 3.0) < 1e-6
    assert sins.run(sins.article_example()).earth is None
    # Read-only, as every result array: an edit would not reach to_csv.
    arrays = [getattr(earth, c) for c in sins.EarthErrors.columns] + [earth.latitude, earth.longitude, earth.height]
    assert not any(a.flags.writeable for a in arrays)


def test_on_the_pad_without_errors_nothing_moves() -> None:
    d = launch(latitude_deg=45.0)
    for key in ("initial_errors", "accelerometer", "gyro"):
        del d[key]
    d["duration_s"] = 60.0
    d["flight"]["segment"] = d["flight"]["segment"][:1]
    for method in ("linear", "nonlinear"):
        result = sins.run(d, method=method)
        assert not np.any(result.dr) and not np.any(result.dv) and not np.any(result.phi)
        earth = result.earth
        assert not any(np.any(getattr(earth, c)) for c in sins.EarthErrors.columns[1:])
        # The body rate is the Earth's, constant: A^T omega_E with A0 = I.
        np.testing.assert_allclose(result.rate, np.tile(earth_rate(45.0, 90.0), (len(result), 1)), rtol=0, atol=1e-20)
        # The vehicle stays where it stood.
        np.testing.assert_allclose(earth.height, 3.0, atol=1e-6)


def test_the_cli_writes_errors_earth_and_the_summary(tmp_path: Path) -> None:
    sins.Scenario.from_dict(launch()).to_toml(tmp_path / "s.toml")
    cmd = [sys.executable, "-m", "sins", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "on the ground: downrange, crossrange, up" in proc.stdout
    with open(tmp_path / "out" / "errors_earth.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["t", "dx", "dy", "dz", "dvx", "dvy", "dvz", "dnorth", "deast", "dup"]
    earth = sins.run(launch()).earth
    values = np.array(rows[1:], dtype=float)
    for i, column in enumerate(sins.EarthErrors.columns):
        np.testing.assert_array_equal(values[:, i], getattr(earth, column))
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["earth"] == pytest.approx(earth.final, rel=0, abs=0)
    # Without a site: no Earth-fixed file, no earth in the summary.
    sins.article_example().to_toml(tmp_path / "a.toml")
    cmd = [sys.executable, "-m", "sins", "run", str(tmp_path / "a.toml"), "--out", str(tmp_path / "plain")]
    assert subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False).returncode == 0
    assert not (tmp_path / "plain" / "errors_earth.csv").exists()
    assert "earth" not in json.loads((tmp_path / "plain" / "summary.json").read_text())


def test_the_example_plots_the_errors_on_the_ground(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    cmd = [sys.executable, "-m", "sins", "run", str(EXAMPLE), "--out", str(tmp_path / "out"), "--plots"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "out" / "earth_errors.png").stat().st_size > 10_000
    pandas = pytest.importorskip("pandas")
    frame = sins.run(sins.Scenario.from_toml(str(EXAMPLE))).earth.to_pandas()
    assert isinstance(frame, pandas.DataFrame) and list(frame.columns) == list(sins.EarthErrors.columns)


def test_sensor_increments_add_up_to_the_segments(tmp_path: Path) -> None:
    d = launch()
    truth = sins.imu(d)
    assert truth.dv_m_s.shape == (len(truth.increment_t_s), 3) == truth.dtheta_rad.shape
    assert not any(a.flags.writeable for a in (truth.increment_t_s, truth.dv_m_s, truth.dtheta_rad))
    # The climb's increments add up to its inputs times its length; the pad's to the pad's truth.
    climb = truth.increment_t_s > 60.0 + 1e-9
    np.testing.assert_allclose(truth.dv_m_s[climb].sum(axis=0), [300.0, 840.0, 0.0], rtol=1e-12)
    np.testing.assert_allclose(truth.dtheta_rad[climb].sum(axis=0), np.radians([0.0, 30.0, -12.0]), rtol=1e-12)
    np.testing.assert_allclose(truth.dtheta_rad[~climb].sum(axis=0), 60.0 * earth_rate(28.5, 90.0), rtol=1e-12)
    sins.Scenario.from_dict(d).to_toml(tmp_path / "s.toml")
    cmd = [sys.executable, "-m", "sins", "imu", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    text = (tmp_path / "out" / "imu_increments.csv").read_text().splitlines()
    assert text[0] == "t_s,dvx_m_s,dvy_m_s,dvz_m_s,dthx_rad,dthy_rad,dthz_rad"
    rows = np.loadtxt(tmp_path / "out" / "imu_increments.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(rows, np.column_stack([truth.increment_t_s, truth.dv_m_s, truth.dtheta_rad]))


@pytest.mark.parametrize(
    ("change", "expected"),
    [
        ({"launch": {"latitude_deg": 91.0, "longitude_deg": 0.0, "azimuth_deg": 0.0}}, "launch.latitude_deg = 91.0"),
        ({"launch": {"latitude_deg": -90.01, "longitude_deg": 0.0, "azimuth_deg": 0.0}}, "launch.latitude_deg"),
        ({"launch": {"latitude_deg": float("nan"), "longitude_deg": 0.0, "azimuth_deg": 0.0}}, "launch.latitude_deg"),
        ({"gravity": {"earth_center_m": [0.0, -6371000.0, 0.0]}}, "gravity.earth_center_m: [launch] sets"),
        ({"gravity": {"model": "j2", "polar_axis": [0.0, 1.0, 0.0]}}, "gravity.polar_axis: [launch] sets"),
        ({"initial": {"velocity_m_s": [0.0, 1.0, 0.0]}}, "initial.velocity_m_s: a flight that starts with hold"),
    ],
)
def test_bad_launch_input_is_named(change: dict[str, Any], expected: str) -> None:
    with pytest.raises(sins.SinsError, match=expected.replace("[", r"\[").replace(".", r"\.")):
        sins.run(launch(**change))


def test_a_hold_needs_a_site_and_comes_first() -> None:
    d = launch()
    del d["launch"]
    with pytest.raises(sins.SinsError, match=r"flight\.segment\[0\]\.hold: holding on the pad needs a \[launch\]"):
        sins.run(d)
    d = launch()
    d["flight"]["segment"].reverse()
    with pytest.raises(sins.SinsError, match=r"flight\.segment\[1\]\.hold: the vehicle is on the pad only before"):
        sins.run(d)
