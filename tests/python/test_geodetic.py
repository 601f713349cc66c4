"""A flight given as a geodetic (aircraft) trajectory (docs/METHOD.md section 9, "Geodetic
trajectories"): inline arrays under the sins and the pyins names, a pyins-written CSV, the sensor
truth at rest against scipy's rotations, the bad inputs named by line and column (Python and CLI),
and the sensor truth in forward-right-down axes (``sins.imu(..., body="frd")``, ``sins imu --body
frd``)."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from scipy.spatial.transform import Rotation

import sins

#: The Earth's rate and WGS84, written out here.
OMEGA_E = 7.292115e-5
A_M, F = 6378137.0, 1.0 / 298.257223563
E2 = F * (2.0 - F)
SINS_NAMES = ("t_s", "lat_deg", "lon_deg", "alt_m", "roll_deg", "pitch_deg", "heading_deg")
SINS_NAMES += ("vn_m_s", "ve_m_s", "vd_m_s")
PYINS_NAMES = ("time", "lat", "lon", "alt", "roll", "pitch", "heading", "VN", "VE", "VD")


def turning_flight(hz: float = 10.0, duration_s: float = 120.0) -> dict[str, np.ndarray]:
    """150 m/s, climbing at 5 m/s, turning from heading 340 deg through north to 20 deg while it
    rolls and pitches, from 50 N, 8 E: the sins columns."""
    t = np.arange(0.0, duration_s + 0.5 / hz, 1.0 / hz)
    heading = (340.0 + 20.0 * (1.0 - np.cos(np.pi * t / duration_s))) % 360.0
    alt = 2000.0 + 5.0 * t
    vn, ve = 150.0 * np.cos(np.radians(heading)), 150.0 * np.sin(np.radians(heading))
    lat, lon = np.empty_like(t), np.empty_like(t)
    lat[0], lon[0] = np.radians(50.0), np.radians(8.0)
    for k in range(len(t) - 1):  # Euler steps: the samples need only be smooth
        s2 = np.sin(lat[k]) ** 2
        n = A_M / np.sqrt(1.0 - E2 * s2)
        m = A_M * (1.0 - E2) / (1.0 - E2 * s2) ** 1.5
        lat[k + 1] = lat[k] + vn[k] / (m + alt[k]) / hz
        lon[k + 1] = lon[k] + ve[k] / ((n + alt[k]) * np.cos(lat[k + 1])) / hz
    columns = [t, np.degrees(lat), np.degrees(lon), alt, 5.0 * np.sin(0.1 * t), 2.0 + np.cos(0.05 * t), heading]
    columns += [vn, ve, np.full_like(t, -5.0)]
    return dict(zip(SINS_NAMES, columns))


def scenario(flight: dict[str, Any], duration_s: float = 60.0, **sections: Any) -> dict[str, Any]:
    return {
        "duration_s": duration_s,
        "step_s": 0.1,
        "flight": flight,
        "accelerometer": {"bias_m_s2": [3e-4, -2e-4, 1e-4]},
        "gyro": {"bias_deg_h": [0.01, -0.005, 0.008]},
        **sections,
    }


def same_run(a: sins.Result, b: sins.Result) -> None:
    for name in ("dr", "dv", "dangles", "r", "angles", "accel", "rate"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert a.earth is not None and b.earth is not None
    assert np.array_equal(a.earth.dnorth, b.earth.dnorth)


def test_the_pyins_names_inline_and_in_a_pyins_csv_give_the_run_of_the_sins_columns(tmp_path: Path) -> None:
    flight = turning_flight()
    reference = sins.run(scenario(flight))
    assert np.abs(reference.dr[-1]).max() > 0.1, "errors worth comparing"
    assert reference.earth is not None, "a geodetic flight has its site"
    pyins = {p: flight[s] for s, p in zip(SINS_NAMES, PYINS_NAMES)}
    same_run(reference, sins.run(scenario(pyins)))
    # pyins's trajectory DataFrame (indexed by time), written as pandas writes it.
    frame = pd.DataFrame({p: pyins[p] for p in PYINS_NAMES[1:]}, index=pd.Index(pyins["time"], name="time"))
    frame.to_csv(tmp_path / "pyins.csv")
    assert (tmp_path / "pyins.csv").read_text().startswith("time,lat,lon,alt,roll,pitch,heading,VN,VE,VD\n")
    from_pyins = sins.run(scenario({"trajectory_csv": str(tmp_path / "pyins.csv")}))
    same_run(reference, from_pyins)
    # The sins header, written by numpy at full precision.
    header = ",".join(SINS_NAMES)
    np.savetxt(tmp_path / "sins.csv", np.column_stack([flight[n] for n in SINS_NAMES]), fmt="%.17g", delimiter=",",
               header=header, comments="")  # fmt: skip
    same_run(reference, sins.run(scenario({"trajectory_csv": str(tmp_path / "sins.csv")})))
    # Both names of one column are refused, naming them.
    with pytest.raises(sins.SinsError, match="lat_deg or its pyins name lat"):
        sins.Scenario.from_dict(scenario({**flight, "lat": flight["lat_deg"]}))


def test_the_dict_form_keeps_the_geodetic_arrays() -> None:
    flight = turning_flight(duration_s=20.0)
    s = sins.Scenario.from_dict(scenario({p: flight[n] for n, p in zip(SINS_NAMES, PYINS_NAMES)}, duration_s=20.0))
    d = s.to_dict()
    for name in SINS_NAMES:
        np.testing.assert_array_equal(d["flight"][name], flight[name])
    assert sins.Scenario.from_toml_str(s.to_toml()) == s
    assert "lat_deg = [" in s.to_toml()


def test_at_rest_the_gyros_read_the_earth_rate_in_body_axes() -> None:
    t = np.arange(0.0, 301.0)
    lat, roll, pitch, heading = 45.0, 2.0, -3.0, 30.0
    flight = {"t_s": t, "lat_deg": np.full_like(t, lat), "lon_deg": np.full_like(t, 10.0)}
    flight |= {"alt_m": np.full_like(t, 100.0), "roll_deg": np.full_like(t, roll)}
    flight |= {"pitch_deg": np.full_like(t, pitch), "heading_deg": np.full_like(t, heading)}
    truth = sins.imu({"duration_s": 300.0, "step_s": 0.1, "flight": flight})
    # FRD to NED by scipy: intrinsic Z-Y-X through heading, pitch, roll.
    c_bn = Rotation.from_euler("ZYX", [heading, pitch, roll], degrees=True).as_matrix()
    phi = math.radians(lat)
    rate_frd = c_bn.T @ (OMEGA_E * np.array([math.cos(phi), 0.0, -math.sin(phi)]))
    rate_sins = np.array([rate_frd[0], -rate_frd[2], rate_frd[1]])
    np.testing.assert_allclose(truth.rate_rad_s, np.broadcast_to(rate_sins, truth.rate_rad_s.shape), rtol=0, atol=1e-9)
    # The specific force is up (the plumb line) to the J2 model's tilt of 1.5e-6 rad at 45 deg.
    up_frd = c_bn.T @ np.array([0.0, 0.0, -1.0])
    up_sins = np.array([up_frd[0], -up_frd[2], up_frd[1]])
    direction = truth.accel_m_s2 / np.linalg.norm(truth.accel_m_s2, axis=1)[:, None]
    assert np.abs(direction - up_sins).max() < 3e-6
    # In forward-right-down, the same vectors (x, y, z) = (X, Z, -Y).
    frd = sins.imu({"duration_s": 300.0, "step_s": 0.1, "flight": flight}, body="frd")
    assert frd.body == "frd" and truth.body == "sins"
    np.testing.assert_allclose(frd.rate_rad_s, np.broadcast_to(rate_frd, frd.rate_rad_s.shape), rtol=0, atol=1e-9)


def frd(values: np.ndarray) -> np.ndarray:
    """sins's body axes (X forward, Y up, Z right) to forward-right-down: (X, Z, -Y)."""
    return np.column_stack([values[:, 0], values[:, 2], -values[:, 1]])


def test_the_sensor_truth_in_frd_is_the_sins_one_with_its_axes_mapped(tmp_path: Path) -> None:
    s = sins.Scenario.from_dict(scenario(turning_flight(duration_s=30.0), duration_s=30.0))
    own, mapped = sins.imu(s), sins.imu(s, body="frd")
    np.testing.assert_array_equal(own.t_s, mapped.t_s)
    for name in ("accel_m_s2", "rate_rad_s", "dv_m_s", "dtheta_rad"):
        np.testing.assert_array_equal(frd(getattr(own, name)), getattr(mapped, name), err_msg=name)
    with pytest.raises(sins.SinsError, match='body = "ned" is invalid: expected "sins"'):
        sins.imu(s, body="ned")  # type: ignore[arg-type]
    # The CLI: the default is the sins axes, byte for byte as without --body; --body frd maps them.
    s.to_toml(tmp_path / "s.toml")
    outputs = {}
    for flag in ([], ["--body", "sins"], ["--body", "frd"]):
        out = tmp_path / ("out" + "".join(flag).replace("--body", "-"))
        proc = run_cli("imu", tmp_path / "s.toml", "--out", out, *flag)
        assert proc.returncode == 0, proc.stderr
        outputs[" ".join(flag)] = out
    for name in ("imu.csv", "imu_increments.csv"):
        default = (outputs[""] / name).read_bytes()
        assert (outputs["--body sins"] / name).read_bytes() == default
        sins_rows = np.loadtxt(outputs[""] / name, delimiter=",", skiprows=1)
        frd_rows = np.loadtxt(outputs["--body frd"] / name, delimiter=",", skiprows=1)
        np.testing.assert_array_equal(frd_rows[:, 0], sins_rows[:, 0])
        np.testing.assert_array_equal(frd_rows[:, 1:4], frd(sins_rows[:, 1:4]))
        np.testing.assert_array_equal(frd_rows[:, 4:7], frd(sins_rows[:, 4:7]))
    sins_csv = (outputs[""] / "imu.csv").read_text().splitlines()
    own.to_csv(tmp_path / "imu.csv")
    assert (tmp_path / "imu.csv").read_text().splitlines() == sins_csv
    proc = run_cli("imu", tmp_path / "s.toml", "--out", tmp_path / "bad", "--body", "ned")
    assert proc.returncode == 2 and "invalid choice: 'ned'" in proc.stderr, proc.stderr


def run_cli(*args: str | Path) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-W", "error", "-m", "sins", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


def spoiled_csv(path: Path, sample: int, column: str, value: float | str, header: str | None = None) -> Path:
    """The turning flight's sins CSV with one cell changed (sample k on line k + 2)."""
    flight = turning_flight(duration_s=30.0)
    rows = [[repr(float(flight[n][k])) for n in SINS_NAMES[:7]] for k in range(len(flight["t_s"]))]
    rows[sample][SINS_NAMES.index(column)] = str(value)
    path.write_text((header or ",".join(SINS_NAMES[:7])) + "\n" + "".join(",".join(r) + "\n" for r in rows))
    return path


BAD = [
    (5, "lat_deg", 90.5, "-90 ..= 90"),
    (3, "alt_m", 1.5e6, "above the ellipsoid"),
    (3, "alt_m", -1.5e5, "above the ellipsoid"),
    (4, "pitch_deg", "nan", "not finite"),
    (6, "t_s", 0.5, "does not increase"),
    (10, "heading_deg", 20.0, "not a wrap through 360"),
]


@pytest.mark.parametrize(("sample", "column", "value", "says"), BAD)
def test_bad_values_are_named_by_line_and_column(
    tmp_path: Path, sample: int, column: str, value: float | str, says: str
) -> None:
    csv = spoiled_csv(tmp_path / "traj.csv", sample, column, value)
    sins.Scenario.from_dict(scenario({"trajectory_csv": "traj.csv"}, duration_s=20.0)).to_toml(tmp_path / "s.toml")
    where = f"line {sample + 2}, column {column}"
    with pytest.raises(sins.SinsError, match=where) as raised:
        sins.run(sins.Scenario.from_toml(tmp_path / "s.toml"))
    assert says in str(raised.value) and str(csv) in str(raised.value)
    proc = run_cli("run", tmp_path / "s.toml", "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    assert where in proc.stderr and says in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_a_header_that_mixes_the_inertial_and_geodetic_columns_is_named(tmp_path: Path) -> None:
    header = "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,psi_deg"
    spoiled_csv(tmp_path / "traj.csv", 0, "t_s", 0.0, header=header)
    sins.Scenario.from_dict(scenario({"trajectory_csv": "traj.csv"}, duration_s=20.0)).to_toml(tmp_path / "s.toml")
    proc = run_cli("run", tmp_path / "s.toml", "--out", tmp_path / "out")
    assert proc.returncode == 2, proc.stderr
    assert "line 1, column psi_deg" in proc.stderr and "mixes" in proc.stderr, proc.stderr


def test_inline_bad_values_name_the_key_and_sample() -> None:
    flight = turning_flight(duration_s=20.0)
    flight["heading_deg"] = flight["heading_deg"].copy()
    flight["heading_deg"][7] += 45.0
    with pytest.raises(sins.SinsError, match=r"flight\.heading_deg\[7\]"):
        sins.run(scenario(flight, duration_s=20.0))
    pyins = {p: turning_flight(duration_s=20.0)[n] for n, p in zip(SINS_NAMES, PYINS_NAMES)}
    pyins["lat"] = pyins["lat"].copy()
    pyins["lat"][3] = np.nan
    with pytest.raises(sins.SinsError, match=r"flight\.lat_deg\[3\] is not finite"):
        sins.run(scenario(pyins, duration_s=20.0))
