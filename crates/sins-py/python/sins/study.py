"""Trade studies: many scenarios (paths, and a grid of a base scenario crossed with named
alternatives for its sections), each checked against the requirements and given its statistics,
in this process or on a Dask cluster, with the same numbers either way.

``sins.study(path_or_dict, client=None, workers=None, progress=None)`` returns a
:class:`StudyResult` (``rows``, ``columns``, ``to_csv``, ``to_pandas``); ``sins study STUDY.toml
--out DIR`` writes ``DIR/study.csv`` and ``DIR/study.png``. The file format is in docs/STUDY.md.

A case is one task: ``sins.check`` of the requirements (the linear model, as ``sins check``) and
``sins.statistics`` with the study's ``runs``, ``nonlinear_runs`` and ``seed`` at ``at``, whose
numbers do not depend on the machine, the process or its threads. A case whose scenario cannot be
made (a missing file, an unknown key) or whose computation fails is a row with status ``error``
and the message; the other cases go on. A worker lost while it runs a case is replaced by Dask,
which runs the case again elsewhere.
"""

from __future__ import annotations

import copy
import csv
import itertools
import math
import os
import sys
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Callable

from sins import _dask, _sins

# Public names of this module that live where they belong: the figure of a study beside the other
# figures, the LocalCluster and the worker count with the rest of the Dask handling.
from sins._dask import WORKERS_INVALID as WORKERS_INVALID
from sins._dask import local_cluster as local_cluster
from sins._dask import worker_count as worker_count
from sins.plots import plot_study as plot_study
from sins.plots import save_study as save_study

#: The sections whose alternatives may name subsections (``[grid.alternatives.uncertainty.gyro.x]``).
NESTED_SECTIONS = {"uncertainty": ("accelerometer", "gyro", "initial_errors")}
#: Sections an alternative replaces as a whole (a flight is one profile, not a mix of two).
REPLACED_SECTIONS = ("flight",)
#: The section of the scenario's top-level keys (``duration_s``, ``step_s``, ``output_every``).
TOP_LEVEL = "scenario"
#: The keys of ``[study]``.
STUDY_KEYS = ("runs", "nonlinear_runs", "seed", "at", "requirements", "scenario")


class StudyError(_sins.SinsError):
    """A study file that cannot be read (its cases' own failures are rows, not this): a
    :class:`sins.SinsError`, so a ``ValueError``, exported as ``sins.StudyError``."""


class StudyInterrupted(KeyboardInterrupt):
    """Ctrl-C during a study: ``result`` holds the cases finished before it."""

    def __init__(self, result: StudyResult) -> None:
        super().__init__(f"interrupted: {len(result.rows)} of {result.cases} cases finished")
        self.result = result


def _read_toml(path: Path) -> dict[str, Any]:
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - the dependency of older Pythons
        import tomli as tomllib
    try:
        with path.open("rb") as f:
            return tomllib.load(f)
    except OSError as e:
        raise StudyError(f"{path}: {e.strerror or e}") from None
    except tomllib.TOMLDecodeError as e:
        raise StudyError(f"{path}: not valid TOML ({e})") from None


class Case:
    """One case of a study: its name and the scenario (a ``Scenario``), or why it has none."""

    def __init__(self, name: str, scenario: Any = None, error: str | None = None) -> None:
        self.name = name
        self.scenario = scenario
        self.error = error

    def __repr__(self) -> str:
        return f"Case({self.name!r}{', error' if self.error else ''})"


class Study:
    """A study file read: its cases, the requirements (``{"requirement": [...]}`` or None) and
    what to compute per case."""

    def __init__(
        self,
        cases: list[Case],
        requirements: dict[str, Any] | None,
        runs: int,
        nonlinear_runs: int,
        seed: int,
        at: str | float,
    ) -> None:
        self.cases = cases
        self.requirements = requirements
        self.runs = runs
        self.nonlinear_runs = nonlinear_runs
        self.seed = seed
        self.at = at


def _count(d: Mapping[str, Any], key: str) -> int:
    value = d.get(key, 0)
    if isinstance(value, bool) or not isinstance(value, int) or value < 0 or value == 1 and key != "seed":
        raise StudyError(
            f"study.{key} = {value!r} is invalid: an integer >= 0 (a Monte Carlo needs at least 2 samples)"
        )
    return value


#: The scenario's sections: a dimension of the grid named after one holds that section's keys.
SECTIONS = (
    "accelerometer",
    "gyro",
    "initial",
    "initial_errors",
    "flight",
    "gravity",
    "uncertainty",
    "uncertainty.accelerometer",
    "uncertainty.gyro",
    "uncertainty.initial_errors",
)


def _merge(scenario: dict[str, Any], values: Mapping[str, Any]) -> None:
    """A partial scenario into a scenario dict: tables merged key by key, other values replaced,
    and a flight replaced whole (a flight is one profile, not a mix of two)."""
    for key, value in values.items():
        here = scenario.get(key)
        if isinstance(value, Mapping) and isinstance(here, dict) and key not in REPLACED_SECTIONS:
            _merge(here, value)
        else:
            scenario[key] = copy.deepcopy(value)


def _partial(dimension: str, values: Mapping[str, Any], sections: Sequence[str]) -> dict[str, Any]:
    """The partial scenario of an alternative of ``dimension``: a section's keys under it (a
    dotted section nested), the top-level keys for ``scenario``, else the alternative as given."""
    if dimension == TOP_LEVEL:
        return dict(values)
    if dimension in sections:
        out: dict[str, Any] = dict(values)
        for part in reversed(dimension.split(".")):
            out = {part: out}
        return out
    return dict(values)


def _alternatives(table: Any, path: tuple[str, ...] = ()) -> list[tuple[str, list[tuple[str, dict[str, Any]]]]]:
    """``[(dimension, [(name, values), ...]), ...]`` of ``[grid.alternatives]``, in file order."""
    where = "grid.alternatives" + "".join(f".{p}" for p in path)
    if not isinstance(table, dict):
        raise StudyError(f"[{where}] must be a table")
    out: list[tuple[str, list[tuple[str, dict[str, Any]]]]] = []
    if not path:
        # A dimension given both ways (`"uncertainty.gyro"` and `uncertainty.gyro`) is one.
        merged: dict[str, list[tuple[str, dict[str, Any]]]] = {}
        for dimension, sub in table.items():
            for name, found in _alternatives(sub, (dimension,)):
                known = {n for n, _ in merged.get(name, [])}
                twice = [n for n, _ in found if n in known]
                if twice:
                    raise StudyError(f"[grid.alternatives.{name}.{twice[0]}] is given twice")
                merged.setdefault(name, []).extend(found)
        return list(merged.items())
    dimension = ".".join(path)
    nested = NESTED_SECTIONS.get(dimension, ())
    options: list[tuple[str, dict[str, Any]]] = []
    for name, values in table.items():
        if name in nested and isinstance(values, dict) and all(isinstance(v, dict) for v in values.values()):
            out.extend(_alternatives(values, (*path, name)))
            continue
        if not isinstance(values, dict):
            raise StudyError(f"[{where}.{name}] must be a table (the alternative's keys), not {type(values).__name__}")
        options.append((name, values))
    if options:
        out.insert(0, (dimension, options))
    return out


def _scenario_case(name: str, path: Path) -> Case:
    try:
        return Case(name, _sins.Scenario.from_toml(str(path)))
    except (OSError, ValueError) as e:
        return Case(name, error=str(e) if str(path) in str(e) else f"{path}: {e}")


def _grid_cases(grid: Mapping[str, Any], folder: Path) -> list[Case]:
    unknown = [k for k in grid if k not in ("base", "name", "alternatives")]
    if unknown:
        raise StudyError(f"[grid]: unknown key {unknown[0]!r} (the keys are base, name, alternatives)")
    if "base" not in grid or not isinstance(grid["base"], str):
        raise StudyError('[grid]: base = "path.toml" (the base scenario, relative to the study file) is required')
    base_path = folder / grid["base"]
    base_name = str(grid.get("name", Path(grid["base"]).stem))
    dimensions = _alternatives(grid.get("alternatives", {}))
    combos = itertools.product(*[[(dimension, n, v) for n, v in options] for dimension, options in dimensions])
    try:
        base = _sins.Scenario.from_toml(str(base_path))
        base_dict = base.to_dict()
    except (OSError, ValueError) as e:
        names = [base_name + "".join(f"/{s}={n}" for s, n, _ in combo) for combo in combos]
        message = str(e) if str(base_path) in str(e) else f"{base_path}: {e}"
        return [Case(n, error=message) for n in names]
    cases = []
    sections = [*SECTIONS, *(k for k, v in base_dict.items() if isinstance(v, dict))]
    for combo in combos:
        name = base_name + "".join(f"/{section}={option}" for section, option, _ in combo)
        d = copy.deepcopy(base_dict)
        try:
            for section, _, values in combo:
                _merge(d, _partial(section, values, sections))
            cases.append(Case(name, _sins.Scenario.from_dict(d, base_dir=str(base_path.parent))))
        except (StudyError, ValueError, TypeError) as e:
            which = ", ".join(f"[grid.alternatives.{s}.{n}]" for s, n, _ in combo)
            cases.append(Case(name, error=f"{e} (with {which} on {base_path})"))
    return cases


def load(study: str | os.PathLike[str] | Mapping[str, Any], base_dir: str | os.PathLike[str] | None = None) -> Study:
    """A study from a TOML file or a dict of the same form (relative paths from the file's folder,
    or ``base_dir``, or the working folder)."""
    if isinstance(study, Mapping):
        data = dict(study)
        folder = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        path = Path(study)
        data = _read_toml(path)
        folder = path.parent
    unknown = [k for k in data if k not in ("study", "grid", "requirement")]
    if unknown:
        raise StudyError(f"unknown table or key {unknown[0]!r}: a study has [study], [grid] and [[requirement]]")
    head = data.get("study", {})
    if not isinstance(head, dict):
        raise StudyError("[study] must be a table")
    unknown = [k for k in head if k not in STUDY_KEYS]
    if unknown:
        raise StudyError(f"study.{unknown[0]}: unknown key (the keys are {', '.join(STUDY_KEYS)})")
    at = head.get("at", "end")
    if not (at in ("all", "end") or (isinstance(at, (int, float)) and not isinstance(at, bool) and math.isfinite(at))):
        raise StudyError(f'study.at = {at!r} is invalid: "end" (default), "all" or a time in s')
    cases: list[Case] = []
    for i, entry in enumerate(head.get("scenario", [])):
        if not isinstance(entry, dict) or "path" not in entry:
            raise StudyError(f'study.scenario[{i}] needs path = "scenario.toml" (and an optional name)')
        bad = [k for k in entry if k not in ("name", "path")]
        if bad:
            raise StudyError(f"study.scenario[{i}].{bad[0]}: unknown key (the keys are name, path)")
        cases.append(_scenario_case(str(entry.get("name", Path(entry["path"]).stem)), folder / entry["path"]))
    if "grid" in data:
        cases.extend(_grid_cases(data["grid"], folder))
    if not cases:
        raise StudyError("the study has no cases: give [[study.scenario]] entries or a [grid]")
    names = [c.name for c in cases]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise StudyError(f"case {twice[0]!r} appears twice: give the scenarios distinct names")
    requirements: dict[str, Any] | None = None
    if "requirement" in data and "requirements" in head:
        raise StudyError('give the requirements as [[requirement]] tables or as study.requirements = "file", not both')
    if "requirement" in data:
        requirements = {"requirement": data["requirement"]}
    elif "requirements" in head:
        requirements = _read_toml(folder / head["requirements"])
    return Study(cases, requirements, _count(head, "runs"), _count(head, "nonlinear_runs"), _count(head, "seed"), at)


def requirement_names(requirements: Mapping[str, Any] | None, results: Sequence[Mapping[str, Any]] = ()) -> list[str]:
    """The column stem of each requirement: its ``name``, else its label as ``sins check`` prints it."""
    if results:
        return [str(r["name"]) for r in results]
    return [str(r.get("name", f"requirement {i}")) for i, r in enumerate((requirements or {}).get("requirement", []))]


def columns(study: Study, requirement_stems: Sequence[str]) -> list[str]:
    """The columns of ``study.csv``."""
    out = ["case", "status", "error", "seconds"]
    prefixes = ["3sigma"] + (["mc_3sigma"] if study.runs else []) + (["nl_3sigma"] if study.nonlinear_runs else [])
    for prefix in prefixes:
        out.extend(f"{prefix}_{c}" for c in _sins.COMPONENTS)
    for stem in requirement_stems:
        out.extend(f"{stem}_{what}" for what in ("achieved", "limit", "margin", "verdict"))
    out.append("warnings")
    return out


def run_case(
    name: str,
    scenario: Any,
    error: str | None,
    requirements: dict[str, Any] | None,
    runs: int,
    nonlinear_runs: int,
    seed: int,
    at: Any,
) -> dict[str, Any]:
    """One case's row (a Dask task, or a call in this process): the final 3-sigma of every
    component (covariance, and the Monte Carlos run), every requirement's achieved value, limit,
    margin and verdict, the validity warnings (``warnings``, joined by "; ") and the wall time; a
    failure is a row with status ``error``."""
    import warnings

    started = time.perf_counter()
    row: dict[str, Any] = {"case": name, "status": "ok", "error": ""}
    if error is not None:
        return {**row, "status": "error", "error": error, "seconds": 0.0}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", _sins.SinsWarning)
            # Without [uncertainty] and Monte Carlos, no statistics (value requirements only).
            uncertain = runs or nonlinear_runs or "uncertainty" in scenario.to_dict()
            stats = _sins.statistics(scenario, runs, seed, nonlinear_runs, at=at) if uncertain else None
            verdict = _sins.check(scenario, requirements) if requirements is not None else None
        blocks = [] if stats is None else [("3sigma", stats.sigma)]
        if stats is not None and stats.mc_sigma is not None:
            blocks.append(("mc_3sigma", stats.mc_sigma))
        if stats is not None and stats.nl_sigma is not None:
            blocks.append(("nl_3sigma", stats.nl_sigma))
        for prefix, sigma in blocks:
            for k, c in enumerate(_sins.COMPONENTS):
                row[f"{prefix}_{c}"] = 3.0 * float(sigma[-1][k])
        if verdict is not None:
            for r in verdict.results:
                stem = str(r["name"])
                row[f"{stem}_achieved"] = float(r["achieved"])
                row[f"{stem}_limit"] = float(r["limit"])
                row[f"{stem}_margin"] = float(r["margin"])
                row[f"{stem}_verdict"] = "met" if r["met"] else "not met"
                row[f"{stem}_unit"] = str(r["unit"])  # for the plot; not a column of study.csv
        # The statistics' and the verdict's validity warnings (a spread past the linear model's
        # reach), issued as SinsWarning in a single call, kept in the case's row here.
        found = [*(stats.warnings if stats is not None else []), *(verdict.warnings if verdict is not None else [])]
        row["warnings"] = "; ".join(dict.fromkeys(str(w) for w in found))
    except (ValueError, TypeError, OSError, RuntimeError) as e:
        row = {"case": name, "status": "error", "error": str(e)}
    row["seconds"] = time.perf_counter() - started
    return row


class StudyResult:
    """The rows of a study, one per finished case in the study's order (a dict per row, keyed by
    :attr:`columns`; missing numbers of a failed case are absent), and how it ran."""

    def __init__(self, study: Study, rows: list[dict[str, Any]], engine: str, seconds: float) -> None:
        self.study = study
        self.cases = len(study.cases)
        order = {c.name: i for i, c in enumerate(study.cases)}
        self.rows = sorted(rows, key=lambda r: order[r["case"]])
        stems: list[str] = []
        for r in self.rows:
            for key in r:
                if key.endswith("_verdict") and key[: -len("_verdict")] not in stems:
                    stems.append(key[: -len("_verdict")])
        if not stems:
            stems = requirement_names(study.requirements)
        self.requirements = stems
        self.columns = columns(study, stems)
        #: "in-process", or "dask: <scheduler address>".
        self.engine = engine
        #: Wall time of the whole study, s.
        self.seconds = seconds

    def __len__(self) -> int:
        return len(self.rows)

    def __repr__(self) -> str:
        failed = sum(1 for r in self.rows if r["status"] != "ok")
        return f"StudyResult({len(self.rows)} of {self.cases} cases, {failed} failed, {self.engine})"

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes ``study.csv`` (atomically): the :attr:`columns`, one line per case (numbers as
        Python's ``repr``, which reads back to the same float; an absent number is empty)."""
        from sins._output import atomic_write

        def write(tmp: Path) -> None:
            with open(tmp, "w", newline="", encoding="utf-8") as f:
                w = csv.writer(f, lineterminator="\n")
                w.writerow(self.columns)
                for r in self.rows:
                    w.writerow([_cell(r.get(c, "")) for c in self.columns])

        atomic_write(Path(path), write)

    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` of the rows, the columns of ``study.csv`` (needs pandas)."""
        try:
            import pandas as pd
        except ImportError as e:
            raise ImportError(
                f"StudyResult.to_pandas() needs pandas, which cannot be imported ({e}); install it with "
                "`pip install pandas` (or `pip install 'sins[pandas]'`)"
            ) from None
        return pd.DataFrame([{c: r.get(c, math.nan) for c in self.columns} for r in self.rows], columns=self.columns)


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return repr(value)
    return str(value)


def study(
    path_or_dict: str | os.PathLike[str] | Mapping[str, Any],
    client: Any = None,
    workers: int | None = None,
    progress: Callable[[dict[str, Any], int, int], object] | None = None,
    base_dir: str | os.PathLike[str] | None = None,
) -> StudyResult:
    """Runs a study (a TOML file, or a dict of its form): every case's row, in the study's order.

    ``client``: a ``dask.distributed.Client`` whose workers run the cases (one task each);
    ``workers``: without a client, a ``LocalCluster`` of that many one-thread worker processes
    started for the study and closed after it (needs ``sins[dask]``); neither: the cases one after
    the other in this process (each on all its cores). The numbers are the same either way.
    ``workers`` below 1 is a :class:`sins.SinsError`, a non-integer (a bool, a float) a
    ``TypeError``; a study file that cannot be read is a :class:`StudyError`.
    ``progress(row, done, total)`` is called as each case finishes. Ctrl-C cancels the cases not
    finished and raises :class:`StudyInterrupted` with the finished rows."""
    if workers is not None:
        workers = worker_count(workers)
    spec = load(path_or_dict, base_dir=base_dir)
    started = time.perf_counter()
    if client is None and workers is not None:
        why = _dask.missing()
        if why is not None:
            raise ImportError(
                f"sins.study(workers=...) needs Dask, which cannot be imported ({why}): install it with "
                "`pip install 'sins[dask]'`, or run the study in this process (no workers, no client)"
            )
        own = _dask.open_client(workers=workers)
        try:
            return run_study(spec, own, progress, started)
        finally:
            _dask.close_client(own)
    return run_study(spec, client, progress, started)


def run_study(spec: Study, client: Any, progress: Any, started: float) -> StudyResult:
    """The rows of the cases of ``spec``: on ``client``'s workers, one task each, or without one
    one after the other in this process; ``progress(row, done, total)`` as each case finishes, the
    study's time counted from ``started``. Ctrl-C cancels the cases not finished and raises
    :class:`StudyInterrupted` with the finished rows."""
    rows: list[dict[str, Any]] = []
    total = len(spec.cases)
    engine = "in-process" if client is None else f"dask: {client.scheduler.address}"
    arguments = [
        (c.name, c.scenario, c.error, spec.requirements, spec.runs, spec.nonlinear_runs, spec.seed, spec.at)
        for c in spec.cases
    ]

    def finished(row: dict[str, Any]) -> None:
        rows.append(row)
        if progress is not None:
            progress(row, len(rows), total)

    if client is None:
        try:
            for args in arguments:
                finished(run_case(*args))
        except KeyboardInterrupt:
            raise StudyInterrupted(StudyResult(spec, rows, engine, time.perf_counter() - started)) from None
        return StudyResult(spec, rows, engine, time.perf_counter() - started)
    import uuid

    from dask.distributed import as_completed

    token = uuid.uuid4().hex
    futures = [
        client.submit(run_case, *args, pure=False, key=f"sins-case-{i}-{token}") for i, args in enumerate(arguments)
    ]
    try:
        for future in as_completed(futures):
            finished(future.result())
            future.release()
    except BaseException as e:
        client.cancel(futures)
        # Ctrl-C can land inside Dask's `with thread_condition:` of as_completed, whose exit then
        # fails to release a lock it no longer holds: a RuntimeError raised during the interrupt.
        if isinstance(e, KeyboardInterrupt) or isinstance(e.__context__, KeyboardInterrupt):
            raise StudyInterrupted(StudyResult(spec, rows, engine, time.perf_counter() - started)) from None
        raise
    return StudyResult(spec, rows, engine, time.perf_counter() - started)
