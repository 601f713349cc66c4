"""The README's Python example runs as written (docs that run)."""

from __future__ import annotations

import csv
import math
import re
import shlex
from pathlib import Path

import numpy as np
import pytest

import sins

README = Path(__file__).resolve().parents[2] / "README.md"


def python_blocks() -> list[str]:
    return re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)


def test_readme_has_a_python_example() -> None:
    assert python_blocks(), "README.md lost its Python example"


@pytest.mark.parametrize("index", range(len(python_blocks())))
def test_readme_python_block_runs(
    index: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    exec(compile(python_blocks()[index], f"README.md python block {index}", "exec"), {"__name__": "readme"})
    if "article_comparison" in python_blocks()[index]:
        out = capsys.readouterr().out
        assert "max |dx|" in out
        assert (tmp_path / "errors.csv").read_text().startswith("t,dx,dy,dz,")


ROOT = README.parent
#: A placeholder the reader replaces (SCENARIO.toml, REQ.toml, PARAMS.csv, LOG.csv), not a file.
PLACEHOLDER = re.compile(r"^[A-Z_]+\.[a-z]+$")


def command_lines() -> list[str]:
    """The commands of the README's shell blocks (```bash, ```sh and plain ```), comments cut."""
    commands, language = [], None
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            language = line[3:].strip() if language is None else None  # an opening or a closing fence
        elif language in ("bash", "sh", ""):
            command = line.split(" #", 1)[0].strip()
            if re.match(r"(sins|bash|python|RAYON_NUM_THREADS=1 dask) ", command):
                commands.append(command)
    return commands


def test_every_file_a_readme_command_names_is_in_the_repository() -> None:
    commands = command_lines()
    assert any(c.startswith("sins study ") for c in commands) and any(c.startswith("sins batch ") for c in commands)
    missing = []
    for command in commands:
        words = shlex.split(command)
        for flag, word in zip(["", *words], words):
            if flag == "--out" or PLACEHOLDER.match(word) or word.startswith("-") or "://" in word:
                continue  # a folder the command makes, a placeholder, a flag, an address
            if "/" in word or re.search(r"\.(toml|csv|py)$", word):
                if not (ROOT / word).exists():
                    missing.append(f"{word} (in `{command}`)")
    assert not missing, missing


def test_the_shipped_example_scenario_and_params_run() -> None:
    examples = ROOT / "python" / "examples"
    scenario = sins.Scenario.from_toml(str(examples / "scenario.toml"))
    # What `sins example` writes as scenario.toml: the article's example.
    assert scenario.to_dict() == sins.article_example().to_dict()
    with (examples / "params.csv").open(newline="", encoding="utf-8") as f:
        rows = [{k: float(v) for k, v in row.items()} for row in csv.DictReader(f)]
    assert len(rows) == 4 and list(rows[0]) == list(sins.PARAMETER_NAMES)
    # The article's table in SI: 0.01 m/s^2, 1 %, 1 arcmin, 1 deg/h, 1 %, 1 arcmin.
    arcmin, deg_h = math.pi / 180.0 / 60.0, math.pi / 180.0 / 3600.0
    table = [0.01] * 3 + [0.01] * 3 + [arcmin] * 6 + [deg_h] * 3 + [0.01] * 3 + [arcmin] * 6
    gyro = [name.startswith("gyro.") for name in sins.PARAMETER_NAMES]
    expected = [table, [v / 2 for v in table], [v * 2 for v in table], [-v if g else v for v, g in zip(table, gyro)]]
    for row, values in zip(rows, expected):
        assert list(row.values()) == pytest.approx(values, rel=1e-15, abs=0.0)
    batch = sins.run_batch(scenario, np.array([list(r.values()) for r in rows]), final_only=True)
    assert batch.dr[0] == pytest.approx(sins.run(scenario).dr[-1], rel=1e-9)


def test_the_readme_lists_every_key_of_the_final_errors_on_the_ground() -> None:
    text = " ".join(README.read_text(encoding="utf-8").split())
    listed = text[text.index("`summary.json`'s `earth`: the final") :].split(". The run also prints them")[0]
    keys = set(re.findall(r"`([a-z_]+)`", listed)) - {"earth"}
    result = sins.run(sins.Scenario.from_toml(str(ROOT / "python" / "examples" / "launch.toml")))
    assert result.earth is not None
    assert keys == set(result.earth.final), sorted(set(result.earth.final) ^ keys)
