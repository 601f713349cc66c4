"""The corners of issue 8 as a user meets them from Python and the command line: maxima that
thinned output must not lower, warnings of a pass near pitch 90 deg, statistics beyond the linear
model. The numbers themselves are pinned by the Rust tests (tests/trust.rs); these check that they
reach the user: ``Result.max_abs``, ``summary.json``, ``sins.check``, ``SinsWarning``, stderr."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins

PITCH_PASS = """
duration_s = 40.0
step_s = 0.01
output_every = 100
[initial]
attitude_deg = [0.0, 70.0, 0.0]
[[flight.segment]]
duration_s = 40.0
rate_deg_s = [0.0, 0.0, 1.0]
[gyro]
bias_deg_h = [1.0, 1.0, 1.0]
"""


def run_module(*args: str | Path) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-W", "error", "-m", "sins", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


def example(output_every: int) -> sins.Scenario:
    s = sins.article_example()
    d = s.to_dict()
    d["output_every"] = output_every
    return sins.Scenario.from_dict(d)


def test_result_maxima_are_over_every_step() -> None:
    dense = sins.run(example(1))
    errors = np.hstack([dense.dr, dense.dv, dense.dangles, dense.phi])
    np.testing.assert_array_equal(dense.max_abs, np.abs(errors).max(axis=0))
    np.testing.assert_array_equal(dense.max_abs_t, dense.t[np.abs(errors).argmax(axis=0)])
    for output_every in (10, 100_000, 10**9):
        thinned = sins.run(example(output_every))
        assert len(thinned.t) < len(dense.t)
        np.testing.assert_array_equal(thinned.max_abs, dense.max_abs)
        np.testing.assert_array_equal(thinned.max_abs_t, dense.max_abs_t)
        rows = {r["name"]: r["computed"] for r in sins.article_comparison(thinned)}
        assert rows["max |dx|"] == dense.max_abs[0]
    assert dense.max_abs[1] == pytest.approx(81.67, abs=0.05)  # max |dy|, not 24.78 m


def test_summary_json_maxima_do_not_depend_on_output_every(tmp_path: Path) -> None:
    summaries: list[dict[str, Any]] = []
    for output_every in (1, 100_000):
        path = tmp_path / f"every{output_every}.toml"
        path.write_text(example(output_every).to_toml(), encoding="utf-8")
        out = tmp_path / f"out{output_every}"
        proc = run_module("run", path, "--out", out)
        assert proc.returncode == 0, proc.stderr
        summaries.append(json.loads((out / "summary.json").read_text(encoding="utf-8")))
    assert summaries[0]["rows"] > summaries[1]["rows"]
    assert summaries[1]["max_abs"] == summaries[0]["max_abs"]
    assert summaries[1]["max_abs_t_s"] == summaries[0]["max_abs_t_s"]
    assert summaries[1]["max_abs"]["dy"] == pytest.approx(81.67, abs=0.05)


def test_check_at_max_reads_every_step() -> None:
    requirement = '[[requirement]]\nquantity = "dy"\nat = "max"\nlimit = 100.0\n'
    achieved = [sins.check(example(n), requirement).results[0]["achieved"] for n in (1, 10**9)]
    assert achieved[1] == pytest.approx(achieved[0], rel=1e-12)
    assert achieved[0] == pytest.approx(81.67, abs=0.05)


def test_a_pass_through_pitch_90_warns_in_python_on_stderr_and_in_summary_json(tmp_path: Path) -> None:
    scenario = sins.Scenario.from_toml_str(PITCH_PASS)
    with pytest.warns(sins.SinsWarning, match=r"within 1 deg of \+-90 deg from t = 19") as caught:
        result = sins.run(scenario)
    assert [str(w.message) for w in caught] == result.warnings
    path = tmp_path / "pass.toml"
    path.write_text(PITCH_PASS, encoding="utf-8")
    proc = run_module("run", path, "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    assert "sins: warning: the nominal pitch is within 1 deg of +-90 deg from t = 19" in proc.stderr
    assert proc.stderr.count("within 1 deg") == 1, proc.stderr  # printed once, not again by Python
    summary = json.loads((tmp_path / "out" / "summary.json").read_text(encoding="utf-8"))
    assert summary["warnings"] == result.warnings


def test_statistics_warn_beyond_the_linear_model() -> None:
    d = sins.Scenario.from_toml_str(PITCH_PASS).to_dict()
    d["initial"]["attitude_deg"] = [0.0, 10.0, 0.0]
    d["uncertainty"] = {"distribution": "normal", "initial_errors": {"attitude_deg": [5.0, 5.0, 5.0]}}
    with pytest.warns(sins.SinsWarning, match="3 sigma of the attitude error"):
        stats = sins.statistics(d)
    assert any("3 sigma of the attitude error" in w for w in stats.warnings)
    d["uncertainty"]["initial_errors"]["attitude_deg"] = [0.1, 0.1, 0.1]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sins.statistics(d).warnings == []


def test_a_spread_that_overflows_is_refused_naming_it() -> None:
    d = sins.Scenario.from_toml_str(PITCH_PASS).to_dict()
    d["initial"]["attitude_deg"] = [0.0, 10.0, 0.0]
    d["uncertainty"] = {"distribution": "normal", "gyro": {"scale": [0.0, 0.0, 1e200]}}
    with pytest.raises(sins.SinsError, match=r"uncertainty\.gyro\.scale\[2\]"):
        sins.statistics(d, runs=100)


def test_a_batch_reports_the_nominals_pass_through_pitch_90() -> None:
    scenario = sins.Scenario.from_toml_str(PITCH_PASS)
    batch = sins.run_batch(scenario, np.zeros((3, 24)), final_only=True)
    assert len(batch.warnings) == 1 and "from t = 19" in batch.warnings[0], batch.warnings
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", sins.SinsWarning)
        assert batch.warnings == [w for w in sins.run(scenario).warnings if "pitch" in w]
