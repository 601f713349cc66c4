"""Statistics that mean nothing say so (issue 17 item 4): a 2 h pad hold with tactical white noise
drives the vertical channel to thousands of km, past 0.1 of the distance to the Earth's centre at
3 sigma, the rule a run warns by. The statistics, the variance budget, a 3-sigma check (Python and
command line) and a study's row all carry the warning; a short hold carries none."""

from __future__ import annotations

import csv
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

import sins

#: The site's distance to the Earth's centre (WGS84, 45 deg N, 100 m), for the rule's own check.
A_M, F = 6378137.0, 1.0 / 298.257223563


def site_distance_m(latitude_deg: float, height_m: float) -> float:
    e2 = F * (2.0 - F)
    b = np.radians(latitude_deg)
    n = A_M / np.sqrt(1.0 - e2 * np.sin(b) ** 2)
    return float(np.hypot((n + height_m) * np.cos(b), (n * (1.0 - e2) + height_m) * np.sin(b)))


def pad_toml(hold_s: float) -> str:
    return f"""
duration_s = {hold_s}
step_s = 1.0
output_every = 10
[launch]
latitude_deg = 45.0
longitude_deg = 10.0
height_m = 100.0
azimuth_deg = 30.0
[[flight.segment]]
duration_s = {hold_s}
hold = true
[uncertainty]
distribution = "normal"
[uncertainty.gyro]
angle_random_walk_deg_rt_h = [0.1, 0.1, 0.1]
[uncertainty.accelerometer]
velocity_random_walk_m_s_rt_h = [0.05, 0.05, 0.05]
"""


REQUIREMENTS = '[[requirement]]\nquantity = "dy"\nlimit = 1e9\nbasis = "3sigma"\n'
RULE = "position error |dR|"


def says(texts: list[str]) -> bool:
    return any(RULE in t and "Earth's centre" in t for t in texts)


@pytest.mark.parametrize(("hold_s", "warned"), [(7200.0, True), (360.0, False)])
def test_statistics_budget_and_check_warn_past_the_rule(hold_s: float, warned: bool) -> None:
    scenario = sins.Scenario.from_toml_str(pad_toml(hold_s))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", sins.SinsWarning)
        stats = sins.statistics(scenario)
        budget = sins.variance_budget(scenario)
        verdict = sins.check(scenario, REQUIREMENTS)
    dr = float(np.linalg.norm(stats.sigma[-1][:3]))
    # The case is on the side of the rule it tests (3 sigma against the site's distance).
    assert (3.0 * dr / site_distance_m(45.0, 100.0) > 0.1) == warned, dr
    assert says(stats.warnings) == warned, stats.warnings
    assert says(budget.warnings) == warned, budget.warnings
    assert says(verdict.warnings) == warned, verdict.warnings
    assert says([str(w.message) for w in caught]) == warned
    assert ('"warnings"' in verdict.to_json()) == warned


def test_the_command_line_and_a_study_carry_the_warning(tmp_path: Path) -> None:
    (tmp_path / "long.toml").write_text(pad_toml(7200.0))
    (tmp_path / "short.toml").write_text(pad_toml(360.0))
    (tmp_path / "req.toml").write_text(REQUIREMENTS)
    for command in (["stats"], ["check", "--requirements", str(tmp_path / "req.toml")]):
        cmd = [sys.executable, "-m", "sins", *command, str(tmp_path / "long.toml"), "--out", str(tmp_path / command[0])]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
        assert proc.returncode == 0, proc.stderr
        assert "sins: warning:" in proc.stderr and RULE in proc.stderr, proc.stderr
    (tmp_path / "study.toml").write_text(
        '[study]\nrequirements = "req.toml"\n'
        '[[study.scenario]]\npath = "long.toml"\n[[study.scenario]]\npath = "short.toml"\n'
    )
    result = sins.study(tmp_path / "study.toml")
    result.to_csv(tmp_path / "study.csv")
    with open(tmp_path / "study.csv", newline="") as f:
        rows = {r["case"]: r for r in csv.DictReader(f)}
    assert says([rows["long"]["warnings"]]) and rows["short"]["warnings"] == "", rows
