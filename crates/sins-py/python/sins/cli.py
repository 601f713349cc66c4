"""The ``sins`` command line (also ``python -m sins``).

Subcommands:

``sins run SCENARIO.toml --out DIR [--method linear|nonlinear|both]``
    Runs a scenario file and writes ``DIR/errors.csv`` (with ``--method both`` also
    ``DIR/errors_nonlinear.csv``), ``DIR/summary.json`` and, with ``--plots``, the PNG figures.

``sins example --out DIR [--method ...]``
    The same for the article's example (the embedded default scenario, ``sins.article_example()``);
    prints the article's published figures beside the computed ones and the sources that make its
    dx, dz and dtheta, and also writes ``DIR/scenario.toml``, the scenario that was run, to edit and
    re-run with ``sins run``, and ``DIR/budget.csv`` (with ``--plots`` also ``DIR/budget.png``).

``sins budget SCENARIO.toml --out DIR [--at SECONDS] [--top N]``
    The error budget at the end (or the output time nearest ``--at``): ``DIR/budget.csv`` (one row
    per source, ``source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma``, then ``sum`` and ``total``; m,
    m/s, rad), ``DIR/budget_groups.csv``, ``DIR/influence.csv`` (per engineering unit) and
    ``DIR/budget.png``; prints the largest sources of each component.

``sins stats SCENARIO.toml --out DIR [--runs N] [--seed S] [--nonlinear-runs M] [--at all|end|SECONDS]``
    The statistics for the scenario's ``[uncertainty]``: ``DIR/stats.csv`` (``t``, ``sigma_*`` of
    the covariance, ``mean_*``, and with runs ``mc_mean_*``, ``mc_sigma_*``, with nonlinear runs
    ``nl_mean_*``, ``nl_sigma_*``) and ``DIR/stats.png``; progress lines on stderr. A Monte Carlo
    estimated (by a short calibration, on CPU time) to take more than :data:`STATS_LIMIT_S` is
    refused without ``--no-time-limit``.

``sins check SCENARIO.toml --requirements REQ.toml --out DIR``
    The verdict on the requirements: ``DIR/check.json`` and a printed table (``--plots``:
    ``DIR/check.png``). Exit 0 when every requirement is met, 1 when one is not.

``sins batch SCENARIO.toml --params PARAMS.csv --out DIR [--method linear|nonlinear]``
    One run per row of sensor errors (a header with the names of ``sins.PARAMETER_NAMES``, SI):
    ``DIR/batch.csv``, one line per row, ``row,t,<parameters>,dx,..,phi_z,error`` (``--plots``:
    ``DIR/batch.png``). A bad row (a non-number, a failed run) is kept with NaN errors and its
    message in ``error``, listed on stderr; the good rows are all written. Exit 0 when every row
    ran, 1 when one did not.

``sins study STUDY.toml --out DIR [--scheduler ADDRESS | --workers N]``
    A trade study (:mod:`sins.study`, the file format in docs/STUDY.md): every case's final 3-sigma,
    requirements verdicts and time in ``DIR/study.csv``, the cases against the limits in
    ``DIR/study.png``; on a Dask ``LocalCluster`` of N workers (default: the cores) or a running
    scheduler, in this process without Dask (``sins[dask]``). Exit 1 when a case failed or missed a
    requirement; Ctrl-C writes the finished rows to ``DIR/study_interrupted.csv`` (the earlier
    ``study.csv`` and ``study.png`` kept) and exits 130.

``sins allan LOG.csv --out DIR [--gravity-removed]``
    The overlapping Allan deviation of a static record (the flight CSV columns, any uniform rate)
    per axis and its fitted noise (white, Gauss-Markov bias, random walk; :mod:`sins.allan`):
    ``DIR/allan.csv`` and ``DIR/allan.png``; prints the fitted parameters and the
    ``[uncertainty.gyro]`` / ``[uncertainty.accelerometer]`` block to paste into a scenario, and a
    warning for each process the record shows but cannot resolve and for samples quantised as
    coarsely as their noise. Needs the extra ``sins[allan]`` (allantools, scipy).

Every command takes ``--plots`` / ``--no-plot``: ``budget``, ``stats`` and ``allan`` draw their
figure by default, the others only with ``--plots``. Every command writes into ``--out DIR`` atomically
(temporary files, renamed into place together when the command completes: a failed or interrupted
command leaves the earlier run's files as they were), never overwrites a file there that sins did not write or that
changed since (``--force`` does), and removes the files an earlier command wrote there and this one
did not (``DIR/.sins-run.json`` records what sins wrote), so a folder holds one run's results.

Exit codes: 0 on success, 2 for a bad scenario, an unreadable or unwritable file, a missing optional
dependency (matplotlib for the figures) or a bad command line; never a traceback for bad input.
``check`` exits 1 when a requirement is not met, ``batch`` when a row failed.
"""

from __future__ import annotations

import argparse
import csv
import importlib
import json
import math
import os
import re
import sys
import time
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

import sins
from sins._output import OutputDir, OutputError, discard_unfinished
from sins.plots import TOP_INVALID, PlotsUnavailable

#: The error columns of ``errors.csv`` that ``summary.json`` reports, with their units, in order.
ERROR_COLUMNS: tuple[tuple[str, str], ...] = (
    ("dx", "m"),
    ("dy", "m"),
    ("dz", "m"),
    ("dvx", "m/s"),
    ("dvy", "m/s"),
    ("dvz", "m/s"),
    ("dpsi", "rad"),
    ("dtheta", "rad"),
    ("dgamma", "rad"),
    ("phi_x", "rad"),
    ("phi_y", "rad"),
    ("phi_z", "rad"),
)

#: The methods of ``--method``; ``both`` runs the linear model (8) and the exact nonlinear error.
METHODS = ("linear", "nonlinear", "both")

EXIT_OK = 0
EXIT_NOT_MET = 1
EXIT_ERROR = 2

#: The components the budget prints and plots, dx .. dgamma (the columns of budget.csv).
BUDGET_COMPONENTS = ("dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma")
#: What ``sins example`` prints of its budget: the article's 350 m, 25 m and 1 deg.
EXAMPLE_BUDGET_COMPONENTS = ("dx", "dz", "dtheta")

#: ``dx/x`` (``dz/z``) is reported only where ``|x|`` at the end is at least this fraction of the
#: distance flown: below it the quotient measures how close the end is to the plane x = 0, not the
#: navigation (a vertical launch ends with |x| ~ 1e-9 m and dx/x ~ 1e13 %).
RELATIVE_MIN_FRACTION = 0.01

#: ``sins stats`` refuses, without ``--no-time-limit``, a computation estimated to take longer, s.
STATS_LIMIT_S = 600.0
#: Above this many samples ``sins stats`` times a small calibration before the real run.
CALIBRATE_ABOVE_RUNS = 20_000
#: On a non-terminal, a progress line at most this often, s (and one per finished stage).
PROGRESS_INTERVAL_S = 5.0

#: What each command writes besides its figures, and its figures (the defaults of --plots).
RUN_FIGURES = ("inputs.png", "trajectory.png", "position_errors.png", "velocity_errors.png", "attitude_errors.png")


class CliError(Exception):
    """A failure to report on stderr as one line, with exit code 2."""


# --------------------------------------------------------------------------------------------
# Numbers as printed


def format_number(value: Any, spec: str = ".4g") -> str:
    """``value`` formatted with ``spec``, zero (also -0.0 and a value that rounds to it) as ``0``,
    ``None`` as ``-``."""
    if value is None:
        return "-"
    value = float(value)
    if not math.isfinite(value):
        return str(value)
    text = format(value, spec)
    if float(text.lstrip("+")) == 0.0:
        return "0"
    return text


def format_time(t_s: Any) -> str:
    """A time, s, in its shortest form at 12 significant digits (far below any step's rounding):
    ``0.09999999999999999`` prints ``0.1``, ``66.0`` prints ``66``."""
    return format_number(t_s, ".12g")


def format_count(value: Any) -> str:
    """An integer count as an integer (never ``1.0``)."""
    return str(int(value))


# --------------------------------------------------------------------------------------------
# Summaries


def _error_array(result: Any) -> np.ndarray:
    """The (T, 12) error columns of a result, in the order of :data:`ERROR_COLUMNS`."""
    return np.hstack(
        [
            np.asarray(result.dr, dtype=float),
            np.asarray(result.dv, dtype=float),
            np.asarray(result.dangles, dtype=float),
            np.asarray(result.phi, dtype=float),
        ]
    )


def _number(value: float) -> float | None:
    """A JSON-safe float: NaN and infinities become ``null``."""
    value = float(value)
    return value if math.isfinite(value) else None


def distance_flown_m(result: Any) -> float:
    """The length of the nominal trajectory over the output times, m."""
    r = np.asarray(result.r, dtype=float)
    if r.shape[0] < 2:
        return 0.0
    return float(np.sum(np.linalg.norm(np.diff(r, axis=0), axis=1)))


def relative_error(error: float, nominal: float, distance_m: float, axis: str) -> tuple[float | None, str | None]:
    """``|error| / |nominal|`` as a fraction and ``None``, or ``None`` and the reason: where
    ``|nominal|`` is below :data:`RELATIVE_MIN_FRACTION` of the distance flown the quotient means
    nothing."""
    if not (math.isfinite(nominal) and math.isfinite(error)):
        return None, f"{axis} or d{axis} at the end is not finite"
    floor = RELATIVE_MIN_FRACTION * distance_m
    if nominal == 0.0 or abs(nominal) < floor:
        return None, (
            f"|{axis}| at the end ({format_number(abs(nominal))} m) is below {100 * RELATIVE_MIN_FRACTION:g} % of "
            f"the distance flown ({format_number(distance_m)} m)"
        )
    return _number(abs(error) / abs(nominal)), None


def summarize(result: Any) -> dict[str, Any]:
    """The error figures of one run: the final values, the maxima of the absolute values over
    every RK4 step of the run and their times (by column of ``errors.csv``, SI units and radians),
    and ``|dx|/|x|``, ``|dz|/|z|`` at the end as fractions (``None``, with the reason in
    ``relative_notes``, where ``|x|`` is below :data:`RELATIVE_MIN_FRACTION` of the distance
    flown)."""
    errors = _error_array(result)
    names = [name for name, _ in ERROR_COLUMNS]
    if errors.shape[0] == 0:
        raise CliError("the run produced no output rows")
    final = errors[-1]
    # Over every RK4 step, not the rows output_every kept (a thinned output never lowers a maximum).
    max_abs = np.asarray(result.max_abs, dtype=float)
    max_abs_t = np.asarray(result.max_abs_t, dtype=float)
    r_end = np.asarray(result.r, dtype=float)[-1]
    dr_end = np.asarray(result.dr, dtype=float)[-1]
    distance = distance_flown_m(result)
    dx_over_x, dx_note = relative_error(dr_end[0], r_end[0], distance, "x")
    dz_over_z, dz_note = relative_error(dr_end[2], r_end[2], distance, "z")
    notes = {k: v for k, v in (("dx_over_x", dx_note), ("dz_over_z", dz_note)) if v is not None}
    return {
        "final": {n: _number(v) for n, v in zip(names, final)},
        "max_abs": {n: _number(v) for n, v in zip(names, max_abs)},
        "max_abs_t_s": {n: _number(v) for n, v in zip(names, max_abs_t)},
        "relative": {"dx_over_x": dx_over_x, "dz_over_z": dz_over_z},
        "relative_notes": notes,
        "distance_flown_m": _number(distance),
        "t_end_s": _number(np.asarray(result.t, dtype=float)[-1]),
        "rows": int(errors.shape[0]),
    }


def jsonable(value: Any) -> Any:
    """``value`` with numpy arrays and scalars turned into lists and floats, paths into strings
    and non-finite floats into ``None``, so that ``json.dumps`` takes it."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist())
    if isinstance(value, np.generic):
        return jsonable(value.item())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float):
        return _number(value)
    return value


def _comparison_rows(result: Any) -> list[dict[str, Any]]:
    return [jsonable(dict(row)) for row in sins.article_comparison(result)]


def format_comparison(rows: Sequence[dict[str, Any]], nonlinear: Sequence[dict[str, Any]] | None = None) -> str:
    """The article's figures beside the computed ones as a text table."""
    header = ["figure", "unit", "article", "computed", "ratio"]
    if nonlinear is not None:
        header += ["nonlinear", "ratio"]
    body = []
    for i, row in enumerate(rows):
        line = [
            str(row["name"]),
            str(row["unit"]),
            _fmt(row["article"]),
            _fmt(row["computed"]),
            _fmt(row["ratio"], ratio=True),
        ]
        if nonlinear is not None:
            line += [_fmt(nonlinear[i]["computed"]), _fmt(nonlinear[i]["ratio"], ratio=True)]
        body.append(line)
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    left = {0, 1}

    def render(cells: Sequence[str]) -> str:
        return "  ".join(c.ljust(w) if i in left else c.rjust(w) for i, (c, w) in enumerate(zip(cells, widths)))

    lines = [render(header), "  ".join("-" * w for w in widths)]
    lines += [render(r) for r in body]
    return "\n".join(lines)


def _fmt(value: Any, ratio: bool = False) -> str:
    if value is None:
        return "-"
    value = float(value)
    if not math.isfinite(value):
        return str(value)
    if ratio:
        return f"x{value:.2f}"
    return format_number(value)


# --------------------------------------------------------------------------------------------
# Running


Method = Literal["linear", "nonlinear"]


def _methods(choice: str) -> list[Method]:
    """The runs of a ``--method`` choice, the one written to ``errors.csv`` first."""
    if choice == "both":
        return ["linear", "nonlinear"]
    if choice in ("linear", "nonlinear"):
        return ["linear"] if choice == "linear" else ["nonlinear"]
    raise CliError(f"--method {choice!r} is invalid: expected one of {', '.join(METHODS)}")


def _methods_label(methods: Sequence[str]) -> str:
    """``linear``, or ``linear and nonlinear`` for ``--method both``."""
    return " and ".join(methods)


def _csv_name(method: str, methods: Sequence[str]) -> str:
    """``errors.csv`` for the first (primary) method, ``errors_nonlinear.csv`` beside a linear one."""
    return "errors.csv" if method == methods[0] else f"errors_{method}.csv"


def _require_figures(make_plots: bool, default_on: bool, figure: str) -> None:
    """Fails before any computation when a figure is asked for and matplotlib is missing."""
    if not make_plots:
        return
    from sins.plots import require_matplotlib

    if default_on:
        require_matplotlib(figure, "pass --no-plot to skip it")
    else:
        require_matplotlib("--plots", "run without --plots")


def _figure_saver(od: OutputDir) -> Callable[[str, Any], Path]:
    """``save(name, figure)`` writing through the output folder (atomic, recorded)."""
    from sins import plots

    return lambda name, fig: od.write(name, lambda tmp: plots.save_figure(fig, tmp))


def run_names(method: str, make_plots: bool, earth: bool = False) -> list[str]:
    """The files ``run`` and ``example`` write (``example`` adds its own); ``earth``: a run from a
    ``[launch]`` site, which adds the errors in the Earth-fixed frame and their figure."""
    methods = _methods(method)
    names = [_csv_name(m, methods) for m in methods] + (["errors_earth.csv"] if earth else []) + ["summary.json"]
    figures = list(RUN_FIGURES) + (["earth_errors.png"] if earth else [])
    return names + (figures if make_plots else [])


def has_launch_site(scenario: Any) -> bool:
    """Whether the scenario has a ``[launch]`` site (and so errors in the Earth-fixed frame)."""
    return "launch" in scenario.to_dict()


def summarize_earth(result: Any) -> dict[str, Any]:
    """The final errors on the ground of a launch-site run (``summary.json``'s ``earth``): along the
    Earth-fixed launch axes (downrange, up, crossrange), at the vehicle (north, east, up), and as
    latitude, longitude and height errors, with the vehicle's final geodetic position."""
    return jsonable(dict(result.earth.final))


def execute(
    scenario: Any,
    od: OutputDir,
    method: str,
    make_plots: bool,
    compare_with_article: bool,
    title: str,
) -> tuple[dict[str, Any], list[Path]]:
    """Runs ``scenario`` with the chosen method(s), writes the files into the output folder and
    returns the summary that went into ``summary.json`` and the paths written."""
    methods = _methods(method)
    results = {m: sins.run(scenario, method=m) for m in methods}
    primary = results[methods[0]]

    written: list[Path] = []
    for m, result in results.items():
        written.append(od.write(_csv_name(m, methods), result.to_csv))
    if primary.earth is not None:
        written.append(od.write("errors_earth.csv", primary.earth.to_csv))

    summary: dict[str, Any] = {"method": method, "methods": methods}
    summary.update(summarize(primary))
    summary["units"] = dict(ERROR_COLUMNS)
    summary["warnings"] = [str(w) for w in primary.warnings]
    if primary.closure is not None:
        # A trajectory flight: how closely the nominal reproduces it (docs/METHOD.md section 9).
        summary["closure"] = dict(primary.closure)
    if primary.trajectory_fit is not None:
        # What the trajectory's samples put into the derived inputs (docs/METHOD.md section 9).
        summary["trajectory_fit"] = dict(primary.trajectory_fit)
    if primary.earth is not None:
        summary["earth"] = summarize_earth(primary)
    if compare_with_article:
        summary["article_comparison"] = _comparison_rows(primary)
    if "nonlinear" in results and methods[0] != "nonlinear":
        nonlinear = results["nonlinear"]
        summary["nonlinear"] = summarize(nonlinear)
        summary["nonlinear"]["warnings"] = [str(w) for w in nonlinear.warnings]
        if nonlinear.earth is not None:
            summary["nonlinear"]["earth"] = summarize_earth(nonlinear)
        if compare_with_article:
            summary["nonlinear"]["article_comparison"] = _comparison_rows(nonlinear)
    summary["scenario"] = jsonable(scenario.to_dict())
    written.append(od.write_text("summary.json", json.dumps(summary, indent=2, allow_nan=False) + "\n"))

    if primary.closure is not None:
        _print_closure(primary.closure)
    if primary.trajectory_fit is not None:
        _print_fit(primary.trajectory_fit)
    found = list(dict.fromkeys(str(w) for r in results.values() for w in r.warnings))
    for w in found:
        print(f"sins: warning: {w}", file=sys.stderr)

    if compare_with_article:
        nonlinear_rows = summary.get("nonlinear", {}).get("article_comparison")
        print(f"{title}: the article's figures beside ours (method: {_methods_label(methods)})")
        print(format_comparison(summary["article_comparison"], nonlinear_rows))
        print()
    else:
        _print_brief(summary, title)

    if make_plots:
        from sins import plots

        written += plots.save_all(od.out, results, title=title, save=_figure_saver(od))
    return summary, written


def _print_closure(c: dict[str, float]) -> None:
    print(
        f"sins: trajectory closure: {c['max_position_gap_m']:.3e} m at t = {c['position_gap_t_s']:g} s, "
        f"{c['max_attitude_gap_rad']:.3e} rad at t = {c['attitude_gap_t_s']:g} s",
        file=sys.stderr,
    )


def _print_fit(f: dict[str, Any]) -> None:
    print(
        f"sins: trajectory samples ({f['samples']}, {f['source']}): scatter {f['sample_noise_position_m']:.3e} m, "
        f"{f['sample_noise_attitude_rad']:.3e} rad; implied noise {f['implied_accel_noise_m_s2']:.3e} m/s^2 "
        f"({100 * f['accel_noise_ratio']:.3g} % of the flight's {f['accel_signal_m_s2']:.3e} m/s^2), "
        f"{f['implied_rate_noise_rad_s']:.3e} rad/s",
        file=sys.stderr,
    )


def report_closure(scenario: Any) -> None:
    """For a trajectory flight, the closure of the nominal that the commands integrating many runs
    along it (budget, stats, check, batch) share, on stderr with its warnings, as ``run`` prints
    it; nothing for other flights."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", sins.SinsWarning)
        closure = sins.closure(scenario)
    if closure is None:
        return
    _print_closure(closure)
    for w in caught:
        print(f"sins: warning: {w.message}", file=sys.stderr)


def _print_brief(summary: dict[str, Any], title: str) -> None:
    final, max_abs, rel = summary["final"], summary["max_abs"], summary["relative"]
    notes = summary.get("relative_notes", {})

    def f(v: Any, scale: float = 1.0) -> str:
        return "-" if v is None else format_number(v * scale)

    label = _methods_label(summary["methods"])
    print(f"{title} (method: {label}, t_end = {format_time(summary['t_end_s'])} s)")
    print(f"  final  dx, dy, dz [m]       = {f(final['dx'])}, {f(final['dy'])}, {f(final['dz'])}")
    print(f"  final  dvx, dvy, dvz [m/s]  = {f(final['dvx'])}, {f(final['dvy'])}, {f(final['dvz'])}")
    deg = 180.0 / math.pi
    print(
        "  final  dpsi, dtheta, dgamma [deg] = "
        f"{f(final['dpsi'], deg)}, {f(final['dtheta'], deg)}, {f(final['dgamma'], deg)}"
    )
    print(f"  max |dx| [m] = {f(max_abs['dx'])}, max |dvx| [m/s] = {f(max_abs['dvx'])}")

    def pct(key: str) -> str:
        v = rel[key]
        return f"n/a ({notes.get(key, 'nominal coordinate 0')})" if v is None else f"{format_number(v * 100.0)} %"

    print(f"  dx/x = {pct('dx_over_x')}, dz/z = {pct('dz_over_z')}")
    earth = summary.get("earth")
    if earth is not None:
        print(
            f"  on the ground: downrange, crossrange, up [m] = {f(earth['downrange_m'])}, "
            f"{f(earth['crossrange_m'])}, {f(earth['up_m'])}; north, east [m] = {f(earth['north_m'])}, "
            f"{f(earth['east_m'])}; height [m] = {f(earth['height_error_m'])}"
        )


def _wrote(paths: Sequence[Path]) -> None:
    print("wrote " + ", ".join(str(p) for p in paths))


def cmd_run(args: argparse.Namespace) -> int:
    _require_figures(args.plots, False, "--plots")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    scenario = sins.Scenario.from_toml(str(args.scenario))
    od.check(run_names(args.method, args.plots, earth=has_launch_site(scenario)))
    _, written = execute(scenario, od, args.method, args.plots, compare_with_article=False, title=str(args.scenario))
    od.finish()
    _wrote(written)
    return EXIT_OK


def cmd_imu(args: argparse.Namespace) -> int:
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    od.check(["imu.csv", "imu_increments.csv"])
    with warnings.catch_warnings():
        # Printed below from truth.warnings, with the fit's numbers.
        warnings.simplefilter("ignore", sins.SinsWarning)
        truth = sins.imu(sins.Scenario.from_toml(str(args.scenario)))
    if truth.trajectory_fit is not None:
        _print_fit(truth.trajectory_fit)
    for w in truth.warnings:
        print(f"sins: warning: {w}", file=sys.stderr)
    written = [od.write("imu.csv", truth.to_csv), od.write("imu_increments.csv", truth.to_increments_csv)]
    od.finish()
    _wrote(written)
    return EXIT_OK


def cmd_example(args: argparse.Namespace) -> int:
    _require_figures(args.plots, False, "--plots")
    scenario = sins.article_example()
    toml_text = scenario.to_toml()
    od = OutputDir(args.out, force=args.force)
    names = ["scenario.toml", *run_names(args.method, args.plots), "budget.csv"]
    # scenario.toml is the file the README invites the user to edit: an edited one stays.
    od.check(names + (["budget.png"] if args.plots else []), contents={"scenario.toml": toml_text})
    written = [od.write_text("scenario.toml", toml_text)]
    _, run_written = execute(
        scenario, od, args.method, args.plots, compare_with_article=True, title="The article's example"
    )
    written += run_written
    budget = sins.budget(scenario)
    print(
        "Which sources make these errors: the error budget (linear model (8), each source alone at its present "
        "value, the 3 largest per component)"
    )
    print(format_budget(budget, EXAMPLE_BUDGET_COMPONENTS, top=3))
    written.append(od.write("budget.csv", budget.to_csv))
    if args.plots:
        from sins import plots

        written.append(
            od.write("budget.png", lambda tmp: plots.save_budget(tmp, budget, title="The article's example"))
        )
    od.finish()
    _wrote(written)
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# Budget, statistics, requirements


def _value(value: float, unit: str) -> tuple[float, str]:
    """A component's value in the unit it is shown in: radians as degrees."""
    return (value * 180.0 / math.pi, "deg") if unit == "rad" else (value, unit)


def format_budget(budget: Any, components: Sequence[str] = BUDGET_COMPONENTS, top: int = 3) -> str:
    """The ``top`` largest sources of each component with their signed contributions (m, m/s,
    deg) and their share of the total, then the sum of all contributions beside the total."""
    names = list(budget.components)
    lines = [f"t = {format_time(budget.t)} s"]
    for name in components:
        k = names.index(name)
        total, unit = _value(float(budget.total[k]), budget.units[k])
        summed, _ = _value(float(budget.sum[k]), budget.units[k])
        lines.append(
            f"{name} [{unit}]: total {format_number(total, '+.4g')}, "
            f"sum of the sources alone {format_number(summed, '+.4g')}"
        )
        ranked = [(s, v) for s, v in budget.ranked(name) if v != 0.0][:top]
        if not ranked:
            lines.append("    (no source contributes)")
        width = max(len(s) for s in budget.sources)
        for i, (source, value) in enumerate(ranked, start=1):
            shown, _ = _value(value, budget.units[k])
            share = ""
            if budget.total[k] != 0:
                percent = 100.0 * value / float(budget.total[k])
                share = f"  {0.0 if round(percent, 1) == 0 else percent:6.1f} % of the total"  # never -0.0
            lines.append(f"  {i:2d}. {source:<{width}}  {format_number(shown, '+.4g'):>12}{share}")
    return "\n".join(lines)


def _at_message(e: Exception) -> str:
    """A core message about ``at_s`` (or ``at``) as one about the ``--at`` flag."""
    text = str(e)
    for name in ("at_s", "at"):
        if text.startswith(name + " ") or text.startswith(name + ":"):
            return "--at" + text[len(name) :]
    return text


def cmd_budget(args: argparse.Namespace) -> int:
    _require_figures(args.plots, True, "budget.png")
    if args.top < 1:
        raise CliError(f"--top {args.top} {TOP_INVALID}")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    od.check(["budget.csv", "budget_groups.csv", "influence.csv"] + (["budget.png"] if args.plots else []))
    scenario = sins.Scenario.from_toml(str(args.scenario))
    report_closure(scenario)
    try:
        budget = sins.budget(scenario, at_s=args.at)
    except sins.SinsError as e:
        raise CliError(_at_message(e)) from None
    written = [
        od.write("budget.csv", budget.to_csv),
        od.write("budget_groups.csv", budget.to_groups_csv),
        od.write("influence.csv", budget.influence.to_csv),
    ]
    print(f"{args.scenario}: error budget (linear model (8), each source alone at its present value)")
    print(format_budget(budget, BUDGET_COMPONENTS, top=args.top))
    if args.plots:
        from sins import plots

        written.append(od.write("budget.png", lambda tmp: plots.save_budget(tmp, budget, title=str(args.scenario))))
    od.finish()
    _wrote(written)
    return EXIT_OK


class Progress:
    """Progress on stderr for the Monte Carlo stages: a line redrawn in place on a terminal (at
    most ten times a second); otherwise (a log, a pipe) a line at most every
    :data:`PROGRESS_INTERVAL_S` with the share done and the time left, and one per finished
    stage. A stage's time runs from the end of the previous one (the first from the creation of
    this object)."""

    def __init__(self, stream: Any = None, interval_s: float | None = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.interval_s = PROGRESS_INTERVAL_S if interval_s is None else interval_s
        self.mark = time.perf_counter()
        self.last_draw = 0.0
        self.last_line = self.mark

    def __call__(self, stage: str, done: int, total: int) -> None:
        now = time.perf_counter()
        label = "linear model" if stage == "linear" else "exact error"
        finished = done >= total
        if self.tty and (finished or now - self.last_draw >= 0.1):
            width = 30
            filled = int(width * done / total) if total else width
            bar = "#" * filled + "." * (width - filled)
            self.stream.write(f"\rsins: Monte Carlo ({label}) [{bar}] {done}/{total}")
            self.last_draw = now
        elif not self.tty and not finished and now - self.last_line >= self.interval_s:
            elapsed = now - self.mark
            left = elapsed * (total - done) / done if done else float("nan")
            self.stream.write(
                f"sins: Monte Carlo ({label}): {done}/{total} samples ({100.0 * done / total:.0f} %), "
                f"{elapsed:.0f} s so far, about {left:.0f} s left\n"
            )
            self.last_line = now
        if finished:
            start, pad = ("\r", " " * 20) if self.tty else ("", "")
            self.stream.write(f"{start}sins: Monte Carlo ({label}): {total} samples in {now - self.mark:.2f} s{pad}\n")
            self.mark = now
            self.last_line = now
        self.stream.flush()


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if not 0 <= value < 2**64:
        # The words of sins.statistics(runs=-1).
        raise argparse.ArgumentTypeError(f"{value} is invalid: must be an integer from 0 to 2**64 - 1")
    return value


def _seconds(text: str) -> float:
    """A finite number of seconds (``nan`` and ``inf`` are refused here, naming the flag)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number of seconds")
    return value


def _stats_at(text: str) -> str | float:
    """``all``, ``end`` or a finite number of seconds."""
    if text in ("all", "end"):
        return text
    try:
        return _seconds(text)
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(f"{text!r} is invalid: expected all, end or a finite time in s") from None


def _human_duration(seconds: float) -> str:
    for unit, size in (("days", 86400.0), ("hours", 3600.0), ("minutes", 60.0)):
        if seconds >= 2 * size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def _parallel_threads() -> int:
    """The threads the Monte Carlo runs on: ``RAYON_NUM_THREADS``, else the cores this process
    may use."""
    try:
        threads = int(os.environ.get("RAYON_NUM_THREADS", "0"))
    except ValueError:
        threads = 0
    if threads > 0:
        return threads
    affinity = getattr(os, "sched_getaffinity", None)
    return max(1, len(affinity(0)) if affinity is not None else os.cpu_count() or 1)


def _cpu_seconds(call: Callable[[], Any]) -> tuple[Any, float]:
    """``call()`` and its CPU time over every thread of this process, s: unlike the wall time, it
    does not grow when other programs load the machine."""
    started = time.process_time()
    value = call()
    return value, time.process_time() - started


def estimate_stats_seconds(scenario: Any, runs: int, nonlinear_runs: int, at: str | float, seed: int) -> float:
    """The wall time ``sins.statistics`` would take on an idle machine, s, from CPU timings: the
    covariance alone, a linear Monte Carlo of a few samples (about a million sample-rows at most,
    so the calibration itself stays short) scaled to ``runs``, and an exact-error Monte Carlo of 64
    samples scaled to ``nonlinear_runs``, the samples' CPU time shared by the threads they run on.
    CPU time, not wall time: the estimate (and so the refusal) does not change with the load of
    the machine. Small computations are not timed (0 is returned for them)."""
    if runs <= CALIBRATE_ABOVE_RUNS and nonlinear_runs <= 200:
        return 0.0
    base, base_s = _cpu_seconds(lambda: sins.statistics(scenario, seed=seed, at=at))
    estimate = base_s
    threads = _parallel_threads()
    if runs > CALIBRATE_ABOVE_RUNS:
        rows = len(base)
        sample = int(min(4096, max(2, 1_000_000 // max(rows, 1))))
        _, cpu_s = _cpu_seconds(lambda: sins.statistics(scenario, runs=sample, seed=seed, at=at))
        estimate += max(cpu_s - base_s, 1e-9) / sample * runs / threads
    if nonlinear_runs > 200:
        # A few exact-error samples, timed as the Monte Carlo runs them (in the batch engine's
        # SIMD lanes without noise, one by one with it), on every core.
        sample = 64
        _, cpu_s = _cpu_seconds(lambda: sins.statistics(scenario, nonlinear_runs=sample, seed=seed, at=at))
        estimate += max(cpu_s - base_s, 1e-9) / sample * nonlinear_runs / threads
    return estimate


def cmd_stats(args: argparse.Namespace) -> int:
    _require_figures(args.plots, True, "stats.png")
    for flag, value in (("--runs", args.runs), ("--nonlinear-runs", args.nonlinear_runs)):
        if value == 1:
            raise CliError(f"{flag} 1 is invalid: a Monte Carlo needs at least 2 samples (0: none)")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    od.check(["stats.csv", "variance_budget.csv"] + (["stats.png", "variance_budget.png"] if args.plots else []))
    scenario = sins.Scenario.from_toml(str(args.scenario))
    report_closure(scenario)
    try:
        estimate = estimate_stats_seconds(scenario, args.runs, args.nonlinear_runs, args.at, args.seed)
    except sins.SinsError as e:
        raise CliError(_at_message(e)) from None
    on_cluster = args.scheduler is not None or args.workers is not None
    if estimate > STATS_LIMIT_S and not args.no_time_limit and not on_cluster:
        asked = " ".join(
            f"{flag} {format_count(n)}"
            for flag, n in (("--runs", args.runs), ("--nonlinear-runs", args.nonlinear_runs))
            if n
        )
        raise CliError(
            f"{asked} would take about "
            f"{_human_duration(estimate)} on this machine (timed on a few samples), more than the limit of "
            f"{STATS_LIMIT_S:g} s: pass --no-time-limit to run it anyway, or fewer samples"
            + ("" if args.at == "end" else ", or --at end to evaluate the final time only")
        )
    if estimate > 10.0 and not on_cluster:
        print(f"sins: the statistics will take about {_human_duration(estimate)}", file=sys.stderr)
    client = None
    if on_cluster:
        from sins import _study_cli

        client = _study_cli.open_client(args.scheduler, args.workers, "the Monte Carlo")
    started = time.perf_counter()
    try:
        # On a cluster the samples run on its workers, with the same numbers bit for bit.
        stats = sins.statistics(
            scenario,
            runs=args.runs,
            seed=args.seed,
            nonlinear_runs=args.nonlinear_runs,
            at=args.at,
            progress=Progress(),
            client=client,
        )
    except sins.SinsError as e:
        raise CliError(_at_message(e)) from None
    finally:
        if client is not None:
            _study_cli.close_client(client, args.scheduler)
    elapsed = time.perf_counter() - started
    for w in stats.warnings:
        print(f"sins: warning: {w}", file=sys.stderr)
    # Every independent source alone at the end (or at the time asked for): which one to improve.
    try:
        variance = sins.variance_budget(scenario, at_s=args.at if isinstance(args.at, float) else None)
    except sins.SinsError as e:
        raise CliError(_at_message(e)) from None
    written = [od.write("stats.csv", stats.to_csv), od.write("variance_budget.csv", variance.to_csv)]
    print(f"{args.scenario}: statistics of the errors ({stats.distribution} errors, {elapsed:.2f} s)")
    print(format_statistics(stats))
    print(format_variance_budget(variance, BUDGET_COMPONENTS, top=3))
    if args.plots:
        from sins import plots

        title = str(args.scenario)
        written.append(od.write("stats.png", lambda tmp: plots.save_statistics(tmp, stats, title=title)))
        written.append(
            od.write("variance_budget.png", lambda tmp: plots.save_variance_budget(tmp, variance, title=title))
        )
    od.finish()
    _wrote(written)
    return EXIT_OK


def format_variance_budget(budget: Any, components: Sequence[str] = BUDGET_COMPONENTS, top: int = 3) -> str:
    """The ``top`` largest shares of each component's variance at ``budget.t`` by independent
    source (random constants and noise processes), with the total 1-sigma."""
    lines = [f"variance budget at t = {format_time(budget.t)} s: the largest shares of each variance"]
    names = list(budget.components)
    width = max(len(s) for s in budget.sources)
    for name in components:
        k = names.index(name)
        unit = budget.units[k].removesuffix("^2").strip("()")
        sigma, shown_unit = _value(math.sqrt(max(float(budget.total[k]), 0.0)), unit)
        lines.append(f"{name}: 1-sigma {sigma:.4g} {shown_unit}")
        ranked = budget.ranked(name)[:top]
        if not ranked:
            lines.append("    (no source contributes)")
        for i, (source, share) in enumerate(ranked, start=1):
            lines.append(f"  {i:2d}. {source:<{width}}  {100.0 * share:6.1f} %")
    return "\n".join(lines)


def format_statistics(stats: Any) -> str:
    """The final (or only) 1-sigma of each component: from the covariance and, when run, the
    Monte Carlo."""
    units = ("m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad")
    header = ["component", "unit", "mean", "sigma (cov.)"]
    blocks = [np.asarray(stats.mean)[-1], np.asarray(stats.sigma)[-1]]
    if stats.mc_sigma is not None:
        header.append(f"sigma (MC, {format_count(stats.runs)})")
        blocks.append(np.asarray(stats.mc_sigma)[-1])
    if stats.nl_sigma is not None:
        header.append(f"sigma (exact, {format_count(stats.nonlinear_runs)})")
        blocks.append(np.asarray(stats.nl_sigma)[-1])
    body = []
    for k, name in enumerate(BUDGET_COMPONENTS):
        _, unit = _value(0.0, units[k])
        body.append([name, unit] + [format_number(_value(float(b[k]), units[k])[0]) for b in blocks])
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    t_end = format_time(float(np.asarray(stats.t)[-1]))
    where = f"at the end, t = {t_end} s" if getattr(stats, "at", "all") in ("all", "end") else f"at t = {t_end} s"
    lines = [where]
    for row in [header, *body]:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    return "\n".join(lines)


def cmd_check(args: argparse.Namespace) -> int:
    _require_figures(args.plots, False, "--plots")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario, args.requirements])
    od.check(["check.json"] + (["check.png"] if args.plots else []))
    scenario = sins.Scenario.from_toml(str(args.scenario))
    report_closure(scenario)
    verdict = sins.check(scenario, args.requirements)
    written = [od.write_text("check.json", verdict.to_json() + "\n")]
    print(str(verdict).rstrip("\n"))
    met = sum(1 for r in verdict.results if r["met"])
    print(f"{met} of {len(verdict.results)} requirements met" + ("" if verdict.all_met else ": NOT ALL MET"))
    for w in verdict.warnings:
        print(f"sins: warning: {w}", file=sys.stderr)
    if args.plots:
        from sins import plots

        written.append(od.write("check.png", lambda tmp: plots.save_check(tmp, verdict, title=str(args.scenario))))
    od.finish()
    _wrote(written)
    return EXIT_OK if verdict.all_met else EXIT_NOT_MET


# --------------------------------------------------------------------------------------------
# Batch


def read_params_csv(path: Path) -> tuple[np.ndarray, dict[int, str], list[int]]:
    """The (N, 24) rows of a parameters CSV (a header with the names of ``sins.PARAMETER_NAMES``
    in any order, SI units), the rows that cannot be read, ``{row: message}`` (those rows are
    NaN), and the file line of each row. A bad header (an unknown or missing name) is an error
    naming it."""
    names = list(sins.PARAMETER_NAMES)
    try:
        with path.open(newline="", encoding="utf-8") as f:
            lines = list(csv.reader(f))
    except UnicodeDecodeError as e:
        raise CliError(f"{path}: not UTF-8 text ({e.reason})") from None
    except csv.Error as e:
        raise CliError(f"{path}: not a CSV file ({e})") from None
    if not lines:
        raise CliError(f"{path}: empty; expected a header with the names of sins.PARAMETER_NAMES")
    header = [h.strip() for h in lines[0]]
    unknown = [h for h in header if h not in names]
    if unknown:
        raise CliError(f"{path}: unknown column {unknown[0]!r}; the columns are sins.PARAMETER_NAMES ({names[0]}, ...)")
    duplicate = [h for h in set(header) if header.count(h) > 1]
    if duplicate:
        raise CliError(f"{path}: column {duplicate[0]!r} appears twice")
    missing = [n for n in names if n not in header]
    if missing:
        raise CliError(f"{path}: missing column {missing[0]!r} ({len(missing)} of {len(names)} missing)")
    order = [header.index(n) for n in names]
    rows: list[list[float]] = []
    bad: dict[int, str] = {}
    data = [(number, line) for number, line in enumerate(lines[1:], start=2) if any(c.strip() for c in line)]
    for i, (number, line) in enumerate(data):
        nan_row = [math.nan] * len(names)
        if len(line) != len(header):
            bad[i] = f"line {number}: {len(line)} fields; the header has {len(header)}"
            rows.append(nan_row)
            continue
        values = []
        for column in order:
            text = line[column].strip()
            try:
                values.append(float(text))
            except ValueError:
                bad[i] = f"line {number}: {header[column]} = {text!r} is not a number"
                break
        rows.append(values if i not in bad else nan_row)
    return np.array(rows, dtype=float).reshape(len(rows), len(names)), bad, [number for number, _ in data]


def cmd_batch(args: argparse.Namespace) -> int:
    _require_figures(args.plots, False, "--plots")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario, args.params])
    od.check(["batch.csv"] + (["batch.png"] if args.plots else []))
    scenario = sins.Scenario.from_toml(str(args.scenario))
    report_closure(scenario)
    params, unreadable, lines = read_params_csv(args.params)
    batch = sins.run_batch(scenario, params, method=args.method, on_error="report", final_only=True)
    # Every bad row names its line of the file, as an unreadable one does.
    failed = {row: f"line {lines[row]}: {message}" for row, message in batch.errors}
    failed.update(unreadable)  # the reason a row could not be read, not the NaN it became
    for w in batch.warnings:
        print(f"sins: warning: {w}", file=sys.stderr)
    written = [od.write("batch.csv", lambda tmp: _batch_csv(batch, failed, tmp))]
    for shown, (row, message) in enumerate(sorted(failed.items())):
        if shown == 10:
            print(
                f"sins: ... and {len(failed) - 10} more bad rows (see the error column of batch.csv)", file=sys.stderr
            )
            break
        print(f"sins: params row {row}: {message}", file=sys.stderr)
    good = len(batch) - len(failed)
    print(f"{args.scenario}: {len(batch)} rows of {args.params} ({args.method}): {good} ran, {len(failed)} bad")
    if args.plots:
        from sins import plots

        written.append(od.write("batch.png", lambda tmp: plots.save_batch(tmp, batch, title=str(args.scenario))))
    od.finish()
    _wrote(written)
    return EXIT_OK if not failed else EXIT_NOT_MET


def _batch_csv(batch: Any, failed: dict[int, str], path: Path) -> None:
    """``batch.to_csv``, with each bad row's message naming its line of the params file in its
    ``error`` column (for a row that could not be read, why: the batch saw only the NaN it became)."""
    batch.to_csv(path)
    if not failed:
        return
    with path.open(newline="", encoding="utf-8") as f:
        lines = list(csv.reader(f))
    for line in lines[1:]:
        row = int(line[0])
        if row in failed:
            line[-1] = failed[row]
    with path.open("w", newline="", encoding="utf-8") as f:
        csv.writer(f, lineterminator="\n").writerows(lines)


# --------------------------------------------------------------------------------------------
# Allan deviation


def cmd_allan(args: argparse.Namespace) -> int:
    # The module, not the function sins.allan that shadows its name in the package.
    allan_module = importlib.import_module("sins.allan")

    _require_figures(args.plots, True, "allan.png")
    try:
        allan_module._require()
    except allan_module.AllanUnavailable as e:
        raise CliError(str(e).replace("sins.allan needs", "sins allan needs")) from None
    od = OutputDir(args.out, force=args.force, inputs=[args.log])
    od.check(["allan.csv"] + (["allan.png"] if args.plots else []))
    result = allan_module.allan(args.log, gravity_removed=args.gravity_removed)
    written = [od.write("allan.csv", result.to_csv)]
    print(
        f"{args.log}: overlapping Allan deviation, {result.samples} samples at {result.rate_hz:.6g} Hz "
        f"({format_time(result.duration_s)} s), {len(result.tau_s)} averaging times "
        f"{format_number(result.tau_s[0])}..{format_number(result.tau_s[-1])} s"
    )
    print("Fitted noise (+- 1-sigma standard error; 0 (<= bound): not resolved by this record)")
    print(result.table())
    for warning in result.warnings:
        print(f"warning: {warning}")
    print()
    print(result.uncertainty_toml().rstrip("\n"))
    print()
    if args.plots:
        from sins import plots

        written.append(od.write("allan.png", lambda tmp: plots.save_allan(tmp, result, title=str(args.log))))
    od.finish()
    _wrote(written)
    return EXIT_OK


# --------------------------------------------------------------------------------------------
# The parser


def _add_out(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help=f"folder for {what} (created if missing)")
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite files in DIR that sins did not write or that changed since it wrote them (refused otherwise)",
    )


def _add_plots(p: argparse.ArgumentParser, default: bool, figures: str) -> None:
    """``--plots`` and ``--no-plot`` (also ``--no-plots``) on every command, with this command's
    default (the one it always had)."""
    group = p.add_mutually_exclusive_group()
    state = "default" if default else "not by default"
    group.add_argument(
        "--plots", dest="plots", action="store_true", help=f"write {figures} ({state}; needs matplotlib)"
    )
    group.add_argument("--no-plot", "--no-plots", dest="plots", action="store_false", help=f"do not write {figures}")
    p.set_defaults(plots=default)


def _add_method(p: argparse.ArgumentParser, choices: Sequence[str] = METHODS) -> None:
    p.add_argument(
        "--method",
        choices=choices,
        default="linear",
        help="linear: the error model (8); nonlinear: the exact error (two navigation runs)"
        + ("; both: errors.csv = linear and errors_nonlinear.csv" if "both" in choices else "")
        + " (default: linear)",
    )


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sins",
        description="SINS error estimation in an inertial frame (Ardashov et al. 2018): run a scenario and write its "
        "errors; its error budget, statistics and the verdict against requirements. Every command writes into "
        "--out DIR atomically, refuses to overwrite files there that sins did not write (--force does) and removes "
        "the earlier run's files, so a folder holds one run's results.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {getattr(sins, '__version__', 'unknown')}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    figures = "PNG figures like the article's Fig. 3-9"

    run = sub.add_parser(
        "run",
        help="run a scenario file (TOML)",
        description="Run a scenario file and write errors.csv and summary.json (and, for a scenario with a "
        "[launch] site, errors_earth.csv: the errors in the Earth-fixed frame and on the ground).",
    )
    run.add_argument(
        "scenario",
        type=Path,
        metavar="SCENARIO.toml",
        help="the scenario file; a relative flight CSV path is taken from its folder",
    )
    _add_out(run, "errors.csv, summary.json and the plots")
    _add_method(run)
    _add_plots(run, False, figures)
    run.set_defaults(handler=cmd_run)

    imu = sub.add_parser(
        "imu",
        help="write the sensor truth of a scenario on its step grid (imu.csv, imu_increments.csv)",
        description="Write imu.csv: the body-frame W and omega the run uses at every step time "
        "(for a trajectory flight, derived from it), in the flight CSV format sins reads; and "
        "imu_increments.csv: their integrals over each step (velocity and angle increments, stamped with the "
        "step's end), as integrating sensors output them.",
    )
    imu.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file")
    _add_out(imu, "imu.csv and imu_increments.csv")
    imu.set_defaults(handler=cmd_imu)

    example = sub.add_parser(
        "example",
        help="run the article's example and compare with its published figures",
        description="Run the article's example (the embedded default scenario), print its figures beside the "
        "article's, and write the files.",
    )
    _add_out(example, "scenario.toml, errors.csv, summary.json, budget.csv and the plots")
    _add_method(example)
    _add_plots(example, False, figures + " and budget.png")
    example.set_defaults(handler=cmd_example)

    budget = sub.add_parser(
        "budget",
        help="the error budget: which error source makes which error",
        description="The contribution of each error source alone (linear model (8)) to every error component, "
        "their sum beside the total, the groups and the influence coefficients: budget.csv, budget_groups.csv, "
        "influence.csv and budget.png.",
    )
    budget.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file")
    _add_out(budget, "the files")
    budget.add_argument(
        "--at",
        type=_seconds,
        default=None,
        metavar="SECONDS",
        help="the time of the budget: the nearest output time (default: the end)",
    )
    budget.add_argument("--top", type=int, default=3, metavar="N", help="sources printed per component (default: 3)")
    _add_plots(budget, True, "budget.png")
    budget.set_defaults(handler=cmd_budget)

    stats = sub.add_parser(
        "stats",
        help="the statistics of the errors for the scenario's [uncertainty]",
        description="Standard deviation of every error component against time by linear propagation "
        "(covariance) and, with --runs, by a seeded Monte Carlo of the linear model; with --nonlinear-runs "
        "also a Monte Carlo of the exact error: stats.csv and stats.png. A computation estimated to take more "
        f"than {STATS_LIMIT_S:g} s (timed on CPU time, so whatever the load) is refused without --no-time-limit "
        "(on this machine; not with --scheduler or "
        "--workers, whose Dask workers run the samples with the same numbers, bit for bit).",
    )
    stats.add_argument(
        "scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file, with an [uncertainty] section"
    )
    _add_out(stats, "the files")
    stats.add_argument(
        "--runs", type=_count, default=0, metavar="N", help="linear Monte Carlo samples (0: none; else >= 2)"
    )
    stats.add_argument("--seed", type=_count, default=0, metavar="S", help="seed of the samples (default: 0)")
    stats.add_argument(
        "--nonlinear-runs",
        type=_count,
        default=0,
        metavar="M",
        help="Monte Carlo samples of the exact error (0: none; else >= 2)",
    )
    stats.add_argument(
        "--at",
        type=_stats_at,
        default="all",
        metavar="all|end|SECONDS",
        help="the output times evaluated: every one (default), the end, or the one nearest SECONDS",
    )
    stats.add_argument(
        "--no-time-limit",
        action="store_true",
        help=f"run a computation estimated to take more than {STATS_LIMIT_S:g} s (refused otherwise); "
        "--force only overwrites files",
    )
    _add_plots(stats, True, "stats.png")
    from sins import _study_cli  # its cluster options: Dask is imported only when one is asked for

    _study_cli.add_cluster_options(stats, "the Monte Carlo samples", "default without either: this process")
    stats.set_defaults(handler=cmd_stats)

    check = sub.add_parser(
        "check",
        help="the verdict on a requirements file (exit 1 when one is not met)",
        description="Each requirement's achieved value, limit, margin and verdict on the linear model (8), "
        "and the allocation of the error groups: check.json and a printed table. Exit 0 when every requirement "
        "is met, 1 otherwise, 2 for bad input.",
    )
    check.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file")
    check.add_argument("--requirements", type=Path, required=True, metavar="REQ.toml", help="the requirements file")
    _add_out(check, "check.json")
    _add_plots(check, False, "check.png (achieved / limit per requirement)")
    check.set_defaults(handler=cmd_check)

    batch = sub.add_parser(
        "batch",
        help="one run per row of a parameters CSV (exit 1 when a row failed)",
        description="Run the scenario once per row of PARAMS.csv (a header with the names of sins.PARAMETER_NAMES, "
        "SI units), each row's sensor errors replacing the scenario's: batch.csv with the row index, the parameters "
        "and the final errors dx..phi_z; a bad row is kept with NaN errors and its message in the error column. "
        "Exit 0 when every row ran, 1 when one did not, 2 for bad input.",
    )
    batch.add_argument(
        "scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file (its initial errors are kept)"
    )
    batch.add_argument(
        "--params", type=Path, required=True, metavar="PARAMS.csv", help="the sensor errors, one row per run"
    )
    _add_out(batch, "batch.csv")
    _add_method(batch, ("linear", "nonlinear"))
    _add_plots(batch, False, "batch.png (histograms of the final errors)")
    batch.set_defaults(handler=cmd_batch)

    allan = sub.add_parser(
        "allan",
        help="sensor noise from a static record: Allan deviation and its fitted noise model",
        description="The overlapping Allan deviation of each axis of a static IMU record (the flight CSV columns "
        "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s or wx_deg_s,..; a uniform rate) and the fit of "
        "white noise, a first-order Gauss-Markov bias and a random walk: allan.csv and allan.png; prints the "
        "[uncertainty.*] block to paste into a scenario. Needs allantools and scipy (pip install 'sins[allan]').",
    )
    allan.add_argument("log", type=Path, metavar="LOG.csv", help="the static record")
    allan.add_argument(
        "--gravity-removed",
        action="store_true",
        help="the record's specific force has gravity taken out (|a| near 0 at rest, not g)",
    )
    _add_out(allan, "allan.csv and allan.png")
    _add_plots(allan, True, "allan.png")
    allan.set_defaults(handler=cmd_allan)

    from sins import _study_cli  # the study command lives in its own module

    _study_cli.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sins`` console script and of ``python -m sins``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        # The commands print the warnings of their runs themselves ("sins: warning: ..."), and
        # write them into summary.json; Python's own report of them would repeat each one.
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sins.SinsWarning)
            return int(args.handler(args))
    except (sins.SinsError, CliError, OutputError, PlotsUnavailable) as e:
        print(f"sins: error: {integers_as_integers(str(e))}", file=sys.stderr)
    except OSError as e:
        print(f"sins: error: {_os_message(e)}", file=sys.stderr)
    except KeyboardInterrupt:
        print("sins: interrupted", file=sys.stderr)
        return 130
    finally:
        # A command that failed or was interrupted leaves the earlier run's files as they were.
        discard_unfinished()
    return EXIT_ERROR


def integers_as_integers(message: str) -> str:
    """``runs = 1.0`` as ``runs = 1``: the core prints every value of a message as a float, and a
    count or a time the user typed as ``10`` should read as typed."""
    return re.sub(r"(= -?\d+)\.0(?![\d.eE])", r"\1", message)


def _os_message(e: OSError) -> str:
    if e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror}"
    return str(e)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
