"""Output folders (issue 8, items 7-9): sins never destroys a file it did not write (or that changed
since) without ``--force``; a folder holds one run's results (the earlier run's own files are removed,
nothing else); every write is atomic, so a failed write leaves the earlier file intact.

Most commands run in-process through ``sins.cli.main`` (fast, and failures can be injected); the
full-disk cases run in a subprocess whose file-size limit makes the writes fail part-way, as a full
disk does."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins
from sins import cli
from sins._output import MANIFEST

SMALL = """
duration_s = 2.0
step_s = 0.01
output_every = 10

[gravity]
mu_m3_s2 = 0.0

[[flight.segment]]
duration_s = 2.0
accel_m_s2 = [20.0, 0.0, 0.0]
rate_deg_s = [0.0, 0.0, 1.0]

[accelerometer]
bias_m_s2 = [0.01, 0.0, 0.0]
"""


def main(*args: Any) -> int:
    return cli.main([str(a) for a in args])


@pytest.fixture
def scenario(tmp_path: Path) -> Path:
    path = tmp_path / "s.toml"
    path.write_text(SMALL, encoding="utf-8")
    return path


def no_temporary_files(folder: Path) -> None:
    assert not [p.name for p in folder.iterdir() if p.name.endswith(".tmp")], list(folder.iterdir())


# --- 7. an edited file is never overwritten without --force -----------------------------------------


def test_example_keeps_an_edited_scenario_toml_without_force(tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "ex"
    assert main("example", "--out", out) == 0
    assert main("example", "--out", out) == 0  # its own, unchanged files: overwritten freely
    edited = (out / "scenario.toml").read_text(encoding="utf-8").replace("duration_s = 66.0", "duration_s = 30.0")
    assert edited != (out / "scenario.toml").read_text(encoding="utf-8")
    (out / "scenario.toml").write_text(edited, encoding="utf-8")
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert main("example", "--out", out) == 2
    err = capsys.readouterr().err
    assert str(out / "scenario.toml") in err and "--force" in err and "changed since" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before, "nothing written when refused"
    assert main("example", "--out", out, "--force") == 0
    assert (out / "scenario.toml").read_text(encoding="utf-8") != edited


def test_a_file_sins_did_not_write_is_not_overwritten(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "run"
    out.mkdir()
    (out / "errors.csv").write_text("mine\n", encoding="utf-8")
    assert main("run", scenario, "--out", out) == 2
    err = capsys.readouterr().err
    assert str(out / "errors.csv") in err and "not written by sins" in err
    assert (out / "errors.csv").read_text(encoding="utf-8") == "mine\n"
    assert main("run", scenario, "--out", out, "--force") == 0
    assert (out / "errors.csv").read_text(encoding="utf-8").startswith("t,dx,")


def test_a_folder_of_an_older_sins_with_the_same_scenario_toml_is_accepted(tmp_path: Path) -> None:
    # No manifest (an older sins wrote it), but scenario.toml holds exactly what would be written.
    out = tmp_path / "old"
    out.mkdir()
    (out / "scenario.toml").write_text(sins.article_example().to_toml(), encoding="utf-8")
    assert main("example", "--out", out) == 0


def test_out_naming_a_file_says_out_must_be_a_folder(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    afile = tmp_path / "afile"
    afile.write_text("x", encoding="utf-8")
    assert main("run", scenario, "--out", afile) == 2
    err = capsys.readouterr().err
    assert f"--out {afile} names a file; --out must be a folder" in err
    assert "File exists" not in err


# --- 8. one run's results per folder ---------------------------------------------------------------


def test_a_new_run_removes_the_earlier_runs_files_and_says_so(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "run"
    assert main("run", scenario, "--out", out, "--method", "both", "--plots") == 0
    assert (out / "errors_nonlinear.csv").exists() and (out / "inputs.png").exists()
    (out / "notes.txt").write_text("my notes", encoding="utf-8")
    capsys.readouterr()
    assert main("run", scenario, "--out", out) == 0
    err = capsys.readouterr().err
    assert "removed the earlier run's" in err and "errors_nonlinear.csv" in err and "inputs.png" in err
    names = {p.name for p in out.iterdir()}
    assert names == {"errors.csv", "summary.json", "notes.txt", MANIFEST}, names
    assert (out / "notes.txt").read_text(encoding="utf-8") == "my notes"
    manifest = json.loads((out / MANIFEST).read_text(encoding="utf-8"))
    assert set(manifest["files"]) == {"errors.csv", "summary.json"}


def test_a_changed_file_of_an_earlier_run_is_kept_with_a_note(scenario: Path, tmp_path: Path, capsys: Any) -> None:
    out = tmp_path / "run"
    assert main("run", scenario, "--out", out, "--method", "both") == 0
    (out / "errors_nonlinear.csv").write_text("edited", encoding="utf-8")
    capsys.readouterr()
    assert main("run", scenario, "--out", out) == 0
    err = capsys.readouterr().err
    assert f"kept {out / 'errors_nonlinear.csv'}" in err and "changed since" in err
    assert (out / "errors_nonlinear.csv").read_text(encoding="utf-8") == "edited"


def test_another_command_in_the_folder_replaces_the_earlier_results(scenario: Path, tmp_path: Path) -> None:
    out = tmp_path / "both"
    assert main("run", scenario, "--out", out) == 0
    assert main("budget", scenario, "--out", out, "--no-plot") == 0
    assert not (out / "errors.csv").exists() and not (out / "summary.json").exists()
    assert (out / "budget.csv").exists()


def test_the_input_scenario_is_never_removed(tmp_path: Path, capsys: Any) -> None:
    # sins example writes scenario.toml; sins run of that file into the same folder keeps it.
    out = tmp_path / "ex"
    assert main("example", "--out", out) == 0
    assert main("run", out / "scenario.toml", "--out", out) == 0
    assert (out / "scenario.toml").exists()
    assert not (out / "budget.csv").exists()  # the example's own output, removed
    # and it is still sins's own: the next example may overwrite it without --force
    assert main("example", "--out", out) == 0


# --- 9. atomic writes ------------------------------------------------------------------------------


def test_a_failed_summary_write_leaves_the_earlier_summary_intact(
    scenario: Path, tmp_path: Path, monkeypatch: Any, capsys: Any
) -> None:
    out = tmp_path / "run"
    assert main("run", scenario, "--out", out) == 0
    before = (out / "summary.json").read_bytes()
    errors_before = (out / "errors.csv").read_bytes()
    real = Path.write_text

    def half_then_full_disk(self: Path, text: str, *args: Any, **kwargs: Any) -> int:
        if self.name.startswith(".summary.json"):
            real(self, text[: len(text) // 2], *args, **kwargs)
            raise OSError(28, "No space left on device", str(self))
        return real(self, text, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", half_then_full_disk)
    scenario.write_text(SMALL.replace("0.01, 0.0, 0.0]", "0.02, 0.0, 0.0]"), encoding="utf-8")
    capsys.readouterr()
    assert main("run", scenario, "--out", out) == 2
    err = capsys.readouterr().err
    assert "No space left on device" in err
    assert (out / "summary.json").read_bytes() == before
    # errors.csv, written before the failure, is not put in place either: the earlier run whole.
    assert (out / "errors.csv").read_bytes() == errors_before
    assert "summary.json" in err and ".tmp" not in err
    no_temporary_files(out)
    monkeypatch.undo()
    assert main("run", scenario, "--out", out) == 0


def test_a_failed_png_save_leaves_the_earlier_png_intact(
    scenario: Path, tmp_path: Path, monkeypatch: Any, capsys: Any
) -> None:
    pytest.importorskip("matplotlib")
    from matplotlib.figure import Figure

    out = tmp_path / "run"
    assert main("run", scenario, "--out", out, "--plots") == 0
    before = (out / "inputs.png").read_bytes()  # the first figure saved

    def broken_savefig(self: Figure, path: Any, **kwargs: Any) -> None:
        Path(path).write_bytes(b"\x89PNG half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", broken_savefig)
    assert main("run", scenario, "--out", out, "--plots") == 2
    assert (out / "inputs.png").read_bytes() == before
    no_temporary_files(out)


def test_a_failed_check_json_write_leaves_the_earlier_one_intact(
    scenario: Path, tmp_path: Path, monkeypatch: Any
) -> None:
    req = tmp_path / "req.toml"
    req.write_text('[[requirement]]\nquantity = "dx"\nlimit = 1000.0\n', encoding="utf-8")
    out = tmp_path / "check"
    assert main("check", scenario, "--requirements", req, "--out", out) == 0
    before = (out / "check.json").read_bytes()
    monkeypatch.setattr(os, "replace", lambda *a: (_ for _ in ()).throw(OSError(5, "Input/output error")))
    assert main("check", scenario, "--requirements", req, "--out", out) == 2
    assert (out / "check.json").read_bytes() == before
    no_temporary_files(out)


def _with_file_size_limit(code: str, limit_bytes: int, cwd: Path) -> subprocess.CompletedProcess[str]:
    """Runs ``code`` in a Python whose writes beyond ``limit_bytes`` per file fail (EFBIG), as on
    a full disk."""

    def limit() -> None:
        import resource

        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, limit_bytes))

    return subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        cwd=cwd,
        preexec_fn=limit,
        timeout=300,
        check=False,
    )


@pytest.mark.skipif(not hasattr(signal, "SIGXFSZ"), reason="needs POSIX file-size limits")
def test_a_full_disk_leaves_the_earlier_csvs_and_toml_intact(tmp_path: Path) -> None:
    out = tmp_path / "ex"
    assert main("example", "--out", out) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert len(before["errors.csv"]) > 100_000
    proc = _with_file_size_limit(
        f"import sys; from sins import cli; sys.exit(cli.main(['example', '--out', {str(out)!r}]))", 50_000, tmp_path
    )
    assert proc.returncode == 2, proc.stderr
    # The file being written, not its temporary file.
    assert f"sins: error: {out / 'errors.csv'}: " in proc.stderr, proc.stderr
    assert ".tmp" not in proc.stderr and "Traceback" not in proc.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    # The Python API's writers, the same way.
    code = (
        "import sins, sys\n"
        "r = sins.run(sins.article_example())\n"
        "for call in (lambda: r.to_csv('errors.csv'), lambda: sins.article_example().to_toml('scenario.toml')):\n"
        "    try:\n        call()\n    except sins.SinsError as e:\n        print(e)\n"
    )
    proc = _with_file_size_limit(code, 200, out)
    assert proc.returncode == 0, proc.stderr
    assert "errors.csv" in proc.stdout and "scenario.toml" in proc.stdout, proc.stdout
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    no_temporary_files(out)


# --- issue 17, item 5: an interrupted or failed rerun leaves the earlier complete set -------------

UNCERTAIN = (
    SMALL
    + """
[uncertainty]
distribution = "normal"
[uncertainty.accelerometer]
bias_m_s2 = [0.01, 0.01, 0.01]
"""
)


def _allan_log(path: Path, seed: int) -> None:
    """A static record: white noise on every axis, 20 Hz for 500 s."""
    rng = np.random.default_rng(seed)
    n = 10_000
    t = np.arange(n) / 20.0
    accel = rng.normal(0.0, 1e-3, (n, 3)) + [0.0, 9.81, 0.0]
    rate = rng.normal(0.0, 1e-4, (n, 3))
    header = "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s"
    np.savetxt(path, np.column_stack([t, accel, rate]), delimiter=",", header=header, comments="")


def _command(name: str, folder: Path, rerun: bool) -> list[str]:
    """The command line of ``name`` on small inputs; the ``rerun``'s inputs (a harder push and a
    larger bias, another seed, limit, parameters, record or method) give other files."""
    scenario = folder / "s.toml"
    text = UNCERTAIN.replace("[20.0, 0.0, 0.0]", "[21.0, 0.0, 0.0]").replace("[0.01, 0.0, 0.0]", "[0.02, 0.0, 0.0]")
    scenario.write_text(text if rerun else UNCERTAIN, encoding="utf-8")
    req = folder / "req.toml"
    limit = "2000.0" if rerun else "1000.0"
    req.write_text(f'[[requirement]]\nquantity = "dx"\nlimit = {limit}\n', encoding="utf-8")
    params = folder / "params.csv"
    row = ",".join(["0.03" if rerun else "0.01"] + ["0.0"] * (len(sins.PARAMETER_NAMES) - 1))
    params.write_text(",".join(sins.PARAMETER_NAMES) + "\n" + f"{row}\n" * 3, encoding="utf-8")
    log = folder / "log.csv"
    if name == "allan":
        _allan_log(log, 2 if rerun else 1)
    return {
        "run": ["run", str(scenario), "--method", "both"],
        "imu": ["imu", str(scenario)],
        "budget": ["budget", str(scenario), "--no-plot"],
        "stats": ["stats", str(scenario), "--runs", "50", "--seed", "1" if rerun else "0", "--no-plot"],
        "check": ["check", str(scenario), "--requirements", str(req), "--plots"],
        "batch": ["batch", str(scenario), "--params", str(params), "--plots"],
        "example": ["example", "--method", "both" if rerun else "linear"],
        "allan": ["allan", str(log)],
    }[name]


#: Runs sins.cli.main with a real SIGINT sent to this process as file number sys.argv[1] of the
#: command is about to be written (the earlier ones written already): Ctrl-C in mid-command.
INTERRUPT_AT_FILE = """
import os, signal, sys
from sins import _output, cli
write = _output.OutputDir.write
calls = []
def interrupted(self, name, fn):
    calls.append(name)
    if len(calls) == int(sys.argv[1]):
        os.kill(os.getpid(), signal.SIGINT)
    return write(self, name, fn)
_output.OutputDir.write = interrupted
sys.exit(cli.main(sys.argv[2:]))
"""


@pytest.mark.parametrize("command", ["run", "imu", "budget", "stats", "check", "batch", "example", "allan"])
def test_ctrl_c_in_a_rerun_leaves_the_earlier_complete_results(command: str, tmp_path: Path) -> None:
    if command == "allan":
        pytest.importorskip("allantools")
        pytest.importorskip("scipy")
    out = tmp_path / "out"
    assert main(*_command(command, tmp_path, rerun=False), "--out", out) in (0, 1)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    args = [*_command(command, tmp_path, rerun=True), "--out", str(out)]
    # The example's first two files (scenario.toml, errors.csv) are the same in both runs: the
    # third, errors_nonlinear.csv, is the first the rerun changes.
    at = "4" if command == "example" else "2"
    proc = subprocess.run(
        [sys.executable, "-c", INTERRUPT_AT_FILE, at, *args], capture_output=True, text=True, timeout=300, check=False
    )
    assert proc.returncode == 130, proc.stderr
    assert "interrupted" in proc.stderr and "Traceback" not in proc.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before, "the earlier results changed"
    no_temporary_files(out)
    # The rerun, not interrupted, replaces them all (no --force: the folder is still sins's).
    assert main(*args) in (0, 1)
    assert {p.name: p.read_bytes() for p in out.iterdir()} != before
