"""The docs run: the README, the guide (docs/guide) and the links of every page.

The rules, also stated in docs/guide/README.md ("Docs that run"):

- Python: the ```python blocks of one page (README.md, docs/guide/*.md) run in order, in one
  namespace, in one temporary working folder holding a copy of python/examples.
- TOML: every ```toml block (those pages and docs/STUDY.md) parses. With a top-level `duration_s` or
  `flight` it is a whole scenario; otherwise a fragment, merged into the embedded default scenario
  (an `[uncertainty]` without `distribution` gets "normal"). `<!-- not-a-scenario: requirements -->`
  on the line before marks a requirements file, `<!-- not-a-scenario: study -->` a study file, any
  other reason TOML only; `<!-- file: NAME -->` writes the block to NAME for the page's commands.
- Commands: every `sins` line of a ```bash / ```sh block runs as written (placeholders replaced) in
  a temporary folder with python/examples and the page's `file:` blocks, and exits 0; a comment
  line `#   text` under it is output it must print. `sins` lines of ```text blocks are usage lines
  whose flags `sins COMMAND --help` must know; a ```text block marked `<!-- output of: COMMAND -->`
  is printed by COMMAND, line for line.
- Links: every relative link of README.md, CHANGELOG.md and docs/**/*.md resolves inside the
  repository, anchors included.
- Numbers quoted twice: the article's table of VALIDATION.md is what sins computes, and the
  README's costs are those of docs/DESIGN.md; the README's table lists every command.
"""

from __future__ import annotations

import copy
import csv
import functools
import math
import os
import re
import shlex
import shutil
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins

if sys.version_info >= (3, 11):
    import tomllib
else:  # the wheel depends on tomli below 3.11
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"
DOCS = ROOT / "docs"
GUIDE = DOCS / "guide"
EXAMPLES = ROOT / "python" / "examples"
#: The pages whose Python blocks and commands run.
RUN_PAGES = [README, *sorted(GUIDE.glob("*.md"))]
#: The pages whose TOML blocks parse.
TOML_PAGES = [*RUN_PAGES, DOCS / "STUDY.md"]
#: The pages whose links must resolve.
LINK_PAGES = [README, ROOT / "CHANGELOG.md", *sorted(DOCS.rglob("*.md"))]
#: The blocks marked as not a scenario, by reason: counted, so that marking one is deliberate.
NOT_A_SCENARIO = {"requirements": 1, "study": 3}
#: A placeholder the reader replaces (SCENARIO.toml, REQ.toml, PARAMS.csv, LOG.csv), not a file.
PLACEHOLDER = re.compile(r"^[A-Z_]+\.[a-z]+$")
#: The address of a running Dask scheduler in the docs; the tests start one.
SCHEDULER = "tcp://head:8786"
MARK = re.compile(r"^<!--\s*(.*?)\s*-->$")


def rel(path: Path) -> str:
    return path.relative_to(ROOT).as_posix()


@dataclass(frozen=True)
class Block:
    """A fenced code block: its page, the line of its opening fence, its language and text, and
    the `<!-- ... -->` marks on the lines right before it."""

    page: Path
    line: int
    language: str
    text: str
    marks: tuple[str, ...]

    def mark(self, key: str) -> str | None:
        """The value of the mark `key: value`, or None."""
        for m in self.marks:
            if m.startswith(key + ":"):
                return m[len(key) + 1 :].strip()
        return None

    @property
    def where(self) -> str:
        return f"{rel(self.page)}:{self.line}"


@functools.cache
def blocks(page: Path) -> tuple[Block, ...]:
    lines = page.read_text(encoding="utf-8").splitlines()
    found, i = [], 0
    while i < len(lines):
        if lines[i].startswith("```"):
            language, start = lines[i][3:].strip(), i
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            assert j < len(lines), f"{rel(page)}:{start + 1}: a code block that is never closed"
            marks: list[str] = []
            k = start - 1
            while k >= 0 and (mark := MARK.match(lines[k].strip())):
                marks.insert(0, mark.group(1))
                k -= 1
            found.append(Block(page, start + 1, language, "\n".join(lines[start + 1 : j]) + "\n", tuple(marks)))
            i = j + 1
        else:
            i += 1
    return tuple(found)


def all_blocks(pages: list[Path], *languages: str) -> list[Block]:
    return [b for page in pages for b in blocks(page) if b.language in languages]


def prepared(folder: Path, page: Path | None = None) -> Path:
    """A working folder with python/examples (so the repository's paths work) and the page's
    `file:` blocks."""
    shutil.copytree(EXAMPLES, folder / "python" / "examples")
    for block in blocks(page) if page else ():
        name = block.mark("file")
        if name:
            (folder / name).write_text(block.text, encoding="utf-8")
    return folder


def console_script() -> str:
    """The installed ``sins`` console script, beside the interpreter (a venv) or on PATH."""
    beside = Path(sys.executable).parent / ("sins.exe" if os.name == "nt" else "sins")
    found = str(beside) if beside.exists() else shutil.which("sins")
    assert found, "the `sins` console script is not installed (pyproject [project.scripts])"
    return found


# --- Python -----------------------------------------------------------------------------------


def python_pages() -> list[Path]:
    return [page for page in RUN_PAGES if any(b.language == "python" for b in blocks(page))]


def test_the_readme_has_a_python_start() -> None:
    assert any(b.language == "python" for b in blocks(README)), "README.md lost its Python example"
    assert len(python_pages()) >= 4, python_pages()


@pytest.mark.parametrize("page", python_pages(), ids=rel)
def test_the_python_blocks_of_a_page_run(
    page: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(prepared(tmp_path))
    namespace: dict[str, Any] = {"__name__": "docs"}
    code = [b for b in blocks(page) if b.language == "python"]
    for block in code:
        exec(compile(block.text, block.where, "exec"), namespace)
    if any("article_comparison" in b.text for b in code):
        out = capsys.readouterr().out
        assert "max |dx|" in out
        assert (tmp_path / "errors.csv").read_text().startswith("t,dx,dy,dz,")


# --- TOML -------------------------------------------------------------------------------------


def toml_blocks() -> list[Block]:
    return all_blocks(TOML_PAGES, "toml")


def merged(base: dict[str, Any], fragment: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for key, value in fragment.items():
        if isinstance(value, dict) and isinstance(out.get(key), dict):
            out[key] = merged(out[key], value)
        else:
            out[key] = copy.deepcopy(value)
    return out


def uncertain_example() -> sins.Scenario:
    """The article's example with its sensor table as the 1-sigma of zero-mean errors."""
    d = tomllib.loads(sins.article_example().to_toml())
    table = {"accelerometer": d.pop("accelerometer"), "gyro": d.pop("gyro")}
    d["uncertainty"] = {"distribution": "normal", **table}
    return sins.Scenario.from_dict(d)


def check_scenario(block: Block, data: dict[str, Any], folder: Path) -> None:
    if "duration_s" in data or "flight" in data:
        scenario = sins.Scenario.from_toml_str(block.text, base_dir=str(folder))
        flight = data.get("flight", {})
        if "csv" not in flight and "trajectory_csv" not in flight:
            scenario.validate()
        return
    if "uncertainty" in data and "distribution" not in data["uncertainty"]:
        data = merged(data, {"uncertainty": {"distribution": "normal"}})
    sins.Scenario.from_dict(merged(tomllib.loads(sins.article_example().to_toml()), data)).validate()


def check_study(data: dict[str, Any], folder: Path) -> None:
    """The study's cases built and checked (the requirements and the covariance), without samples."""
    data = merged(data, {"study": {"runs": 0, "nonlinear_runs": 0}})
    paths = [s["path"] for s in data.get("study", {}).get("scenario", [])]
    paths += [data["grid"]["base"]] if "grid" in data else []
    for path in paths:
        if not (folder / path).exists():  # a file of the reader's: the example study's base scenario
            (folder / path).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(EXAMPLES / "study" / "base.toml", folder / path)
    result = sins.study(data, base_dir=str(folder))
    assert len(result.rows) >= 2
    assert all(row["status"] == "ok" for row in result.rows), [(r["case"], r["error"]) for r in result.rows]


@pytest.mark.parametrize("block", toml_blocks(), ids=lambda b: b.where)
def test_every_toml_block_parses(block: Block, tmp_path: Path) -> None:
    data = tomllib.loads(block.text)
    reason = block.mark("not-a-scenario")
    folder = prepared(tmp_path)
    if reason is None:
        check_scenario(block, data, folder)
    elif reason.startswith("requirements"):
        verdict = sins.check(uncertain_example(), block.text)
        assert len(verdict.results) == len(data["requirement"])
    elif reason.startswith("study"):
        check_study(data, folder)


def test_the_blocks_that_are_not_scenarios_are_counted() -> None:
    reasons = [b.mark("not-a-scenario") for b in toml_blocks()]
    counted = {key: sum(1 for r in reasons if r and r.startswith(key)) for key in NOT_A_SCENARIO}
    assert counted == NOT_A_SCENARIO
    assert all(r is None or r.startswith(tuple(NOT_A_SCENARIO)) for r in reasons), reasons
    marked = [b for page in TOML_PAGES for b in blocks(page) if b.mark("not-a-scenario")]
    assert all(b.language == "toml" for b in marked), [b.where for b in marked]


# --- Commands ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Command:
    block: Block
    text: str
    output: tuple[str, ...]

    @property
    def words(self) -> list[str]:
        """The command's words, the placeholders replaced by the page's or the examples' files."""
        study = [b.mark("file") or "" for b in blocks(self.block.page) if (b.mark("not-a-scenario") or "") == "study"]
        study = [name for name in study if name]
        replace = {"SCENARIO.toml": "python/examples/scenario.toml", "STUDY.toml": study[0] if study else "STUDY.toml"}
        return [replace.get(w, w) for w in shlex.split(self.text)]


def shell_commands(languages: tuple[str, ...] = ("bash", "sh")) -> list[Command]:
    """The command lines of the shell blocks (comments cut), each with the `#   ` lines under it."""
    out: list[Command] = []
    for block in all_blocks(RUN_PAGES, *languages):
        for line in block.text.splitlines():
            expected = re.match(r"^#\s{3}(\S.*)$", line)
            if expected and out and out[-1].block is block:
                out[-1] = Command(block, out[-1].text, (*out[-1].output, expected.group(1)))
                continue
            command = line.split(" #", 1)[0].strip()
            if command and not command.startswith("#"):
                out.append(Command(block, command, ()))
    return out


def sins_commands() -> list[Command]:
    """The `sins` lines to run, each once (the same words after the placeholders are one command)."""
    seen: dict[tuple[str, ...], Command] = {}
    for c in shell_commands():
        if c.text.startswith("sins "):
            key = tuple(c.words)
            first = seen.get(key, c)
            seen[key] = Command(first.block, first.text, (*first.output, *c.output)) if first is not c else c
    return list(seen.values())


@pytest.fixture(scope="module")
def scheduler() -> Iterator[str]:
    """A Dask scheduler with one one-thread worker, for the docs' `--scheduler tcp://head:8786`."""
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster:
        yield cluster.scheduler_address


@pytest.mark.parametrize("command", sins_commands(), ids=lambda c: f"{c.block.where}: {c.text}")
def test_every_command_shown_runs(command: Command, tmp_path: Path, request: pytest.FixtureRequest) -> None:
    words = command.words
    if SCHEDULER in words:
        words = [request.getfixturevalue("scheduler") if w == SCHEDULER else w for w in words]
    work = prepared(tmp_path, command.block.page)
    proc = subprocess.run(
        [console_script(), *words[1:]], cwd=work, capture_output=True, text=True, timeout=900, check=False
    )
    assert proc.returncode == 0, f"exit {proc.returncode}\nstdout:\n{proc.stdout}\nstderr:\n{proc.stderr}"
    assert "Traceback" not in proc.stderr, proc.stderr
    printed = " ".join((proc.stdout + proc.stderr).split())
    for expected in command.output:
        assert " ".join(expected.split()) in printed, (expected, proc.stdout)
    if "--out" in words:
        assert any((work / words[words.index("--out") + 1]).iterdir())


def test_the_guide_shows_a_command_of_each_kind() -> None:
    shown = {c.text.split()[1] for c in sins_commands()}
    assert {"example", "run", "batch", "imu", "study"} <= shown, shown


@functools.cache
def help_text(subcommand: str = "") -> str:
    """`sins SUBCOMMAND --help` (`sins --help` without one)."""
    argv = [console_script(), *([subcommand] if subcommand else []), "--help"]
    proc = subprocess.run(argv, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, (subcommand, proc.stderr)
    return proc.stdout


def usage_lines() -> list[tuple[Block, str]]:
    return [
        (b, line.strip())
        for b in all_blocks(RUN_PAGES, "text")
        for line in b.text.splitlines()
        if line.startswith("sins ") and not b.mark("output of")
    ]


@pytest.mark.parametrize("block, line", usage_lines(), ids=lambda x: x if isinstance(x, str) else x.where)
def test_every_usage_line_names_flags_the_command_has(block: Block, line: str) -> None:
    words = line.split()
    text = help_text(words[1])
    flags = re.findall(r"--[a-z][a-z-]*", line)
    assert flags, line
    missing = [f for f in flags if not re.search(rf"(?<![\w-]){re.escape(f)}(?![\w-])", text)]
    assert not missing, (line, missing)


def test_the_readme_lists_every_command_and_which_draw() -> None:
    listed = re.findall(r"^\| `sins ([a-z]+)[ `]", README.read_text(encoding="utf-8"), flags=re.M)
    commands = re.findall(r"^    ([a-z]+) ", help_text().split("positional arguments:")[1], flags=re.M)
    assert sorted(listed) == sorted(commands) and len(commands) >= 9, (listed, commands)
    # "--plots / --no-plot (all but imu, which draws nothing)"
    assert [c for c in commands if "--no-plot" not in help_text(c)] == ["imu"]


def output_blocks() -> list[Block]:
    return [b for b in all_blocks(RUN_PAGES, "text") if b.mark("output of")]


@pytest.mark.parametrize("block", output_blocks(), ids=lambda b: f"{b.where}: {b.mark('output of')}")
def test_every_printed_output_is_what_the_command_prints(block: Block, tmp_path: Path) -> None:
    words = shlex.split(block.mark("output of") or "")
    argv = [console_script(), *words[1:]] if words[0] == "sins" else [sys.executable, "-W", "error", *words[1:]]
    assert words[0] in ("sins", "python"), words
    proc = subprocess.run(argv, cwd=prepared(tmp_path), capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    printed = {line.rstrip() for line in proc.stdout.splitlines()}
    missing = [line for line in block.text.splitlines() if line.strip() and line.rstrip() not in printed]
    assert not missing, (missing, proc.stdout)


def test_every_file_a_command_names_is_in_the_repository() -> None:
    commands = [c.text for c in shell_commands(("bash", "sh", "", "text"))]
    commands = [c for c in commands if re.match(r"(sins|bash|python|RAYON_NUM_THREADS=1 dask) ", c)]
    assert any(c.startswith("sins study ") for c in commands) and any(c.startswith("sins batch ") for c in commands)
    written = {b.mark("file") for page in RUN_PAGES for b in blocks(page) if b.mark("file")}
    missing = []
    for command in commands:
        words = shlex.split(command)
        for flag, word in zip(["", *words], words):
            if flag == "--out" or PLACEHOLDER.match(word) or word.startswith("-") or "://" in word or word in written:
                continue  # a folder the command makes, a placeholder, a flag, an address, a file the page shows
            if "/" in word or re.search(r"\.(toml|csv|py)$", word):
                if not (ROOT / word).exists():
                    missing.append(f"{word} (in `{command}`)")
    assert not missing, missing


# --- The shipped examples and the listed keys -------------------------------------------------


def test_the_shipped_example_scenario_and_params_run() -> None:
    scenario = sins.Scenario.from_toml(str(EXAMPLES / "scenario.toml"))
    # What `sins example` writes as scenario.toml: the article's example.
    assert scenario.to_dict() == sins.article_example().to_dict()
    with (EXAMPLES / "params.csv").open(newline="", encoding="utf-8") as f:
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


def test_the_guide_lists_every_key_of_the_final_errors_on_the_ground() -> None:
    text = " ".join((GUIDE / "launch-and-trajectories.md").read_text(encoding="utf-8").split())
    listed = text[text.index("`summary.json`'s `earth`: the final") :].split(". The run also prints them")[0]
    keys = set(re.findall(r"`([a-z_]+)`", listed)) - {"earth"}
    result = sins.run(sins.Scenario.from_toml(str(EXAMPLES / "launch.toml")))
    assert result.earth is not None
    assert keys == set(result.earth.final), sorted(set(result.earth.final) ^ keys)


def test_the_article_table_is_what_sins_computes() -> None:
    """VALIDATION.md's table of the article's six figures (and the README's range of ratios): the
    computed values to the digits shown, the exact error within 0.5 % of the linear model."""
    text = (DOCS / "VALIDATION.md").read_text(encoding="utf-8")
    table = text[text.index("| figure | article | sins (linear) | ratio |") :].split("\n\n")[0].splitlines()[2:]
    rows = [[cell.strip() for cell in line.strip("|").split("|")] for line in table]
    linear = sins.article_comparison(sins.run(sins.article_example()))
    exact = sins.article_comparison(sins.run(sins.article_example(), method="nonlinear"))
    assert len(rows) == len(linear) == 6
    for (figure, article, computed, ratio), row, exact_row in zip(rows, linear, exact):
        value = computed.split()[0]
        digits = len(value.replace(".", "").lstrip("0"))
        assert f"{row['computed']:.{digits}g}" == value, (figure, row)
        assert float(article.split()[0]) == row["article"] and f"{row['ratio']:.2f}" == ratio, (figure, row)
        assert exact_row["computed"] == pytest.approx(row["computed"], rel=0.005), (figure, exact_row)
    ratios = sorted(f"{row['ratio']:.2f}" for row in linear)
    assert f"at {ratios[0]} to {ratios[-1]} times" in " ".join(README.read_text(encoding="utf-8").split())


def test_the_readme_costs_are_those_measured_in_design() -> None:
    """The README's short table of costs quotes docs/DESIGN.md: every number of it is there."""
    text = README.read_text(encoding="utf-8")
    table = text[text.index("| what | measured |") :].split("\n\n")[0].splitlines()[2:]
    design = " ".join((DOCS / "DESIGN.md").read_text(encoding="utf-8").split())
    assert len(table) >= 5
    for line in table:
        measured = line.strip("|").split("|")[1]
        for number in re.findall(r"\d[\d.]* (?:ns|ms|s)\b", measured):
            assert number in design, (number, line)


# --- Links ------------------------------------------------------------------------------------

LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE = re.compile(r"^\s*\[[^\]]+\]:\s*(\S+)", re.M)
HTML = re.compile(r"""(?:href|src)\s*=\s*["']([^"']+)["']""")


def prose(page: Path) -> str:
    """The page without its code blocks and inline code, where a bracket is not a link."""
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.S | re.M)
    return re.sub(r"`[^`\n]*`", "", text)


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces as hyphens."""
    text = re.sub(r"[`*_]|<[^>]+>", "", heading.strip().lower())
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", text)
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


@functools.cache
def anchors(page: Path) -> frozenset[str]:
    text = re.sub(r"^```.*?^```", "", page.read_text(encoding="utf-8"), flags=re.S | re.M)
    seen: dict[str, int] = {}
    out = set()
    for heading in re.findall(r"^#{1,6}\s+(.+?)\s*#*$", text, flags=re.M):
        s = slug(heading)
        out.add(s if s not in seen else f"{s}-{seen[s]}")
        seen[s] = seen.get(s, 0) + 1
    return frozenset(out)


def links(page: Path) -> list[str]:
    text = prose(page)
    return LINK.findall(text) + REFERENCE.findall(text) + HTML.findall(text)


def test_the_guide_has_its_pages() -> None:
    pages = {p.name for p in GUIDE.glob("*.md")}
    assert "README.md" in pages and len(pages - {"README.md"}) >= 5, pages
    assert len(README.read_text(encoding="utf-8").splitlines()) <= 250
    for page in pages - {"README.md"}:
        assert f"({page})" in (GUIDE / "README.md").read_text(encoding="utf-8"), f"the guide's index lacks {page}"
        assert f"(docs/guide/{page}" in README.read_text(encoding="utf-8"), f"the README lacks a link to {page}"


@pytest.mark.parametrize("page", LINK_PAGES, ids=rel)
def test_every_relative_link_resolves_inside_the_repository(page: Path) -> None:
    bad = []
    for target in links(page):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, flags=re.I) and not target.lower().startswith("file:"):
            assert target.startswith(("https://", "http://", "mailto:")), target
            continue  # a web address
        path, _, anchor = target.partition("#")
        if target.lower().startswith("file:") or path.startswith(("/", "~", "\\")) or re.match(r"^[A-Za-z]:", path):
            bad.append(f"{target}: an absolute local path")
            continue
        resolved = (page.parent / path).resolve() if path else page
        if not resolved.is_relative_to(ROOT):
            bad.append(f"{target}: outside the repository")
        elif not resolved.exists():
            bad.append(f"{target}: no such file")
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            bad.append(f"{target}: no heading #{anchor} in {rel(resolved)}")
    assert not bad, bad
