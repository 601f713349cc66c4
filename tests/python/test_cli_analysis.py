"""The command line's analysis subcommands (``sins budget``, ``sins stats``, ``sins check`` and the
budget of ``sins example``), run as a user runs them: in a subprocess, against the installed wheel,
checking the files they write and their exit codes."""

from __future__ import annotations

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

BUDGET_HEADER = "source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z"
COMPONENTS = BUDGET_HEADER.split(",")[1:]
NINE = COMPONENTS[:9]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

#: A 3 s climbing turn with every sensor error and an initial velocity error (independent of conftest).
SCENARIO = """
duration_s = 3.0
step_s = 0.01
output_every = 5

[initial]
attitude_deg = [10.0, 60.0, 5.0]
velocity_m_s = [100.0, 150.0, 0.0]

[[flight.segment]]
duration_s = 1.5
accel_m_s2 = [25.0, 1.0, -0.5]
rate_deg_s = [2.0, -1.0, -3.0]

[[flight.segment]]
duration_s = 1.5
accel_m_s2 = [18.0, -0.5, 1.0]
rate_deg_s = [-1.0, 2.0, -2.0]

[initial_errors]
velocity_m_s = [0.1, 0.0, -0.05]

[accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
scale = [0.01, 0.01, 0.01]
nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

[gyro]
bias_deg_h = [1.0, 1.0, 1.0]
scale = [0.01, 0.01, 0.01]
nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
"""

UNCERTAINTY = """
[uncertainty]
distribution = "normal"

[uncertainty.accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
scale = [0.001, 0.001, 0.001]

[uncertainty.gyro]
bias_deg_h = [1.0, 1.0, 1.0]
nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

[uncertainty.initial_errors]
position_m = [10.0, 10.0, 10.0]
"""


def run_module(*args: str | Path) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-W", "error", "-m", "sins", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


def exits(proc: subprocess.CompletedProcess[str], code: int) -> subprocess.CompletedProcess[str]:
    assert proc.returncode == code, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr
    if code == 2:
        assert proc.stderr.strip(), "no message on stderr"
    return proc


def write(path: Path, text: str) -> Path:
    path.write_text(text.strip() + "\n", encoding="utf-8")
    return path


def read_table(path: Path) -> tuple[list[str], list[str], np.ndarray]:
    """Header, first column and the numbers of a CSV with a name column."""
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return rows[0], [r[0] for r in rows[1:]], np.array([r[1:] for r in rows[1:]], dtype=float)


def is_png(path: Path) -> None:
    assert path.is_file() and path.stat().st_size > 10_000, path
    assert path.read_bytes()[:8] == PNG_MAGIC, path


@pytest.fixture(scope="module")
def scenario(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write(tmp_path_factory.mktemp("scenario") / "s.toml", SCENARIO)


@pytest.fixture(scope="module")
def uncertain(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write(tmp_path_factory.mktemp("uncertain") / "u.toml", SCENARIO + UNCERTAINTY)


# --- sins budget ----------------------------------------------------------------------------------


def test_budget_writes_the_csv_files_and_the_figure(scenario: Path, tmp_path: Path) -> None:
    proc = exits(run_module("budget", scenario, "--out", tmp_path / "out"), 0)
    out = tmp_path / "out"
    assert (out / "budget.csv").read_text(encoding="utf-8").splitlines()[0] == BUDGET_HEADER
    header, names, values = read_table(out / "budget.csv")
    assert len(names) == 35 and names[-2:] == ["sum", "total"]
    for name in ("accelerometer.bias.x", "gyro.nonorthogonality.phi3", "initial.position.x", "initial.attitude.gamma"):
        assert name in names
    assert len(set(names[:33])) == 33
    np.testing.assert_allclose(values[33], values[:33].sum(axis=0), rtol=1e-12, atol=1e-15)  # the sum row

    # The total row is the end of `sins run`'s errors.csv, and the initial velocity error alone
    # gives dvx = 0.1 m/s (carried unchanged by the error model but for the gravity gradient,
    # mu / R^3 t^2 / 2 ~ 1e-5 relative here).
    exits(run_module("run", scenario, "--out", tmp_path / "run"), 0)
    with (tmp_path / "run" / "errors.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    final = dict(zip(rows[0], map(float, rows[-1])))
    np.testing.assert_allclose(values[34], [final[c] for c in COMPONENTS], rtol=1e-9, atol=1e-12)
    assert values[names.index("initial.velocity.x"), NINE.index("dvx")] == pytest.approx(0.1, rel=1e-4)

    groups_header, groups, _ = read_table(out / "budget_groups.csv")
    assert groups_header[0] == "group" and groups[0] == "accelerometer.bias" and groups[-1] == "total"
    with (out / "influence.csv").open(newline="", encoding="utf-8") as f:
        influence = list(csv.reader(f))
    assert influence[0][:3] == ["source", "unit", "dx"] and [r[0] for r in influence[1:]] == names[:33]
    assert [r[1] for r in influence[1:4]] == ["m/s^2"] * 3 and influence[13][1] == "deg/h"
    is_png(out / "budget.png")
    # the printed table names the largest sources of every component, with units
    for component in ("dx [m]", "dvz [m/s]", "dtheta [deg]"):
        assert component in proc.stdout
    top_dx = names[int(np.argmax(np.abs(values[:33, 0])))]
    assert top_dx in proc.stdout.split("dy [m]")[0]


def test_budget_at_a_time_and_without_the_figure(scenario: Path, tmp_path: Path) -> None:
    exits(run_module("budget", scenario, "--out", tmp_path, "--at", "1.5", "--no-plot", "--top", "5"), 0)
    assert not (tmp_path / "budget.png").exists()
    _, names, values = read_table(tmp_path / "budget.csv")
    # dvx from the initial velocity error alone is 0.1 m/s at any time (up to the gravity gradient)
    assert values[names.index("initial.velocity.x"), 3] == pytest.approx(0.1, rel=1e-4)
    exits(run_module("run", scenario, "--out", tmp_path / "run"), 0)
    with (tmp_path / "run" / "errors.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    at = next(r for r in rows[1:] if abs(float(r[0]) - 1.5) < 1e-9)
    np.testing.assert_allclose(values[34], np.array(at[1:13], dtype=float), rtol=1e-9, atol=1e-12)


def test_budget_bad_input_exits_2(scenario: Path, tmp_path: Path) -> None:
    # The flag the user typed, and the time as typed (10, not 10.0).
    assert "--at = 10 is invalid" in exits(run_module("budget", scenario, "--out", tmp_path, "--at", "10"), 2).stderr
    exits(run_module("budget", tmp_path / "missing.toml", "--out", tmp_path), 2)
    exits(run_module("budget", scenario), 2)  # no --out
    exits(run_module("budget", scenario, "--out", tmp_path, "--at", "soon"), 2)


def test_budget_figure_without_matplotlib_exits_2_with_a_hint(scenario: Path, tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from sins.cli import main\n"
        f"sys.exit(main(['budget', {str(scenario)!r}, '--out', {str(tmp_path / 'out')!r}]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    stderr = exits(proc, 2).stderr
    assert "matplotlib" in stderr and "--no-plot" in stderr
    assert not (tmp_path / "out" / "budget.csv").exists(), "fails before computing, not after"


# --- sins stats -----------------------------------------------------------------------------------


def test_stats_writes_the_covariance_columns(uncertain: Path, tmp_path: Path) -> None:
    exits(run_module("stats", uncertain, "--out", tmp_path, "--no-plot"), 0)
    header = (tmp_path / "stats.csv").read_text(encoding="utf-8").splitlines()[0].split(",")
    assert header[:13] == ["t", *[f"sigma_{c}" for c in COMPONENTS]]
    assert not any(h.startswith("mc_") for h in header)
    assert not (tmp_path / "stats.png").exists()
    with (tmp_path / "stats.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 61 and float(rows[-1]["t"]) == pytest.approx(3.0)
    # the initial position spread (10 m) is carried to the end, with more on top of it
    assert float(rows[0]["sigma_dx"]) == pytest.approx(10.0, rel=1e-12)
    assert float(rows[-1]["sigma_dx"]) > 10.0


def test_stats_with_monte_carlo_runs(uncertain: Path, tmp_path: Path) -> None:
    proc = exits(
        run_module("stats", uncertain, "--out", tmp_path, "--runs", "4000", "--seed", "3", "--nonlinear-runs", "8"), 0
    )
    with (tmp_path / "stats.csv").open(newline="", encoding="utf-8") as f:
        reader = csv.reader(f)
        header = next(reader)
        data = np.array(list(reader), dtype=float)
    assert header[:13] == ["t", *[f"sigma_{c}" for c in COMPONENTS]]
    mc = [header.index(f"mc_sigma_{c}") for c in NINE]
    sigma = [header.index(f"sigma_{c}") for c in NINE]
    assert all(f"nl_sigma_{c}" in header for c in NINE)
    # within sampling error of the covariance (5 standard errors, 1/sqrt(2N) each)
    np.testing.assert_allclose(data[-1, mc[:6]], data[-1, sigma[:6]], rtol=5 / math.sqrt(2 * 4000) + 2e-3)
    is_png(tmp_path / "stats.png")
    assert "Monte Carlo" in proc.stderr and "4000" in proc.stderr
    # the same seed gives the same file
    exits(
        run_module(
            "stats",
            uncertain,
            "--out",
            tmp_path / "again",
            "--runs",
            "4000",
            "--seed",
            "3",
            "--nonlinear-runs",
            "8",
            "--no-plot",
        ),
        0,
    )
    assert (tmp_path / "again" / "stats.csv").read_bytes() == (tmp_path / "stats.csv").read_bytes()


def test_stats_without_uncertainty_exits_2_naming_it(scenario: Path, tmp_path: Path) -> None:
    stderr = exits(run_module("stats", scenario, "--out", tmp_path, "--no-plot"), 2).stderr
    assert "uncertainty" in stderr


def test_stats_bad_input_exits_2(uncertain: Path, tmp_path: Path) -> None:
    assert "runs" in exits(run_module("stats", uncertain, "--out", tmp_path, "--runs", "1", "--no-plot"), 2).stderr
    exits(run_module("stats", uncertain, "--out", tmp_path, "--runs", "-5"), 2)
    bad = write(tmp_path / "bad.toml", SCENARIO + UNCERTAINTY.replace("position_m", "positon_m"))
    assert "positon_m" in exits(run_module("stats", bad, "--out", tmp_path, "--no-plot"), 2).stderr


# --- sins check -----------------------------------------------------------------------------------


def final_dx(scenario: Path, tmp_path: Path) -> float:
    exits(run_module("run", scenario, "--out", tmp_path / "run"), 0)
    return abs(json.loads((tmp_path / "run" / "summary.json").read_text(encoding="utf-8"))["final"]["dx"])


def test_check_exits_0_when_met_and_1_when_not(scenario: Path, tmp_path: Path) -> None:
    dx = final_dx(scenario, tmp_path)
    loose = write(tmp_path / "loose.toml", f'[[requirement]]\nname = "range"\nquantity = "dx"\nlimit = {2 * dx}\n')
    tight = write(
        tmp_path / "tight.toml",
        f'[[requirement]]\nname = "range"\nquantity = "dx"\nlimit = {2 * dx}\n'
        f'[[requirement]]\nname = "tight range"\nquantity = "dx"\nat = "max"\nlimit = {dx / 2}\n',
    )
    proc = exits(run_module("check", scenario, "--requirements", loose, "--out", tmp_path / "loose"), 0)
    assert "range" in proc.stdout and "met" in proc.stdout
    verdict = json.loads((tmp_path / "loose" / "check.json").read_text(encoding="utf-8"))
    assert [r["met"] for r in verdict["results"]] == [True]
    assert verdict["results"][0]["achieved"] == pytest.approx(dx, rel=1e-9)
    assert verdict["results"][0]["margin"] == pytest.approx(dx, rel=1e-9)

    proc = exits(run_module("check", scenario, "--requirements", tight, "--out", tmp_path / "tight"), 1)
    assert "NOT MET" in proc.stdout and "tight range" in proc.stdout
    verdict = json.loads((tmp_path / "tight" / "check.json").read_text(encoding="utf-8"))
    assert [r["met"] for r in verdict["results"]] == [True, False]
    assert "allocation" in verdict and "uniform" in verdict


#: Every noise process, so the allocation lists every noise group (the longest name: 38 characters).
NOISE = """
[uncertainty.accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
velocity_random_walk_m_s_rt_h = [0.05, 0.05, 0.05]
bias_instability_m_s2 = [1e-4, 1e-4, 1e-4]
bias_correlation_s = [100.0, 100.0, 100.0]
acceleration_random_walk_m_s2_rt_h = [1e-3, 1e-3, 1e-3]

[uncertainty.gyro]
bias_deg_h = [1.0, 1.0, 1.0]
angle_random_walk_deg_rt_h = [0.1, 0.1, 0.1]
bias_instability_deg_h = [0.5, 0.5, 0.5]
bias_correlation_s = [100.0, 100.0, 100.0]
rate_random_walk_deg_h_rt_h = [0.5, 0.5, 0.5]
"""


def test_the_allocation_table_keeps_its_columns_with_long_group_names(tmp_path: Path) -> None:
    noisy = write(tmp_path / "n.toml", SCENARIO + '[uncertainty]\ndistribution = "normal"\n' + NOISE)
    req = write(tmp_path / "r.toml", '[[requirement]]\nquantity = "position_error_norm"\nlimit = 1e4\nbasis = "3sigma"')
    proc = exits(run_module("check", noisy, "--requirements", req, "--out", tmp_path / "o"), 0)
    table = proc.stdout[proc.stdout.index("allocation:") :].splitlines()[1:]
    rows = [line for line in table if line.startswith("  ")]
    groups = [line.split()[0] for line in rows]
    assert "accelerometer.acceleration_random_walk" in groups and "uniform" in groups, proc.stdout
    # Each value starts in one column, after the longest group's name and a space.
    starts = {len(line) - len(line[len(group) + 2 :].lstrip()) for line, group in zip(rows, groups)}
    assert starts == {2 + max(map(len, groups)) + 1}, proc.stdout


def test_check_bad_input_exits_2(scenario: Path, uncertain: Path, tmp_path: Path) -> None:
    bad = write(tmp_path / "bad.toml", '[[requirement]]\nquantity = "range"\nlimit = 1.0\n')
    assert (
        "requirement[0].quantity"
        in exits(run_module("check", scenario, "--requirements", bad, "--out", tmp_path), 2).stderr
    )
    exits(run_module("check", scenario, "--requirements", tmp_path / "missing.toml", "--out", tmp_path), 2)
    sigma = write(tmp_path / "sigma.toml", '[[requirement]]\nquantity = "dx"\nlimit = 1.0\nbasis = "3sigma"\n')
    assert "uncertainty" in exits(run_module("check", scenario, "--requirements", sigma, "--out", tmp_path), 2).stderr
    # with the [uncertainty] section the same 3-sigma requirement is judged (and fails: exit 1)
    exits(run_module("check", uncertain, "--requirements", sigma, "--out", tmp_path / "u"), 1)
    assert not (tmp_path / "check.json").exists()


# --- sins example ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def example(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("example")
    return out, exits(run_module("example", "--out", out, "--plots"), 0)


def test_example_prints_and_writes_its_budget(example: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, proc = example
    _, names, values = read_table(out / "budget.csv")
    assert (out / "budget.csv").read_text(encoding="utf-8").splitlines()[0] == BUDGET_HEADER
    total = dict(zip(NINE, values[names.index("total")]))
    # the article's 350 m, 25 m and 1 deg
    assert 300 < abs(total["dx"]) < 420 and 20 < abs(total["dz"]) < 32
    assert 0.8 < abs(total["dtheta"]) / (math.pi / 180) < 1.2
    text = proc.stdout.split("Which sources")[1]
    for component in ("dx [m]", "dz [m]", "dtheta [deg]"):
        assert component in text
    for k, component in ((0, "dx"), (2, "dz"), (7, "dtheta")):
        top3 = [names[j] for j in np.argsort(-np.abs(values[:33, k]))[:3] if values[j, k] != 0]
        section = text.split(f"{component} [")[1].split("\n", 4)
        for name in top3:
            assert name in "\n".join(section[:4]), f"{name} among the top 3 of {component}"
    # the pitch error is the 1 % gyro scale error over the ~100 deg pitch turn
    assert names[int(np.argmax(np.abs(values[:33, 7])))] == "gyro.scale.z"
    is_png(out / "budget.png")


def test_example_without_plots_writes_no_budget_figure(tmp_path: Path) -> None:
    exits(run_module("example", "--out", tmp_path), 0)
    assert (tmp_path / "budget.csv").is_file() and not (tmp_path / "budget.png").exists()


def test_help_lists_the_analysis_subcommands() -> None:
    proc = exits(run_module("--help"), 0)
    for command in ("budget", "stats", "check"):
        assert command in proc.stdout


def test_the_budget_example_script_runs() -> None:
    script = Path(__file__).resolve().parents[2] / "python" / "examples" / "budget_example.py"
    proc = subprocess.run(
        [sys.executable, "-W", "error", str(script)], capture_output=True, text=True, timeout=300, check=False
    )
    exits(proc, 0)
    assert "accelerometer.scale.x" in proc.stdout and "gyro.scale.z" in proc.stdout
    assert "allocation" in proc.stdout and "all requirements met" in proc.stdout
