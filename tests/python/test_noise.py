"""Sensor noise from Python and the command line: the variance budget (every random constant and
noise process alone) against the closed forms of docs/METHOD.md section 8, its files and printout."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import sins

ARW_DEG_RT_H = 0.15  # gyro angle random walk, deg/sqrt(h)
VRW_M_S_RT_H = 0.06  # accelerometer velocity random walk, m/s/sqrt(h)
T_S = 60.0

# Gravity off, no rotation, zero thrust: A = I, and the closed forms hold exactly.
STILL = f"""
duration_s = {T_S}
step_s = 0.05
output_every = 20
[gravity]
mu_m3_s2 = 0.0
[[flight.segment]]
duration_s = {T_S}
[uncertainty]
distribution = "normal"
[uncertainty.gyro]
angle_random_walk_deg_rt_h = [{ARW_DEG_RT_H}, 0.0, 0.0]
[uncertainty.accelerometer]
velocity_random_walk_m_s_rt_h = [0.0, {VRW_M_S_RT_H}, 0.0]
bias_m_s2 = [0.0, 0.0, 0.001]
"""


def test_the_variance_budget_meets_the_closed_forms_and_sums_to_the_total() -> None:
    vb = sins.variance_budget(sins.Scenario.from_toml_str(STILL))
    assert vb.t == pytest.approx(T_S)
    sources = list(vb.sources)
    assert len(sources) == 33 + 18 and sources[33] == "gyro.angle_random_walk.x"
    variance = np.asarray(vb.variance)
    np.testing.assert_allclose(variance.sum(axis=0), vb.total, rtol=1e-12, atol=1e-300)
    k = {c: i for i, c in enumerate(vb.components)}
    # Gyro white noise N: sigma_phi = N sqrt(t), N from deg/sqrt(h) to rad/sqrt(s).
    n_gyro = ARW_DEG_RT_H * math.pi / 180.0 / 60.0
    arw = variance[sources.index("gyro.angle_random_walk.x")]
    assert arw[k["phi_x"]] == pytest.approx(n_gyro**2 * T_S, rel=1e-6)
    # Accelerometer white noise N: sigma_V = N sqrt(t), sigma_R = N sqrt(t^3 / 3).
    n_accel = VRW_M_S_RT_H / 60.0
    vrw = variance[sources.index("accelerometer.velocity_random_walk.y")]
    assert vrw[k["dvy"]] == pytest.approx(n_accel**2 * T_S, rel=1e-6)
    assert vrw[k["dy"]] == pytest.approx(n_accel**2 * T_S**3 / 3.0, rel=1e-6)
    # A random constant bias b (1-sigma s): sigma_R = s t^2 / 2.
    bias = variance[sources.index("accelerometer.bias.z")]
    assert bias[k["dz"]] == pytest.approx((0.001 * T_S**2 / 2.0) ** 2, rel=1e-9)
    ranked = vb.ranked("dy")
    assert ranked[0][0] == "accelerometer.velocity_random_walk.y" and ranked[0][1] == pytest.approx(1.0)
    assert not np.asarray(vb.variance).flags.writeable
    frame = vb.to_pandas()
    assert list(frame.index) == [*sources, "total"] and list(frame.columns) == list(sins.COMPONENTS)
    np.testing.assert_array_equal(frame.to_numpy()[:-1], variance)


def test_variance_budget_needs_an_uncertainty_section_and_names_bad_keys() -> None:
    plain = STILL.split("[uncertainty]")[0]
    with pytest.raises(sins.SinsError, match=r"\[uncertainty\]"):
        sins.variance_budget(sins.Scenario.from_toml_str(plain))
    negative = sins.Scenario.from_toml_str(STILL.replace(f"[{ARW_DEG_RT_H}, 0.0, 0.0]", "[-1.0, 0.0, 0.0]"))
    with pytest.raises(sins.SinsError, match=r"uncertainty\.gyro\.angle_random_walk_deg_rt_h\[0\]"):
        sins.variance_budget(negative)
    with pytest.raises(TypeError):
        sins.variance_budget(sins.Scenario.from_toml_str(STILL), at_s="10")  # type: ignore[arg-type]


def test_sins_stats_writes_the_variance_budget(tmp_path: Path) -> None:
    scenario = tmp_path / "still.toml"
    scenario.write_text(STILL, encoding="utf-8")
    cmd = [sys.executable, "-W", "error", "-m", "sins", "stats", str(scenario), "--out", str(tmp_path / "out")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert proc.returncode == 0, proc.stderr
    assert "variance budget at t = 60 s" in proc.stdout
    assert "accelerometer.velocity_random_walk.y" in proc.stdout
    with (tmp_path / "out" / "variance_budget.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["source", *sins.COMPONENTS]
    assert [r[0] for r in rows[1:]] == [*sins.variance_budget(sins.Scenario.from_toml_str(STILL)).sources, "total"]
    assert (tmp_path / "out" / "variance_budget.png").stat().st_size > 10_000


def test_the_noise_example_script_runs(tmp_path: Path) -> None:
    script = Path(__file__).resolve().parents[2] / "python" / "examples" / "noise_example.py"
    proc = subprocess.run(
        [sys.executable, "-W", "error", str(script), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr
    assert "largest shares" in proc.stdout and "gyro.angle_random_walk.z" in proc.stdout
    for name in ("stats.png", "variance_budget.png", "variance_budget.csv"):
        assert (tmp_path / name).stat().st_size > 0


def test_statistics_and_check_include_the_noise() -> None:
    scenario = sins.Scenario.from_toml_str(STILL)
    stats = sins.statistics(scenario, runs=4000, seed=3, at="end")
    k = {c: i for i, c in enumerate(stats.components)}
    n_gyro = ARW_DEG_RT_H * math.pi / 180.0 / 60.0
    # Gyro white noise N alone drives phi_x: sigma = N sqrt(t) (closed form), and the variance
    # budget's total is the same covariance.
    assert stats.sigma[-1, k["phi_x"]] == pytest.approx(n_gyro * math.sqrt(T_S), rel=1e-6)
    np.testing.assert_allclose(stats.sigma[-1] ** 2, sins.variance_budget(scenario).total, rtol=1e-9, atol=1e-300)
    # The Monte Carlo samples the noise: its sigma within 5 standard errors of the covariance's.
    assert stats.mc_sigma[-1, k["phi_x"]] == pytest.approx(stats.sigma[-1, k["phi_x"]], rel=5 / math.sqrt(2 * 4000))
    requirement = '[[requirement]]\nquantity = "phi_x"\nbasis = "3sigma"\nlimit = 1.0\n'
    achieved = sins.check(scenario, requirement).results[0]["achieved"]
    assert achieved == pytest.approx(3.0 * n_gyro * math.sqrt(T_S) * 180.0 / math.pi, rel=1e-6)
