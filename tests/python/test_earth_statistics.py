"""Statistics, budgets and requirements on the ground (issue 19): ``Statistics.earth``, the
Earth-fixed covariance against the superposition of one run per uncertain parameter, the Monte
Carlo's own Earth-fixed spread, ``Budget.earth``, ``VarianceBudget.earth``, the requirements
``downrange`` .. ``cep50``, and the files ``sins stats`` / ``sins budget`` write with a site."""

from __future__ import annotations

import copy
import csv
import math
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins

EARTH_COLUMNS = ["dx", "dy", "dz", "dvx", "dvy", "dvz", "dnorth", "deast", "dup"]

#: The parameters made uncertain below: every one enters the linear model linearly at zero mean
#: (an initial attitude error does not: A(angles + d) is not linear in d), so the superposition of
#: one run per parameter is the covariance exactly.
SPREADS: dict[str, dict[str, list[float]]] = {
    "accelerometer": {"bias_m_s2": [1e-3, 2e-3, 5e-4], "scale": [1e-4, 2e-4, 5e-5]},
    "gyro": {"bias_deg_h": [1.0, 0.5, 2.0], "nonorthogonality_arcmin": [0.5, 1.0, 0.2, 0.3, 0.4, 0.6]},
    "initial_errors": {"position_m": [3.0, 2.0, 1.0], "velocity_m_s": [0.05, 0.02, 0.1]},
}


def site_scenario(**extra: Any) -> dict[str, Any]:
    """Half a minute on the pad, then a climb with a turn, from a site at 45 N; zero present errors
    and the spreads of :data:`SPREADS`."""
    d: dict[str, Any] = {
        "duration_s": 90.0,
        "step_s": 0.02,
        "output_every": 50,
        "launch": {"latitude_deg": 45.0, "longitude_deg": 30.0, "height_m": 100.0, "azimuth_deg": 40.0},
        "flight": {
            "segment": [
                {"duration_s": 30.0, "hold": True},
                {"duration_s": 60.0, "accel_m_s2": [6.0, 14.0, 0.0], "rate_deg_s": [0.0, 0.4, -0.3]},
            ]
        },
        "uncertainty": {"distribution": "normal", **copy.deepcopy(SPREADS)},
    }
    d.update(extra)
    return d


def without_a_site() -> dict[str, Any]:
    """:func:`site_scenario` without its site (and so without the pad hold that needs one)."""
    d = site_scenario()
    del d["launch"]
    d["flight"] = {"segment": [{"duration_s": 90.0, "accel_m_s2": [1.0, 9.81, 0.0]}]}
    return d


def one_parameter_runs(d: dict[str, Any]) -> list[np.ndarray]:
    """Per uncertain parameter, the errors on the ground (T, 9) of the linear run with only that
    parameter at its 1-sigma (every other error zero)."""
    out = []
    for section, keys in SPREADS.items():
        for key, sigmas in keys.items():
            for i, sigma in enumerate(sigmas):
                one = {k: v for k, v in d.items() if k != "uncertainty"}
                values = [0.0] * len(sigmas)
                values[i] = sigma
                one[section] = {key: values}
                earth = sins.run(one).earth
                assert earth is not None
                out.append(np.column_stack([np.asarray(getattr(earth, c)) for c in EARTH_COLUMNS]))
    return out


def test_earth_covariance_is_the_superposition_of_one_run_per_parameter() -> None:
    d = site_scenario()
    stats = sins.statistics(d)
    earth = stats.earth
    assert earth is not None and list(earth.columns) == EARTH_COLUMNS
    runs = one_parameter_runs(d)
    expected = sum(np.einsum("ti,tj->tij", e, e) for e in runs)
    covariance = np.asarray(earth.covariance)
    assert covariance.shape == (len(stats), 9, 9)
    scale = np.sqrt(np.einsum("tii->ti", expected))
    norm = np.maximum(scale[:, :, None] * scale[:, None, :], 1e-300)
    worst = float(np.max(np.abs(covariance - expected)[1:] / norm[1:]))
    assert worst < 1e-9, worst
    np.testing.assert_allclose(np.asarray(earth.sigma)[1:], scale[1:], rtol=1e-9)
    # The mean is the run at the present values: zero here.
    assert np.max(np.abs(np.asarray(earth.mean))) == 0.0
    # The inertial covariance is there too, and its diagonal is sigma squared.
    full = np.asarray(stats.covariance)
    assert full.shape == (len(stats), 12, 12)
    np.testing.assert_allclose(np.sqrt(np.einsum("tii->ti", full)), np.asarray(stats.sigma), rtol=1e-12)


def test_the_monte_carlo_spread_on_the_ground_is_within_its_sampling_band() -> None:
    runs = 4000
    stats = sins.statistics(site_scenario(), runs=runs, seed=3, nonlinear_runs=200, at="end")
    earth = stats.earth
    assert earth is not None and earth.mc_sigma is not None and earth.nl_sigma is not None
    sigma = np.asarray(earth.sigma)[-1]
    # The sample sigma of a normal has a relative standard error of 1 / sqrt(2 (n - 1)).
    for values, n in ((earth.mc_sigma, runs), (earth.nl_sigma, 200)):
        ratio = np.asarray(values)[-1] / sigma
        band = 4.0 / math.sqrt(2.0 * (n - 1))
        assert np.all(np.abs(ratio - 1.0) < band), (ratio, band)
    # The mean of the samples' Earth-fixed errors is the mapped mean of their components.
    mean = np.asarray(earth.mc_mean)[-1]
    assert np.all(np.abs(mean) < 4.0 * sigma / math.sqrt(runs))


def test_cep50_of_the_covariance_and_its_rate() -> None:
    stats = sins.statistics(site_scenario())
    earth = stats.earth
    assert earth is not None
    p = np.asarray(earth.covariance)[-1][6:8, 6:8]
    # An independent Monte Carlo of the horizontal Gaussian: the fraction inside the CEP50.
    rng = np.random.default_rng(11)
    points = rng.multivariate_normal(np.zeros(2), p, size=400_000)
    inside = float(np.mean(np.hypot(points[:, 0], points[:, 1]) <= earth.cep50_m[-1]))
    assert abs(inside - 0.5) < 4.0 * math.sqrt(0.25 / 400_000), inside
    np.testing.assert_allclose(
        np.asarray(earth.drms_m), np.sqrt(np.einsum("tii->t", np.asarray(earth.covariance)[:, 6:8, 6:8])), rtol=1e-12
    )
    t = np.asarray(earth.t) - float(np.asarray(earth.t)[0])
    slope = float(np.sum(t * np.asarray(earth.cep50_m)) / np.sum(t * t))
    assert earth.cep_rate_nmi_h == pytest.approx(slope * 3600.0 / 1852.0, rel=1e-12)


def test_without_a_site_there_is_no_earth_part() -> None:
    d = without_a_site()
    stats = sins.statistics(d)
    assert stats.earth is None
    budget = sins.budget(d)
    assert budget.earth is None and budget.earth_total is None
    with pytest.raises(sins.SinsError, match=r"\[launch\]"):
        budget.to_earth_csv("unused.csv")


def test_budget_on_the_ground_sums_to_its_total_and_the_run() -> None:
    d = site_scenario(
        accelerometer={"bias_m_s2": [1e-3, -2e-3, 5e-4], "scale": [1e-4, 0.0, 2e-4]},
        gyro={"bias_deg_h": [1.0, -0.5, 2.0]},
        initial_errors={"position_m": [3.0, 2.0, 1.0]},
    )
    budget = sins.budget(d)
    assert budget.earth is not None and budget.earth_sum is not None and budget.earth_total is not None
    contributions = np.asarray(budget.earth)
    assert contributions.shape == (33, 9) and list(budget.earth_columns) == EARTH_COLUMNS
    np.testing.assert_allclose(contributions.sum(axis=0), np.asarray(budget.earth_sum), rtol=1e-12, atol=1e-12)
    earth = sins.run(d).earth
    assert earth is not None
    final = np.array([float(np.asarray(getattr(earth, c))[-1]) for c in EARTH_COLUMNS])
    np.testing.assert_allclose(np.asarray(budget.earth_total), final, rtol=1e-9, atol=1e-9)
    # Linear in the parameters but for the (1 + k) phi products: the sum is the total to second order.
    np.testing.assert_allclose(np.asarray(budget.earth_sum), final, rtol=1e-3, atol=1e-6)


def test_variance_budget_on_the_ground_sums_to_the_statistics() -> None:
    d = site_scenario()
    d["uncertainty"]["gyro"]["angle_random_walk_deg_rt_h"] = [0.05, 0.05, 0.05]
    d["uncertainty"]["accelerometer"]["velocity_random_walk_m_s_rt_h"] = [0.02, 0.02, 0.02]
    variance = sins.variance_budget(d)
    assert variance.earth is not None and variance.earth_total is not None
    v = np.asarray(variance.earth)
    assert v.shape == (len(variance.sources), 9)
    np.testing.assert_allclose(v.sum(axis=0), np.asarray(variance.earth_total), rtol=1e-9)
    stats = sins.statistics(d, at="end")
    assert stats.earth is not None
    np.testing.assert_allclose(np.asarray(variance.earth_total), np.asarray(stats.earth.sigma)[-1] ** 2, rtol=1e-9)
    # The noise is in it: a noise process alone has a share.
    noise_rows = [i for i, s in enumerate(variance.sources) if "random_walk" in s]
    assert v[noise_rows].sum() > 0.0


def requirements_file(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "req.toml"
    path.write_text(body)
    return path


def test_requirements_on_the_ground_read_the_earth_statistics(tmp_path: Path) -> None:
    d = site_scenario(accelerometer={"bias_m_s2": [1e-3, -2e-3, 5e-4]})
    stats = sins.statistics(d)
    earth = stats.earth
    assert earth is not None
    run = sins.run(d).earth
    assert run is not None
    limit = 1e6
    body = "".join(
        f'[[requirement]]\nquantity = "{q}"\nlimit = {limit}\nbasis = "{b}"\n'
        for q, b in [
            ("north", "3sigma"),
            ("crossrange", "value"),
            ("horizontal", "value"),
            ("horizontal", "3sigma"),
            ("cep50", "value"),
            ("local_up", "3sigma"),
            ("downrange", "value"),
            ("up", "3sigma"),
            ("east", "value"),
        ]
    )
    verdict = sins.check(d, requirements_file(tmp_path, body))
    achieved = {(r["quantity"], r["basis"]): r["achieved"] for r in verdict.results}
    k = EARTH_COLUMNS.index
    mean, sigma = np.asarray(earth.mean)[-1], np.asarray(earth.sigma)[-1]
    assert achieved[("north", "3sigma")] == pytest.approx(abs(mean[k("dnorth")]) + 3 * sigma[k("dnorth")], rel=1e-9)
    assert achieved[("local_up", "3sigma")] == pytest.approx(abs(mean[k("dup")]) + 3 * sigma[k("dup")], rel=1e-9)
    assert achieved[("up", "3sigma")] == pytest.approx(abs(mean[k("dy")]) + 3 * sigma[k("dy")], rel=1e-9)
    assert achieved[("crossrange", "value")] == pytest.approx(abs(float(np.asarray(run.dz)[-1])), rel=1e-9)
    assert achieved[("downrange", "value")] == pytest.approx(abs(float(np.asarray(run.dx)[-1])), rel=1e-9)
    assert achieved[("east", "value")] == pytest.approx(abs(float(np.asarray(run.deast)[-1])), rel=1e-9)
    horizontal = math.hypot(float(np.asarray(run.dnorth)[-1]), float(np.asarray(run.deast)[-1]))
    assert achieved[("horizontal", "value")] == pytest.approx(horizontal, rel=1e-9)
    assert achieved[("cep50", "value")] == pytest.approx(float(earth.cep50_m[-1]), rel=1e-9)
    # The 99.73 % radius about the truth, checked by an independent sampling of the Gaussian.
    p = np.asarray(earth.covariance)[-1][6:8, 6:8]
    rng = np.random.default_rng(5)
    points = rng.multivariate_normal(mean[6:8], p, size=400_000)
    inside = float(np.mean(np.hypot(points[:, 0], points[:, 1]) <= achieved[("horizontal", "3sigma")]))
    assert abs(inside - 0.9973002039367398) < 4.0 * math.sqrt(0.0027 / 400_000), inside


def test_the_allocation_works_on_the_ground(tmp_path: Path) -> None:
    d = site_scenario()
    stats = sins.statistics(d)
    assert stats.earth is not None
    cep = float(stats.earth.cep50_m[-1])
    verdict = sins.check(d, requirements_file(tmp_path, f'[[requirement]]\nquantity = "cep50"\nlimit = {2 * cep}\n'))
    assert verdict.results[0]["met"]
    # The uniform multiple of every group meets the CEP50 limit exactly at its edge: CEP50 scales
    # with the spread (the mean is zero here), so the multiple is 2 whatever the groups.
    assert verdict.uniform["multiple"] == pytest.approx(2.0, rel=1e-6)


@pytest.mark.parametrize(
    "quantity", ["downrange", "crossrange", "up", "north", "east", "local_up", "horizontal", "cep50"]
)
def test_a_quantity_on_the_ground_without_a_site_is_refused(tmp_path: Path, quantity: str) -> None:
    d = without_a_site()
    with pytest.raises(sins.SinsError, match=rf"requirement\[0\]\.quantity.*{quantity}.*\[launch\]"):
        sins.check(d, requirements_file(tmp_path, f'[[requirement]]\nquantity = "{quantity}"\nlimit = 1.0\n'))


def test_cep50_takes_the_value_basis_only(tmp_path: Path) -> None:
    body = '[[requirement]]\nquantity = "cep50"\nlimit = 1.0\nbasis = "3sigma"\n'
    with pytest.raises(sins.SinsError, match=r"requirement\[0\]\.basis"):
        sins.check(site_scenario(), requirements_file(tmp_path, body))


def test_sins_stats_and_budget_write_the_files_on_the_ground(tmp_path: Path) -> None:
    scenario = tmp_path / "site.toml"
    sins.Scenario.from_dict(site_scenario()).to_toml(scenario)
    out = tmp_path / "stats"
    done = subprocess.run(
        [sys.executable, "-m", "sins", "stats", str(scenario), "--out", str(out), "--runs", "100"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    assert "CEP50" in done.stdout and "CEP rate" in done.stdout and "nmi/h" in done.stdout
    with open(out / "stats_earth.csv", newline="") as f:
        header = next(csv.reader(f))
    assert header[:10] == ["t"] + [f"sigma_{c}" for c in EARTH_COLUMNS]
    assert header[10:12] == ["cep50_m", "drms_m"]
    assert "mc_sigma_dnorth" in header and "mc_mean_dup" in header
    assert (out / "variance_budget_earth.csv").exists() and (out / "stats_earth.png").stat().st_size > 10_000
    out = tmp_path / "budget"
    done = subprocess.run(
        [sys.executable, "-m", "sins", "budget", str(scenario), "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    with open(out / "budget_earth.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["source"] + EARTH_COLUMNS and rows[-2][0] == "sum" and rows[-1][0] == "total"
