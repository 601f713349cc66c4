"""A flight given as a trajectory in the flight dict: position and attitude samples, the sensor truth
derived from smooth curves through them (docs/METHOD.md section 9)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins

RADIUS_M, TURN_RAD_S, CLIMB_M_S = 1000.0, 0.1, 20.0


def helix(hz: float = 10.0, duration_s: float = 20.0) -> dict[str, Any]:
    """A helix about the inertial Y axis with a constant-rate pitch and roll, gravity off."""
    t = np.arange(0.0, duration_s + 0.5 / hz, 1.0 / hz)
    position = np.column_stack([RADIUS_M * np.cos(TURN_RAD_S * t), CLIMB_M_S * t, RADIUS_M * np.sin(TURN_RAD_S * t)])
    attitude = np.column_stack([np.full_like(t, 10.0), 5.0 + 2.0 * t, -20.0 + 4.0 * t])
    return {
        "duration_s": duration_s,
        "step_s": 0.05,
        "gravity": {"mu_m3_s2": 0.0},
        "flight": {"t_s": t, "position_m": position, "attitude_deg": attitude},
        "gyro": {"scale": [0.01, 0.01, 0.01]},
    }


def test_a_trajectory_run_follows_the_given_path() -> None:
    d = helix()
    result = sins.run(sins.Scenario.from_dict(d))
    t = result.t
    expected = np.column_stack([RADIUS_M * np.cos(TURN_RAD_S * t), CLIMB_M_S * t, RADIUS_M * np.sin(TURN_RAD_S * t)])
    np.testing.assert_allclose(result.r, expected, rtol=0, atol=1e-4)
    # The derived rate of the pitch and roll: omega_x is the roll rate, 4 deg/s.
    np.testing.assert_allclose(result.rate[:, 0], np.radians(4.0), rtol=1e-6)
    assert result.warnings == []
    assert result.closure is not None and result.closure["max_position_gap_m"] < 1e-4
    assert sins.run(sins.Scenario.from_dict(d), method="nonlinear").closure is not None


def test_the_cli_reports_the_closure(tmp_path: Path) -> None:
    sins.Scenario.from_dict(helix()).to_toml(tmp_path / "s.toml")
    cmd = [sys.executable, "-m", "sins", "run", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    assert summary["closure"]["max_position_gap_m"] < 1e-4
    assert "trajectory closure" in proc.stderr


def test_the_dict_form_keeps_the_trajectory_as_arrays() -> None:
    s = sins.Scenario.from_dict(helix())
    back = s.to_dict()["flight"]
    assert isinstance(back["position_m"], np.ndarray) and back["position_m"].shape == (201, 3)
    assert isinstance(back["attitude_deg"], np.ndarray) and back["attitude_deg"].shape == (201, 3)
    again = sins.run(sins.Scenario.from_dict(s.to_dict()))
    np.testing.assert_array_equal(again.dr, sins.run(s).dr)


def test_quaternions_give_the_same_flight() -> None:
    d = helix()
    psi, theta, gamma = (np.radians(d["flight"]["attitude_deg"][:, i]) for i in range(3))

    # A = R_Y(psi) R_Z(theta) R_X(gamma) of eq. (2) as a product of quaternions.
    def q(axis: int, angle: np.ndarray) -> np.ndarray:
        out = np.zeros((angle.size, 4))
        out[:, 0] = np.cos(angle / 2.0)
        out[:, 1 + axis] = np.sin(angle / 2.0)
        return out

    def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        w1, x1, y1, z1 = a.T
        w2, x2, y2, z2 = b.T
        return np.column_stack(
            [
                w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
            ]
        )

    quaternion = mul(mul(q(1, psi), q(2, theta)), q(0, gamma))
    e = helix()
    del e["flight"]["attitude_deg"]
    e["flight"]["quaternion"] = quaternion
    a, b = sins.run(sins.Scenario.from_dict(d)), sins.run(sins.Scenario.from_dict(e))
    np.testing.assert_allclose(b.phi, a.phi, rtol=1e-9, atol=1e-15)


def test_bad_trajectories_are_refused_naming_them() -> None:
    d = helix()
    d["flight"]["quaternion"] = np.tile([1.0, 0.0, 0.0, 0.0], (201, 1))
    with pytest.raises(sins.SinsError, match="attitude_deg or flight.quaternion, not both"):
        sins.Scenario.from_dict(d).validate()
    del d["flight"]["attitude_deg"]
    d["flight"]["quaternion"][7] = [1.01, 0.0, 0.0, 0.0]
    with pytest.raises(sins.SinsError, match=r"flight\.quaternion\[7\]"):
        sins.Scenario.from_dict(d).validate()
    e = helix()
    e["flight"]["t_s"][3] = 0.0
    with pytest.raises(sins.SinsError, match="not strictly increasing at index 3"):
        sins.Scenario.from_dict(e).validate()
    f = helix()
    f["initial"] = {"position_m": [0.0, 0.0, 0.0]}
    with pytest.raises(sins.SinsError, match="initial"):
        sins.Scenario.from_dict(f).validate()


def test_imu_gives_the_sensor_truth_on_the_step_grid(tmp_path: Path) -> None:
    d = helix()
    truth = sins.imu(d)
    # 20 s at 0.05 s: 400 steps and the start.
    assert truth.t_s.shape == (401,) and len(truth) == 401
    assert truth.accel_m_s2.shape == (401, 3) and truth.rate_rad_s.shape == (401, 3)
    assert not truth.rate_rad_s.flags.writeable
    np.testing.assert_allclose(truth.rate_rad_s[:, 0], np.radians(4.0), rtol=1e-6)
    result = sins.run(sins.Scenario.from_dict(d))
    # The run reaches each time as the end of a step, t + h, and imu as t0 + k h: a rounding apart.
    np.testing.assert_allclose(truth.accel_m_s2, result.accel, rtol=0, atol=1e-10)
    # The CLI writes it as a flight CSV, which reads back as a flight with the same samples.
    sins.Scenario.from_dict(d).to_toml(tmp_path / "s.toml")
    cmd = [sys.executable, "-m", "sins", "imu", str(tmp_path / "s.toml"), "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    rows = np.loadtxt(tmp_path / "out" / "imu.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "out" / "imu.csv").read_text().splitlines()[0]
    assert header == "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s"
    np.testing.assert_array_equal(rows[:, 0], truth.t_s)
    np.testing.assert_array_equal(rows[:, 1:4], truth.accel_m_s2)
    np.testing.assert_array_equal(rows[:, 4:7], truth.rate_rad_s)
    replay = {"duration_s": 20.0, "step_s": 0.05, "gravity": {"mu_m3_s2": 0.0}, "flight": {"csv": "imu.csv"}}
    assert len(sins.imu(sins.Scenario.from_dict(replay, base_dir=tmp_path / "out"))) == 401


def test_a_trajectory_csv_stays_found_when_the_scenario_is_written_elsewhere(tmp_path: Path) -> None:
    flight = helix()["flight"]
    rows = np.column_stack([flight["t_s"], flight["position_m"], flight["attitude_deg"]])
    (tmp_path / "a").mkdir()
    header = "t_s,x_m,y_m,z_m,psi_deg,theta_deg,gamma_deg"
    np.savetxt(tmp_path / "a" / "traj.csv", rows, delimiter=",", header=header, comments="")
    (tmp_path / "a" / "s.toml").write_text(
        'duration_s = 20.0\nstep_s = 0.05\n[gravity]\nmu_m3_s2 = 0.0\n[flight]\ntrajectory_csv = "traj.csv"\n'
    )
    s = sins.Scenario.from_toml(tmp_path / "a" / "s.toml")
    (tmp_path / "b").mkdir()
    s.to_toml(tmp_path / "b" / "s.toml")
    moved = sins.Scenario.from_toml(tmp_path / "b" / "s.toml")
    np.testing.assert_array_equal(sins.run(moved).dr, sins.run(s).dr)


def test_the_nominal_closure_is_reported_where_many_runs_share_it(tmp_path: Path) -> None:
    d = helix()
    # The nominal alone closes exactly as a run's nominal does.
    assert sins.closure(d) == sins.run(d).closure
    assert sins.closure(sins.article_example()) is None
    # A velocity that contradicts the positions: the nominal leaves the trajectory, and says so.
    wrong = helix()
    wrong["flight"]["velocity_m_s"] = [0.0, 25.0, 100.0]
    with pytest.warns(sins.SinsWarning, match="leaves it by"):
        assert sins.closure(wrong)["max_position_gap_m"] > 1.0
    sins.Scenario.from_dict(wrong).to_toml(tmp_path / "s.toml")
    out = str(tmp_path / "out")
    cmd = [sys.executable, "-m", "sins", "budget", str(tmp_path / "s.toml"), "--out", out, "--no-plot"]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "sins: trajectory closure:" in proc.stderr
    assert "sins: warning:" in proc.stderr and "leaves it by" in proc.stderr


# --- trajectories from noisy or rounded samples (issue 17) -------------------------------------

MU_M3_S2, ORBIT_RADIUS_M, ORBIT_HZ = 3.986004418e14, 7.0e6, 10.0


def write_orbit(folder: Path, spoil: Any, fmt: str = "%.17g") -> Path:
    """A circular orbit of 7000 km sampled at 10 Hz for 600 s, in free fall about a geocentric
    point mass (its specific force is 0), as a trajectory CSV with its positions changed by
    ``spoil`` and written with ``fmt``; and a scenario reading it. Returns the scenario's path."""
    n = np.sqrt(MU_M3_S2 / ORBIT_RADIUS_M**3)
    t = np.arange(0, 6001) / ORBIT_HZ
    position = ORBIT_RADIUS_M * np.column_stack([np.cos(n * t), np.zeros_like(t), np.sin(n * t)])
    rows = np.column_stack([t, spoil(position), np.zeros((len(t), 3))])
    folder.mkdir(parents=True, exist_ok=True)
    fmts = ["%.17g"] + [fmt] * 3 + ["%.17g"] * 3
    header = "t_s,x_m,y_m,z_m,psi_deg,theta_deg,gamma_deg"
    np.savetxt(folder / "orbit.csv", rows, fmt=fmts, delimiter=",", header=header, comments="")
    (folder / "s.toml").write_text(
        "duration_s = 590.0\nstep_s = 0.05\n[gravity]\nearth_center_m = [0.0, 0.0, 0.0]\n"
        '[flight]\ntrajectory_csv = "orbit.csv"\n'
    )
    return folder / "s.toml"


def imu_of(scenario: Path) -> tuple[sins.Imu, list[str]]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", sins.SinsWarning)
        imu = sins.imu(sins.Scenario.from_toml(scenario))
    return imu, [str(w.message) for w in caught]


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(a**2, axis=1))))


STEP_M, SIGMA_M = 0.01, 0.01


@pytest.mark.parametrize(
    "case, spoil, fmt, sigma_m",
    [
        ("clean", lambda r: r, "%.17g", 0.0),
        # Written to 1 cm (%.2f): the rounding's sigma is q / sqrt(12).
        ("rounded", lambda r: r, "%.2f", STEP_M / np.sqrt(12.0)),
        ("noisy", lambda r: r + np.random.default_rng(5).normal(0.0, SIGMA_M, r.shape), "%.17g", SIGMA_M),
    ],
)
def test_noisy_or_rounded_samples_are_measured_and_warned_about(
    tmp_path: Path, case: str, spoil: Any, fmt: str, sigma_m: float
) -> None:
    imu, caught = imu_of(write_orbit(tmp_path, spoil, fmt))
    fit = imu.trajectory_fit
    assert fit is not None and fit["fit"] == "interpolant" and fit["samples"] == 6001
    assert fit["residual_position_m"] < 1e-6 and fit["residual_attitude_rad"] < 1e-12
    g = MU_M3_S2 / ORBIT_RADIUS_M**2
    # Free fall: the derived W should be 0, so what it holds is the samples' noise passed through.
    w_error = rms(imu.accel_m_s2)
    print(f"{case}: W error {w_error:.3e} m/s^2 RMS, {np.abs(imu.accel_m_s2).max():.3e} at most; fit {fit}")
    if sigma_m == 0.0:
        assert caught == [] and imu.warnings == []
        assert fit["sample_noise_position_m"] < 1e-8 and fit["accel_noise_ratio"] < 1e-6
        assert fit["accel_signal_m_s2"] == pytest.approx(g, rel=1e-6)
        return
    assert 0.5 < fit["sample_noise_position_m"] / sigma_m < 2.0, fit
    assert 0.5 < fit["implied_accel_noise_m_s2"] / w_error < 2.0, (fit, w_error)
    assert fit["accel_noise_ratio"] > fit["warning_ratio"] == 0.01
    assert len(caught) == 1 and caught == imu.warnings
    assert str(tmp_path / "orbit.csv") in caught[0] and "smooth" in caught[0]
    said = re.search(r"scatter about a smooth curve by (\S+) m .* specific force as (\S+) m/s\^2", caught[0])
    assert said is not None, caught[0]
    assert float(said[1]) == pytest.approx(fit["sample_noise_position_m"], rel=1e-2)
    assert float(said[2]) == pytest.approx(fit["implied_accel_noise_m_s2"], rel=1e-2)


def test_sins_imu_and_sins_run_report_the_fit(tmp_path: Path) -> None:
    scenario = write_orbit(tmp_path, lambda r: r, "%.2f")
    imu = [sys.executable, "-m", "sins", "imu", str(scenario), "--out", str(tmp_path / "imu")]
    proc = subprocess.run(imu, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "sins: trajectory samples (6001" in proc.stderr
    assert "sins: warning: " in proc.stderr and "orbit.csv: the position samples scatter" in proc.stderr
    run = [sys.executable, "-m", "sins", "run", str(scenario), "--out", str(tmp_path / "run")]
    proc = subprocess.run(run, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    fit = summary["trajectory_fit"]
    assert 0.5 < fit["sample_noise_position_m"] / (STEP_M / np.sqrt(12.0)) < 2.0
    assert any("the position samples scatter" in w for w in summary["warnings"])
    assert "max_position_gap_m" in summary["closure"]  # the old keys stay


def readme_smooth() -> Any:
    """The ``smooth`` function of the guide's recipe for logs, as written there."""
    page = Path(__file__).resolve().parents[2] / "docs" / "guide" / "launch-and-trajectories.md"
    text = page.read_text(encoding="utf-8")
    block = next(b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "def smooth(" in b)
    namespace: dict[str, Any] = {}
    exec(compile(block, f"{page.name}, the smoothing recipe", "exec"), namespace)
    return namespace["smooth"]


def test_a_log_smoothed_as_the_readme_shows_gives_the_flight_back(tmp_path: Path) -> None:
    pytest.importorskip("scipy.interpolate")
    smooth = readme_smooth()

    def noisy(position: np.ndarray) -> np.ndarray:
        return position + np.random.default_rng(5).normal(0.0, SIGMA_M, position.shape)

    t = np.arange(6001) / ORBIT_HZ
    noisy_imu, _ = imu_of(write_orbit(tmp_path / "noisy", noisy))
    smoothed_imu, caught = imu_of(write_orbit(tmp_path / "smoothed", lambda r: smooth(t, noisy(r))))
    g = MU_M3_S2 / ORBIT_RADIUS_M**2
    before, after = rms(noisy_imu.accel_m_s2), rms(smoothed_imu.accel_m_s2)
    print(f"free-fall W error (RMS): 1 cm noise {before:.3e} m/s^2, smoothed {after:.3e} m/s^2")
    assert caught == [] and smoothed_imu.warnings == []
    assert after < 1e-4 * g and after < before / 1e4
