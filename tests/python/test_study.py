"""``sins study`` (issue 12): the study file's cases and errors, ``study.csv`` and ``study.png``, the
same rows on a Dask ``LocalCluster`` and in this process without Dask, Ctrl-C keeping the finished
rows. Run as a subprocess against the installed wheel."""

from __future__ import annotations

import csv
import importlib
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from test_dask import write_study

import sins

study_module = importlib.import_module("sins.study")


def run_cli(*args: str | Path, no_dask: bool = False) -> subprocess.CompletedProcess[str]:
    code = (
        "import sys\n"
        + ("sys.modules['dask'] = None\n" if no_dask else "")
        + ("from sins.cli import main\nsys.exit(main(sys.argv[1:]))")
    )
    cmd = [sys.executable, "-c", code, *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)


def read_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def test_study_writes_one_row_per_case_the_same_with_and_without_dask(tmp_path: Path) -> None:
    path = write_study(tmp_path)
    on_cluster = run_cli("study", path, "--out", tmp_path / "cluster", "--workers", "2")
    # Three cases fail (a missing file, an unknown key twice): exit 1, every other row written.
    assert on_cluster.returncode == 1, on_cluster.stderr
    assert "LocalCluster of 2 workers" in on_cluster.stderr
    assert on_cluster.stderr.count("sins: case ") == 6 and "case 6/6" in on_cluster.stderr
    rows = read_csv(tmp_path / "cluster" / "study.csv")
    header = list(rows[0])
    components = list(sins.COMPONENTS)
    assert header[:4] == ["case", "status", "error", "seconds"]
    assert header[4:16] == [f"3sigma_{c}" for c in components]
    assert header[16:28] == [f"mc_3sigma_{c}" for c in components]
    assert header[28:40] == [f"nl_3sigma_{c}" for c in components]
    assert header[40:44] == [f"final position_{w}" for w in ("achieved", "limit", "margin", "verdict")]
    assert len(header) == 49 and header[44].endswith("_achieved")
    # The validity warnings last (a tactical study's spreads stay inside the linear model's reach).
    assert header[48] == "warnings" and all(r["warnings"] == "" for r in rows)
    assert [r["status"] for r in rows] == ["ok", "error", "ok", "ok", "error", "error"]
    assert "no_such_scenario.toml" in rows[1]["error"] and "bias_deg_hh" in rows[4]["error"]
    assert rows[0]["final position_limit"] == "5.0" and rows[0]["final position_verdict"] in ("met", "not met")
    assert (tmp_path / "cluster" / "study.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # The time of each case's line counts from the study's start, as its closing total does.
    so_far = [float(m) for m in re.findall(r"; ([\d.]+) s so far\)", on_cluster.stderr)]
    closing = re.search(r"6 of 6 cases in ([\d.]+) s", on_cluster.stdout)
    assert closing is not None, on_cluster.stdout
    total = float(closing.group(1))
    assert len(so_far) == 6 and so_far == sorted(so_far) and so_far[-1] <= total + 0.05, (so_far, total)

    in_process = run_cli("study", path, "--out", tmp_path / "local", "--no-plot", no_dask=True)
    assert in_process.returncode == 1, in_process.stderr
    assert "Dask is not installed" in in_process.stderr and "same results" in in_process.stderr
    again = read_csv(tmp_path / "local" / "study.csv")
    # Every number as written (repr of the float): the same bits.
    assert [{k: v for k, v in r.items() if k != "seconds"} for r in again] == [
        {k: v for k, v in r.items() if k != "seconds"} for r in rows
    ]
    assert not (tmp_path / "local" / "study.png").exists()


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[study]\nrunz = 3\n", "study.runz: unknown key"),
        ("[study]\nruns = 1\n[[study.scenario]]\npath = 'base.toml'\n", "study.runs = 1 is invalid"),
        ("[study]\n", "the study has no cases"),
        ("[grid]\nbase = 'base.toml'\nalternative = 1\n", "[grid]: unknown key 'alternative'"),
        ("[grid]\nbase = 'base.toml'\n[grid.alternatives.gyro]\nfast = 3\n", "[grid.alternatives.gyro.fast] must be"),
        ("[[study.scenario]]\npath = 'base.toml'\n[[study.scenario]]\npath = 'base.toml'\n", "'base' appears twice"),
        ("not toml [", "not valid TOML"),
    ],
)
def test_a_bad_study_file_exits_2_naming_the_key(tmp_path: Path, text: str, message: str) -> None:
    write_study(tmp_path)
    bad = tmp_path / "bad.toml"
    bad.write_text(text, encoding="utf-8")
    proc = run_cli("study", bad, "--out", tmp_path / "out", "--no-plot", no_dask=True)
    assert proc.returncode == 2 and message in proc.stderr, proc.stderr
    assert "Traceback" not in proc.stderr


def test_a_grid_of_several_sections_names_its_cases_and_reaches_the_scenario(tmp_path: Path) -> None:
    write_study(tmp_path)
    spec = study_module.load(
        {
            "study": {"runs": 0},
            "grid": {
                "base": "base.toml",
                "alternatives": {
                    "imu": {
                        "a": {"gyro": {"bias_deg_h": [7.0, 7.0, 7.0]}, "uncertainty": {"gyro": {"scale": [0.0] * 3}}},
                        "b": {"accelerometer": {"scale": [0.0, 0.0, 0.0]}},
                    },
                    "scenario": {"short": {"duration_s": 2.0}},
                },
            },
        },
        base_dir=tmp_path,
    )
    assert [c.name for c in spec.cases] == ["base/imu=a/scenario=short", "base/imu=b/scenario=short"]
    a = spec.cases[0].scenario.to_dict()
    assert a["gyro"]["bias_deg_h"] == [7.0, 7.0, 7.0] and a["duration_s"] == 2.0
    assert a["uncertainty"]["gyro"]["scale"] == [0.0] * 3 and a["uncertainty"]["gyro"]["bias_deg_h"] == [1.0] * 3
    assert spec.cases[1].scenario.to_dict()["accelerometer"]["scale"] == [0.0, 0.0, 0.0]


def test_ctrl_c_in_a_rerun_keeps_the_earlier_study_and_writes_the_finished_rows_beside_it(tmp_path: Path) -> None:
    path = write_study(tmp_path, runs=0, nonlinear_runs=60000)  # about 2 s a case
    out = tmp_path / "out"
    # The complete study first (three cases fail by design: exit 1).
    complete = run_cli("study", path, "--out", out, "--workers", "2")
    assert complete.returncode == 1, complete.stderr
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(read_csv(out / "study.csv")) == 6 and "study.png" in before
    code = "import sys\nfrom sins.cli import main\nsys.exit(main(sys.argv[1:]))"
    args = [sys.executable, "-c", code, "study", str(path), "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(args, stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert proc.stderr is not None
    lines = []
    started = time.monotonic()
    while time.monotonic() - started < 120:
        line = proc.stderr.readline()
        lines.append(line)
        # The failed cases finish at once; stop after the first computed one.
        if line.startswith("sins: case ") and "error" not in line:
            break
    proc.send_signal(signal.SIGINT)
    _, rest = proc.communicate(timeout=60)
    stderr = "".join(lines) + rest
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr and "removed" not in stderr
    assert "the earlier study.csv and study.png kept" in stderr
    # The earlier complete study as it was, the finished rows of this one beside it.
    results = {name: data for name, data in before.items() if name != ".sins-run.json"}
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.name in results} == results
    rows = read_csv(out / "study_interrupted.csv")
    assert 1 <= len(rows) < 6 and any(r["status"] == "ok" for r in rows)
    # The next complete study replaces both (no --force: they are sins's).
    again = run_cli("study", path, "--out", out, "--no-plot", no_dask=True)
    assert again.returncode == 1, again.stderr
    assert "study_interrupted.csv" in again.stderr and "removed the earlier run's" in again.stderr
    assert not (out / "study_interrupted.csv").exists() and len(read_csv(out / "study.csv")) == 6


def test_the_example_study_has_its_nine_cases() -> None:
    example = Path(__file__).resolve().parents[2] / "python" / "examples" / "study" / "study.toml"
    spec = study_module.load(example)
    assert [c.error for c in spec.cases] == [None] * 9
    assert spec.cases[0].name == "launch/flight=article/imu=navigation"
    assert (spec.runs, spec.nonlinear_runs, spec.seed, spec.at) == (2000, 2000, 1, "end")
    steady = spec.cases[3].scenario.to_dict()
    assert steady["flight"]["segment"][0]["duration_s"] == 66.0 and len(steady["flight"]["segment"]) == 1
    assert steady["uncertainty"]["gyro"]["angle_random_walk_deg_rt_h"] == [0.002] * 3
    assert steady["uncertainty"]["initial_errors"]["position_m"] == [1.0] * 3
    assert [r["name"] for r in spec.requirements["requirement"]] == ["final position", "final velocity", "attitude"]


# --- issue 17: the Python API's checks are the command line's ---------------------------------------

#: sins.study(path, workers=...) in a fresh Python, with a timeout: workers=0 used to hang for ever.
STUDY_WITH_WORKERS = """
import sys, sins
try:
    sins.study(sys.argv[1], workers=eval(sys.argv[2]))
except (TypeError, sins.SinsError) as e:
    print(type(e).__name__, e)
"""


@pytest.mark.parametrize(
    ("workers", "error"),
    [
        ("0", "SinsError workers = 0 is invalid: at least 1 worker"),
        ("-2", "SinsError workers = -2 is invalid: at least 1 worker"),
        ("1.5", "TypeError workers must be an integer, not float (1.5)"),
        ("True", "TypeError workers must be an integer, not bool (True)"),
        ("'2'", "TypeError workers must be an integer, not str ('2')"),
    ],
)
def test_sins_study_refuses_a_worker_count_as_the_command_line_does(tmp_path: Path, workers: str, error: str) -> None:
    path = write_study(tmp_path, runs=0, nonlinear_runs=0)
    proc = subprocess.run(
        [sys.executable, "-c", STUDY_WITH_WORKERS, str(path), workers],
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert proc.stdout.strip() == error, proc.stdout + proc.stderr
    if workers.lstrip("-").isdigit():
        cli = run_cli("study", path, "--out", tmp_path / "o", "--workers", workers)
        assert cli.returncode == 2 and f"argument --workers: {workers} is invalid: at least 1 worker" in cli.stderr


def test_a_bad_study_file_is_a_sins_error_exported_as_sins_study_error(tmp_path: Path) -> None:
    assert issubclass(sins.StudyError, sins.SinsError) and issubclass(sins.StudyError, ValueError)
    assert "StudyError" in sins.__all__ and sins.StudyError is study_module.StudyError
    with pytest.raises(sins.SinsError, match="study.bogus: unknown key"):
        sins.study({"study": {"bogus": 1}})
    with pytest.raises(sins.StudyError, match="not valid TOML"):
        (tmp_path / "bad.toml").write_text("[study\n", encoding="utf-8")
        sins.study(tmp_path / "bad.toml")
