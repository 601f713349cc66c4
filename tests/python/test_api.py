"""The Python API of a single run: scenarios in and out, results, errors naming their field."""

from __future__ import annotations

import csv
import math
import pickle
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins
from conftest import ARCMIN, DEG_PER_H, counts_during, flight_dict, still_dict

SERIES = ("dr", "dv", "dangles", "phi", "r", "v", "angles", "accel", "rate")


# --- results: shapes, dtypes, closed forms --------------------------------------------------------


def test_result_attributes_have_the_documented_shapes_and_dtypes(flight: dict[str, Any]) -> None:
    result = sins.run(sins.Scenario.from_dict(flight))
    # 3 s at 0.01 s is 300 steps; every 5th kept, plus the start: 61 times.
    assert result.t.shape == (61,)
    assert result.t.dtype == np.float64
    np.testing.assert_allclose(result.t, np.linspace(0.0, 3.0, 61), rtol=0, atol=1e-12)
    for name in SERIES:
        a = getattr(result, name)
        assert isinstance(a, np.ndarray), name
        assert a.shape == (61, 3), name
        assert a.dtype == np.float64, name
        assert np.isfinite(a).all(), name
    assert len(result) == 61
    assert result.method == "linear"
    assert result.warnings == []
    # The same array each time (not a fresh copy per access).
    assert result.dr is result.dr


def test_accelerometer_bias_at_rest_gives_b_t_and_b_t2_over_2() -> None:
    b = np.array([0.01, -0.02, 0.03])
    d = still_dict(duration_s=2.0, accelerometer={"bias_m_s2": b.tolist()})
    result = sins.run(sins.Scenario.from_dict(d))
    t = result.t[:, None]
    np.testing.assert_allclose(result.dv, b * t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(result.dr, b * t**2 / 2, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(result.dangles, 0.0)
    np.testing.assert_array_equal(result.r, 0.0)


def test_gyro_bias_under_constant_thrust_tilts_the_thrust() -> None:
    # Body at rest in attitude zero, W = (a, 0, 0) m/s^2, gyro bias about z: phi = b t about z, and
    # the tilted thrust gives dv_y = a b t^2 / 2, dr_y = a b t^3 / 6 (first order).
    a, bz = 2.0, 1e-4
    d = still_dict(
        duration_s=2.0,
        accel_m_s2=(a, 0.0, 0.0),
        gyro={"bias_deg_h": [0.0, 0.0, bz / DEG_PER_H]},
    )
    result = sins.run(sins.Scenario.from_dict(d))
    t = result.t
    np.testing.assert_allclose(result.phi[:, 2], bz * t, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(result.dangles[:, 1], bz * t, rtol=1e-7, atol=1e-18)  # pitch error
    np.testing.assert_allclose(result.dv[:, 1], a * bz * t**2 / 2, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(result.dr[:, 1], a * bz * t**3 / 6, rtol=1e-12, atol=1e-18)
    np.testing.assert_allclose(result.v[:, 0], a * t, rtol=1e-12)
    np.testing.assert_array_equal(result.accel, np.tile([a, 0.0, 0.0], (len(t), 1)))


def test_linear_and_nonlinear_agree_for_small_errors(flight_scenario: sins.Scenario) -> None:
    linear = sins.run(flight_scenario)
    exact = sins.run(flight_scenario, method="nonlinear")
    assert exact.method == "nonlinear"
    np.testing.assert_array_equal(linear.t, exact.t)
    np.testing.assert_allclose(linear.r, exact.r, rtol=1e-12, atol=1e-9)
    for name, scale in (("dr", 1e-3), ("dv", 1e-3), ("phi", 1e-3), ("dangles", 1e-3)):
        a, b = getattr(linear, name), getattr(exact, name)
        assert np.abs(a).max() > 0, name
        # Second order in errors of about 1 %: the difference is well below 1 % of the error.
        assert np.abs(a - b).max() <= scale * np.abs(a).max() + 1e-12, name


@pytest.mark.parametrize("make", [still_dict, flight_dict], ids=["still", "flight"])
def test_run_accepts_a_dict(make: Any) -> None:
    # The same run from the dict as from the Scenario made of it: every output array, bit for bit
    # (the flight, with sensor errors and motion, has no array that is zero whatever was lost).
    d = make()
    from_dict, from_scenario = sins.run(d), sins.run(sins.Scenario.from_dict(d))
    arrays = [n for n in dir(from_dict) if not n.startswith("_") and isinstance(getattr(from_dict, n), np.ndarray)]
    assert set(arrays) >= {"t", *SERIES, "max_abs", "max_abs_t"}, arrays
    for name in arrays:
        np.testing.assert_array_equal(getattr(from_dict, name), getattr(from_scenario, name), err_msg=name, strict=True)
    for name in ("method", "warnings", "closure", "trajectory_fit", "earth"):
        assert getattr(from_dict, name) == getattr(from_scenario, name), name


def test_a_start_near_vertical_warns() -> None:
    d = still_dict(initial={"attitude_deg": [0.0, 89.5, 0.0]})
    with pytest.warns(sins.SinsWarning, match="90 deg") as caught:
        result = sins.run(d)
    assert any("90 deg" in w for w in result.warnings)
    assert [str(w.message) for w in caught] == result.warnings


# --- scenarios in and out --------------------------------------------------------------------------


def test_dict_and_toml_round_trips(flight_scenario: sins.Scenario) -> None:
    d = flight_scenario.to_dict()
    assert d["flight"]["segment"][1]["rate_deg_s"] == [-1.0, 2.0, -2.0]
    assert d["initial"]["attitude_deg"] == [10.0, 60.0, 5.0]
    assert sins.Scenario.from_dict(d) == flight_scenario
    assert sins.Scenario.from_toml_str(flight_scenario.to_toml()) == flight_scenario
    assert sins.Scenario.from_json(flight_scenario.to_json()) == flight_scenario
    assert pickle.loads(pickle.dumps(flight_scenario)) == flight_scenario
    assert flight_scenario != sins.Scenario.from_dict(flight_dict(duration_s=2.0))


def test_to_toml_with_a_path_writes_the_file(tmp_path: Path, flight_scenario: sins.Scenario) -> None:
    text = flight_scenario.to_toml(tmp_path / "s.toml")
    assert (tmp_path / "s.toml").read_text() == text
    assert sins.Scenario.from_toml(tmp_path / "s.toml") == sins.Scenario.from_toml_str(text, tmp_path)


def test_inline_numpy_flight_round_trips_and_runs() -> None:
    t = np.linspace(0.0, 2.0, 201)
    accel = np.column_stack([np.full_like(t, 3.0), 0.1 * t, np.zeros_like(t)])
    rate = np.column_stack([np.zeros_like(t), np.zeros_like(t), np.full_like(t, -0.01)])
    d = still_dict(duration_s=2.0)
    d["flight"] = {"t_s": t, "accel_m_s2": accel, "rate_rad_s": rate}
    s = sins.Scenario.from_dict(d)
    back = s.to_dict()["flight"]
    for key, a in (("t_s", t), ("accel_m_s2", accel), ("rate_rad_s", rate)):
        assert isinstance(back[key], np.ndarray)
        np.testing.assert_array_equal(back[key], a)
    assert sins.Scenario.from_dict(s.to_dict()) == s
    assert sins.Scenario.from_toml_str(s.to_toml()) == s
    result = sins.run(s)
    np.testing.assert_allclose(result.t, t, rtol=0, atol=1e-14)
    np.testing.assert_allclose(result.accel, accel, rtol=0, atol=1e-12)


def test_arrays_of_other_dtypes_and_strides_are_converted() -> None:
    t = np.linspace(0.0, 2.0, 21)
    accel = np.zeros((21, 3))
    accel[:, 0] = 1.0
    base = still_dict(duration_s=2.0)
    base["flight"] = {"t_s": t, "accel_m_s2": accel, "rate_rad_s": np.zeros((21, 3))}
    reference = sins.Scenario.from_dict(base)
    variants = {
        "int": {"t_s": np.arange(21) / 10, "accel_m_s2": accel.astype(np.int32), "rate_rad_s": np.zeros((21, 3), int)},
        "float32": {"t_s": t, "accel_m_s2": accel.astype(np.float32), "rate_rad_s": np.zeros((21, 3), np.float32)},
        "fortran": {"t_s": t, "accel_m_s2": np.asfortranarray(accel), "rate_rad_s": np.zeros((21, 3), order="F")},
        "strided": {
            "t_s": np.linspace(0.0, 2.0, 41)[::2],
            "accel_m_s2": np.repeat(accel, 2, axis=1)[:, ::2],
            "rate_rad_s": np.zeros((21, 6))[:, 1::2],
        },
        "lists": {"t_s": t.tolist(), "accel_m_s2": accel.tolist(), "rate_rad_s": [[0, 0, 0]] * 21},
    }
    for name, flight in variants.items():
        d = dict(base, flight=flight)
        s = sins.Scenario.from_dict(d)
        got = s.to_dict()["flight"]
        np.testing.assert_allclose(got["t_s"], t, rtol=0, atol=1e-15, err_msg=name)
        np.testing.assert_array_equal(got["accel_m_s2"], accel, err_msg=name)
    assert reference.to_dict()["flight"]["t_s"].dtype == np.float64


def test_numpy_scalars_and_paths_are_accepted(tmp_path: Path) -> None:
    d = still_dict(duration_s=np.float32(2.0), step_s=np.float64(0.01), output_every=np.int64(4))
    d["initial"] = {"position_m": np.array([1.0, 2.0, 3.0])}
    s = sins.Scenario.from_dict(d)
    assert (s.duration_s, s.step_s, s.output_every) == (2.0, 0.01, 4)
    assert s.to_dict()["initial"]["position_m"] == [1.0, 2.0, 3.0]


def test_from_toml_takes_a_relative_csv_path_from_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data = tmp_path / "data"
    data.mkdir()
    with open(data / "flight.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "ax_m_s2", "ay_m_s2", "az_m_s2", "wx_rad_s", "wy_rad_s", "wz_rad_s"])
        for i in range(301):
            w.writerow([i * 0.01, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    (data / "scenario.toml").write_text(
        'duration_s = 3.0\nstep_s = 0.01\n[gravity]\nmu_m3_s2 = 0.0\n[flight]\ncsv = "flight.csv"\n'
        "[accelerometer]\nbias_m_s2 = [0.0, 0.5, 0.0]\n"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    s = sins.Scenario.from_toml(Path("..") / "data" / "scenario.toml")
    assert s.base_dir is not None
    result = sins.run(s)
    np.testing.assert_allclose(result.dv[-1], [0.0, 1.5, 0.0], rtol=1e-12)
    np.testing.assert_allclose(result.v[-1], [6.0, 0.0, 0.0], rtol=1e-12)
    # Written elsewhere, the copy still finds the CSV.
    s.to_toml(elsewhere / "copy.toml")
    np.testing.assert_array_equal(sins.run(sins.Scenario.from_toml(elsewhere / "copy.toml")).dv, result.dv)
    # From a string, a relative path is taken from base_dir.
    text = (data / "scenario.toml").read_text()
    with pytest.raises(sins.SinsError, match="flight.csv"):
        sins.run(sins.Scenario.from_toml_str(text))
    np.testing.assert_array_equal(sins.run(sins.Scenario.from_toml_str(text, base_dir=data)).dv, result.dv)


def test_properties_read_and_set(still: dict[str, Any]) -> None:
    s = sins.Scenario.from_dict(still)
    assert (s.duration_s, s.step_s, s.output_every) == (2.0, 0.01, 1)
    s.duration_s, s.step_s, s.output_every = 1.0, 0.02, 5
    assert len(sins.run(s).t) == 11
    with pytest.raises(sins.SinsError, match="output_every"):
        s.output_every = 0
    assert "duration_s=1.0" in repr(s)


def test_sensor_parameters_follow_parameter_names() -> None:
    names = sins.PARAMETER_NAMES
    assert len(names) == 24
    assert names[:3] == ("accelerometer.bias.x", "accelerometer.bias.y", "accelerometer.bias.z")
    assert names[4] == "accelerometer.scale.y"
    assert names[8] == "accelerometer.nonorthogonality.phi3"
    assert names[14] == "gyro.bias.z"
    assert names[23] == "gyro.nonorthogonality.phi6"
    d = still_dict(
        accelerometer={"bias_m_s2": [1.0, 2.0, 3.0], "scale": [4.0, 5.0, 6.0], "nonorthogonality_arcmin": [60.0] * 6},
        gyro={"bias_deg_h": [3600.0, 0.0, 0.0], "scale": [0.1, 0.2, 0.3], "nonorthogonality_arcmin": [0.0] * 5 + [1.0]},
    )
    p = sins.Scenario.from_dict(d).sensor_parameters()
    assert p.shape == (24,) and p.dtype == np.float64
    np.testing.assert_allclose(p[:6], [1, 2, 3, 4, 5, 6])
    np.testing.assert_allclose(p[6:12], math.pi / 180.0)
    np.testing.assert_allclose(p[12], math.pi / 180.0)
    np.testing.assert_allclose(p[15:18], [0.1, 0.2, 0.3])
    np.testing.assert_allclose(p[23], ARCMIN)


# --- outputs -----------------------------------------------------------------------------------------


def test_to_csv_writes_the_contract_header(tmp_path: Path, flight_scenario: sins.Scenario) -> None:
    result = sins.run(flight_scenario)
    result.to_csv(tmp_path / "errors.csv")
    with open(tmp_path / "errors.csv", newline="") as f:
        rows = list(csv.reader(f))
    header = "t,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z,x,y,z,vx,vy,vz,psi,theta,gamma"
    assert ",".join(rows[0]) == header
    assert ",".join(sins.CSV_HEADER) == header
    values = np.array(rows[1:], dtype=float)
    assert values.shape == (61, 22)
    np.testing.assert_array_equal(values[:, 0], result.t)
    np.testing.assert_array_equal(values[:, 1:4], result.dr)
    np.testing.assert_array_equal(values[:, 19:22], result.angles)


def test_to_pandas_has_the_csv_columns(flight_scenario: sins.Scenario) -> None:
    pd = pytest.importorskip("pandas")
    result = sins.run(flight_scenario)
    frame = result.to_pandas()
    assert isinstance(frame, pd.DataFrame)
    assert list(frame.columns) == list(sins.CSV_HEADER)
    np.testing.assert_array_equal(frame["dvx"].to_numpy(), result.dv[:, 0])
    np.testing.assert_array_equal(frame["gamma"].to_numpy(), result.angles[:, 2])


def test_to_pandas_without_pandas_says_so(flight_scenario: sins.Scenario, monkeypatch: pytest.MonkeyPatch) -> None:
    result = sins.run(flight_scenario)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match="pip install pandas"):
        result.to_pandas()


def test_article_example_and_comparison() -> None:
    s = sins.article_example()
    assert isinstance(s, sins.Scenario)
    assert s.duration_s > 0
    figures = sins.article_comparison(sins.run(s))
    assert [f["name"] for f in figures][:2] == ["max |dVx|", "max |dx|"]
    for f in figures:
        assert set(f) == {"name", "unit", "article", "computed", "ratio"}
        assert f["ratio"] == pytest.approx(f["computed"] / f["article"])


def test_run_releases_the_interpreter() -> None:
    # 200 000 steps: long enough for a Python thread to count while the run integrates.
    d = still_dict(duration_s=200.0, step_s=0.001, output_every=1000, accel_m_s2=(1.0, 0.0, 0.0))
    s = sins.Scenario.from_dict(d)
    assert counts_during(lambda: sins.run(s)) > 1000


# --- bad input: SinsError naming the field -------------------------------------------------------------


def _bad(d: dict[str, Any], match: str, *, method: Any = "linear") -> None:
    with pytest.raises(sins.SinsError, match=match):
        sins.run(sins.Scenario.from_dict(d), method=method)


def test_sins_error_is_a_value_error() -> None:
    assert issubclass(sins.SinsError, ValueError)


def test_unknown_keys_are_named() -> None:
    _bad(dict(still_dict(), duration_sec=1.0), "duration_sec")
    _bad(dict(still_dict(), gravity={"mu": 1.0}), r"unknown field `mu`")
    d = still_dict()
    d["flight"]["segment"][0]["rate_deg_h"] = [0.0, 0.0, 0.0]
    _bad(d, r"flight\.segment\[0\].*rate_deg_h")


def test_wrong_types_and_lengths_are_named() -> None:
    _bad(still_dict(duration_s="long"), "duration_s")
    _bad(still_dict(accelerometer={"bias_m_s2": [0.1, 0.2]}), r"accelerometer\.bias_m_s2")
    _bad(still_dict(initial={"position_m": [0.0, {1}, 0.0]}), r"initial\.position_m\[1\]")
    _bad({"step_s": 0.01, "flight": {"segment": []}}, "duration_s")


def test_bad_values_are_named() -> None:
    _bad(still_dict(step_s=0.0), r"step_s = 0(\.0)? is invalid")
    _bad(still_dict(step_s=-0.01), "step_s")
    _bad(still_dict(step_s=math.nan), r"step_s is not finite")
    d = still_dict()
    d["duration_s"] = 5.0
    _bad(d, r"duration_s = 5(\.0)? s runs past the end of the flight")
    _bad(still_dict(gyro={"scale": [0.0, math.inf, 0.0]}), r"gyro\.scale\[1\] is not finite")
    _bad(still_dict(initial={"attitude_deg": [0.0, math.nan, 0.0]}), r"initial\.attitude_deg\[1\]")
    d = still_dict()
    d["flight"]["segment"][0]["duration_s"] = -1.0
    _bad(d, r"flight\.segment\[0\]\.duration_s")


def test_bad_method_is_named(still: dict[str, Any]) -> None:
    _bad(still, r"method = \"exact\" is invalid", method="exact")


def test_bad_flight_arrays_are_named() -> None:
    t = np.linspace(0.0, 2.0, 5)
    good = {"t_s": t, "accel_m_s2": np.zeros((5, 3)), "rate_rad_s": np.zeros((5, 3))}

    def flight(**arrays: Any) -> dict[str, Any]:
        return dict(still_dict(), flight=dict(good, **arrays))

    nan = np.zeros((5, 3))
    nan[2, 1] = np.nan
    _bad(flight(accel_m_s2=nan), r"flight\.accel_m_s2\[2\]\[1\] is not finite")
    _bad(flight(t_s=np.array([0.0, 0.5, 0.5, 1.0, 2.0])), "not strictly increasing at index 2")
    with pytest.raises(sins.SinsError, match=r"flight\.accel_m_s2 has shape \(5, 2\); expected \(N, 3\)"):
        sins.Scenario.from_dict(flight(accel_m_s2=np.zeros((5, 2))))
    with pytest.raises(sins.SinsError, match=r"flight\.t_s has shape \(5, 1\); expected \(N,\)"):
        sins.Scenario.from_dict(flight(t_s=t[:, None]))
    with pytest.raises(sins.SinsError, match=r"flight\.rate_rad_s must be an array of numbers.*dtype"):
        sins.Scenario.from_dict(flight(rate_rad_s=np.full((5, 3), "x")))
    with pytest.raises(sins.SinsError, match=r"flight\.rate_rad_s must be an array of numbers"):
        sins.Scenario.from_dict(flight(rate_rad_s=[[0, 0, 0], [0, 0]]))
    _bad(flight(rate_rad_s=np.zeros((4, 3))), r"flight\.rate_rad_s has length 4, expected 5")
    _bad(dict(still_dict(), flight={"t_s": t, "accel_m_s2": np.zeros((5, 3))}), "rate_rad_s")


def test_scenario_argument_of_the_wrong_type_is_refused() -> None:
    with pytest.raises(TypeError, match="scenario must be a sins.Scenario or a dict, not int"):
        sins.run(42)  # type: ignore[arg-type]


def test_missing_toml_file_and_bad_toml_are_sins_errors(tmp_path: Path) -> None:
    with pytest.raises(sins.SinsError, match="nope.toml"):
        sins.Scenario.from_toml(tmp_path / "nope.toml")
    with pytest.raises(sins.SinsError, match="line 2"):
        sins.Scenario.from_toml_str("duration_s = 1.0\nstep_s = = 0.1\n")
