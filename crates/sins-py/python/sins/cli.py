"""The ``sins`` command line (also ``python -m sins``).

Subcommands:

``sins run SCENARIO.toml --out DIR [--method linear|nonlinear|both] [--plots]``
    Runs a scenario file and writes ``DIR/errors.csv`` (with ``--method both`` also
    ``DIR/errors_nonlinear.csv``), ``DIR/summary.json`` and, with ``--plots``, the PNG figures.

``sins example --out DIR [--method ...] [--plots]``
    The same for the article's example (the embedded default scenario, ``sins.article_example()``);
    prints the article's published figures beside the computed ones and the sources that make its
    dx, dz and dtheta, and also writes ``DIR/scenario.toml``, the scenario that was run, to edit and
    re-run with ``sins run``, and ``DIR/budget.csv`` (with ``--plots`` also ``DIR/budget.png``).

``sins budget SCENARIO.toml --out DIR [--at SECONDS] [--top N] [--no-plot]``
    The error budget at the end (or the output time nearest ``--at``): ``DIR/budget.csv`` (one row
    per source, ``source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma``, then ``sum`` and ``total``; m,
    m/s, rad), ``DIR/budget_groups.csv``, ``DIR/influence.csv`` (per engineering unit) and
    ``DIR/budget.png``; prints the largest sources of each component.

``sins stats SCENARIO.toml --out DIR [--runs N] [--seed S] [--nonlinear-runs M] [--no-plot]``
    The statistics for the scenario's ``[uncertainty]``: ``DIR/stats.csv`` (``t``, ``sigma_*`` of
    the covariance, ``mean_*``, and with runs ``mc_mean_*``, ``mc_sigma_*``, with nonlinear runs
    ``nl_mean_*``, ``nl_sigma_*``) and ``DIR/stats.png``; a progress line on stderr.

``sins check SCENARIO.toml --requirements REQ.toml --out DIR``
    The verdict on the requirements: ``DIR/check.json`` and a printed table. Exit 0 when every
    requirement is met, 1 when one is not.

Exit codes: 0 on success, 2 for a bad scenario, an unreadable or unwritable file, a missing optional
dependency (matplotlib for ``--plots`` and the figures of ``budget`` and ``stats``) or a bad command
line; never a traceback for bad input. ``check`` exits 1 when a requirement is not met.
The parser is a tree of subparsers so that further subcommands slot in beside ``run`` and
``example``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

import sins
from sins.plots import PlotsUnavailable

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


class CliError(Exception):
    """A failure to report on stderr as one line, with exit code 2."""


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


def _relative(error: float, nominal: float) -> float | None:
    """``|error| / |nominal|`` as a fraction, or ``None`` when the nominal value is 0."""
    if nominal == 0.0 or not math.isfinite(nominal):
        return None
    return _number(abs(error) / abs(nominal))


def summarize(result: Any) -> dict[str, Any]:
    """The error figures of one run: the final values, the maxima of the absolute values over the
    run (both by column of ``errors.csv``, SI units and radians), and ``|dx|/|x|``, ``|dz|/|z|`` at
    the end as fractions (``None`` where the nominal coordinate is 0)."""
    errors = _error_array(result)
    names = [name for name, _ in ERROR_COLUMNS]
    if errors.shape[0] == 0:
        raise CliError("the run produced no output rows")
    final = errors[-1]
    max_abs = np.max(np.abs(errors), axis=0)
    r_end = np.asarray(result.r, dtype=float)[-1]
    dr_end = np.asarray(result.dr, dtype=float)[-1]
    return {
        "final": {n: _number(v) for n, v in zip(names, final)},
        "max_abs": {n: _number(v) for n, v in zip(names, max_abs)},
        "relative": {
            "dx_over_x": _relative(dr_end[0], r_end[0]),
            "dz_over_z": _relative(dr_end[2], r_end[2]),
        },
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
    return f"{value:.4g}"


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


def _csv_name(method: str, methods: Sequence[str]) -> str:
    """``errors.csv`` for the first (primary) method, ``errors_nonlinear.csv`` beside a linear one."""
    return "errors.csv" if method == methods[0] else f"errors_{method}.csv"


def _check_plots_available() -> None:
    from sins.plots import require_matplotlib

    require_matplotlib()


def execute(
    scenario: Any,
    out: Path,
    method: str,
    make_plots: bool,
    compare_with_article: bool,
    title: str,
) -> dict[str, Any]:
    """Runs ``scenario`` with the chosen method(s), writes the files into ``out`` and returns
    the summary that went into ``summary.json``."""
    if make_plots:
        _check_plots_available()  # fail before the run, not after it
    methods = _methods(method)
    out.mkdir(parents=True, exist_ok=True)

    results = {m: sins.run(scenario, method=m) for m in methods}
    primary = results[methods[0]]

    written: list[Path] = []
    for m, result in results.items():
        path = out / _csv_name(m, methods)
        result.to_csv(str(path))
        written.append(path)

    summary: dict[str, Any] = {"method": method, "methods": methods}
    summary.update(summarize(primary))
    summary["units"] = dict(ERROR_COLUMNS)
    summary["warnings"] = [str(w) for w in primary.warnings]
    if compare_with_article:
        summary["article_comparison"] = _comparison_rows(primary)
    if "nonlinear" in results and methods[0] != "nonlinear":
        nonlinear = results["nonlinear"]
        summary["nonlinear"] = summarize(nonlinear)
        summary["nonlinear"]["warnings"] = [str(w) for w in nonlinear.warnings]
        if compare_with_article:
            summary["nonlinear"]["article_comparison"] = _comparison_rows(nonlinear)
    summary["scenario"] = jsonable(scenario.to_dict())

    summary_path = out / "summary.json"
    summary_path.write_text(json.dumps(summary, indent=2, allow_nan=False) + "\n", encoding="utf-8")
    written.append(summary_path)

    warnings = list(dict.fromkeys(str(w) for r in results.values() for w in r.warnings))
    for w in warnings:
        print(f"sins: warning: {w}", file=sys.stderr)

    if compare_with_article:
        nonlinear_rows = summary.get("nonlinear", {}).get("article_comparison")
        print(f"{title}: the article's figures beside ours (method: {methods[0]})")
        print(format_comparison(summary["article_comparison"], nonlinear_rows))
        print()
    else:
        _print_brief(summary, title)

    if make_plots:
        from sins import plots

        written += plots.save_all(out, results, title=title)

    print("wrote " + ", ".join(str(p) for p in written))
    return summary


def _print_brief(summary: dict[str, Any], title: str) -> None:
    final, max_abs, rel = summary["final"], summary["max_abs"], summary["relative"]

    def f(v: Any, scale: float = 1.0) -> str:
        return "-" if v is None else f"{v * scale:.4g}"

    print(f"{title} (method: {summary['methods'][0]}, t_end = {f(summary['t_end_s'])} s)")
    print(f"  final  dx, dy, dz [m]       = {f(final['dx'])}, {f(final['dy'])}, {f(final['dz'])}")
    print(f"  final  dvx, dvy, dvz [m/s]  = {f(final['dvx'])}, {f(final['dvy'])}, {f(final['dvz'])}")
    deg = 180.0 / math.pi
    print(
        "  final  dpsi, dtheta, dgamma [deg] = "
        f"{f(final['dpsi'], deg)}, {f(final['dtheta'], deg)}, {f(final['dgamma'], deg)}"
    )
    print(f"  max |dx| [m] = {f(max_abs['dx'])}, max |dvx| [m/s] = {f(max_abs['dvx'])}")
    def pct(v: Any) -> str:
        return "n/a (nominal coordinate 0)" if v is None else f"{v * 100.0:.4g} %"

    print(f"  dx/x = {pct(rel['dx_over_x'])}, dz/z = {pct(rel['dz_over_z'])}")


def cmd_run(args: argparse.Namespace) -> int:
    scenario = sins.Scenario.from_toml(str(args.scenario))
    execute(scenario, args.out, args.method, args.plots, compare_with_article=False, title=str(args.scenario))
    return EXIT_OK


def cmd_example(args: argparse.Namespace) -> int:
    scenario = sins.article_example()
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "scenario.toml").write_text(scenario.to_toml(), encoding="utf-8")
    execute(scenario, args.out, args.method, args.plots, compare_with_article=True, title="The article's example")
    budget = sins.budget(scenario)
    print(
        "Which sources make these errors: the error budget (linear model (8), each source alone at its present "
        "value, the 3 largest per component)"
    )
    print(format_budget(budget, EXAMPLE_BUDGET_COMPONENTS, top=3))
    written = [_write_budget_csv(budget, args.out)]
    if args.plots:
        from sins import plots

        written.append(plots.save_budget(args.out / "budget.png", budget, title="The article's example"))
    print("wrote " + ", ".join(str(p) for p in written))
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
    lines = [f"t = {budget.t:.6g} s"]
    for name in components:
        k = names.index(name)
        total, unit = _value(float(budget.total[k]), budget.units[k])
        summed, _ = _value(float(budget.sum[k]), budget.units[k])
        lines.append(f"{name} [{unit}]: total {total:+.4g}, sum of the sources alone {summed:+.4g}")
        ranked = [(s, v) for s, v in budget.ranked(name) if v != 0.0][:top]
        if not ranked:
            lines.append("    (no source contributes)")
        width = max(len(s) for s in budget.sources)
        for i, (source, value) in enumerate(ranked, start=1):
            shown, _ = _value(value, budget.units[k])
            share = f"  {100.0 * value / float(budget.total[k]):6.1f} % of the total" if budget.total[k] != 0 else ""
            lines.append(f"  {i:2d}. {source:<{width}}  {shown:+12.4g}{share}")
    return "\n".join(lines)


def _write_budget_csv(budget: Any, out: Path) -> Path:
    path = out / "budget.csv"
    budget.to_csv(str(path))
    return path


def _require_figures(no_plot: bool, figure: str) -> None:
    if not no_plot:
        from sins.plots import require_matplotlib

        require_matplotlib(figure, "pass --no-plot to skip it")


def cmd_budget(args: argparse.Namespace) -> int:
    _require_figures(args.no_plot, "budget.png")
    if args.top < 1:
        raise CliError(f"--top {args.top} is invalid: must be >= 1")
    scenario = sins.Scenario.from_toml(str(args.scenario))
    budget = sins.budget(scenario, at_s=args.at)
    args.out.mkdir(parents=True, exist_ok=True)
    written = [_write_budget_csv(budget, args.out)]
    groups = args.out / "budget_groups.csv"
    budget.to_groups_csv(str(groups))
    influence = args.out / "influence.csv"
    budget.influence.to_csv(str(influence))
    written += [groups, influence]
    print(f"{args.scenario}: error budget (linear model (8), each source alone at its present value)")
    print(format_budget(budget, BUDGET_COMPONENTS, top=args.top))
    if not args.no_plot:
        from sins import plots

        written.append(plots.save_budget(args.out / "budget.png", budget, title=str(args.scenario)))
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK


class Progress:
    """A progress line on stderr for the Monte Carlo stages: redrawn in place on a terminal (at
    most ten times a second), one line per finished stage otherwise. A stage's time runs from the
    end of the previous one (the first from the creation of this object)."""

    def __init__(self, stream: Any = None) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.mark = time.perf_counter()
        self.last_draw = 0.0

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
        if finished:
            start, pad = ("\r", " " * 20) if self.tty else ("", "")
            self.stream.write(f"{start}sins: Monte Carlo ({label}): {total} samples in {now - self.mark:.2f} s{pad}\n")
            self.mark = now
        self.stream.flush()


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"{value} is negative")
    return value


def cmd_stats(args: argparse.Namespace) -> int:
    _require_figures(args.no_plot, "stats.png")
    scenario = sins.Scenario.from_toml(str(args.scenario))
    started = time.perf_counter()
    stats = sins.statistics(
        scenario, runs=args.runs, seed=args.seed, nonlinear_runs=args.nonlinear_runs, progress=Progress()
    )
    elapsed = time.perf_counter() - started
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "stats.csv"
    stats.to_csv(str(path))
    written = [path]
    print(f"{args.scenario}: statistics of the errors ({stats.distribution} errors, {elapsed:.2f} s)")
    print(format_statistics(stats))
    if not args.no_plot:
        from sins import plots

        written.append(plots.save_statistics(args.out / "stats.png", stats, title=str(args.scenario)))
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK


def format_statistics(stats: Any) -> str:
    """The final 1-sigma of each component: from the covariance and, when run, the Monte Carlo."""
    units = ("m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad")
    header = ["component", "unit", "mean", "sigma (cov.)"]
    blocks = [np.asarray(stats.mean)[-1], np.asarray(stats.sigma)[-1]]
    if stats.mc_sigma is not None:
        header.append(f"sigma (MC, {stats.runs})")
        blocks.append(np.asarray(stats.mc_sigma)[-1])
    if stats.nl_sigma is not None:
        header.append(f"sigma (exact, {stats.nonlinear_runs})")
        blocks.append(np.asarray(stats.nl_sigma)[-1])
    body = []
    for k, name in enumerate(BUDGET_COMPONENTS):
        _, unit = _value(0.0, units[k])
        body.append([name, unit] + [f"{_value(float(b[k]), units[k])[0]:.4g}" for b in blocks])
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    lines = [f"at the end, t = {float(np.asarray(stats.t)[-1]):.6g} s"]
    for row in [header, *body]:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    return "\n".join(lines)


def cmd_check(args: argparse.Namespace) -> int:
    scenario = sins.Scenario.from_toml(str(args.scenario))
    verdict = sins.check(scenario, args.requirements)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "check.json"
    path.write_text(verdict.to_json() + "\n", encoding="utf-8")
    print(str(verdict).rstrip("\n"))
    met = sum(1 for r in verdict.results if r["met"])
    print(f"{met} of {len(verdict.results)} requirements met" + ("" if verdict.all_met else ": NOT ALL MET"))
    print(f"wrote {path}")
    return EXIT_OK if verdict.all_met else EXIT_NOT_MET


# --------------------------------------------------------------------------------------------
# The parser


def _add_output_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for errors.csv, summary.json and the plots (created if missing)")
    p.add_argument(
        "--method",
        choices=METHODS,
        default="linear",
        help="linear: the error model (8); nonlinear: the exact error (two navigation runs); both: errors.csv = linear and errors_nonlinear.csv (default: linear)",
    )
    p.add_argument("--plots", action="store_true", help="also write PNG figures like the article's Fig. 3-9 (needs matplotlib)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sins",
        description="SINS error estimation in an inertial frame (Ardashov et al. 2018): run a scenario and write its "
        "errors; its error budget, statistics and the verdict against requirements.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {getattr(sins, '__version__', 'unknown')}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    run = sub.add_parser("run", help="run a scenario file (TOML)", description="Run a scenario file and write errors.csv and summary.json.")
    run.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file; a relative flight CSV path is taken from its folder")
    _add_output_options(run)
    run.set_defaults(handler=cmd_run)

    example = sub.add_parser(
        "example",
        help="run the article's example and compare with its published figures",
        description="Run the article's example (the embedded default scenario), print its figures beside the article's, and write the files.",
    )
    _add_output_options(example)
    example.set_defaults(handler=cmd_example)

    budget = sub.add_parser(
        "budget",
        help="the error budget: which error source makes which error",
        description="The contribution of each error source alone (linear model (8)) to every error component, "
        "their sum beside the total, the groups and the influence coefficients: budget.csv, budget_groups.csv, "
        "influence.csv and budget.png.",
    )
    budget.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file")
    budget.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the files (created if missing)")
    budget.add_argument("--at", type=float, default=None, metavar="SECONDS", help="the time of the budget: the nearest output time (default: the end)")
    budget.add_argument("--top", type=int, default=3, metavar="N", help="sources printed per component (default: 3)")
    budget.add_argument("--no-plot", action="store_true", help="do not write budget.png")
    budget.set_defaults(handler=cmd_budget)

    stats = sub.add_parser(
        "stats",
        help="the statistics of the errors for the scenario's [uncertainty]",
        description="Standard deviation of every error component against time by linear propagation "
        "(covariance) and, with --runs, by a seeded Monte Carlo of the linear model; with --nonlinear-runs "
        "also a Monte Carlo of the exact error: stats.csv and stats.png.",
    )
    stats.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file, with an [uncertainty] section")
    stats.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for the files (created if missing)")
    stats.add_argument("--runs", type=_count, default=0, metavar="N", help="linear Monte Carlo samples (0: none; else >= 2)")
    stats.add_argument("--seed", type=_count, default=0, metavar="S", help="seed of the samples (default: 0)")
    stats.add_argument("--nonlinear-runs", type=_count, default=0, metavar="M", help="Monte Carlo samples of the exact error (0: none; else >= 2)")
    stats.add_argument("--no-plot", action="store_true", help="do not write stats.png")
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
    check.add_argument("--out", type=Path, required=True, metavar="DIR", help="folder for check.json (created if missing)")
    check.set_defaults(handler=cmd_check)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``sins`` console script and of ``python -m sins``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.handler(args))
    except (sins.SinsError, CliError, PlotsUnavailable) as e:
        print(f"sins: error: {e}", file=sys.stderr)
    except OSError as e:
        print(f"sins: error: {_os_message(e)}", file=sys.stderr)
    except KeyboardInterrupt:
        print("sins: interrupted", file=sys.stderr)
        return 130
    return EXIT_ERROR


def _os_message(e: OSError) -> str:
    if e.filename is not None and e.strerror:
        return f"{e.filename}: {e.strerror}"
    return str(e)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
