"""Hostile input at the Python boundary (issue 5, items 3-5), with hypothesis.

Every call either returns a correct result or raises `sins.SinsError` naming the field, the row or
the time; it never crashes the interpreter and never raises another exception type for bad data.
"Correct" is checked against independent facts only:

- a flight or a parameter array given in another dtype or memory layout gives, bit for bit, the
  result of the same values given as a float64 C-contiguous array;
- a batch row equals the single run with the same sensor errors;
- a successful result holds finite numbers only;
- a message names the key, the array element or the row that was wrong.

Scenarios are small (one or two seconds, step 0.05 s) so that each example takes milliseconds.
Defects this file found are regression tests at the end of the file (each says what it was);
an open one would be an `xfail(strict=True)` test with a minimal reproducer.
"""

from __future__ import annotations

import _thread
import functools
import math
import os
import re
import signal
import subprocess
import sys
import textwrap
import threading
import time
import warnings
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import sins

RESULT_ATTRS = ("t", "dr", "dv", "dangles", "phi", "r", "v", "angles", "accel", "rate")
BATCH_ERRORS = ("dr", "dv", "dangles", "phi")
BATCH_NOMINAL = ("r", "v", "angles", "accel", "rate")
FLIGHT_FIELDS = ("t_s", "accel_m_s2", "rate_rad_s")
NAMES = sins.PARAMETER_NAMES
STEP = 0.05


#: `SINS_HYPOTHESIS_SCALE=20 pytest ...` runs 20 times the examples (a longer hunt; default 1).
EXAMPLE_SCALE = float(os.environ.get("SINS_HYPOTHESIS_SCALE", "1"))


def hypothesis_settings(examples: int) -> settings:
    """Few examples, no deadline (a first call may compile caches), no example database on disk."""
    return settings(
        max_examples=max(1, int(examples * EXAMPLE_SCALE)),
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.filter_too_much],
    )


# --- outcomes and comparisons ---------------------------------------------------------------------


def outcome(call: Callable[[], Any]) -> tuple[str, Any]:
    """("ok", value) or ("error", message) of a SinsError; any other exception propagates (a bug).
    A SinsWarning (a pass near pitch 90 deg, errors beyond the linear model) is part of an "ok"
    outcome: its text is in the result's warnings."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sins.SinsWarning)
            return "ok", call()
    except sins.SinsError as e:
        return "error", str(e)


def run_dict(d: dict[str, Any], method: Any = "linear") -> tuple[str, Any]:
    """`from_dict` then `run`, as an outcome."""
    return outcome(lambda: sins.run(sins.Scenario.from_dict(d), method=method))


def bits(a: Any) -> np.ndarray:
    """The array's float64 values as integers, every NaN as one pattern: equal bits, not merely
    equal values (-0.0 != 0.0), while NaN equals NaN whatever its payload."""
    a = np.asarray(a)
    assert a.dtype == np.float64
    return np.where(np.isnan(a), np.uint64(0x7FF8000000000000), np.ascontiguousarray(a).view(np.uint64))


def assert_bit_equal(a: Any, b: Any, what: str) -> None:
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{what}: shape {a.shape} != {b.shape}"
    assert np.array_equal(bits(a), bits(b)), f"{what} differs"


def assert_same_result(a: sins.Result, b: sins.Result) -> None:
    for name in RESULT_ATTRS:
        assert_bit_equal(getattr(a, name), getattr(b, name), name)
    assert a.warnings == b.warnings


def assert_same_outcome(got: tuple[str, Any], reference: tuple[str, Any]) -> None:
    assert got[0] == reference[0], f"{got} vs reference {reference}"
    if got[0] == "error":
        assert got[1] == reference[1]
    else:
        assert_same_result(got[1], reference[1])


def assert_finite_result(result: sins.Result) -> None:
    for name in RESULT_ATTRS:
        a = getattr(result, name)
        assert a.dtype == np.float64, name
        bad = np.argwhere(~np.isfinite(a))
        assert bad.size == 0, f"{name} is not finite at {bad[:3].tolist()} (t = {result.t[bad[0][0]]} s)"
    assert all(isinstance(w, str) for w in result.warnings)


def assert_same_batch(a: sins.BatchResult, b: sins.BatchResult) -> None:
    for name in BATCH_ERRORS + BATCH_NOMINAL + ("t", "params"):
        assert_bit_equal(getattr(a, name), getattr(b, name), name)
    np.testing.assert_array_equal(a.ok, b.ok)
    assert a.errors == b.errors
    assert a.warnings == b.warnings


# --- inline flight arrays: values, dtypes and layouts ----------------------------------------------

FLOAT_DTYPES = ("float64", "float32", "float16", "longdouble", ">f8", ">f4")
INT_DTYPES = ("int64", "int32", "int16", "int8", "uint8", "uint16", "uint64", ">i4")
GOOD_DTYPES = FLOAT_DTYPES + INT_DTYPES
BAD_DTYPES = (
    "bool",
    "complex128",
    "complex64",
    "object",
    "U8",
    "S8",
    "datetime64[s]",
    "timedelta64[ms]",
    [("a", "f8")],
)
LAYOUTS_1D = ("c", "strided", "negative", "readonly", "list", "tuple", "memoryview")
LAYOUTS_2D = LAYOUTS_1D + ("fortran", "columns", "negative_columns", "broadcast")


def is_int(dtype: Any) -> bool:
    return np.dtype(dtype).kind in "iu"


def junk_for(dtype: Any) -> Any:
    """What fills the memory around a strided view: NaN for floats (so that reading it would raise
    or show), an unlikely number for integers."""
    return np.nan if np.dtype(dtype).kind == "f" else 99


def lay_out(values: np.ndarray, layout: str) -> Any:
    """The same values (already in their dtype) in another memory layout or container."""
    junk = junk_for(values.dtype)
    if layout == "c":
        return np.ascontiguousarray(values)
    if layout == "fortran":
        return np.asfortranarray(values)
    if layout == "strided":  # every other row of a larger buffer, the rest junk
        big = np.full((2 * len(values), *values.shape[1:]), junk, dtype=values.dtype)
        big[::2] = values
        return big[::2]
    if layout == "negative":  # rows in reverse memory order
        return np.ascontiguousarray(values[::-1])[::-1]
    if layout == "columns":  # every other column of a wider buffer
        big = np.full((len(values), 2 * values.shape[1] + 1), junk, dtype=values.dtype)
        big[:, 1::2] = values
        return big[:, 1::2]
    if layout == "negative_columns":  # both strides negative
        return np.ascontiguousarray(values[::-1, ::-1])[::-1, ::-1]
    if layout == "readonly":
        a = values.copy()
        a.flags.writeable = False
        return a
    if layout == "broadcast":  # zero row stride: only used for constant rows
        assert (values == values[:1]).all()
        return np.broadcast_to(values[0], values.shape)
    if layout == "list":
        return values.tolist()
    if layout == "tuple":
        return tuple(tuple(row) for row in values.tolist()) if values.ndim == 2 else tuple(values.tolist())
    if layout == "memoryview":
        return memoryview(np.ascontiguousarray(values))  # type: ignore[arg-type]
    raise AssertionError(layout)


@st.composite
def flight_values(draw: Any, int_valued: bool) -> dict[str, np.ndarray]:
    """Inline flight arrays as float64, exactly representable in every dtype of GOOD_DTYPES (integer
    valued when `int_valued`, else multiples of 1/4, 1/8 and 1/64 small enough for float16), with
    times strictly increasing, non-negative (for unsigned dtypes) and rates of at most 2 rad/s."""
    n = draw(st.integers(2, 7))
    steps = draw(st.lists(st.integers(1, 3), min_size=n - 1, max_size=n - 1))
    start = draw(st.integers(0, 5))
    t_int = np.cumsum([start, *steps]).astype(np.float64)
    const = draw(st.booleans())  # constant rows (so that a broadcast view can carry them)
    rows = 1 if const else n
    if int_valued:
        t = t_int
        accel = np.array(draw(st.lists(st.integers(0, 20), min_size=3 * rows, max_size=3 * rows)), float)
        rate = np.array(draw(st.lists(st.integers(0, 2), min_size=3 * rows, max_size=3 * rows)), float)
    else:
        t = t_int / 4
        accel = np.array(draw(st.lists(st.integers(-160, 160), min_size=3 * rows, max_size=3 * rows))) / 8
        rate = np.array(draw(st.lists(st.integers(-128, 128), min_size=3 * rows, max_size=3 * rows))) / 64
    accel = np.broadcast_to(accel.reshape(rows, 3), (n, 3)).copy()
    rate = np.broadcast_to(rate.reshape(rows, 3), (n, 3)).copy()
    return {"t_s": t, "accel_m_s2": accel, "rate_rad_s": rate, "const": np.array(const)}


def flight_scenario_dict(arrays: dict[str, Any], duration_s: float, output_every: int = 1) -> dict[str, Any]:
    """A small scenario around inline flight arrays: gravity on, an attitude, the article's sensors."""
    return {
        "duration_s": duration_s,
        "step_s": STEP,
        "output_every": output_every,
        "initial": {"attitude_deg": [10.0, 20.0, 30.0], "velocity_m_s": [50.0, 10.0, 0.0]},
        "flight": dict(arrays),
        "accelerometer": {"bias_m_s2": [0.01] * 3, "scale": [0.01] * 3, "nonorthogonality_arcmin": [1.0] * 6},
        "gyro": {"bias_deg_h": [1.0] * 3, "scale": [0.01] * 3, "nonorthogonality_arcmin": [1.0] * 6},
    }


def duration_of(t: np.ndarray) -> float:
    """At most 1.5 s of the flight's span (a whole number of steps or not)."""
    return float(min(t[-1] - t[0], 1.5))


@hypothesis_settings(200)
@given(data=st.data(), method=st.sampled_from(["linear", "nonlinear"]), output_every=st.integers(1, 4))
def test_flight_arrays_in_any_dtype_and_layout_give_the_float64_result(
    data: Any, method: Any, output_every: int
) -> None:
    dtypes = {f: data.draw(st.sampled_from(GOOD_DTYPES), label=f"dtype {f}") for f in FLIGHT_FIELDS}
    values = data.draw(flight_values(any(is_int(d) for d in dtypes.values())), label="values")
    const = bool(values.pop("const"))
    layouts = {}
    for f in FLIGHT_FIELDS:
        choices = LAYOUTS_1D if f == "t_s" else LAYOUTS_2D if const else LAYOUTS_2D[:-1]
        layouts[f] = data.draw(st.sampled_from(choices), label=f"layout {f}")
    duration = duration_of(values["t_s"])
    reference = run_dict(flight_scenario_dict(values, duration, output_every), method)
    assert reference[0] == "ok", reference  # a valid, gentle flight
    assert_finite_result(reference[1])
    variant = {f: lay_out(values[f].astype(dtypes[f]), layouts[f]) for f in FLIGHT_FIELDS}
    before = {f: np.array(variant[f], dtype=np.float64) for f in FLIGHT_FIELDS}
    got = run_dict(flight_scenario_dict(variant, duration, output_every), method)
    assert_same_outcome(got, reference)
    for f in FLIGHT_FIELDS:  # the caller's arrays are read, never written
        assert_bit_equal(np.array(variant[f], dtype=np.float64), before[f], f"caller's {f}")


def bad_array(draw: Any, field: str, n: int) -> tuple[Any, str]:
    """A wrong value for one flight array of N samples, and what the message must contain."""
    width = () if field == "t_s" else (3,)
    kind = draw(st.sampled_from(["dtype", "ndim", "width", "ragged", "not an array"]))
    name = f"flight.{field}"
    if kind == "dtype":
        dtype = draw(st.sampled_from(BAD_DTYPES))
        shape = (n, *width)
        source = np.arange(math.prod(shape)).reshape(shape) if np.dtype(dtype).kind in "mM" else np.zeros(shape)
        return source.astype(dtype), name
    if kind == "ndim":
        shapes = [(), (n, 3, 1), (1, n, 3), (n, 1)] if width else [(), (n, 1), (1, n), (n, 1, 1)]
        if width:
            shapes.append((n * 3,))
        return np.zeros(draw(st.sampled_from(shapes))), name
    if kind == "width":
        if not width:
            return np.zeros((n, draw(st.integers(0, 4)))), name
        return np.zeros((n, draw(st.sampled_from([0, 1, 2, 4, 6])))), name
    if kind == "ragged":  # one row of another length (numpy cannot make an array of it)
        rows: list[Any] = [[0.0, 0.0, 0.0] for _ in range(n)] if width else [0.0] * n
        rows[draw(st.integers(0, n - 1))] = [0.0, 0.0] if width else [0.0, 1.0]
        return rows, name
    return draw(st.sampled_from([{"a": 1.0}, "0,1,2", b"abc", {1.0, 2.0}, object(), 1 + 2j])), name


@hypothesis_settings(150)
@given(data=st.data())
def test_flight_arrays_of_a_wrong_dtype_or_shape_raise_naming_the_array(data: Any) -> None:
    n = data.draw(st.integers(2, 6))
    t = np.arange(n, dtype=float) * 0.25
    arrays: dict[str, Any] = {"t_s": t, "accel_m_s2": np.ones((n, 3)), "rate_rad_s": np.zeros((n, 3))}
    field = data.draw(st.sampled_from(FLIGHT_FIELDS))
    arrays[field], must_name = bad_array(data.draw, field, n)
    got = run_dict(flight_scenario_dict(arrays, 0.25))
    assert got[0] == "error"
    assert must_name in got[1], got[1]


@hypothesis_settings(40)
@given(
    n=st.integers(0, 1),
    field=st.sampled_from(["accel_m_s2", "rate_rad_s"]),
    extra=st.sampled_from([-2, -1, 1, 3]),
)
def test_too_few_samples_or_unequal_lengths_raise(n: int, field: str, extra: int) -> None:
    # Fewer than two samples: named as the flight's samples.
    short = {"t_s": np.zeros(n), "accel_m_s2": np.zeros((n, 3)), "rate_rad_s": np.zeros((n, 3))}
    got = run_dict(flight_scenario_dict(short, 0.25))
    assert got[0] == "error" and "flight" in got[1] and "sample" in got[1], got
    # One array of another length than t_s: named.
    m = 4
    arrays = {"t_s": np.arange(m) * 0.25, "accel_m_s2": np.ones((m, 3)), "rate_rad_s": np.zeros((m, 3))}
    arrays[field] = np.zeros((max(m + extra, 0), 3))
    got = run_dict(flight_scenario_dict(arrays, 0.25))
    assert got[0] == "error" and f"flight.{field}" in got[1], got


NON_FINITE = st.sampled_from([math.nan, math.inf, -math.inf, -math.nan])


@hypothesis_settings(150)
@given(data=st.data(), values=flight_values(False))
def test_nan_and_inf_anywhere_in_the_flight_arrays_raise_naming_the_element(
    data: Any, values: dict[str, np.ndarray]
) -> None:
    values.pop("const")
    n = len(values["t_s"])
    duration = duration_of(values["t_s"])
    places = data.draw(
        st.lists(
            st.tuples(st.sampled_from(FLIGHT_FIELDS), st.integers(0, n - 1), st.integers(0, 2), NON_FINITE),
            min_size=1,
            max_size=3,
        ),
        label="non-finite places",
    )
    names = set()
    for field, row, col, value in places:
        if field == "t_s":
            values[field][row] = value
            names.add(f"flight.t_s[{row}]")
        else:
            values[field][row, col] = value
            names.add(f"flight.{field}[{row}][{col}]")
    variant = {}
    for f in FLIGHT_FIELDS:
        dtype = data.draw(st.sampled_from(["float64", "float32", "float16", ">f8"]), label=f"dtype {f}")
        layouts = LAYOUTS_1D if f == "t_s" else LAYOUTS_2D[:-1]
        variant[f] = lay_out(values[f].astype(dtype), data.draw(st.sampled_from(layouts), label=f"layout {f}"))
    d = flight_scenario_dict(variant, duration)
    for got in (
        run_dict(d, data.draw(st.sampled_from(["linear", "nonlinear"]))),
        outcome(lambda: sins.Scenario.from_dict(d).validate()),
        outcome(lambda: sins.run_batch(d, np.zeros((2, 24)))),
    ):
        assert got[0] == "error", got
        message = got[1]
        assert "not finite" in message, message
        assert any(name in message for name in names), f"{message!r} names none of {sorted(names)}"


# --- run_batch parameters: values, dtypes and layouts -----------------------------------------------

#: A batch scenario: gravity on, a turn, initial errors (kept by every row); 1 s at 0.05 s.
BATCH_SCENARIO: dict[str, Any] = {
    "duration_s": 1.0,
    "step_s": STEP,
    "output_every": 2,
    "initial": {"attitude_deg": [10.0, 60.0, 5.0], "velocity_m_s": [100.0, 150.0, 0.0]},
    "initial_errors": {"position_m": [1.0, -2.0, 0.5], "attitude_deg": [0.01, -0.02, 0.03]},
    "flight": {"segment": [{"duration_s": 1.0, "accel_m_s2": [25.0, 1.0, -0.5], "rate_deg_s": [2.0, -1.0, -3.0]}]},
}
PARAM_LAYOUTS = ("c", "fortran", "strided", "negative", "columns", "negative_columns", "readonly", "list", "tuple")


@st.composite
def param_rows(draw: Any, int_valued: bool) -> np.ndarray:
    """(N, 24) sensor errors in SI, exactly representable in every dtype of GOOD_DTYPES (float16
    included: small integers times powers of two)."""
    n = draw(st.integers(0, 5))
    if int_valued:
        cells = st.integers(0, 1)  # unsigned dtypes too; 1 rad/s or 100 % is hostile but legal
        return np.array(draw(st.lists(cells, min_size=24 * n, max_size=24 * n)), dtype=float).reshape(n, 24)
    # bias, scale, non-orthogonality; accelerometer then gyro
    scales = np.repeat([2.0**-10, 2.0**-12, 2.0**-16, 2.0**-20, 2.0**-12, 2.0**-16], [3, 3, 6, 3, 3, 6])
    k = np.array(draw(st.lists(st.integers(-64, 64), min_size=24 * n, max_size=24 * n)), dtype=float).reshape(n, 24)
    return k * scales


@hypothesis_settings(150)
@given(data=st.data(), method=st.sampled_from(["linear", "nonlinear"]), final_only=st.booleans())
def test_params_in_any_dtype_and_layout_give_the_float64_batch(data: Any, method: Any, final_only: bool) -> None:
    dtype = data.draw(st.sampled_from(GOOD_DTYPES), label="dtype")
    params = data.draw(param_rows(is_int(dtype)), label="params")
    nonfinite_rows: dict[int, set[int]] = {}
    if np.dtype(dtype).kind == "f" and len(params):
        for row, col, value in data.draw(
            st.lists(st.tuples(st.integers(0, len(params) - 1), st.integers(0, 23), NON_FINITE), max_size=3),
            label="non-finite cells",
        ):
            params[row, col] = value
            nonfinite_rows.setdefault(row, set()).add(col)
    # An empty list has no width: (0,) is refused (tested in test_an_empty_batch_in_any_layout_is_empty).
    layouts = PARAM_LAYOUTS if len(params) else tuple(x for x in PARAM_LAYOUTS if x not in ("list", "tuple"))
    layout = data.draw(st.sampled_from(layouts), label="layout")
    kwargs: dict[str, Any] = {"method": method, "final_only": final_only, "on_error": "report"}
    reference = sins.run_batch(BATCH_SCENARIO, np.ascontiguousarray(params, dtype=np.float64), **kwargs)
    given_params = lay_out(params.astype(dtype), layout)
    before = np.array(given_params, dtype=np.float64)
    got = sins.run_batch(BATCH_SCENARIO, given_params, **kwargs)
    assert_same_batch(got, reference)
    assert_bit_equal(np.array(given_params, dtype=np.float64), before, "the caller's params")
    # The rows with a non-finite entry, and only those, are reported, naming one of their entries.
    failed = {row: message for row, message in reference.errors}
    assert set(failed) == set(nonfinite_rows)
    np.testing.assert_array_equal(reference.ok, [i not in nonfinite_rows for i in range(len(params))])
    for row, cols in nonfinite_rows.items():
        assert any(f"{NAMES[c]} (column {c}) is not finite" in failed[row] for c in cols), failed[row]
        assert np.isnan(reference.dr[row]).all()
    for name in BATCH_ERRORS + BATCH_NOMINAL:
        assert np.isfinite(getattr(reference, name)[reference.ok]).all(), name
    # on_error="raise" names the first bad row, in any layout.
    if nonfinite_rows:
        with pytest.raises(sins.SinsError, match=rf"^params row {min(nonfinite_rows)}: "):
            sins.run_batch(BATCH_SCENARIO, lay_out(params.astype(dtype), layout), method=method)


@hypothesis_settings(40)
@given(data=st.data())
def test_params_broadcast_rows_give_the_copied_batch(data: Any) -> None:
    row = data.draw(param_rows(False).filter(lambda p: len(p) > 0))[0]
    n = data.draw(st.integers(1, 6))
    view = np.broadcast_to(row, (n, 24))  # zero row stride, read-only
    assert view.strides[0] == 0
    assert_same_batch(sins.run_batch(BATCH_SCENARIO, view), sins.run_batch(BATCH_SCENARIO, np.tile(row, (n, 1))))


@hypothesis_settings(100)
@given(data=st.data())
def test_params_of_a_wrong_dtype_shape_or_type_raise_naming_params(data: Any) -> None:
    kind = data.draw(st.sampled_from(["dtype", "shape", "other", "type"]))
    if kind == "dtype":
        dtype = data.draw(st.sampled_from(BAD_DTYPES))
        source = np.arange(48).reshape(2, 24) if np.dtype(dtype).kind in "mM" else np.zeros((2, 24))
        params: Any = source.astype(dtype)
    elif kind == "shape":
        shape = data.draw(
            st.sampled_from([(), (24,), (0,), (3, 0), (3, 23), (3, 25), (2, 3, 24), (24, 3), (1, 1, 1, 24)])
        )
        params = np.zeros(shape)
    elif kind == "other":
        params = data.draw(st.sampled_from([[[0.0] * 24, [0.0] * 23], [[None] * 24]]))
    else:
        # No array at all: a wrong type (issue 17).
        params = data.draw(st.sampled_from([None, "0" * 24, {"a": 1}, 5, 2.5]))
        with pytest.raises(TypeError, match="^params must be an"):
            sins.run_batch(BATCH_SCENARIO, params)
        return
    got = outcome(lambda: sins.run_batch(BATCH_SCENARIO, params))
    assert got[0] == "error", got
    assert got[1].startswith("params "), got[1]


def test_an_empty_batch_in_any_layout_is_empty() -> None:
    empties: list[Any] = [np.zeros((0, 24)), np.zeros((0, 24), dtype=np.int8), np.zeros((0, 48))[:, ::2], []]
    for params in empties:
        if isinstance(params, list):
            with pytest.raises(sins.SinsError, match=r"params has shape \(0,\)"):
                sins.run_batch(BATCH_SCENARIO, params)
            continue
        batch = sins.run_batch(BATCH_SCENARIO, params)
        assert len(batch) == 0
        assert batch.dr.shape[0] == 0 and batch.ok.shape == (0,) and batch.errors == []


# --- arbitrary dicts merged into a valid scenario ----------------------------------------------------

#: The keys of each section of the scenario file (README / sins_core::scenario), by section path.
KNOWN_KEYS: dict[str, tuple[str, ...]] = {
    "": (
        "duration_s",
        "step_s",
        "output_every",
        "attitude_extraction",
        "gravity",
        "launch",
        "initial",
        "flight",
        "initial_errors",
        "accelerometer",
        "gyro",
        "uncertainty",
    ),
    "gravity": ("mu_m3_s2", "earth_center_m", "model", "polar_axis"),
    "launch": ("latitude_deg", "longitude_deg", "height_m", "azimuth_deg"),
    "initial": ("position_m", "velocity_m_s", "attitude_deg", "dcm"),
    "flight": ("csv", "segment", "t_s", "accel_m_s2", "rate_rad_s"),
    "flight.segment[0]": ("duration_s", "hold", "accel_m_s2", "rate_deg_s", "rate_rad_s"),
    "initial_errors": ("position_m", "velocity_m_s", "attitude_deg", "rotation_rad"),
    "accelerometer": ("bias_m_s2", "scale", "nonorthogonality_arcmin"),
    "gyro": ("bias_deg_h", "scale", "nonorthogonality_arcmin"),
}


def valid_dict() -> dict[str, Any]:
    return {
        "duration_s": 1.0,
        "step_s": STEP,
        "initial": {"attitude_deg": [10.0, 20.0, 30.0], "velocity_m_s": [100.0, 0.0, 0.0]},
        "gravity": {"mu_m3_s2": 3.986e14},
        "flight": {"segment": [{"duration_s": 1.0, "accel_m_s2": [10.0, 1.0, 0.0], "rate_deg_s": [1.0, 2.0, 3.0]}]},
        "initial_errors": {"position_m": [1.0, 0.0, 0.0]},
        "accelerometer": {"bias_m_s2": [0.01] * 3, "scale": [0.01] * 3, "nonorthogonality_arcmin": [1.0] * 6},
        "gyro": {"bias_deg_h": [1.0] * 3, "scale": [0.01] * 3, "nonorthogonality_arcmin": [1.0] * 6},
    }


def section_of(d: dict[str, Any], path: str) -> dict[str, Any]:
    if path == "":
        return d
    if path == "flight.segment[0]":
        return d["flight"]["segment"][0]
    if path == "launch":
        # Not in valid_dict (its runs stay in the plain frame): added when a key of it is drawn.
        return d.setdefault("launch", {"latitude_deg": 45.0, "longitude_deg": 10.0, "azimuth_deg": 30.0})
    return d[path]


SCALARS = (
    st.none()
    | st.booleans()
    | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.sampled_from([0.0, -0.0, 1e-320, 1e308, -1e308, 0.05, 1.0, 1e-9, 1e9])
    | st.text(max_size=8)
)
VALUES = st.recursive(
    SCALARS,
    lambda inner: st.lists(inner, max_size=6) | st.dictionaries(st.text(max_size=6), inner, max_size=4),
    max_leaves=12,
)
#: Values that often have the right type and shape, to get past the parser into the checks.
NEAR_VALID = st.lists(
    st.floats(allow_nan=True, allow_infinity=True) | st.integers(-3, 3), min_size=3, max_size=3
) | st.lists(st.floats(-1e3, 1e3), min_size=6, max_size=6)

#: Runs longer than this many steps are only validated, not integrated (a fuzzed step_s = 1e-9
#: would otherwise legitimately take hours).
MAX_TEST_STEPS = 20_000


def run_bounded(s: sins.Scenario, method: Any) -> tuple[str, Any]:
    steps = s.duration_s / s.step_s if s.step_s > 0 and math.isfinite(s.duration_s / s.step_s) else 0.0
    if steps > MAX_TEST_STEPS:
        return outcome(s.validate)
    return outcome(lambda: sins.run(s, method=method))


@hypothesis_settings(600)
@given(
    section=st.sampled_from(sorted(KNOWN_KEYS)),
    data=st.data(),
    method=st.sampled_from(["linear", "nonlinear"]),
)
def test_arbitrary_keys_and_values_give_sins_error_naming_the_key_or_a_finite_run(
    section: str, data: Any, method: Any
) -> None:
    known = KNOWN_KEYS[section]
    key = data.draw(st.sampled_from(known) | st.text(max_size=10), label="key")
    value = data.draw(VALUES | NEAR_VALID if key in known else VALUES, label="value")
    d = valid_dict()
    section_of(d, section)[key] = value
    with np.errstate(all="ignore"):
        read = outcome(lambda: sins.Scenario.from_dict(d))
    event(f"from_dict: {read[0]}")
    if key not in known and value is not None:
        assert read[0] == "error", f"unknown key {key!r} accepted"
        assert key in read[1], f"{read[1]!r} does not name {key!r}"
        return
    if read[0] == "error":
        assert read[1], "an empty message"
        return
    got = run_bounded(read[1], method)
    event(f"run: {got[0]}" + (" (validated only)" if got[0] == "ok" and got[1] is None else ""))
    if got[0] == "ok" and isinstance(got[1], sins.Result):
        assert_finite_result(got[1])


@hypothesis_settings(100)
@given(
    path=st.sampled_from(sorted(KNOWN_KEYS)),
    key=st.text(min_size=1, max_size=12).filter(lambda k: k not in {k2 for ks in KNOWN_KEYS.values() for k2 in ks}),
)
def test_an_unknown_key_is_named_wherever_it_is(path: str, key: str) -> None:
    d = valid_dict()
    section_of(d, path)[key] = 1.0
    got = outcome(lambda: sins.Scenario.from_dict(d))
    assert got[0] == "error", f"unknown key {key!r} in {path or 'the top level'} accepted"
    assert key in got[1] and "unknown" in got[1], got[1]
    if path:
        assert path.split("[")[0] in got[1], got[1]


@hypothesis_settings(80)
@given(d=st.dictionaries(st.text(max_size=8), VALUES, max_size=6))
def test_a_scenario_made_only_of_random_keys_is_refused(d: dict[str, Any]) -> None:
    got = outcome(lambda: sins.Scenario.from_dict(d))
    # duration_s, step_s and flight are required; random values do not make a valid scenario.
    assert got[0] == "error"


# --- numbers: steps, durations, decimation, angles, magnitudes -----------------------------------

WEIRD = st.sampled_from([0.0, -0.0, -1.0, math.nan, math.inf, -math.inf, 1e-300, 5e-324, 1e300, -1e-9])


def magnitude(top: float) -> st.SearchStrategy[float]:
    """Signed magnitudes from subnormal to `top` (log-uniform), and zero."""
    return st.one_of(
        st.just(0.0),
        st.sampled_from([5e-324, 1e-320, 2.2e-308]),
        st.builds(lambda e, s: s * 10.0**e, st.floats(-300, math.log10(top)), st.sampled_from([1.0, -1.0])),
    )


@hypothesis_settings(400)
@given(
    step=st.one_of(st.floats(1e-3, 0.25), st.floats(1e-3, 0.25), st.floats(1e-3, 0.25), WEIRD),
    duration=st.one_of(st.floats(0.01, 3.0), st.floats(0.01, 3.0), st.floats(0.01, 3.0), WEIRD),
    output_every=st.integers(1, 10) | st.sampled_from([0, 2**40, 10**12]),
    attitude=st.tuples(
        st.floats(-1e300, 1e300) | st.floats(-720, 720),
        st.floats(-91, 91) | st.sampled_from([90.0, -90.0, 89.5, -89.999, 1e300]),
        st.floats(-1e300, 1e300) | st.floats(-720, 720),
    ),
    accel=st.tuples(magnitude(1e308), magnitude(1e308), magnitude(1e4)),
    gyro=st.tuples(magnitude(1e308), magnitude(1e308), magnitude(1e308)),
    velocity=magnitude(1e300),
    rate=magnitude(1e8),
    method=st.sampled_from(["linear", "nonlinear"]),
)
def test_any_numbers_give_sins_error_or_a_finite_result(
    step: float,
    duration: float,
    output_every: int,
    attitude: tuple[float, float, float],
    accel: tuple[float, float, float],
    gyro: tuple[float, float, float],
    velocity: float,
    rate: float,
    method: Any,
) -> None:
    segment = duration if math.isfinite(duration) and duration > 0 else 1.0
    d = {
        "duration_s": duration,
        "step_s": step,
        "output_every": output_every,
        "initial": {"attitude_deg": list(attitude), "velocity_m_s": [velocity, 10.0, 0.0]},
        "flight": {
            "segment": [{"duration_s": segment, "accel_m_s2": [20.0, -1.0, 0.5], "rate_deg_s": [3.0, -2.0, rate]}]
        },
        "accelerometer": {
            "bias_m_s2": [accel[0], -accel[0], accel[0]],
            "scale": [accel[1]] * 3,
            "nonorthogonality_arcmin": [accel[2]] * 6,
        },
        "gyro": {
            "bias_deg_h": [gyro[0], gyro[0], -gyro[0]],
            "scale": [gyro[1], -gyro[1], gyro[1]],
            "nonorthogonality_arcmin": [gyro[2]] * 6,
        },
    }
    s = sins.Scenario.from_dict(d)  # every number has the right type: reading succeeds
    got = run_bounded(s, method)
    event(f"run: {got[0]}" + (" (validated only)" if got[0] == "ok" and got[1] is None else ""))
    if got[0] == "error":
        assert got[1]
        return
    if got[1] is None:  # validated only
        return
    result = got[1]
    assert_finite_result(result)
    # Independent facts about the time grid: it starts at 0, ends at the duration, increases.
    assert result.t[0] == 0.0
    assert abs(result.t[-1] - duration) <= 1e-9 * duration
    assert (np.diff(result.t) > 0).all()
    if abs(abs(attitude[1]) - 90.0) < 0.999 and max(abs(attitude[0]), abs(attitude[2])) < 1e6:
        assert any("phi" in w for w in result.warnings), result.warnings


TIME_IN_MESSAGE = re.compile(r"t = ([-+0-9.eE]+) s")


def assert_names_a_time_of_the_run(message: str, duration: float) -> None:
    """The message names a time, and it lies within the run (after the start, by the end)."""
    found = TIME_IN_MESSAGE.search(message)
    assert found, f"{message!r} names no time"
    assert 0.0 < float(found.group(1)) <= duration * (1 + 1e-9), message


@hypothesis_settings(150)
@given(
    rate=magnitude(1e12),
    axis=st.integers(0, 2),
    step=st.floats(1e-3, 0.25),
    output_every=st.integers(1, 5),
    method=st.sampled_from(["linear", "nonlinear"]),
    batch=st.booleans(),
)
def test_a_step_far_too_large_for_the_body_rate_is_an_error_naming_the_time(
    rate: float, axis: int, step: float, output_every: int, method: Any, batch: bool
) -> None:
    # RK4 on the attitude equation is stable up to h |omega| = 2 sqrt(2); far beyond it the DCM
    # grows without bound. Either the run stays finite or it is an error naming the time.
    w = [0.0, 0.0, 0.0]
    w[axis] = rate
    d = {
        "duration_s": 1.0,
        "step_s": step,
        "output_every": output_every,
        "gravity": {"mu_m3_s2": 0.0},
        "flight": {"segment": [{"duration_s": 1.0, "accel_m_s2": [1.0, 0.0, 0.0], "rate_rad_s": w}]},
        "initial_errors": {"attitude_deg": [0.01, 0.0, 0.0]},
        "gyro": {"scale": [0.01, 0.01, 0.01]},
    }
    if batch:
        params = np.stack([sins.Scenario.from_dict(d).sensor_parameters()] * 2)
        got: tuple[str, Any] = outcome(lambda: sins.run_batch(d, params, method=method, on_error="report"))
        assert got[0] == "ok" or "t = " in got[1], got  # the nominal run itself may fail
        if got[0] == "ok":
            for _row, message in got[1].errors:
                assert_names_a_time_of_the_run(message, 1.0)
            for name in BATCH_ERRORS + BATCH_NOMINAL:
                assert np.isfinite(getattr(got[1], name)[got[1].ok]).all(), name
        else:
            assert_names_a_time_of_the_run(got[1], 1.0)
        return
    got = run_dict(d, method)
    event(f"run: {got[0]}")
    if got[0] == "error":
        assert_names_a_time_of_the_run(got[1], 1.0)
    else:
        assert_finite_result(got[1])


@hypothesis_settings(60)
@given(
    offset=st.floats(-0.99, 0.99),
    sign=st.sampled_from([1.0, -1.0]),
    yaw=st.floats(-180, 180),
    roll=st.floats(-180, 180),
    method=st.sampled_from(["linear", "nonlinear"]),
)
def test_a_start_within_1_deg_of_pitch_90_warns_and_points_to_phi(
    offset: float, sign: float, yaw: float, roll: float, method: Any
) -> None:
    d = valid_dict()
    d["initial"]["attitude_deg"] = [yaw, sign * 90.0 + offset, roll]
    with pytest.warns(sins.SinsWarning, match="within 1 deg of"):
        run = sins.run(d, method=method)
    for found in (run.warnings, sins.run_batch(d, np.zeros((1, 24))).warnings):
        near = [w for w in found if "90" in w]
        assert near, found
        assert any("phi" in w and "dpsi" in w and "dgamma" in w for w in near), near


@hypothesis_settings(40)
# The flight of valid_dict turns the pitch by up to about 4 deg in its 1 s, and a pass near
# pitch 90 deg anywhere warns: starts within 85 deg of level never come within 1 deg of it.
@given(pitch=st.floats(-85.0, 85.0), yaw=st.floats(-180, 180), roll=st.floats(-180, 180))
def test_a_start_away_from_pitch_90_does_not_warn(pitch: float, yaw: float, roll: float) -> None:
    d = valid_dict()
    d["initial"]["attitude_deg"] = [yaw, pitch, roll]
    assert sins.run(d).warnings == []


@hypothesis_settings(80)
@given(value=st.integers(-(2**70), 2**70) | st.floats(allow_nan=True, allow_infinity=True))
def test_setters_take_any_number_and_run_checks_it(value: Any) -> None:
    s = sins.Scenario.from_dict(valid_dict())
    for attr in ("step_s", "duration_s"):
        t = sins.Scenario.from_dict(valid_dict())
        setattr(t, attr, float(value))
        got = run_bounded(t, "linear")
        if got[0] == "ok" and got[1] is not None:
            assert_finite_result(got[1])
        else:
            assert got[0] == "ok" or got[1]
    if isinstance(value, int) and -(2**63) <= value < 2**63:
        got = outcome(lambda: setattr(s, "output_every", value))
        assert (got[0] == "ok") == (value >= 1), got
        if value < 1:
            assert "output_every" in got[1]


# --- batches keep their work -------------------------------------------------------------------------


@st.composite
def sensor_section(draw: Any) -> dict[str, Any]:
    """Sensor errors in the file's units: mostly around the article's table, some huge."""
    small = st.floats(-0.05, 0.05)
    huge = st.sampled_from([1e300, -1e300, 1e308, 1e150])
    return {
        "accelerometer": {
            "bias_m_s2": draw(st.lists(small | huge, min_size=3, max_size=3)),
            "scale": draw(st.lists(small | huge, min_size=3, max_size=3)),
            "nonorthogonality_arcmin": draw(st.lists(st.floats(-3, 3), min_size=6, max_size=6)),
        },
        "gyro": {
            "bias_deg_h": draw(st.lists(st.floats(-3, 3), min_size=3, max_size=3)),
            "scale": draw(st.lists(small, min_size=3, max_size=3)),
            "nonorthogonality_arcmin": draw(st.lists(st.floats(-3, 3), min_size=6, max_size=6)),
        },
    }


def as_columns(message: str) -> str:
    """A scenario's message about its sensor errors (``accelerometer.scale[2]``) as a batch row
    names them: by their ``PARAMETER_NAMES`` column (``accelerometer.scale.z (column 5)``)."""

    def column(m: re.Match[str]) -> str:
        c = (0 if m[1] == "accelerometer" else 12) + {"bias": 0, "scale": 3, "nonorthogonality": 6}[m[2]] + int(m[3])
        return f"{NAMES[c]} (column {c})"

    return re.sub(r"(accelerometer|gyro)\.(bias|scale|nonorthogonality)\[(\d)\]", column, message)


@hypothesis_settings(80)
@given(
    sensors=st.lists(sensor_section(), min_size=1, max_size=6),
    data=st.data(),
    method=st.sampled_from(["linear", "nonlinear"]),
    final_only=st.booleans(),
)
def test_report_keeps_the_good_rows_and_names_the_bad_ones(
    sensors: list[dict[str, Any]], data: Any, method: Any, final_only: bool
) -> None:
    scenarios = [sins.Scenario.from_dict({**BATCH_SCENARIO, **s}) for s in sensors]
    params = np.stack([s.sensor_parameters() for s in scenarios])
    singles = [outcome(functools.partial(sins.run, s, method=method)) for s in scenarios]
    # Some rows get a non-finite entry on top.
    nonfinite: dict[int, int] = {}
    for row in data.draw(st.sets(st.integers(0, len(params) - 1)), label="non-finite rows"):
        col = data.draw(st.integers(0, 23), label=f"column of row {row}")
        params[row, col] = data.draw(NON_FINITE)
        nonfinite[row] = col
    batch = sins.run_batch(BATCH_SCENARIO, params, method=method, on_error="report", final_only=final_only)
    failed = dict(batch.errors)
    assert [row for row, _ in batch.errors] == sorted(failed)  # by index, each once
    for i, single in enumerate(singles):
        if i in nonfinite:
            c = nonfinite[i]
            assert not batch.ok[i]
            assert f"{NAMES[c]} (column {c}) is not finite" in failed[i], failed[i]
        elif single[0] == "error":  # the same row run alone fails: reported with its reason
            assert not batch.ok[i]
            assert failed[i] == as_columns(single[1])
        else:
            assert batch.ok[i], failed.get(i)
            for name in BATCH_ERRORS:
                expected = getattr(single[1], name)
                if final_only and method == "linear":
                    # Superposed from the sensitivities: equal to rounding (README, the batch engine).
                    scale = np.abs(expected).max()
                    assert np.abs(getattr(batch, name)[i] - expected[-1]).max() <= 2e-12 * scale, f"{name} row {i}"
                else:
                    want = expected[-1] if final_only else expected
                    assert_bit_equal(getattr(batch, name)[i], want, f"{name} row {i}")
        if not batch.ok[i]:
            for name in BATCH_ERRORS:
                assert np.isnan(getattr(batch, name)[i]).all()
    np.testing.assert_array_equal(batch.ok, [i not in failed for i in range(len(params))])
    # With on_error="raise": the first row with a non-finite entry (those are checked before
    # anything runs), else the first row that failed in its run.
    if failed:
        first = min(nonfinite) if nonfinite else min(failed)
        with pytest.raises(sins.SinsError, match=rf"^params row {first}: "):
            sins.run_batch(BATCH_SCENARIO, params, method=method, final_only=final_only)


# --- Ctrl-C --------------------------------------------------------------------------------------

LONG_STILL: dict[str, Any] = {
    "duration_s": 10.0,
    "step_s": 0.01,
    "gravity": {"mu_m3_s2": 0.0},
    "flight": {"segment": [{"duration_s": 10.0, "accel_m_s2": [1.0, 0.0, 0.0]}]},
}


def seconds_per_row(scenario: dict[str, Any], rows: int, **batch: Any) -> float:
    started = time.perf_counter()
    sins.run_batch(scenario, np.zeros((rows, 24)), **{"final_only": True, **batch})
    return (time.perf_counter() - started) / rows


def interrupt_during(call: Callable[[], Any], after_s: float, how: str) -> tuple[float, float]:
    """Runs `call` in the main thread, interrupting it `after_s` later from a helper thread;
    returns (seconds from the interrupt to the KeyboardInterrupt, total seconds)."""
    assert threading.current_thread() is threading.main_thread()
    main_id = threading.main_thread().ident
    assert main_id is not None
    fired: list[float] = []
    running = threading.Event()

    def fire() -> None:
        time.sleep(after_s)
        if not running.is_set():
            return
        fired.append(time.perf_counter())
        if how == "pthread_kill":
            signal.pthread_kill(main_id, signal.SIGINT)
        else:
            _thread.interrupt_main()

    helper = threading.Thread(target=fire)
    started = time.perf_counter()
    running.set()
    helper.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
        raised = time.perf_counter()
    finally:
        running.clear()
        helper.join()
    assert fired, "the call ended before the interrupt"
    return raised - fired[0], raised - started


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
@pytest.mark.parametrize(("how", "method"), [("pthread_kill", "linear"), ("interrupt_main", "nonlinear")])
def test_a_long_batch_answers_ctrl_c_within_a_second(how: str, method: Any) -> None:
    # About 10 s of work, measured on this machine. Linear final values are superposed from the
    # sensitivities (microseconds a row): linear full histories integrate every row.
    scenario = {
        **LONG_STILL,
        "duration_s": 1000.0,
        "output_every": 100_000,
        "flight": {"segment": [{"duration_s": 1000.0, "accel_m_s2": [1.0, 0.0, 0.0]}]},
    }
    final_only = method == "nonlinear"
    rows = max(100, int(10.0 / seconds_per_row(scenario, 32, method=method, final_only=final_only)))
    params = np.zeros((rows, 24))
    latency, total = interrupt_during(
        lambda: sins.run_batch(scenario, params, method=method, final_only=final_only, on_error="report"), 0.5, how
    )
    assert latency < 1.0, f"KeyboardInterrupt {latency:.2f} s after the interrupt"
    assert total < 2.0
    # The module is usable afterwards (the worker pool is not left busy or poisoned).
    after = sins.run_batch(BATCH_SCENARIO, np.zeros((3, 24)))
    assert after.ok.all()


# --- memory --------------------------------------------------------------------------------------


def max_rss_bytes() -> int:
    import resource  # POSIX only

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # Linux: kB


def test_a_batch_too_large_for_memory_is_refused_before_allocating_and_final_only_runs() -> None:
    # 5e6 steps kept (T = 5e6 + 1 times) for 10^4 rows: 4 series x 3 x 8 bytes x N x T = 4.4 TiB.
    long = {**LONG_STILL, "duration_s": 5e4, "step_s": 0.01}
    long["flight"] = {"segment": [{"duration_s": 5e4, "accel_m_s2": [1.0, 0.0, 0.0]}]}
    n, times = 10_000, 5_000_001
    needed_gib = 4 * 3 * 8 * n * times / 2**30
    params = np.broadcast_to(np.zeros(24), (n, 24))  # no memory of its own
    rss = max_rss_bytes()
    started = time.perf_counter()
    with pytest.raises(sins.SinsError) as refused:
        sins.run_batch(long, params)
    assert time.perf_counter() - started < 1.0  # nothing was integrated
    assert max_rss_bytes() - rss < 200 * 2**20  # nothing large was allocated
    message = str(refused.value)
    assert f"{n} runs" in message and f"{times} output times" in message, message
    assert f"{needed_gib:.1f} GiB" in message, message
    assert "final_only=True" in message, message
    # The same N with final_only, for a small scenario: (N, 3) arrays equal to the single run's end.
    small = {**BATCH_SCENARIO, "output_every": 1}
    final = sins.run_batch(small, params, final_only=True)
    single = sins.run(small)
    assert final.final_only and final.ok.all() and final.errors == []
    assert final.t.shape == (1,) and final.t[0] == single.t[-1]
    for name in BATCH_ERRORS:
        stacked = getattr(final, name)
        assert stacked.shape == (n, 3), name
        # Each row has zero sensor errors; the scenario's initial errors are kept.
        assert (bits(stacked) == bits(getattr(single, name)[-1])).all(), name


# --- defects this file found, fixed since: regression tests -----------------------------------------


def in_a_subprocess(code: str) -> tuple[int, str]:
    """Runs `code` (which prints its outcome) in a fresh interpreter, so that a crash cannot take
    the test session down; returns (exit code, stdout and stderr)."""
    proc = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=60, check=False
    )
    return proc.returncode, proc.stdout + proc.stderr


@pytest.mark.parametrize(
    "build",
    [
        "x = {}; x['a'] = x; d['gyro'] = x",
        "x = []; x.append(x); d['gyro'] = {'scale': x}",
        "x = {}\nfor _ in range(200_000): x = {'a': x}\nd['gyro'] = x",
        "x = 1.0\nfor _ in range(200_000): x = [x]\nd['gyro'] = {'scale': x}",
    ],
    ids=["self-referential dict", "self-referential list", "dicts nested 200000 deep", "lists nested 200000 deep"],
)
def test_recursive_or_deeply_nested_dicts_are_refused_without_a_crash(build: str) -> None:
    # Found here: they overflowed the stack of from_dict's recursion (SIGSEGV).
    code, output = in_a_subprocess(
        "\n".join(
            [
                "import sins",
                'd = {"duration_s": 1.0, "step_s": 0.05, "flight": {"segment": [{"duration_s": 1.0}]}}',
                build,
                "try:",
                "    sins.Scenario.from_dict(d)",
                "    print('accepted')",
                "except sins.SinsError as e:",
                "    print('SinsError', str(e)[:100])",
            ]
        )
    )
    assert code == 0, f"exit code {code}: {output[-300:]}"
    assert "SinsError gyro" in output, output[-300:]


@pytest.mark.parametrize("where", ["dict value", "dict key", "toml text", "json text"])
def test_lone_surrogates_raise_sins_error(where: str) -> None:
    # Found here: a str holding '\ud800' (legal in Python, not UTF-8) raised UnicodeEncodeError.
    calls: dict[str, Callable[[], Any]] = {
        "dict value": lambda: sins.Scenario.from_dict({**valid_dict(), "attitude_extraction": "\ud800"}),
        "dict key": lambda: sins.Scenario.from_dict({**valid_dict(), "\ud800": 1.0}),
        "toml text": lambda: sins.Scenario.from_toml_str('duration_s = "\ud800"'),
        "json text": lambda: sins.Scenario.from_json('{"duration_s": "\ud800"}'),
    }
    with pytest.raises(sins.SinsError):
        calls[where]()


@hypothesis_settings(60)
@given(value=st.integers(-(2**200), 2**200) | st.sampled_from([0, -1, 2**64, -(2**63), 2**64 - 1]))
def test_the_output_every_setter_takes_any_integer(value: int) -> None:
    # Found here: 2**64 raised OverflowError. Valid: 1 <= value (up to the platform's usize).
    s = sins.Scenario.from_dict(valid_dict())
    got = outcome(lambda: setattr(s, "output_every", value))
    if value < 1 or value >= 2**64:
        assert got[0] == "error" and "output_every" in got[1], got
    elif value < 2**63:
        assert got[0] == "ok" and s.output_every == value, got


def test_a_refused_final_only_batch_does_not_advise_final_only() -> None:
    # Found here: the refusal advised "pass final_only=True" to a caller who had.
    huge = np.broadcast_to(np.zeros(24), (10**12, 24))  # 96 TB of final values
    with pytest.raises(sins.SinsError) as refused:
        sins.run_batch(BATCH_SCENARIO, huge, final_only=True)
    message = str(refused.value)
    assert "pass final_only=True" not in message and "split" in message, message


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
def test_a_batch_of_long_rows_answers_ctrl_c_within_a_second() -> None:
    # Found here: Ctrl-C was seen only between chunks and after the nominal run (each a row long).
    def still(duration: float) -> dict[str, Any]:
        return {**LONG_STILL, "duration_s": duration, "flight": {"segment": [{"duration_s": duration}]}}

    # One row alone of 2e5 steps (plus the nominal run, as long): the time of a step.
    per_step = seconds_per_row(still(2000.0), 1) / 4e5
    duration = min(3.0 / per_step * 0.01, 9e4)  # rows of about 3 s (at most 9e6 steps)
    scenario = {**still(duration), "output_every": 1000}
    for final_only in (True, False):
        latency, _ = interrupt_during(
            lambda final_only=final_only: sins.run_batch(scenario, np.zeros((2, 24)), final_only=final_only),
            0.3,
            "pthread_kill",
        )
        assert latency < 1.0, f"KeyboardInterrupt {latency:.2f} s after the interrupt (final_only={final_only})"


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_a_long_single_run_answers_ctrl_c_within_a_second(method: Any) -> None:
    long = {**LONG_STILL, "duration_s": 9e4, "output_every": 1000}
    long["flight"] = {"segment": [{"duration_s": 9e4, "accel_m_s2": [1.0, 0.0, 0.0]}]}
    latency, _ = interrupt_during(lambda: sins.run(long, method=method), 0.3, "interrupt_main")
    assert latency < 1.0, f"KeyboardInterrupt {latency:.2f} s after the interrupt"


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
def test_ctrl_c_during_the_first_single_run_is_a_keyboard_interrupt() -> None:
    # Found here: in a fresh interpreter it surfaced after the run as pyo3_runtime.PanicException
    # ("Failed to access NumPy array API capsule: ... KeyboardInterrupt"), a Rust panic.
    code, output = in_a_subprocess(
        """
        import signal, threading, time, sins
        d = {"duration_s": 9e4, "step_s": 0.01, "output_every": 1000, "gravity": {"mu_m3_s2": 0.0},
             "flight": {"segment": [{"duration_s": 9e4, "accel_m_s2": [1.0, 0.0, 0.0]}]}}
        fired = []
        def interrupt():
            fired.append(time.perf_counter())
            signal.pthread_kill(threading.main_thread().ident, signal.SIGINT)
        threading.Timer(0.3, interrupt).start()
        try:
            sins.run(d)
            print("finished before the interrupt")
        except KeyboardInterrupt:
            print("KeyboardInterrupt after", time.perf_counter() - fired[0])
        except BaseException as e:
            print("raised", type(e).__module__, type(e).__name__)
        """
    )
    assert code == 0 and "PanicException" not in output, output[-300:]
    lines = [line for line in output.splitlines() if line.startswith("KeyboardInterrupt after")]
    assert lines, output[-300:]
    assert float(lines[0].split()[-1]) < 1.0, lines


def test_a_bytes_path_like_flight_csv_raises_sins_error_naming_it() -> None:
    # Found here: a path-like whose __fspath__ returns bytes raised TypeError.
    class BytesPath:
        def __fspath__(self) -> bytes:
            return b"/tmp/flight.csv"

    d = valid_dict()
    d["flight"] = {"csv": BytesPath()}
    with pytest.raises(sins.SinsError, match="flight.csv"):
        sins.Scenario.from_dict(d)


@pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")
@pytest.mark.parametrize("where", ["params", "flight.t_s"])
def test_ctrl_c_while_numpy_reads_an_argument_is_a_keyboard_interrupt(where: str) -> None:
    # Found here: numpy.asarray's KeyboardInterrupt (and MemoryError) became SinsError("... numpy
    # cannot read it: KeyboardInterrupt"), so that `except SinsError` swallowed Ctrl-C.
    class SlowArray:
        def __init__(self, shape: tuple[int, ...]) -> None:
            self.shape = shape

        def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
            time.sleep(2.0)  # interruptible: the KeyboardInterrupt is raised here
            return np.zeros(self.shape)

    if where == "params":

        def call() -> Any:
            return sins.run_batch(BATCH_SCENARIO, SlowArray((3, 24)))
    else:
        flight = {"t_s": SlowArray((3,)), "accel_m_s2": np.zeros((3, 3)), "rate_rad_s": np.zeros((3, 3))}

        def call():
            return sins.Scenario.from_dict(flight_scenario_dict(flight, 1.0))

    latency, _ = interrupt_during(call, 0.3, "pthread_kill")
    assert latency < 1.0


def test_memory_error_while_numpy_reads_params_is_not_sins_error() -> None:
    class NoMemory:
        def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
            raise MemoryError("no memory for this array")

    with pytest.raises(MemoryError):
        sins.run_batch(BATCH_SCENARIO, NoMemory())


# --- issue 17: a string where a number goes, and batch rows named as their columns -------------

NUMBER_BASE: dict[str, Any] = {"duration_s": 1.0, "step_s": 0.1, "flight": {"segment": [{"duration_s": 1.0}]}}


@pytest.mark.parametrize(
    "change, key",
    [
        ({"launch": {"latitude_deg": "x", "longitude_deg": 0.0, "azimuth_deg": 0.0}}, "launch.latitude_deg"),
        ({"duration_s": "long"}, "duration_s"),
        ({"accelerometer": {"scale": [0.0, "a", 0.0]}}, "accelerometer.scale[1]"),
        ({"gravity": {"mu_m3_s2": "big"}}, "gravity.mu_m3_s2"),
    ],
)
def test_a_string_where_a_number_goes_says_a_number(change: dict[str, Any], key: str) -> None:
    d = {**NUMBER_BASE, **change}
    with pytest.raises(sins.SinsError) as e:
        sins.Scenario.from_dict(d)
    assert f"{key}: invalid type: string" in str(e.value) and "expected a number" in str(e.value), str(e.value)
    assert "f64" not in str(e.value)


@pytest.mark.parametrize("as_text", [False, True])
def test_a_requirement_with_a_string_limit_says_a_number(as_text: bool) -> None:
    requirements: Any = (
        '[[requirement]]\nquantity = "dx"\nlimit = "a"\n'
        if as_text
        else {"requirement": [{"quantity": "dx", "limit": "a"}]}
    )
    with pytest.raises(sins.SinsError) as e:
        sins.check(sins.Scenario.from_dict(NUMBER_BASE), requirements)
    assert "requirement[0].limit" in str(e.value) and "expected a number" in str(e.value), str(e.value)
    assert "f64" not in str(e.value)


@pytest.mark.parametrize(
    "column, value, name",
    [
        (3, 1e300, "accelerometer.scale.x"),
        (5, -2e3, "accelerometer.scale.z"),
        (12, 1e7, "gyro.bias.x"),
        (23, 2e3, "gyro.nonorthogonality.phi6"),
    ],
)
def test_a_batch_row_refused_by_its_run_names_the_column(column: int, value: float, name: str) -> None:
    params = np.zeros((3, 24))
    params[2, column] = value
    assert sins.PARAMETER_NAMES[column] == name
    scenario = sins.Scenario.from_dict(NUMBER_BASE)
    with pytest.raises(sins.SinsError) as e:
        sins.run_batch(scenario, params)
    assert str(e.value).startswith(f"params row 2: {name} (column {column}) = "), str(e.value)
    assert "[" not in str(e.value).split(" is invalid")[0]
    batch = sins.run_batch(scenario, params, on_error="report")
    assert [row for row, _ in batch.errors] == [2] and batch.errors[0][1].startswith(f"{name} (column {column})")
