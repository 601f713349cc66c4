"""The Python API's rules (issue 8): a wrong type is ``TypeError``, a wrong value ``SinsError``
(item 14); a ``str`` is a path unless it holds a newline (item 15); result arrays are read-only
(item 16); one vocabulary for requirement results (item 17); statistics at one time (item 22);
``BatchResult.to_csv`` and ``to_pandas`` (item 20)."""

from __future__ import annotations

import copy
import csv
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import sins
from conftest import ARTICLE_SENSORS, flight_dict
from sins import plots


@pytest.fixture(scope="module")
def article() -> sins.Scenario:
    return sins.article_example()


@pytest.fixture(scope="module")
def result(article: sins.Scenario) -> sins.Result:
    return sins.run(article)


# --- 14. a wrong type is TypeError, a wrong value SinsError -----------------------------------------


WRONG_TYPES: list[tuple[str, Callable[[sins.Scenario, sins.Result], Any], str]] = [
    ("run method None", lambda s, r: sins.run(s, method=None), "method"),  # type: ignore[arg-type]
    ("run scenario int", lambda s, r: sins.run(42), "scenario must be a sins.Scenario or a dict, not int"),  # type: ignore[arg-type]
    ("from_dict list", lambda s, r: sins.Scenario.from_dict([1, 2]), "d must be a dict"),  # type: ignore[arg-type]
    ("budget at_s str", lambda s, r: sins.budget(s, at_s="10"), "at_s"),  # type: ignore[arg-type]
    ("to_csv int", lambda s, r: r.to_csv(5), "path must be a str or an os.PathLike path, not int"),  # type: ignore[arg-type]
    (
        "from_toml bytes",
        lambda s, r: sins.Scenario.from_toml(b"s.toml"),
        "path must be a str or an os.PathLike path, not bytes",
    ),  # type: ignore[arg-type]
    ("from_toml_str bytes", lambda s, r: sins.Scenario.from_toml_str(b"duration_s = 1.0"), "text must be a str"),  # type: ignore[arg-type]
    ("article_comparison None", lambda s, r: sins.article_comparison(None), "result"),  # type: ignore[arg-type]
    ("check int", lambda s, r: sins.check(s, 5), "requirements must be a path"),  # type: ignore[arg-type]
    ("statistics runs str", lambda s, r: sins.statistics(s, runs="10"), "runs must be an integer"),  # type: ignore[arg-type]
    ("statistics progress int", lambda s, r: sins.statistics(s, progress=3), "progress must be a callable"),  # type: ignore[arg-type]
    ("statistics at list", lambda s, r: sins.statistics(s, at=[1]), "at must be"),  # type: ignore[arg-type]
    (
        "batch progress int",
        lambda s, r: sins.run_batch(s, np.zeros((1, 24)), progress=3),
        "progress must be a callable",
    ),  # type: ignore[arg-type]
    ("statistics runs bool", lambda s, r: sins.statistics(s, runs=True), "runs must be an integer, not bool"),
    ("statistics seed bool", lambda s, r: sins.statistics(s, seed=False), "seed must be an integer, not bool"),
    ("batch params str", lambda s, r: sins.run_batch(s, "x"), "params must be an .N, 24. array of numbers"),  # type: ignore[arg-type]
    ("batch params dict", lambda s, r: sins.run_batch(s, {}), "params must be .* not dict"),  # type: ignore[arg-type]
    ("batch params None", lambda s, r: sins.run_batch(s, None), "params must be .* not NoneType"),  # type: ignore[arg-type]
    ("study workers float", lambda s, r: sins.study({}, workers=1.5), r"workers must be an integer, not float \(1.5\)"),  # type: ignore[arg-type]
    ("study workers bool", lambda s, r: sins.study({}, workers=True), r"workers must be an integer, not bool \(True\)"),
    ("plot top float", lambda s, r: plots.plot_budget(None, top=2.5), r"top must be an integer, not float \(2.5\)"),  # type: ignore[arg-type]
    ("plot top bool", lambda s, r: plots.plot_variance_budget(None, top=False), r"top must be an integer, not bool"),
    ("setter str", lambda s, r: setattr(copy.copy(s), "duration_s", "1"), "duration_s must be a number"),
    (
        "base_dir int",
        lambda s, r: sins.Scenario.from_toml_str("", base_dir=5),
        "base_dir must be a str or an os.PathLike",
    ),  # type: ignore[arg-type]
]


@pytest.mark.parametrize("call, named", [(c, n) for _, c, n in WRONG_TYPES], ids=[i for i, _, _ in WRONG_TYPES])
def test_a_wrong_type_is_a_type_error_naming_the_argument(
    call: Callable[[sins.Scenario, sins.Result], Any], named: str, article: sins.Scenario, result: sins.Result
) -> None:
    with pytest.raises(TypeError, match=named) as raised:
        call(article, result)
    assert not isinstance(raised.value, sins.SinsError)
    # The message never claims bytes are accepted.
    assert "str, bytes or os.PathLike" not in str(raised.value)


WRONG_VALUES: list[tuple[str, Callable[[sins.Scenario, sins.Result], Any], str]] = [
    ("run method", lambda s, r: sins.run(s, method="exact"), "method"),
    ("budget at_s nan", lambda s, r: sins.budget(s, at_s=float("nan")), "at_s"),
    ("statistics runs 1", lambda s, r: sins.statistics(s, runs=1), "runs = 1 is invalid"),
    ("statistics at word", lambda s, r: sins.statistics(s, at="later"), "at"),
    ("dict value", lambda s, r: sins.Scenario.from_dict({"duration_s": "long"}), "duration_s"),
    ("output_every 0", lambda s, r: setattr(copy.copy(s), "output_every", 0), "output_every"),
    ("missing file", lambda s, r: sins.Scenario.from_toml("/nonexistent/s.toml"), "s.toml"),
    ("batch params 1-D", lambda s, r: sins.run_batch(s, [0.0] * 24), "params has shape"),
    # An array of text is an array, of the wrong dtype: a wrong value.
    ("batch params text", lambda s, r: sins.run_batch(s, np.array([["x"] * 24])), "params must be .* dtype <U1"),
    # The words of sins study --workers 0 and sins budget --top 0 (checked before anything runs).
    ("study workers 0", lambda s, r: sins.study({}, workers=0), "^workers = 0 is invalid: at least 1 worker$"),
    ("study workers -3", lambda s, r: sins.study({}, workers=-3), "^workers = -3 is invalid: at least 1 worker$"),
    ("plot top 0", lambda s, r: plots.plot_budget(None, top=0), "^top = 0 is invalid: must be >= 1$"),
    ("plot top -1", lambda s, r: plots.plot_variance_budget(None, top=-1), "^top = -1 is invalid: must be >= 1$"),
]


@pytest.mark.parametrize("call, named", [(c, n) for _, c, n in WRONG_VALUES], ids=[i for i, _, _ in WRONG_VALUES])
def test_a_wrong_value_is_a_sins_error_naming_it(
    call: Callable[[sins.Scenario, sins.Result], Any], named: str, article: sins.Scenario, result: sins.Result
) -> None:
    with pytest.raises(sins.SinsError, match=named):
        call(article, result)


def test_the_runs_message_prints_an_integer(article: sins.Scenario) -> None:
    d = article.to_dict()
    d["uncertainty"] = {"distribution": "normal", "accelerometer": {"bias_m_s2": [0.01] * 3}}
    with pytest.raises(sins.SinsError) as refused:
        sins.statistics(d, runs=1)
    assert "1.0" not in str(refused.value)


# --- 15. a str is a path unless it holds a newline ---------------------------------------------------


REQUIREMENT = '[[requirement]]\nname = "dx"\nquantity = "dx"\nlimit = 1000.0\n'


def test_a_str_path_with_an_equals_sign_is_read_as_a_path(tmp_path: Path, article: sins.Scenario) -> None:
    folder = tmp_path / "a=b"
    folder.mkdir()
    (folder / "req.toml").write_text(REQUIREMENT, encoding="utf-8")
    verdict = sins.check(article, str(folder / "req.toml"))
    assert verdict.results[0]["name"] == "dx"
    assert sins.check(article, folder / "req.toml").results[0]["name"] == "dx"
    assert sins.check(article, REQUIREMENT).results[0]["name"] == "dx"  # text: it has a newline


def test_one_line_toml_is_a_path_and_the_message_says_why(article: sins.Scenario) -> None:
    with pytest.raises(sins.SinsError) as refused:
        sins.check(article, 'requirement = [{quantity = "dx", limit = 1.0}]')
    message = str(refused.value)
    assert message.startswith("requirements: ") and "a str without a newline is a path" in message


# --- 16. result arrays are read-only ----------------------------------------------------------------


def _arrays(obj: Any, names: str) -> list[tuple[str, np.ndarray]]:
    return [(n, getattr(obj, n)) for n in names.split() if getattr(obj, n) is not None]


def test_every_result_array_is_read_only(article: sins.Scenario, result: sins.Result) -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    budget = sins.budget(article)
    stats = sins.statistics(d, runs=10, nonlinear_runs=2)
    batch = sins.run_batch(article, np.tile(article.sensor_parameters(), (2, 1)), final_only=True)
    found = (
        _arrays(result, "t dr dv dangles phi r v angles accel rate")
        + _arrays(batch, "t dr dv dangles phi r v angles accel rate params ok")
        + _arrays(budget, "present contributions sum total groups")
        + _arrays(budget.influence, "coefficients")
        + _arrays(stats, "t sigma mean mc_mean mc_sigma samples nl_mean nl_sigma nl_samples")
        + _arrays(sins.sensitivity(article), "t matrix parameters")
    )
    assert len(found) == 40
    for name, array in found:
        assert not array.flags.writeable, name
        with pytest.raises(ValueError, match="read-only"):
            array[...] = 0
    copied = result.dr.copy()
    copied[0, 0] = 1.0  # a copy is the user's to change


def test_run_batch_does_not_freeze_the_callers_params(article: sins.Scenario) -> None:
    params = np.tile(article.sensor_parameters(), (2, 1))
    batch = sins.run_batch(article, params, final_only=True)
    assert params.flags.writeable
    params[0, 0] = 99.0
    assert batch.params[0, 0] != 99.0


# --- 17. one vocabulary for requirement results ------------------------------------------------------


def test_requirement_results_use_name_and_t_s_with_the_old_aliases(article: sins.Scenario) -> None:
    text = REQUIREMENT + '[[requirement]]\nname = "pitch"\nquantity = "dtheta"\nat = "max"\nlimit = 0.5\n'
    verdict = sins.check(article, text)
    for r in verdict.results:
        assert r["name"] == r["label"]
        assert r["t_s"] == r["t"]
    for a in [*verdict.allocation, verdict.uniform]:
        if a["binding"] is None:
            assert a["binding_index"] is None
        else:
            assert isinstance(a["binding_index"], int)
            assert verdict.results[a["binding_index"]]["name"] == a["binding"]
    assert {a["binding_index"] for a in verdict.allocation} <= {0, 1, None}


# --- 22. statistics at one time ---------------------------------------------------------------------


def test_statistics_at_the_end_equal_the_last_row_of_every_row() -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    full = sins.statistics(d, runs=500, seed=3, nonlinear_runs=3)
    end = sins.statistics(d, runs=500, seed=3, nonlinear_runs=3, at="end")
    assert full.at == "all" and end.at == "end"
    assert end.t.shape == (1,) and end.t[0] == full.t[-1]
    for name in ("sigma", "mean", "mc_mean", "mc_sigma", "nl_mean", "nl_sigma"):
        np.testing.assert_allclose(getattr(end, name)[0], getattr(full, name)[-1], rtol=1e-12, atol=1e-15, err_msg=name)
    assert end.samples.shape == (50, 1, 12)
    mid = sins.statistics(d, runs=500, seed=3, at=1.52)
    i = int(np.argmin(np.abs(full.t - 1.52)))
    assert mid.t[0] == full.t[i]
    np.testing.assert_allclose(mid.mc_sigma[0], full.mc_sigma[i], rtol=1e-12, atol=1e-15)
    with pytest.raises(sins.SinsError, match="at = 99 is invalid|^at"):
        sins.statistics(d, at=99.0)


def test_statistics_at_the_end_write_the_monte_carlo_columns(tmp_path: Path) -> None:
    d = flight_dict(uncertainty={"distribution": "normal", **copy.deepcopy(ARTICLE_SENSORS)})
    sins.statistics(d, runs=100, at="end").to_csv(tmp_path / "s.csv")
    with (tmp_path / "s.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    assert len(rows) == 2 and "mc_sigma_dx" in rows[0]


# --- 20. BatchResult.to_csv and to_pandas ------------------------------------------------------------


def test_batch_to_csv_and_to_pandas_hold_the_parameters_and_final_errors(
    tmp_path: Path, article: sins.Scenario
) -> None:
    params = np.tile(article.sensor_parameters(), (3, 1))
    params[1, 0] = np.nan
    batch = sins.run_batch(article, params, on_error="report", final_only=True)
    batch.to_csv(tmp_path / "b.csv")
    with (tmp_path / "b.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    header = ["row", "t", *sins.PARAMETER_NAMES, *sins.COMPONENTS, "error"]
    assert list(rows[0]) == header
    assert [r["row"] for r in rows] == ["0", "1", "2"]
    assert rows[1]["error"].startswith("accelerometer.bias.x") and rows[0]["error"] == ""
    single = sins.run(article)
    # Linear final values come from the sensitivities: equal to rounding (README, batch engine).
    assert float(rows[2]["dx"]) == pytest.approx(single.dr[-1, 0], rel=1e-12)
    assert float(rows[2]["phi_z"]) == pytest.approx(single.phi[-1, 2], abs=1e-12 * np.abs(single.phi).max())
    assert float(rows[0]["t"]) == single.t[-1]
    pytest.importorskip("pandas")
    df = batch.to_pandas()
    assert list(df.columns) == header
    assert df["dx"].iloc[2] == pytest.approx(single.dr[-1, 0], rel=1e-12) and np.isnan(df["dx"].iloc[1])


def test_batch_with_full_histories_has_one_line_per_row_and_time(tmp_path: Path) -> None:
    d = flight_dict()
    batch = sins.run_batch(d, np.zeros((2, 24)))
    pytest.importorskip("pandas")
    df = batch.to_pandas()
    assert len(df) == 2 * len(batch.t)
    np.testing.assert_array_equal(df["dvy"].to_numpy(), batch.dv[:, :, 1].ravel())
