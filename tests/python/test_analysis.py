"""The error budget, the statistics and the requirements verdict through the Python API
(``sins.sensitivity``, ``sins.budget``, ``sins.statistics``, ``sins.check``), checked against
independent numbers: direct runs with one source at a time, closed forms, and the sampling error of
a Monte Carlo."""

from __future__ import annotations

import copy
import json
import math
import threading
import time
from typing import Any

import numpy as np
import pytest

import sins
from conftest import ARTICLE_SENSORS, counts_during, flight_dict, still_dict

COMPONENTS = ["dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z"]
DEG = math.pi / 180.0

#: Where each of the 33 sources lives in a scenario dict: (section, key, index).
SOURCE_KEYS: dict[str, tuple[str, str, int]] = {}
for _triad, _bias in (("accelerometer", "bias_m_s2"), ("gyro", "bias_deg_h")):
    for _i, _axis in enumerate("xyz"):
        SOURCE_KEYS[f"{_triad}.bias.{_axis}"] = (_triad, _bias, _i)
        SOURCE_KEYS[f"{_triad}.scale.{_axis}"] = (_triad, "scale", _i)
    for _i in range(6):
        SOURCE_KEYS[f"{_triad}.nonorthogonality.phi{_i + 1}"] = (_triad, "nonorthogonality_arcmin", _i)
for _i, _axis in enumerate("xyz"):
    SOURCE_KEYS[f"initial.position.{_axis}"] = ("initial_errors", "position_m", _i)
    SOURCE_KEYS[f"initial.velocity.{_axis}"] = ("initial_errors", "velocity_m_s", _i)
for _i, _angle in enumerate(("psi", "theta", "gamma")):
    SOURCE_KEYS[f"initial.attitude.{_angle}"] = ("initial_errors", "attitude_deg", _i)

INITIAL_ERRORS = {"position_m": [5.0, -3.0, 2.0], "velocity_m_s": [0.1, -0.2, 0.05], "attitude_deg": [0.1, -0.05, 0.2]}
LENGTHS = {
    "bias_m_s2": 3,
    "bias_deg_h": 3,
    "scale": 3,
    "nonorthogonality_arcmin": 6,
    "position_m": 3,
    "velocity_m_s": 3,
    "attitude_deg": 3,
}


def full_flight() -> dict[str, Any]:
    """The generic flight of conftest with every sensor error and initial errors too."""
    return flight_dict(initial_errors=copy.deepcopy(INITIAL_ERRORS))


def only(d: dict[str, Any], source: str) -> dict[str, Any]:
    """``d`` with every error zero but ``source`` (at its value in ``d``)."""
    section, key, index = SOURCE_KEYS[source]
    value = d[section][key][index]
    out = copy.deepcopy(d)
    for s in ("accelerometer", "gyro", "initial_errors"):
        out.pop(s, None)
    vector = [0.0] * LENGTHS[key]
    vector[index] = value
    out[section] = {key: vector}
    return out


def final_components(result: sins.Result, row: int = -1) -> np.ndarray:
    return np.concatenate([result.dr[row], result.dv[row], result.dangles[row], result.phi[row]])


def assert_components_close(actual: np.ndarray, expected: np.ndarray, rtol: float, what: str) -> None:
    """Per group of like components (m, m/s, rad), relative to the group's largest magnitude."""
    for name, part in (
        ("position", slice(0, 3)),
        ("velocity", slice(3, 6)),
        ("angles", slice(6, 9)),
        ("phi", slice(9, 12)),
    ):
        scale = max(float(np.max(np.abs(expected[part]))), 1e-300)
        np.testing.assert_allclose(actual[part], expected[part], rtol=0, atol=rtol * scale, err_msg=f"{what}: {name}")


# --- sensitivity ----------------------------------------------------------------------------------


def test_sensitivity_times_the_parameters_is_the_linear_run() -> None:
    d = full_flight()
    s = sins.sensitivity(sins.Scenario.from_dict(d))
    run = sins.run(sins.Scenario.from_dict(d))
    assert s.matrix.shape == (len(run), 15, 39) and s.matrix.dtype == np.float64
    assert s.t.shape == (len(run),) and len(s) == len(run)
    assert len(s.parameter_names) == 39 and len(s.state_names) == 15
    assert s.parameter_names[:3] == ["accelerometer.bias.x", "accelerometer.bias.y", "accelerometer.bias.z"]
    assert s.state_names[:6] == ["dvx", "dvy", "dvz", "dx", "dy", "dz"]
    np.testing.assert_array_equal(s.t, run.t)
    state = np.einsum("tij,j->ti", s.matrix, s.parameters)
    for rows, series in ((slice(0, 3), run.dv), (slice(3, 6), run.dr)):
        np.testing.assert_allclose(state[:, rows], series, rtol=0, atol=1e-9 * np.max(np.abs(series)))
    # S at t = 0 is the identity on the initial errors and zero on the sensors.
    np.testing.assert_array_equal(s.matrix[0, :, :24], 0.0)
    np.testing.assert_array_equal(s.matrix[0, 3:6, 24:27], np.eye(3))
    np.testing.assert_array_equal(s.matrix[0, 0:3, 27:30], np.eye(3))


# --- budget ---------------------------------------------------------------------------------------


def test_budget_layout() -> None:
    b = sins.budget(sins.Scenario.from_dict(full_flight()))
    assert len(b.sources) == 33 and len(set(b.sources)) == 33
    assert set(b.sources) == set(SOURCE_KEYS)
    assert b.sources[:24] == list(sins.PARAMETER_NAMES)
    assert "gyro.nonorthogonality.phi3" in b.sources and "initial.position.x" in b.sources
    assert b.components == COMPONENTS and list(sins.COMPONENTS) == COMPONENTS
    assert b.units == ["m"] * 3 + ["m/s"] * 3 + ["rad"] * 6
    assert b.contributions.shape == (33, 12) and b.sum.shape == (12,) and b.total.shape == (12,)
    assert b.present.shape == (33,)
    assert len(b.group_names) == 9 and b.groups.shape == (9, 12)
    assert b.group_names[0] == "accelerometer.bias" and b.group_names[-1] == "initial.attitude"
    assert b.t == pytest.approx(3.0) and b.row == 60
    np.testing.assert_allclose(b.sum, b.contributions.sum(axis=0), rtol=1e-12, atol=1e-15)
    assert b.influence.coefficients.shape == (33, 12) and b.influence.sources == b.sources
    assert b.influence.units[:12] == ["m/s^2"] * 3 + ["ppm"] * 3 + ["arcmin"] * 6
    assert b.influence.units[12:15] == ["deg/h"] * 3 and b.influence.units[30:] == ["deg"] * 3


def test_each_contribution_is_a_run_with_that_source_alone_and_the_total_is_the_full_run() -> None:
    d = full_flight()
    b = sins.budget(sins.Scenario.from_dict(d))
    for j, source in enumerate(b.sources):
        alone = final_components(sins.run(sins.Scenario.from_dict(only(d, source))))
        assert_components_close(b.contributions[j], alone, 1e-9, source)
        assert np.any(b.contributions[j] != 0.0), source
    assert_components_close(b.total, final_components(sins.run(sins.Scenario.from_dict(d))), 1e-9, "total")


def test_a_single_source_scenario_has_one_nonzero_row_equal_to_its_run() -> None:
    d = only(full_flight(), "gyro.scale.z")
    b = sins.budget(sins.Scenario.from_dict(d))
    run = final_components(sins.run(sins.Scenario.from_dict(d)))
    j = b.sources.index("gyro.scale.z")
    assert_components_close(b.contributions[j], run, 1e-9, "gyro.scale.z")
    np.testing.assert_array_equal(np.delete(b.contributions, j, axis=0), 0.0)
    np.testing.assert_array_equal(b.sum, b.contributions[j])
    np.testing.assert_allclose(b.total, b.sum, rtol=1e-12, atol=0)
    assert b.ranked("dx")[0] == ("gyro.scale.z", b.contributions[j, 0])


def test_budget_at_an_intermediate_time_is_the_run_at_that_time() -> None:
    d = full_flight()
    run = sins.run(sins.Scenario.from_dict(d))
    b = sins.budget(sins.Scenario.from_dict(d), at_s=1.52)  # nearest output time: 1.5 s
    assert b.t == pytest.approx(1.5) and run.t[b.row] == pytest.approx(1.5)
    assert_components_close(b.total, final_components(run, b.row), 1e-9, "total at 1.5 s")


def test_sum_equals_total_without_k_phi_products() -> None:
    # Biases and initial position/velocity errors only: dR, dV, phi are linear in them, so the sum of
    # the contributions is the total to rounding; the angle errors (9) are nonlinear in dA (second
    # order in the gyro bias's attitude error).
    d = flight_dict(initial_errors={"position_m": [5.0, -3.0, 2.0], "velocity_m_s": [0.1, -0.2, 0.05]})
    d["accelerometer"] = {"bias_m_s2": [0.01, -0.02, 0.015]}
    d["gyro"] = {"bias_deg_h": [30.0, -20.0, 50.0]}
    b = sins.budget(sins.Scenario.from_dict(d))
    for part in (slice(0, 6), slice(9, 12)):
        np.testing.assert_allclose(b.sum[part], b.total[part], rtol=1e-12, atol=1e-12 * np.max(np.abs(b.total[part])))
    np.testing.assert_allclose(b.sum[6:9], b.total[6:9], rtol=1e-3, atol=1e-6 * np.max(np.abs(b.total[6:9])))
    # With scale and non-orthogonality errors together the products (1 + k) phi break superposition.
    full = sins.budget(sins.Scenario.from_dict(flight_dict()))
    gap = np.abs(full.sum[:6] - full.total[:6])
    assert np.max(gap / np.max(np.abs(full.total[:6]))) > 1e-6


def test_ranked_and_groups() -> None:
    b = sins.budget(sins.Scenario.from_dict(full_flight()))
    ranked = b.ranked("dx")
    assert len(ranked) == 33
    magnitudes = [abs(v) for _, v in ranked]
    assert magnitudes == sorted(magnitudes, reverse=True)
    name, value = ranked[0]
    assert value == b.contributions[b.sources.index(name), 0]
    groups = b.ranked_groups("dz")
    assert {g for g, _ in groups} == set(b.group_names)
    # A group of sources that do not multiply each other (the biases) is the sum of its members.
    g = b.group_names.index("accelerometer.bias")
    np.testing.assert_allclose(b.groups[g, :6], b.contributions[0:3, :6].sum(axis=0), rtol=1e-12, atol=1e-12)
    with pytest.raises(sins.SinsError, match="component"):
        b.ranked("dq")


def test_influence_coefficients_are_per_engineering_unit() -> None:
    # An accelerometer bias at rest: dx = b t^2 / 2 per m/s^2; a ppm of x-scale under a body
    # acceleration a: dx = 1e-6 a t^2 / 2; an initial velocity error: dx = t per m/s.
    a, t = 3.0, 2.0
    b = sins.budget(sins.Scenario.from_dict(still_dict(duration_s=t, accel_m_s2=(a, 0.0, 0.0))))
    table = b.influence
    row = {name: table.coefficients[j] for j, name in enumerate(table.sources)}
    assert row["accelerometer.bias.x"][0] == pytest.approx(t**2 / 2, rel=1e-9)
    assert row["accelerometer.scale.x"][0] == pytest.approx(1e-6 * a * t**2 / 2, rel=1e-9)
    assert row["initial.velocity.y"][1] == pytest.approx(t, rel=1e-9)
    assert row["initial.position.z"][2] == pytest.approx(1.0, rel=1e-12)
    assert table.t == pytest.approx(t)


def test_budget_to_pandas_and_csv(tmp_path: Any) -> None:
    b = sins.budget(sins.Scenario.from_dict(full_flight()))
    df = b.to_pandas()
    assert list(df.columns) == COMPONENTS
    assert list(df.index) == [*b.sources, "sum", "total"] and df.index.name == "source"
    np.testing.assert_array_equal(df.to_numpy()[:33], b.contributions)
    np.testing.assert_array_equal(df.loc["total"].to_numpy(), b.total)
    influence = b.influence.to_pandas()
    assert list(influence.columns) == ["unit", *COMPONENTS] and len(influence) == 33
    path = tmp_path / "budget.csv"
    b.to_csv(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    assert lines[0] == "source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z"
    assert [line.split(",")[0] for line in lines[1:]] == [*b.sources, "sum", "total"]
    # the CSV numbers read back to the same floats
    np.testing.assert_array_equal(
        np.array([line.split(",")[1:] for line in lines[1:34]], dtype=float), b.contributions[:, :12]
    )


# --- statistics -----------------------------------------------------------------------------------


def bias_uncertainty(distribution: str, spread: float) -> dict[str, Any]:
    return {"distribution": distribution, "accelerometer": {"bias_m_s2": [spread, 0.0, 0.0]}}


@pytest.mark.parametrize(("distribution", "sd_per_spread"), [("normal", 1.0), ("uniform", 1.0 / math.sqrt(3.0))])
def test_covariance_of_a_single_bias_is_the_closed_form(distribution: str, sd_per_spread: float) -> None:
    # mu = 0, no rotation, zero mean: dvx = b t, dx = b t^2 / 2 with b of standard deviation sd.
    spread = 0.02
    d = still_dict(duration_s=2.0, uncertainty=bias_uncertainty(distribution, spread))
    stats = sins.statistics(sins.Scenario.from_dict(d))
    t = stats.t
    sd = spread * sd_per_spread
    assert stats.sigma.shape == (len(t), 12) and stats.mean.shape == (len(t), 12)
    np.testing.assert_allclose(stats.sigma[:, 0], sd * t**2 / 2, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(stats.sigma[:, 3], sd * t, rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(stats.sigma[:, [1, 2, 4, 5]], 0.0)
    np.testing.assert_array_equal(stats.mean, 0.0)
    assert stats.distribution == distribution
    assert stats.mc_sigma is None and stats.mc_mean is None and stats.samples is None
    assert stats.nl_sigma is None and stats.nl_mean is None and stats.nl_samples is None


def test_mean_is_the_present_value_and_the_spread_is_around_it() -> None:
    d = still_dict(
        duration_s=2.0, accelerometer={"bias_m_s2": [0.05, 0.0, 0.0]}, uncertainty=bias_uncertainty("normal", 0.01)
    )
    stats = sins.statistics(sins.Scenario.from_dict(d), runs=4000, seed=3)
    t = stats.t
    np.testing.assert_allclose(stats.mean[:, 0], 0.05 * t**2 / 2, rtol=1e-12)
    assert stats.mc_mean is not None and stats.mc_sigma is not None
    # the sample mean within 5 standard errors of the mean
    assert abs(stats.mc_mean[-1, 0] - 0.05 * 2.0) < 5 * 0.01 * 2.0 / math.sqrt(4000)


def test_monte_carlo_agrees_with_the_covariance_within_sampling_error() -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    runs = 20_000
    stats = sins.statistics(sins.Scenario.from_dict(d), runs=runs, seed=11)
    assert stats.mc_sigma is not None and stats.samples is not None
    assert stats.mc_sigma.shape == stats.sigma.shape and stats.runs == runs and stats.seed == 11
    assert stats.samples.shape == (50, len(stats.t), 12)
    # relative standard error of a sample standard deviation ~ 1/sqrt(2N); five of them, plus what
    # the covariance linearises (the (1 + k) phi products)
    tolerance = 5 / math.sqrt(2 * runs) + 2e-3
    final_sigma, final_mc = stats.sigma[-1, :9], stats.mc_sigma[-1, :9]
    np.testing.assert_allclose(final_mc, final_sigma, rtol=tolerance)


def test_monte_carlo_with_a_seed_is_reproducible_and_the_nonlinear_one_sees_the_same_samples() -> None:
    d = flight_dict(uncertainty={"distribution": "uniform", **copy.deepcopy(ARTICLE_SENSORS)})
    s = sins.Scenario.from_dict(d)
    a = sins.statistics(s, runs=3000, seed=5, nonlinear_runs=4)
    b = sins.statistics(s, runs=3000, seed=5, nonlinear_runs=4)
    c = sins.statistics(s, runs=3000, seed=6)
    for name in ("mc_mean", "mc_sigma", "samples", "nl_mean", "nl_sigma", "nl_samples"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.mc_sigma is not None and c.mc_sigma is not None
    assert not np.array_equal(a.mc_sigma, c.mc_sigma)
    assert a.nl_samples is not None and a.samples is not None
    assert a.nl_samples.shape == (4, len(a.t), 12)
    # sample k of the exact error is sample k of the linear model, to second order in the errors
    scale = np.max(np.abs(a.samples[:4, :, 0:3]))
    np.testing.assert_allclose(a.nl_samples[:, :, 0:3], a.samples[:4, :, 0:3], rtol=0, atol=0.05 * scale)


def test_statistics_progress_and_pandas() -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    calls: list[tuple[str, int, int]] = []
    stats = sins.statistics(
        sins.Scenario.from_dict(d), runs=5000, nonlinear_runs=3, progress=lambda *a: calls.append(a)
    )
    stages = [c[0] for c in calls]
    assert stages == sorted(stages, key=["linear", "nonlinear"].index), "linear first"
    assert ("linear", 5000, 5000) in calls and ("nonlinear", 3, 3) in calls
    df = stats.to_pandas()
    assert list(df.columns[:13]) == ["t", *[f"sigma_{c}" for c in COMPONENTS]]
    for prefix in ("mean", "mc_mean", "mc_sigma", "nl_mean", "nl_sigma"):
        assert f"{prefix}_dx" in df.columns
    np.testing.assert_array_equal(df["sigma_dz"].to_numpy(), stats.sigma[:, 2])


def test_an_exception_in_the_progress_callback_stops_the_monte_carlo() -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})

    def fail(stage: str, done: int, total: int) -> None:
        raise RuntimeError(f"stop at {stage} {done}")

    with pytest.raises(RuntimeError, match="stop at linear"):
        sins.statistics(sins.Scenario.from_dict(d), runs=50_000, progress=fail)
    with pytest.raises(TypeError, match="progress"):  # a wrong type: TypeError, not SinsError
        sins.statistics(sins.Scenario.from_dict(d), runs=10, progress=3)  # type: ignore[arg-type]


def test_ctrl_c_stops_a_long_monte_carlo() -> None:
    # interrupt_main() is what a SIGINT does: the binding checks for it between batches of samples.
    import _thread

    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    s = sins.Scenario.from_dict(d)
    timer = threading.Timer(0.3, _thread.interrupt_main)
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            sins.statistics(s, runs=20_000_000)  # about a minute of work
    finally:
        timer.cancel()
    assert time.perf_counter() - started < 10.0


def test_statistics_csv_columns(tmp_path: Any) -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    path = tmp_path / "stats.csv"
    sins.statistics(sins.Scenario.from_dict(d), runs=100, seed=1).to_csv(path)
    header = path.read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header[:13] == ["t", *[f"sigma_{c}" for c in COMPONENTS]]
    assert [f"mc_sigma_{c}" for c in COMPONENTS] == [h for h in header if h.startswith("mc_sigma_")]


# --- requirements ---------------------------------------------------------------------------------


def test_check_loose_and_tight_requirements() -> None:
    d = full_flight()
    s = sins.Scenario.from_dict(d)
    dx = abs(sins.run(s).dr[-1, 0])
    loose = sins.check(s, f'[[requirement]]\nquantity = "dx"\nlimit = {2 * dx}\n')
    assert loose.all_met
    (r,) = loose.results
    assert r["achieved"] == pytest.approx(dx, rel=1e-9)
    assert r["margin"] == pytest.approx(dx, rel=1e-9) and r["ratio"] == pytest.approx(0.5, rel=1e-9)
    assert r["met"] is True and r["unit"] == "m" and r["quantity"] == "dx" and r["label"] == "dx end value"
    tight = sins.check(s, {"requirement": [{"name": "tight dx", "quantity": "dx", "limit": dx / 2}]})
    assert not tight.all_met and tight.results[0]["met"] is False and tight.results[0]["label"] == "tight dx"
    assert "NOT MET" in str(tight) and "tight dx" in str(tight)
    data = json.loads(tight.to_json())
    assert data["results"][0]["met"] is False
    # The allocation: the uniform multiple of every group is the ratio for a quantity linear in them
    # (dx is, up to the k phi products), and each allocation names its group.
    assert tight.uniform["group"] == "uniform" and tight.uniform["status"] == "limited"
    assert tight.uniform["multiple"] == pytest.approx(0.5, rel=2e-2)
    assert {a["group"] for a in tight.allocation} <= set(sins.budget(s).group_names)


def test_check_reads_a_requirements_file_and_a_3sigma_requirement(tmp_path: Any) -> None:
    spread = 0.02
    d = still_dict(duration_s=2.0, uncertainty=bias_uncertainty("normal", spread))
    path = tmp_path / "req.toml"
    three_sigma = 3 * spread * 2.0**2 / 2
    path.write_text(
        '[[requirement]]\nquantity = "position_error_norm"\nat = "max"\nbasis = "3sigma"\n'
        f"limit = {1.01 * three_sigma}\n",
        encoding="utf-8",
    )
    v = sins.check(sins.Scenario.from_dict(d), path)
    assert v.all_met and v.results[0]["achieved"] == pytest.approx(three_sigma, rel=1e-9)
    assert v.results[0]["t"] == pytest.approx(2.0)
    assert sins.check(sins.Scenario.from_dict(d), str(path)).results == v.results


# --- bad input ------------------------------------------------------------------------------------


def test_unknown_key_in_uncertainty_names_it() -> None:
    with pytest.raises(sins.SinsError, match=r"uncertainty\.accelerometer\.bias_ms2"):
        sins.Scenario.from_dict(
            still_dict(uncertainty={"distribution": "normal", "accelerometer": {"bias_ms2": [1, 1, 1]}})
        )
    text = (
        "duration_s = 1.0\nstep_s = 0.1\n[flight]\nsegment = [{duration_s = 1.0}]\n"
        '[uncertainty]\ndistribution = "normal"\nsigma = 2\n'
    )
    with pytest.raises(sins.SinsError, match="sigma"):
        sins.Scenario.from_toml_str(text)
    with pytest.raises(sins.SinsError, match="distribution"):
        sins.Scenario.from_dict(still_dict(uncertainty={"distribution": "gaussian"}))


def test_bad_uncertainty_values_and_a_missing_section_name_the_field() -> None:
    bad = still_dict(uncertainty={"distribution": "normal", "accelerometer": {"bias_m_s2": [0.1, -0.1, 0.0]}})
    with pytest.raises(sins.SinsError, match=r"uncertainty\.accelerometer\.bias_m_s2\[1\]"):
        sins.statistics(sins.Scenario.from_dict(bad))
    with pytest.raises(sins.SinsError, match="uncertainty"):
        sins.statistics(sins.Scenario.from_dict(still_dict()))
    ok = still_dict(uncertainty=bias_uncertainty("normal", 0.01))
    with pytest.raises(sins.SinsError, match="runs"):
        sins.statistics(sins.Scenario.from_dict(ok), runs=1)
    for kwargs, named in (({"runs": -1}, "runs"), ({"seed": 2**64}, "seed")):
        with pytest.raises(sins.SinsError, match=named):
            sins.statistics(sins.Scenario.from_dict(ok), **kwargs)
    with pytest.raises(TypeError, match="nonlinear_runs must be an integer, not float"):
        sins.statistics(sins.Scenario.from_dict(ok), nonlinear_runs=2.5)


def test_bad_requirements_name_the_field(tmp_path: Any) -> None:
    s = sins.Scenario.from_dict(still_dict(accelerometer={"bias_m_s2": [0.01, 0.0, 0.0]}))
    cases = [
        ('[[requirement]]\nquantity = "dq"\nlimit = 1.0\n', r"requirement\[0\]\.quantity"),
        (
            '[[requirement]]\nquantity = "dx"\nlimit = 1.0\n[[requirement]]\nquantity = "dx"\nlimit = -1.0\n',
            r"requirement\[1\]\.limit",
        ),
        ('[[requirement]]\nquantity = "dx"\nlimit = 1.0\nbasis = "2sigma"\n', r"requirement\[0\]\.basis"),
        ('[[requirement]]\nquantity = "dx"\nlimit = 1.0\nlimt = 2.0\n', r"requirement\[0\]\.limt"),
        ('[[requirement]]\nquantity = "dx"\n', "limit"),
        ('[[requirement]]\nquantity = "dx"\nlimit = 1.0\nbasis = "3sigma"\n', r"requirement\[0\]\.basis.*uncertainty"),
        ("requirement = 3 =\n", "requirements"),
    ]
    for text, named in cases:
        with pytest.raises(sins.SinsError, match=named):
            sins.check(s, text)
    with pytest.raises(sins.SinsError, match="missing.toml"):
        sins.check(s, tmp_path / "missing.toml")
    with pytest.raises(TypeError, match="requirements must be a path"):
        sins.check(s, 3)  # type: ignore[arg-type]


def test_bad_budget_time_names_at_s() -> None:
    s = sins.Scenario.from_dict(still_dict(duration_s=2.0))
    with pytest.raises(sins.SinsError, match="at_s"):
        sins.budget(s, at_s=5.0)
    with pytest.raises(sins.SinsError, match="at_s"):
        sins.budget(s, at_s=math.nan)
    with pytest.raises(sins.SinsError, match="step_s"):
        sins.budget(sins.Scenario.from_dict(still_dict(step_s=-1.0)))


def test_budget_releases_the_interpreter() -> None:
    d = still_dict(duration_s=60.0, step_s=0.001, output_every=1000, accel_m_s2=(1.0, 0.0, 0.0))
    s = sins.Scenario.from_dict(d)
    assert counts_during(lambda: sins.budget(s)) > 1000
