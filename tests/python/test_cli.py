"""The command line (``sins`` console script and ``python -m sins``), run as a user runs it: in a
subprocess, against the installed wheel, checking the files it writes and its exit codes."""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

HEADER = "t,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z,x,y,z,vx,vy,vz,psi,theta,gamma"
ERROR_COLUMNS = HEADER.split(",")[1:13]
PNGS = ("inputs.png", "trajectory.png", "position_errors.png", "velocity_errors.png", "attitude_errors.png")
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
DEG = math.pi / 180.0


def run_module(*args: str | Path, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``python -W error -m sins ARGS``."""
    cmd = [sys.executable, "-W", "error", "-m", "sins", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=300, check=False)


def console_script() -> str:
    """The installed ``sins`` console script, beside the interpreter (a venv) or on PATH."""
    beside = Path(sys.executable).parent / ("sins.exe" if os.name == "nt" else "sins")
    found = str(beside) if beside.exists() else shutil.which("sins")
    assert found, "the `sins` console script is not installed (pyproject [project.scripts])"
    return found


def ok(proc: subprocess.CompletedProcess[str]) -> subprocess.CompletedProcess[str]:
    assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    return proc


def failed(proc: subprocess.CompletedProcess[str]) -> str:
    """Asserts exit code 2 with a one-line-style message and no traceback; returns stderr."""
    assert proc.returncode == 2, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr and "Traceback" not in proc.stdout, proc.stderr
    assert proc.stderr.strip(), "no message on stderr"
    return proc.stderr


def strict_json(path: Path) -> dict[str, Any]:
    def no_constant(name: str) -> None:
        raise ValueError(f"{path} holds {name}, which is not JSON")

    value = json.loads(path.read_text(encoding="utf-8"), parse_constant=no_constant)
    assert isinstance(value, dict)
    return value


def read_csv(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array(rows[1:], dtype=float)


def check_errors_csv(path: Path) -> np.ndarray:
    assert path.is_file(), path
    first_line = path.read_text(encoding="utf-8").splitlines()[0]
    assert first_line == HEADER
    header, data = read_csv(path)
    assert data.ndim == 2 and data.shape[1] == 22 and data.shape[0] >= 2
    assert np.all(np.isfinite(data))
    assert np.all(np.diff(data[:, 0]) > 0), "t must increase"
    return data


def check_summary(path: Path) -> dict[str, Any]:
    summary = strict_json(path)
    for key in ("final", "max_abs", "relative", "scenario", "method", "warnings"):
        assert key in summary, f"summary.json lacks {key!r}"
    for key in ("final", "max_abs"):
        assert list(summary[key]) == ERROR_COLUMNS
        assert all(isinstance(v, float) for v in summary[key].values())
    assert all(v >= 0 for v in summary["max_abs"].values())
    assert set(summary["relative"]) == {"dx_over_x", "dz_over_z"}
    assert isinstance(summary["scenario"], dict) and "duration_s" in summary["scenario"]
    assert isinstance(summary["warnings"], list)
    return summary


# --------------------------------------------------------------------------------------------
# The article's example


@pytest.fixture(scope="module")
def example(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess[str]]:
    out = tmp_path_factory.mktemp("example")
    return out, ok(run_module("example", "--out", out, "--plots", "--method", "both"))


def test_example_writes_the_csv_files(example: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, _ = example
    linear = check_errors_csv(out / "errors.csv")
    nonlinear = check_errors_csv(out / "errors_nonlinear.csv")
    assert linear.shape == nonlinear.shape
    np.testing.assert_array_equal(linear[:, 0], nonlinear[:, 0])
    np.testing.assert_allclose(linear[:, 13:], nonlinear[:, 13:], rtol=1e-12, atol=1e-9)  # same nominal
    # the linear model (8) agrees with the exact error to second order: a few per cent here
    scale = np.max(np.abs(nonlinear[:, 1:7]), axis=0)
    assert np.all(np.max(np.abs(linear[:, 1:7] - nonlinear[:, 1:7]), axis=0) <= 0.1 * scale + 1e-6)


def test_example_summary(example: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    out, _ = example
    summary = check_summary(out / "summary.json")
    linear = check_errors_csv(out / "errors.csv")
    final = dict(zip(ERROR_COLUMNS, linear[-1, 1:13]))
    for name in ERROR_COLUMNS:
        assert summary["final"][name] == pytest.approx(final[name], rel=1e-9, abs=1e-12)
        # the CSV may be thinned by output_every, the maxima come from the same rows
        assert summary["max_abs"][name] >= abs(final[name]) * (1 - 1e-12)
    for key, c in (("dx_over_x", 0), ("dz_over_z", 2)):
        error, nominal = linear[-1, 1 + c], linear[-1, 13 + c]
        if nominal == 0:
            assert summary["relative"][key] is None
        else:
            assert summary["relative"][key] == pytest.approx(abs(error) / abs(nominal), rel=1e-9)
    assert "nonlinear" in summary
    assert list(summary["nonlinear"]["final"]) == ERROR_COLUMNS
    assert len(summary["article_comparison"]) == 6


def test_example_figures_within_a_factor_1_5_of_the_article(
    example: tuple[Path, subprocess.CompletedProcess[str]],
) -> None:
    out, proc = example
    summary = strict_json(out / "summary.json")
    rows = summary["article_comparison"]
    published = [18.0, 350.0, 1.5, 25.0, 5.0, 1.0]
    assert [row["article"] for row in rows] == pytest.approx(published)
    for row in rows:
        assert set(row) >= {"name", "unit", "article", "computed", "ratio"}
        assert row["ratio"] == pytest.approx(row["computed"] / row["article"], rel=1e-9)
        assert 1 / 1.5 <= row["ratio"] <= 1.5, f"{row['name']}: {row['computed']} {row['unit']} vs {row['article']}"
        assert row["name"] in proc.stdout, "the table names every figure"
    # the table's figures are the summary's, in the article's order and units
    percent = {"%": 100.0}
    m, rel, final = summary["max_abs"], summary["relative"], summary["final"]
    expected = [
        m["dvx"],
        m["dx"],
        rel["dx_over_x"] * percent.get(rows[2]["unit"], 1.0),
        abs(final["dz"]),
        rel["dz_over_z"] * percent.get(rows[4]["unit"], 1.0),
        abs(final["dtheta"]) / (DEG if rows[5]["unit"] == "deg" else 1.0),
    ]
    assert [row["computed"] for row in rows] == pytest.approx(expected, rel=1e-9)


def test_example_plots_are_png_images(example: tuple[Path, subprocess.CompletedProcess[str]]) -> None:
    import matplotlib.image

    out, _ = example
    for name in PNGS:
        path = out / name
        assert path.is_file() and path.stat().st_size > 10_000, path
        assert path.read_bytes()[:8] == PNG_MAGIC
        image = matplotlib.image.imread(path)
        assert image.ndim == 3 and image.shape[0] >= 300 and image.shape[1] >= 400 and image.shape[2] in (3, 4)
        assert float(np.std(image[..., :3])) > 0.01, f"{name} is blank"


def test_example_scenario_file_reproduces_the_run(
    example: tuple[Path, subprocess.CompletedProcess[str]], tmp_path: Path
) -> None:
    out, _ = example
    ok(run_module("run", out / "scenario.toml", "--out", tmp_path))
    again, first = check_errors_csv(tmp_path / "errors.csv"), check_errors_csv(out / "errors.csv")
    np.testing.assert_allclose(again, first, rtol=1e-12, atol=0)


def test_console_script(tmp_path: Path) -> None:
    proc = ok(
        subprocess.run(
            [console_script(), "example", "--out", str(tmp_path)],
            capture_output=True,
            text=True,
            timeout=300,
            check=False,
        )
    )
    assert "article" in proc.stdout and "ratio" in proc.stdout
    check_errors_csv(tmp_path / "errors.csv")
    assert check_summary(tmp_path / "summary.json")["method"] == "linear"
    assert not (tmp_path / "errors_nonlinear.csv").exists()
    assert not (tmp_path / "inputs.png").exists(), "no plots without --plots"


def test_help_lists_the_subcommands() -> None:
    proc = ok(run_module("--help"))
    assert "run" in proc.stdout and "example" in proc.stdout


# --------------------------------------------------------------------------------------------
# `sins run` with a scenario file


def write_scenario(path: Path, text: str) -> Path:
    path.write_text(text.strip() + "\n", encoding="utf-8")
    return path


FLIGHT_CSV_SCENARIO = """
duration_s = 20.0
step_s = 0.01
output_every = 5

[initial]
position_m = [0.0, 0.0, 0.0]
velocity_m_s = [0.0, 0.0, 0.0]
attitude_deg = [0.0, 80.0, 0.0]

[flight]
csv = "data/flight.csv"

[initial_errors]
velocity_m_s = [0.1, 0.0, 0.0]

[accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
scale = [0.01, 0.01, 0.01]
nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]

[gyro]
bias_deg_h = [1.0, 1.0, 1.0]
scale = [0.01, 0.01, 0.01]
nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
"""


def test_run_with_a_relative_flight_csv_and_both_methods(tmp_path: Path) -> None:
    (tmp_path / "data").mkdir()
    with (tmp_path / "data" / "flight.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(["t_s", "ax_m_s2", "ay_m_s2", "az_m_s2", "wx_rad_s", "wy_rad_s", "wz_rad_s"])
        for t in np.linspace(0.0, 20.0, 201):
            w.writerow([t, 25.0 + 0.2 * t, 0.0, 0.1, 0.0, 0.002, -0.02])
    scenario = write_scenario(tmp_path / "scenario.toml", FLIGHT_CSV_SCENARIO)
    out = tmp_path / "out" / "nested"
    # the CSV path is taken from the scenario's folder, not from the working directory
    proc = ok(run_module("run", scenario, "--out", out, "--method", "both", cwd=Path(scenario.anchor)))
    assert "errors.csv" in proc.stdout
    linear = check_errors_csv(out / "errors.csv")
    nonlinear = check_errors_csv(out / "errors_nonlinear.csv")
    assert linear.shape == nonlinear.shape == (20 * 100 // 5 + 1, 22)
    assert linear[-1, 0] == pytest.approx(20.0)
    summary = check_summary(out / "summary.json")
    assert summary["method"] == "both"
    assert list(summary["nonlinear"]["final"]) == ERROR_COLUMNS
    assert summary["nonlinear"]["final"]["dx"] == pytest.approx(nonlinear[-1, 1], rel=1e-9)
    assert "article_comparison" not in summary
    # the linear and the exact error agree to second order in the error sizes
    assert summary["final"]["dx"] == pytest.approx(summary["nonlinear"]["final"]["dx"], rel=0.05)
    assert summary["scenario"]["accelerometer"]["bias_m_s2"] == [0.01, 0.01, 0.01]
    assert not (out / "inputs.png").exists()


SEGMENT_SCENARIO = """
duration_s = {duration}
step_s = 0.01
output_every = 10

[gravity]
mu_m3_s2 = 0.0

[initial]
attitude_deg = [0.0, 0.0, 0.0]

[[flight.segment]]
duration_s = {duration}
accel_m_s2 = [{ax}, 0.0, 0.0]
rate_deg_s = [0.0, 0.0, 0.0]

[accelerometer]
bias_m_s2 = [{bias}, 0.0, 0.0]

[gyro]
bias_deg_h = [0.0, 0.0, {gyro}]
"""


def test_constant_accelerometer_bias_gives_the_closed_form(tmp_path: Path) -> None:
    """No gravity, no rotation, a bias b along x: dvx = b t, dx = b t^2 / 2 (RK4 exact), the rest 0."""
    b, t = 0.01, 10.0
    scenario = write_scenario(tmp_path / "bias.toml", SEGMENT_SCENARIO.format(duration=t, ax=5.0, bias=b, gyro=0.0))
    ok(run_module("run", scenario, "--out", tmp_path / "out", "--method", "both"))
    summary = check_summary(tmp_path / "out" / "summary.json")
    for s in (summary, summary["nonlinear"]):
        final = s["final"]
        assert final["dvx"] == pytest.approx(b * t, rel=1e-10)
        assert final["dx"] == pytest.approx(b * t**2 / 2, rel=1e-10)
        assert s["max_abs"]["dx"] == pytest.approx(b * t**2 / 2, rel=1e-10)
        for name in ("dy", "dz", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z"):
            assert final[name] == pytest.approx(0.0, abs=1e-12), name
        x = 5.0 * t**2 / 2
        assert s["relative"]["dx_over_x"] == pytest.approx(b / 5.0, rel=1e-10)
        assert s["relative"]["dz_over_z"] is None, "z = 0 all along: no relative error"
    data = check_errors_csv(tmp_path / "out" / "errors.csv")
    np.testing.assert_allclose(data[:, 1], b * data[:, 0] ** 2 / 2, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(data[:, 13], 5.0 * data[:, 0] ** 2 / 2, rtol=1e-10, atol=1e-13)
    assert data[-1, 13] == pytest.approx(x)


def test_constant_gyro_bias_gives_the_pitch_error(tmp_path: Path) -> None:
    """Level, at rest in zero gravity, a z-gyro bias of 36 deg/h over 100 s: the body turns about z
    (pitch in eq. (2)) by 1 deg. phi_z is exactly b t; eq. (9) on the linear A + dA carries
    asin(b t) (relative excess (b t)^2/6); the exact error is b t."""
    rate_deg_h, t = 36.0, 100.0
    expected = rate_deg_h / 3600.0 * t * DEG
    scenario = write_scenario(
        tmp_path / "gyro.toml", SEGMENT_SCENARIO.format(duration=t, ax=0.0, bias=0.0, gyro=rate_deg_h)
    )
    ok(run_module("run", scenario, "--out", tmp_path / "out", "--method", "both"))
    summary = check_summary(tmp_path / "out" / "summary.json")
    linear, exact = summary["final"], summary["nonlinear"]["final"]
    assert linear["phi_z"] == pytest.approx(expected, rel=1e-10)
    assert linear["dtheta"] == pytest.approx(math.asin(expected), rel=1e-10)
    assert exact["dtheta"] == pytest.approx(expected, rel=1e-10)
    assert exact["phi_z"] == pytest.approx(expected, rel=1e-3)
    for name in ("dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dgamma"):
        assert linear[name] == pytest.approx(0.0, abs=1e-12), name


# --------------------------------------------------------------------------------------------
# Bad input: exit code 2, a message naming the fault, never a traceback

GOOD = SEGMENT_SCENARIO.format(duration=10.0, ax=5.0, bias=0.01, gyro=0.0)


@pytest.mark.parametrize(
    ("text", "named"),
    [
        (GOOD.replace("bias_deg_h", "bias_deg_hr"), "bias_deg_hr"),
        (GOOD.replace("output_every = 10", "output_every = 10\nstep_size = 0.1"), "step_size"),
        (GOOD.replace("duration_s = 10.0\nstep_s", "duration_s = nan\nstep_s"), "duration_s"),
        (GOOD.replace("step_s = 0.01", "step_s = nan"), "step_s"),
        (GOOD.replace("bias_m_s2 = [0.01, 0.0, 0.0]", "bias_m_s2 = [0.01, nan, 0.0]"), "accelerometer.bias"),
        (GOOD.replace("step_s = 0.01", "step_s = 0.0"), "step_s"),
        (GOOD.replace("step_s = 0.01", "step_s = -0.01"), "step_s"),
        (GOOD.replace("output_every = 10", "output_every = 0"), "output_every"),
        (GOOD.replace("mu_m3_s2 = 0.0", 'mu_m3_s2 = "big"'), "mu_m3_s2"),
        (GOOD.replace("[[flight.segment]]", "[[flight.segmnt]]"), "segmnt"),
    ],
    ids=[
        "unknown-key",
        "unknown-top-key",
        "nan-duration",
        "nan-step",
        "nan-bias",
        "zero-step",
        "negative-step",
        "zero-output-every",
        "wrong-type",
        "unknown-table",
    ],
)
def test_bad_scenario_exits_2_naming_the_key(tmp_path: Path, text: str, named: str) -> None:
    scenario = write_scenario(tmp_path / "bad.toml", text)
    message = failed(run_module("run", scenario, "--out", tmp_path / "out"))
    assert named in message
    assert not (tmp_path / "out" / "errors.csv").exists()


def test_missing_scenario_file_exits_2(tmp_path: Path) -> None:
    message = failed(run_module("run", tmp_path / "nowhere.toml", "--out", tmp_path / "out"))
    assert "nowhere.toml" in message


def test_missing_flight_csv_exits_2_naming_it(tmp_path: Path) -> None:
    scenario = write_scenario(tmp_path / "s.toml", FLIGHT_CSV_SCENARIO.replace("data/flight.csv", "missing.csv"))
    assert "missing.csv" in failed(run_module("run", scenario, "--out", tmp_path / "out"))


def test_bad_flight_csv_row_exits_2(tmp_path: Path) -> None:
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "flight.csv").write_text(
        "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s\n0,1,0,0,0,0,0\n10,1,0,zero,0,0,0\n20,1,0,0,0,0,0\n",
        encoding="utf-8",
    )
    scenario = write_scenario(tmp_path / "s.toml", FLIGHT_CSV_SCENARIO)
    assert "az_m_s2" in failed(run_module("run", scenario, "--out", tmp_path / "out"))


def test_unwritable_output_exits_2(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder", encoding="utf-8")
    failed(run_module("example", "--out", blocker / "out"))


def test_bad_command_line_exits_2(tmp_path: Path) -> None:
    failed(run_module("run", "--out", tmp_path))  # no scenario
    failed(run_module("example"))  # no --out
    failed(run_module("example", "--out", tmp_path, "--method", "quadratic"))


def test_plots_without_matplotlib_exit_2_with_a_hint(tmp_path: Path) -> None:
    code = (
        "import sys; sys.modules['matplotlib'] = None\n"
        "from sins.cli import main\n"
        f"sys.exit(main(['example', '--out', {str(tmp_path / 'out')!r}, '--plots']))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-W", "error", "-c", code], capture_output=True, text=True, timeout=300, check=False
    )
    assert "matplotlib" in failed(proc)
    assert not (tmp_path / "out" / "errors.csv").exists(), "fails before running, not after"
