"""``sins run``, ``sins example`` and ``sins imu``: one scenario run (the article's example for
``example``) written as ``errors.csv``, ``summary.json`` and the run's figures; the sensor truth of
a scenario for ``imu``."""

from __future__ import annotations

import argparse
import json
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, Literal

import numpy as np

import sins
from sins._output import OutputDir
from sins.cli._common import (
    EXIT_OK,
    METHODS,
    CliError,
    add_method,
    add_out,
    add_plots,
    format_number,
    format_time,
    print_closure,
    print_written,
    require_figures,
)
from sins.cli.budget import format_budget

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

#: What ``sins example`` prints of its budget: the article's 350 m, 25 m and 1 deg.
EXAMPLE_BUDGET_COMPONENTS = ("dx", "dz", "dtheta")

#: ``dx/x`` (``dz/z``) is reported only where ``|x|`` at the end is at least this fraction of the
#: distance flown: below it the quotient measures how close the end is to the plane x = 0, not the
#: navigation (a vertical launch ends with |x| ~ 1e-9 m and dx/x ~ 1e13 %).
RELATIVE_MIN_FRACTION = 0.01

#: What each command writes besides its figures, and its figures (the defaults of --plots).
RUN_FIGURES = ("inputs.png", "trajectory.png", "position_errors.png", "velocity_errors.png", "attitude_errors.png")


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


def ned_names(make_plots: bool) -> list[str]:
    """The files a geodetic (aircraft) flight adds: its errors in the local level and their figure.
    Whether a flight is one is known once it has run, so ``execute`` checks these then, before it
    writes anything."""
    return ["errors_ned.csv"] + (["errors_ned.png"] if make_plots else [])


def has_launch_site(scenario: Any) -> bool:
    """Whether the scenario has a site on the Earth, a ``[launch]`` section or a geodetic
    trajectory (and so errors in the Earth-fixed frame)."""
    return bool(scenario.has_site)


def summarize_earth(result: Any) -> dict[str, Any]:
    """The final errors on the ground of a launch-site run (``summary.json``'s ``earth``): along the
    Earth-fixed launch axes (downrange, up, crossrange), at the vehicle (north, east, up), and as
    latitude, longitude and height errors, with the vehicle's final geodetic position."""
    final: dict[str, Any] = jsonable(dict(result.earth.final))  # a dict stays a dict
    return final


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
    if primary.ned is not None:
        od.check(ned_names(make_plots))

    written: list[Path] = []
    for m, result in results.items():
        written.append(od.write(_csv_name(m, methods), result.to_csv))
    if primary.earth is not None:
        written.append(od.write("errors_earth.csv", primary.earth.to_csv))
    if primary.ned is not None:
        written.append(od.write("errors_ned.csv", primary.ned.to_csv))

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
        print_closure(primary.closure)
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


def _print_fit(f: dict[str, Any]) -> None:
    print(
        f"sins: trajectory samples ({f['samples']}, {f['source']}): scatter {f['sample_noise_position_m']:.3e} m, "
        f"{f['sample_noise_attitude_rad']:.3e} rad; implied noise {f['implied_accel_noise_m_s2']:.3e} m/s^2 "
        f"({100 * f['accel_noise_ratio']:.3g} % of the flight's {f['accel_signal_m_s2']:.3e} m/s^2), "
        f"{f['implied_rate_noise_rad_s']:.3e} rad/s",
        file=sys.stderr,
    )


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


def cmd_run(args: argparse.Namespace) -> int:
    require_figures(args.plots, False, "--plots")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    scenario = sins.Scenario.from_toml(str(args.scenario))
    od.check(run_names(args.method, args.plots, earth=has_launch_site(scenario)))
    _, written = execute(scenario, od, args.method, args.plots, compare_with_article=False, title=str(args.scenario))
    od.finish()
    print_written(written)
    return EXIT_OK


def cmd_imu(args: argparse.Namespace) -> int:
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    od.check(["imu.csv", "imu_increments.csv"])
    with warnings.catch_warnings():
        # Printed below from truth.warnings, with the fit's numbers.
        warnings.simplefilter("ignore", sins.SinsWarning)
        truth = sins.imu(sins.Scenario.from_toml(str(args.scenario)), body=args.body)
    if truth.trajectory_fit is not None:
        _print_fit(truth.trajectory_fit)
    for w in truth.warnings:
        print(f"sins: warning: {w}", file=sys.stderr)
    written = [od.write("imu.csv", truth.to_csv), od.write("imu_increments.csv", truth.to_increments_csv)]
    od.finish()
    print_written(written)
    return EXIT_OK


def cmd_example(args: argparse.Namespace) -> int:
    require_figures(args.plots, False, "--plots")
    scenario = sins.article_example()
    toml_text = scenario.to_toml()
    od = OutputDir(args.out, force=args.force)
    names = ["scenario.toml", *run_names(args.method, args.plots), "budget.csv"]
    # scenario.toml is the file the guide invites the user to edit: an edited one stays.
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
    print_written(written)
    return EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``run``, ``imu`` and ``example`` subcommands on the parser's subparsers."""
    figures = "PNG figures like the article's Fig. 3-9"

    run = sub.add_parser(
        "run",
        help="run a scenario file (TOML)",
        description="Run a scenario file and write errors.csv and summary.json (and, for a scenario with a "
        "[launch] site, errors_earth.csv: the errors in the Earth-fixed frame and on the ground; for a geodetic "
        "(aircraft) flight, errors_ned.csv: the errors in the local level, with roll, pitch and heading).",
    )
    run.add_argument(
        "scenario",
        type=Path,
        metavar="SCENARIO.toml",
        help="the scenario file; a relative flight CSV path is taken from its folder",
    )
    add_out(run, "errors.csv, summary.json and the plots")
    add_method(run)
    add_plots(run, False, figures)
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
    imu.add_argument(
        "--body",
        choices=["sins", "frd"],
        default="sins",
        help="the body axes of the vectors: sins (X forward, Y up, Z right; the default, the flight CSV "
        "sins reads back) or frd (forward, right, down: x, y, z = X, Z, -Y), for a navigation algorithm "
        "of the aircraft convention",
    )
    add_out(imu, "imu.csv and imu_increments.csv")
    imu.set_defaults(handler=cmd_imu)

    example = sub.add_parser(
        "example",
        help="run the article's example and compare with its published figures",
        description="Run the article's example (the embedded default scenario), print its figures beside the "
        "article's, and write the files.",
    )
    add_out(example, "scenario.toml, errors.csv, summary.json, budget.csv and the plots")
    add_method(example)
    add_plots(example, False, figures + " and budget.png")
    example.set_defaults(handler=cmd_example)
