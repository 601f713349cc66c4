"""The command line's rules of issue 8 (items 13, 17, 18, 20, 22): flags named in messages, integers
printed as integers, ``--plots``/``--no-plot`` on every command, the cost limit and progress lines of
``sins stats``, relative figures only with a meaningful denominator, numbers as printed, ``sins
batch`` and ``sins stats --at``. Run in-process through ``sins.cli.main`` (the subprocess behaviour
of the same commands is pinned by test_cli.py and test_cli_analysis.py)."""

from __future__ import annotations

import csv
import io
import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins
from sins import cli
from sins.cli import stats as stats_cli

SCENARIO = """
duration_s = 2.0
step_s = 0.01
output_every = 10

[initial]
attitude_deg = [10.0, 30.0, 5.0]
velocity_m_s = [100.0, 50.0, 20.0]

[[flight.segment]]
duration_s = 2.0
accel_m_s2 = [20.0, 0.5, -0.5]
rate_deg_s = [1.0, -1.0, 2.0]

[accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
scale = [0.01, 0.01, 0.01]

[uncertainty]
distribution = "normal"

[uncertainty.accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
"""

#: A vertical launch: x and z stay (numerically) zero, so dx/x means nothing.
VERTICAL = """
duration_s = 0.3
step_s = 0.1

[initial]
attitude_deg = [0.0, 90.0, 0.0]

[[flight.segment]]
duration_s = 0.3
accel_m_s2 = [30.0, 0.0, 0.0]

[accelerometer]
bias_m_s2 = [0.01, 0.01, 0.0]
"""


def main(*args: Any) -> int:
    return cli.main([str(a) for a in args])


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SCENARIO, encoding="utf-8")
    return path


# --- 13. the flag in messages; integers as integers -------------------------------------------------


@pytest.mark.parametrize("command", ["budget", "stats"])
def test_at_nan_names_the_flag(command: str, scenario: Path, tmp_path: Path, capsys: Any) -> None:
    with pytest.raises(SystemExit) as exited:
        main(command, scenario, "--out", tmp_path / "o", "--at", "nan")
    assert exited.value.code == 2
    err = capsys.readouterr().err
    assert "argument --at" in err and "'nan'" in err and "at_s" not in err


def test_at_outside_the_run_names_the_flag_with_the_time_as_typed(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    assert main("budget", scenario, "--out", tmp_path / "o", "--at", "10") == 2
    err = capsys.readouterr().err
    assert "--at = 10 is invalid" in err and "10.0" not in err
    assert main("stats", scenario, "--out", tmp_path / "o", "--at", "10") == 2
    err = capsys.readouterr().err
    assert "--at = 10 is invalid" in err and "10.0" not in err


def test_runs_1_prints_an_integer(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    assert main("stats", scenario, "--out", tmp_path / "o", "--runs", "1") == 2
    err = capsys.readouterr().err
    assert "--runs 1 is invalid" in err and "1.0" not in err
    assert cli.integers_as_integers("runs = 1.0 is invalid; step_s = 0.5; t = 2.0e3") == (
        "runs = 1 is invalid; step_s = 0.5; t = 2.0e3"
    )


# --- 17. --plots and --no-plot on every command -----------------------------------------------------


def test_every_command_takes_plots_and_no_plot_keeping_its_default(scenario: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    req = tmp_path / "req.toml"
    req.write_text('[[requirement]]\nquantity = "dx"\nlimit = 1000.0\n', encoding="utf-8")
    params = tmp_path / "p.csv"
    params.write_text(",".join(sins.PARAMETER_NAMES) + "\n" + ",".join(["0"] * 24) + "\n", encoding="utf-8")
    commands = {
        "run": ([scenario], "position_errors.png", False),
        "example": ([], "position_errors.png", False),
        "budget": ([scenario], "budget.png", True),
        "stats": ([scenario], "stats.png", True),
        "check": ([scenario, "--requirements", req], "check.png", False),
        "batch": ([scenario, "--params", params], "batch.png", False),
    }
    for command, (args, figure, default) in commands.items():
        for flags, drawn in (([], default), (["--plots"], True), (["--no-plot"], False)):
            out = tmp_path / f"{command}{len(flags)}{drawn}"
            assert main(command, *args, "--out", out, *flags) == 0, (command, flags)
            assert (out / figure).exists() == drawn, (command, flags)


def test_plots_and_no_plot_together_are_refused(scenario: Path, tmp_path: Path) -> None:
    with pytest.raises(SystemExit) as exited:
        main("run", scenario, "--out", tmp_path / "o", "--plots", "--no-plot")
    assert exited.value.code == 2


# --- 18. the cost of sins stats, progress, --method both, relative figures, numbers -----------------


def test_stats_refuses_a_monte_carlo_past_the_limit_without_no_time_limit(
    scenario: Path, tmp_path: Path, capsys: Any
) -> None:
    assert main("stats", scenario, "--out", tmp_path / "o", "--runs", "1000000000000") == 2
    err = capsys.readouterr().err
    assert "--runs 1000000000000 would take about" in err and "--no-time-limit" in err and "600 s" in err
    assert "--force" not in err
    assert not (tmp_path / "o" / "stats.csv").exists()


def test_stats_runs_past_the_limit_with_no_time_limit_and_not_with_force(
    scenario: Path, tmp_path: Path, capsys: Any, monkeypatch: Any
) -> None:
    monkeypatch.setattr(stats_cli, "STATS_LIMIT_S", 1e-6)
    monkeypatch.setattr(stats_cli, "CALIBRATE_ABOVE_RUNS", 10)
    assert main("stats", scenario, "--out", tmp_path / "o", "--runs", "1000", "--no-plot") == 2
    assert "--no-time-limit" in capsys.readouterr().err
    # --force is for files only: it no longer lifts the time limit.
    assert main("stats", scenario, "--out", tmp_path / "o", "--runs", "1000", "--no-plot", "--force") == 2
    assert main("stats", scenario, "--out", tmp_path / "o", "--runs", "1000", "--no-plot", "--no-time-limit") == 0
    capsys.readouterr()
    with pytest.raises(SystemExit):
        main("stats", "--help")
    help_text = " ".join(capsys.readouterr().out.split())
    force_help = help_text.split("--force overwrite files", 1)[1].split(" --", 1)[0]
    assert "time" not in force_help and "limit" not in force_help, force_help
    assert "--no-time-limit run a computation estimated to take more than" in help_text


def test_a_negative_count_reads_the_same_on_the_command_line_and_in_python(
    scenario: Path, tmp_path: Path, capsys: Any
) -> None:
    with pytest.raises(SystemExit):
        main("stats", scenario, "--out", tmp_path / "o", "--runs", "-1")
    assert "argument --runs: -1 is invalid: must be an integer from 0 to 2**64 - 1" in capsys.readouterr().err
    with pytest.raises(sins.SinsError) as refused:
        sins.statistics(sins.Scenario.from_toml(str(scenario)), runs=-1)
    assert str(refused.value) == "runs = -1 is invalid: must be an integer from 0 to 2**64 - 1"


def test_the_stats_time_estimate_does_not_follow_the_load_of_the_machine(scenario: Path, monkeypatch: Any) -> None:
    # A loaded machine stretches the wall time of the calibration (here 4 times, as 8 programs
    # on 2 cores do) but not its CPU time: the estimate, and so the refusal, stays.
    s = sins.Scenario.from_toml(str(scenario))
    monkeypatch.setattr(stats_cli, "CALIBRATE_ABOVE_RUNS", 10)
    idle = [cli.estimate_stats_seconds(s, 100_000, 0, "all", 0) for _ in range(3)]
    real = time.perf_counter
    monkeypatch.setattr(time, "perf_counter", lambda: 4.0 * real())
    loaded = [cli.estimate_stats_seconds(s, 100_000, 0, "all", 0) for _ in range(3)]
    assert 0.5 < min(loaded) / min(idle) < 2.0, (idle, loaded)


def test_progress_on_a_non_terminal_prints_lines_as_it_goes() -> None:
    stream = io.StringIO()
    progress = cli.Progress(stream, interval_s=0.0)
    for done in (100, 200, 300):
        progress("linear", done, 400)
    progress("linear", 400, 400)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 4, lines
    assert lines[0].startswith("sins: Monte Carlo (linear model): 100/400 samples (25 %)") and "left" in lines[0]
    assert lines[-1].startswith("sins: Monte Carlo (linear model): 400 samples in")
    assert "\r" not in stream.getvalue()
    quiet = io.StringIO()
    slow = cli.Progress(quiet)  # the default interval: nothing before the end of a fast stage
    slow("linear", 100, 400)
    slow("linear", 400, 400)
    assert len(quiet.getvalue().splitlines()) == 1


def test_example_with_both_methods_says_both(tmp_path: Path, capsys: Any) -> None:
    assert main("example", "--out", tmp_path / "o", "--method", "both") == 0
    out = capsys.readouterr().out
    assert "(method: linear and nonlinear)" in out and "(method: linear)" not in out


def test_a_relative_figure_needs_a_meaningful_denominator(tmp_path: Path, capsys: Any) -> None:
    path = tmp_path / "v.toml"
    path.write_text(VERTICAL, encoding="utf-8")
    assert main("run", path, "--out", tmp_path / "o") == 0
    out = capsys.readouterr().out
    summary = json.loads((tmp_path / "o" / "summary.json").read_text(encoding="utf-8"))
    assert summary["relative"] == {"dx_over_x": None, "dz_over_z": None}
    assert "below 1 % of the distance flown" in summary["relative_notes"]["dx_over_x"]
    assert summary["distance_flown_m"] == pytest.approx(0.5 * (30.0 - 9.82) * 0.3**2, rel=0.01)  # less gravity
    assert "dx/x = n/a (|x| at the end" in out and "e+" not in out.split("dx/x")[1]
    # The article's example keeps both of its figures (x = 25 km, z = 461 m of 27 km flown).
    assert main("example", "--out", tmp_path / "ex") == 0
    example = json.loads((tmp_path / "ex" / "summary.json").read_text(encoding="utf-8"))
    assert example["relative"]["dx_over_x"] == pytest.approx(0.0142, rel=0.01)
    assert example["relative"]["dz_over_z"] == pytest.approx(0.0572, rel=0.01)
    assert example["relative_notes"] == {}


def test_numbers_print_in_shortest_form_and_zero_as_0(tmp_path: Path, capsys: Any) -> None:
    assert cli.format_time(0.1 * 3) == "0.3" and cli.format_time(0.09999999999999999) == "0.1"
    assert cli.format_time(66.0) == "66" and cli.format_time(-0.0) == "0"
    assert cli.format_number(-0.0) == "0" and cli.format_number(-1e-300, "+.4g") == "-1e-300"
    assert cli.format_number(-0.00001, ".2f") == "0"
    path = tmp_path / "v.toml"
    path.write_text(VERTICAL, encoding="utf-8")
    assert main("run", path, "--out", tmp_path / "o") == 0
    assert main("budget", path, "--out", tmp_path / "b", "--no-plot", "--at", "0.1") == 0
    # The numbers, not the paths: pytest's first temporary folder is .../pytest-0/, whose "-0" is
    # no signed zero.
    out = capsys.readouterr().out.replace(str(tmp_path), "TMP")
    assert "t_end = 0.3 s" in out and "t = 0.1 s" in out
    assert not re.findall(r"(?<![\d.])[-+]0(?:\.0*)?(?![\d.e])", out), "a signed zero is printed"


# --- 20. sins batch ---------------------------------------------------------------------------------


def _params_csv(path: Path, rows: list[list[Any]], names: tuple[str, ...] = sins.PARAMETER_NAMES) -> Path:
    with path.open("w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(names)
        w.writerows(rows)
    return path


def test_batch_writes_one_row_of_final_errors_per_parameter_row(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    s = sins.Scenario.from_toml(scenario)
    p = s.sensor_parameters()
    names = sins.PARAMETER_NAMES[::-1]  # any column order
    params = _params_csv(tmp_path / "p.csv", [list(p[::-1]), list(2 * p[::-1])], names)
    assert main("batch", scenario, "--params", params, "--out", tmp_path / "o") == 0
    with (tmp_path / "o" / "batch.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == ["row", "t", *sins.PARAMETER_NAMES, *sins.COMPONENTS, "error"]
    single = sins.run(s)
    # Linear final values come from the sensitivities: equal to rounding (README, batch engine).
    assert float(rows[0]["dx"]) == pytest.approx(single.dr[-1, 0], rel=1e-12)
    assert float(rows[0]["dgamma"]) == pytest.approx(single.dangles[-1, 2], abs=1e-12 * abs(single.dangles).max())
    assert float(rows[1]["accelerometer.bias.y"]) == 2 * p[1]
    assert [r["error"] for r in rows] == ["", ""]
    assert "2 ran, 0 bad" in capsys.readouterr().out


def test_batch_keeps_the_good_rows_and_reports_the_bad_ones(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    good = [0.0] * 24
    not_a_number = [0.0] * 24
    not_a_number[3] = "abc"
    nan = [0.0] * 24
    nan[5] = "nan"
    absurd = [0.0] * 24
    absurd[3] = 1e300  # read, then refused by its run
    params = _params_csv(tmp_path / "p.csv", [good, not_a_number, good[:5], nan, good, absurd])
    assert main("batch", scenario, "--params", params, "--out", tmp_path / "o") == 1
    captured = capsys.readouterr()
    with (tmp_path / "o" / "batch.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 6
    errors = [r["error"] for r in rows]
    assert errors[0] == errors[4] == ""
    assert errors[1] == "line 3: accelerometer.scale.x = 'abc' is not a number"
    assert errors[2] == "line 4: 5 fields; the header has 24"
    # Every bad row names its line, as its column is spelt in the header.
    assert errors[3].startswith("line 5: accelerometer.scale.z (column 5) is not finite")
    assert errors[5].startswith("line 7: accelerometer.scale.x (column 3) = 1e300 is invalid")
    assert np.isfinite(float(rows[4]["dx"])) and np.isnan(float(rows[1]["dx"]))
    for row in (1, 2, 3, 5):
        assert f"sins: params row {row}: line {row + 2}: " in captured.err
    assert "2 ran, 4 bad" in captured.out


@pytest.mark.parametrize(
    "header, message",
    [
        (("accelerometer.bias.x", "bogus"), "unknown column 'bogus'"),
        (sins.PARAMETER_NAMES[:-1], "missing column 'gyro.nonorthogonality.phi6'"),
        (sins.PARAMETER_NAMES + sins.PARAMETER_NAMES[:1], "column 'accelerometer.bias.x' appears twice"),
    ],
)
def test_batch_with_a_bad_header_exits_2_naming_the_column(
    header: tuple[str, ...], message: str, scenario: Path, tmp_path: Path, capsys: Any
) -> None:
    params = _params_csv(tmp_path / "p.csv", [], header)
    assert main("batch", scenario, "--params", params, "--out", tmp_path / "o") == 2
    assert message in capsys.readouterr().err


def test_batch_without_a_params_file_exits_2(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    assert main("batch", scenario, "--params", tmp_path / "none.csv", "--out", tmp_path / "o") == 2
    assert "none.csv" in capsys.readouterr().err


# --- 22. sins stats --at ----------------------------------------------------------------------------


def test_stats_at_end_writes_the_final_time_only(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    assert main("stats", scenario, "--out", tmp_path / "all", "--runs", "200", "--no-plot") == 0
    assert main("stats", scenario, "--out", tmp_path / "end", "--runs", "200", "--no-plot", "--at", "end") == 0
    assert main("stats", scenario, "--out", tmp_path / "one", "--runs", "200", "--no-plot", "--at", "1.04") == 0
    out = capsys.readouterr().out
    assert "at t = 1 s" in out

    def read(name: str) -> list[dict[str, str]]:
        with (tmp_path / name / "stats.csv").open(newline="", encoding="utf-8") as f:
            return list(csv.DictReader(f))

    full, end, one = read("all"), read("end"), read("one")
    assert len(end) == 1 and len(one) == 1 and len(full) == 21
    assert end[0] == full[-1]
    assert one[0] == full[10]
