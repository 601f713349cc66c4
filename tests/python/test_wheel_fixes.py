"""Regression tests of the wheel's fixes for hostile input and Ctrl-C latency.

Each defect has its own test: recursion depth of scenario dicts (in a subprocess, since the defect
killed the interpreter), lone surrogates, bytes path-likes, setter overflow and non-numbers, the
advice of a refused `final_only=True` batch, the mapping of the core's `StepTooLarge`, and how soon
`run`, `run_batch`, `sensitivity` and `budget` answer Ctrl-C when single runs take about a second.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import sins


def small() -> dict[str, Any]:
    return {"duration_s": 1.0, "step_s": 0.05, "flight": {"segment": [{"duration_s": 1.0}]}}


def in_subprocess(code: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True, timeout=120, check=False
    )


# --- 1. nesting depth ------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("build", "path"),
    [
        ("x = {}; x['a'] = x; d['gyro'] = x", "gyro.a.a.a"),
        ("x = []; x.append(x); d['gyro'] = {'scale': x}", "gyro.scale[0][0][0]"),
        ("x = {}\nfor _ in range(300_000): x = {'a': x}\nd['gyro'] = x", "gyro.a.a.a"),
        ("x = []\nfor _ in range(300_000): x = [x]\nd['flight']['segment'] = x", "flight.segment[0][0]"),
    ],
    ids=["self-referential dict", "self-referential list", "dict 300000 deep", "list 300000 deep"],
)
def test_deep_or_recursive_dicts_are_refused_naming_the_key_path(build: str, path: str) -> None:
    code = f"""
import sins
d = {small()!r}
{build}
for call in (lambda: sins.Scenario.from_dict(d), lambda: sins.run(d)):
    try:
        call()
        print("accepted")
    except sins.SinsError as e:
        print("SinsError:", str(e))
"""
    proc = in_subprocess(code)
    assert proc.returncode == 0, f"exit code {proc.returncode}: {proc.stderr[-500:]}"
    lines = proc.stdout.splitlines()
    assert len(lines) == 2
    for line in lines:
        assert line.startswith("SinsError:"), line
        assert "nested deeper than 32 levels" in line
        assert line.removeprefix("SinsError: ").startswith(path)


def test_nesting_within_the_limit_reaches_the_deserialiser() -> None:
    # 20 levels: not refused for its depth, but for the unknown key, which the message names.
    x: dict[str, Any] = {}
    for _ in range(20):
        x = {"a": x}
    d = small()
    d["gyro"] = x
    with pytest.raises(sins.SinsError) as refused:
        sins.Scenario.from_dict(d)
    assert "nested deeper" not in str(refused.value)
    assert "gyro" in str(refused.value)


def test_a_requirements_dict_that_contains_itself_is_refused() -> None:
    r: dict[str, Any] = {}
    r["requirement"] = [r]
    with pytest.raises(sins.SinsError, match="nested deeper than 32 levels"):
        sins.check(small(), r)


# --- 2. lone surrogates ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "named"),
    [
        (lambda: sins.Scenario.from_dict({**small(), "attitude_extraction": "\ud800"}), "attitude_extraction"),
        (lambda: sins.Scenario.from_dict({**small(), "gyro": {"sc\udfffale": [0.0] * 3}}), "gyro"),
        (lambda: sins.Scenario.from_dict({**small(), "flight": {"csv": "a\ud800.csv"}}), "flight.csv"),
        (lambda: sins.Scenario.from_toml_str('duration_s = "\ud800"'), "text"),
        (lambda: sins.Scenario.from_json('{"duration_s": "\ud800"}'), "text"),
        (lambda: sins.check(small(), 'requirement = [{quantity = "\ud800"}]\n'), "requirements"),
        (lambda: sins.check(small(), {"requirement": [{"quantity": "\ud800"}]}), "requirement[0].quantity"),
    ],
    ids=["dict value", "dict key", "csv path", "toml text", "json text", "requirements text", "requirements dict"],
)
def test_lone_surrogates_raise_sins_error_naming_the_argument(call: Callable[[], Any], named: str) -> None:
    with pytest.raises(sins.SinsError) as refused:
        call()
    assert named in str(refused.value)
    assert "Unicode" in str(refused.value)


def test_non_str_text_is_still_a_type_error() -> None:
    with pytest.raises(TypeError):
        sins.Scenario.from_toml_str(b"duration_s = 1.0")  # type: ignore[arg-type]
    with pytest.raises(TypeError):
        sins.Scenario.from_json(5)  # type: ignore[arg-type]


# --- 3. bytes path-likes ---------------------------------------------------------------------------


class BytesPath:
    def __init__(self, path: bytes) -> None:
        self.path = path

    def __fspath__(self) -> bytes:
        return self.path


class StrPath:
    def __init__(self, path: str) -> None:
        self.path = path

    def __fspath__(self) -> str:
        return self.path


def test_a_bytes_path_like_flight_csv_is_refused_naming_it(tmp_path: Any) -> None:
    d = small()
    d["flight"] = {"csv": BytesPath(os.fsencode(tmp_path / "flight.csv"))}
    with pytest.raises(sins.SinsError, match=r"flight\.csv.*bytes.*str path"):
        sins.Scenario.from_dict(d)
    # The same path as a str path-like is taken as it is.
    d["flight"] = {"csv": StrPath(str(tmp_path / "flight.csv"))}
    assert sins.Scenario.from_dict(d).to_dict()["flight"]["csv"] == str(tmp_path / "flight.csv")


def test_a_bytes_path_like_requirements_file_is_refused() -> None:
    # An argument of the wrong type (bytes): TypeError; inside a scenario dict it is a value.
    with pytest.raises(TypeError, match="requirements.*bytes"):
        sins.check(small(), BytesPath(b"/tmp/requirements.toml"))  # type: ignore[arg-type]


# --- 4. setters ------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", [2**64, 2**200, -(2**64), 0, -5])
def test_output_every_setter_refuses_with_sins_error(value: Any) -> None:
    s = sins.Scenario.from_dict(small())
    with pytest.raises(sins.SinsError, match="output_every"):
        s.output_every = value
    assert s.output_every == 1  # unchanged


@pytest.mark.parametrize("value", [2.5, "3", None])
def test_output_every_setter_refuses_a_non_integer_with_type_error(value: Any) -> None:
    s = sins.Scenario.from_dict(small())
    with pytest.raises(TypeError, match="output_every must be an integer"):
        s.output_every = value
    assert s.output_every == 1


def test_output_every_setter_takes_large_valid_integers() -> None:
    s = sins.Scenario.from_dict(small())
    s.output_every = 2**40
    assert s.output_every == 2**40
    s.output_every = np.int64(3)  # type: ignore[assignment]
    assert s.output_every == 3


@pytest.mark.parametrize("name", ["duration_s", "step_s"])
@pytest.mark.parametrize("value", ["1.0", None, [1.0]])
def test_float_setters_refuse_non_numbers_with_type_error(name: str, value: Any) -> None:
    s = sins.Scenario.from_dict(small())
    before = getattr(s, name)
    with pytest.raises(TypeError, match=f"{name} must be a number"):
        setattr(s, name, value)
    assert getattr(s, name) == before


@pytest.mark.parametrize("name", ["duration_s", "step_s"])
def test_float_setters_refuse_an_int_too_large_for_a_float_with_sins_error(name: str) -> None:
    s = sins.Scenario.from_dict(small())
    with pytest.raises(sins.SinsError, match=name):
        setattr(s, name, 10**400)


def test_float_setters_take_ints_and_numpy_numbers() -> None:
    s = sins.Scenario.from_dict(small())
    s.duration_s = 2
    s.step_s = np.float32(0.25)  # type: ignore[assignment]
    assert (s.duration_s, s.step_s) == (2.0, 0.25)


@pytest.mark.parametrize("kwargs", [{"runs": 2**64}, {"seed": -1}])
def test_statistics_counts_refuse_with_sins_error(kwargs: dict[str, Any]) -> None:
    with pytest.raises(sins.SinsError, match=next(iter(kwargs))):
        sins.statistics(small(), **kwargs)


@pytest.mark.parametrize("kwargs", [{"runs": 1.5}, {"nonlinear_runs": "2"}])
def test_statistics_counts_of_the_wrong_type_raise_type_error(kwargs: dict[str, Any]) -> None:
    with pytest.raises(TypeError, match=f"{next(iter(kwargs))} must be an integer"):
        sins.statistics(small(), **kwargs)


# --- 5. the advice of a refused final_only batch ---------------------------------------------------


def test_a_refused_final_only_batch_advises_splitting() -> None:
    huge = np.broadcast_to(np.zeros(24), (10**12, 24))
    with pytest.raises(sins.SinsError) as refused:
        sins.run_batch(small(), huge, final_only=True)
    message = str(refused.value)
    assert "would need" in message
    assert "pass final_only=True" not in message
    assert "split" in message


def test_a_refused_full_batch_still_advises_final_only() -> None:
    huge = np.broadcast_to(np.zeros(24), (10**12, 24))
    with pytest.raises(sins.SinsError, match="pass final_only=True"):
        sins.run_batch(small(), huge)


# --- the core's new errors -------------------------------------------------------------------------


def test_step_too_large_is_a_sins_error_naming_step_s() -> None:
    d = {
        "duration_s": 1.0,
        "step_s": 0.05,
        "gravity": {"mu_m3_s2": 0.0},
        "flight": {"segment": [{"duration_s": 1.0, "rate_rad_s": [1e5, 0.0, 0.0]}]},
    }
    for method in ("linear", "nonlinear"):
        with pytest.raises(sins.SinsError, match="step_s is too large"):
            sins.run(d, method)
    # The nominal run of a batch fails too: the batch raises even with on_error="report".
    with pytest.raises(sins.SinsError, match=r"t = 0\.05 s.*step_s is too large"):
        sins.run_batch(d, np.zeros((2, 24)), on_error="report")


# --- 6. Ctrl-C latency -----------------------------------------------------------------------------


def still(duration: float) -> dict[str, Any]:
    return {
        "duration_s": duration,
        "step_s": 0.01,
        "output_every": 10**9,
        "gravity": {"mu_m3_s2": 0.0},
        "flight": {"segment": [{"duration_s": duration, "accel_m_s2": [1.0, 0.0, 0.0]}]},
    }


@pytest.fixture(scope="module")
def one_second() -> dict[str, Any]:
    """A still scenario whose linear run takes about 1.5 s here (at most 2e7 steps)."""
    started = time.perf_counter()
    sins.run(still(2000.0))  # 2e5 steps
    per_step = (time.perf_counter() - started) / 2e5
    return still(min(1.5 / per_step * 0.01, 2e5))


def latency_of_ctrl_c(call: Callable[[], Any], after_s: float = 0.3) -> tuple[float, float]:
    """(seconds from SIGINT to KeyboardInterrupt, seconds of the whole call)."""
    assert threading.current_thread() is threading.main_thread()
    main_id = threading.main_thread().ident
    assert main_id is not None
    fired: list[float] = []

    def fire() -> None:
        fired.append(time.perf_counter())
        signal.pthread_kill(main_id, signal.SIGINT)

    timer = threading.Timer(after_s, fire)
    started = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
        raised = time.perf_counter()
    finally:
        timer.cancel()
        timer.join()
    assert fired
    return raised - fired[0], raised - started


posix_only = pytest.mark.skipif(os.name != "posix", reason="needs POSIX signals")


@posix_only
@pytest.mark.parametrize("method", ["linear", "nonlinear"])
def test_a_long_run_answers_ctrl_c_promptly(one_second: dict[str, Any], method: Any) -> None:
    started = time.perf_counter()
    sins.run(one_second, method)  # runs to the end without an interrupt
    whole = time.perf_counter() - started
    latency, total = latency_of_ctrl_c(lambda: sins.run(one_second, method), after_s=0.2)
    assert latency < 0.3, f"KeyboardInterrupt {latency:.2f} s after SIGINT"
    assert total < whole


@posix_only
def test_a_batch_of_long_rows_answers_ctrl_c_promptly(one_second: dict[str, Any]) -> None:
    latency, _ = latency_of_ctrl_c(lambda: sins.run_batch(one_second, np.zeros((2, 24)), final_only=True))
    assert latency < 0.3, f"KeyboardInterrupt {latency:.2f} s after SIGINT"


@posix_only
def test_a_batch_interrupted_during_its_nominal_run_answers_promptly(one_second: dict[str, Any]) -> None:
    latency, _ = latency_of_ctrl_c(lambda: sins.run_batch(one_second, np.zeros((1, 24))), after_s=0.1)
    assert latency < 0.3, f"KeyboardInterrupt {latency:.2f} s after SIGINT"


@posix_only
@pytest.mark.parametrize("call", [sins.sensitivity, sins.budget], ids=["sensitivity", "budget"])
def test_sensitivity_and_budget_answer_ctrl_c_promptly(one_second: dict[str, Any], call: Any) -> None:
    # The sensitivity integration is slower per step than a run: a shorter flight does.
    d = still(one_second["duration_s"] / 20)
    latency, _ = latency_of_ctrl_c(lambda: call(d), after_s=0.1)
    assert latency < 0.3, f"KeyboardInterrupt {latency:.2f} s after SIGINT"


@posix_only
def test_the_wheel_works_after_an_interrupted_batch(one_second: dict[str, Any]) -> None:
    latency_of_ctrl_c(lambda: sins.run_batch(one_second, np.zeros((4, 24)), final_only=True), after_s=0.1)
    # Nothing left running or cancelled: a following batch equals single runs.
    d = small()
    params = np.zeros((3, 24))
    params[:, 0] = [0.0, 0.01, 0.02]
    batch = sins.run_batch(d, params)
    for i, bias in enumerate(params[:, 0]):
        single = sins.run({**d, "accelerometer": {"bias_m_s2": [bias, 0.0, 0.0]}})
        np.testing.assert_array_equal(batch.dv[i], single.dv)


def test_progress_is_called_from_the_calling_thread() -> None:
    threads: set[int] = set()
    d = still(50.0)
    sins.run_batch(d, np.zeros((64, 24)), final_only=True, progress=lambda _d, _t: threads.add(threading.get_ident()))
    assert threads == {threading.get_ident()}


def test_an_exception_in_progress_stops_the_batch_early() -> None:
    d = still(50.0)  # 5000 steps a row
    calls: list[int] = []

    def fail(done: int, total: int) -> None:
        calls.append(done)
        raise RuntimeError("stop")

    with pytest.raises(RuntimeError, match="stop"):
        sins.run_batch(d, np.zeros((100_000, 24)), final_only=True, progress=fail)
    assert len(calls) == 1


class SlowArray:
    """An array-like whose conversion takes 2 s (interruptible: KeyboardInterrupt is raised here)."""

    def __init__(self, shape: tuple[int, ...], raises: type[BaseException] | None = None) -> None:
        self.shape, self.raises = shape, raises

    def __array__(self, dtype: Any = None, copy: Any = None) -> np.ndarray:
        if self.raises is not None:
            raise self.raises("from __array__")
        time.sleep(2.0)
        return np.zeros(self.shape)


@posix_only
@pytest.mark.parametrize("where", ["params", "flight array"])
def test_ctrl_c_while_numpy_reads_an_argument_is_a_keyboard_interrupt(where: str) -> None:
    if where == "params":

        def call() -> Any:
            return sins.run_batch(small(), SlowArray((3, 24)))
    else:
        flight = {"t_s": [0.0, 1.0], "accel_m_s2": SlowArray((2, 3)), "rate_rad_s": np.zeros((2, 3))}
        d = {"duration_s": 1.0, "step_s": 0.05, "flight": flight}

        def call():
            return sins.Scenario.from_dict(d)

    latency, _ = latency_of_ctrl_c(call, after_s=0.2)
    assert latency < 0.5


@pytest.mark.parametrize(("raises", "expected"), [(MemoryError, MemoryError), (ValueError, sins.SinsError)])
def test_errors_of_numpy_reading_params(raises: type[BaseException], expected: type[BaseException]) -> None:
    # Bad data is SinsError naming params; running out of memory is not disguised as bad data.
    with pytest.raises(expected, match="params" if expected is sins.SinsError else "from __array__"):
        sins.run_batch(small(), SlowArray((3, 24), raises))
