"""``sins stats``: the spread of the errors for the scenario's ``[uncertainty]`` (covariance, and
Monte Carlos of the linear model and of the exact error, in this process or on a Dask cluster)
and the variance budget: ``stats.csv``, ``variance_budget.csv`` and their figures, with progress
lines on stderr; with ``[[aiding]]`` also ``aided.csv`` (the true, the filter's and the free
sigma) and ``aided.png``. A Monte Carlo estimated to take more than :data:`STATS_LIMIT_S` on this machine is
refused without ``--no-time-limit``."""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

import numpy as np

import sins
from sins import _dask
from sins._output import OutputDir
from sins.cli._common import (
    BUDGET_COMPONENTS,
    EXIT_OK,
    CliError,
    add_cluster_options,
    add_out,
    add_plots,
    at_flag_message,
    count_flag,
    format_count,
    format_number,
    format_time,
    has_aiding,
    has_site,
    in_shown_unit,
    open_client,
    print_written,
    report_closure,
    require_figures,
    seconds_flag,
)

#: ``sins stats`` refuses, without ``--no-time-limit``, a computation estimated to take longer, s.
STATS_LIMIT_S = 600.0
#: Above this many samples ``sins stats`` times a small calibration before the real run.
CALIBRATE_ABOVE_RUNS = 20_000
#: On a non-terminal, a progress line at most this often, s (and one per finished stage).
PROGRESS_INTERVAL_S = 5.0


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


def _stats_at(text: str) -> str | float:
    """``all``, ``end`` or a finite number of seconds."""
    if text in ("all", "end"):
        return text
    try:
        return seconds_flag(text)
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


def _within_time_limit(scenario: Any, args: argparse.Namespace, on_cluster: bool) -> None:
    """Refuses, without ``--no-time-limit``, statistics estimated to take more than
    :data:`STATS_LIMIT_S` on this machine, and says how long a long one will take; neither on a
    cluster, whose workers run the samples (the estimate still checks ``--at`` first)."""
    try:
        estimate = estimate_stats_seconds(scenario, args.runs, args.nonlinear_runs, args.at, args.seed)
    except sins.SinsError as e:
        raise CliError(at_flag_message(e)) from None
    if on_cluster:
        return
    if estimate > STATS_LIMIT_S and not args.no_time_limit:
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
    if estimate > 10.0:
        print(f"sins: the statistics will take about {_human_duration(estimate)}", file=sys.stderr)


def cmd_stats(args: argparse.Namespace) -> int:
    require_figures(args.plots, True, "stats.png")
    for flag, value in (("--runs", args.runs), ("--nonlinear-runs", args.nonlinear_runs)):
        if value == 1:
            raise CliError(f"{flag} 1 is invalid: a Monte Carlo needs at least 2 samples (0: none)")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    scenario = sins.Scenario.from_toml(str(args.scenario))
    site = has_site(scenario)
    names = ["stats.csv", "variance_budget.csv"] + (["stats.png", "variance_budget.png"] if args.plots else [])
    if site:
        names += ["stats_earth.csv", "variance_budget_earth.csv"] + (["stats_earth.png"] if args.plots else [])
    aided_names = ["aided.csv"] + (["aided.png"] if args.plots else [])
    if has_aiding(scenario):
        names += aided_names
    od.check(names)
    report_closure(scenario)
    on_cluster = args.scheduler is not None or args.workers is not None
    _within_time_limit(scenario, args, on_cluster)
    client = open_client(args.scheduler, args.workers, "the Monte Carlo") if on_cluster else None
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
        raise CliError(at_flag_message(e)) from None
    finally:
        if client is not None:
            _dask.close_client(client)
    elapsed = time.perf_counter() - started
    for w in stats.warnings:
        print(f"sins: warning: {w}", file=sys.stderr)
    # Every independent source alone at the end (or at the time asked for): which one to improve.
    try:
        variance = sins.variance_budget(scenario, at_s=args.at if isinstance(args.at, float) else None)
    except sins.SinsError as e:
        raise CliError(at_flag_message(e)) from None
    aided = is_aided(stats)
    if aided and not has_aiding(scenario):  # (not foreseen above: checked now, before any write)
        od.check(aided_names)
    written = [od.write("stats.csv", stats.to_csv), od.write("variance_budget.csv", variance.to_csv)]
    if stats.earth is not None:
        written.append(od.write("stats_earth.csv", stats.earth.to_csv))
        written.append(od.write("variance_budget_earth.csv", variance.to_earth_csv))
    if aided:
        written.append(od.write_text("aided.csv", aided_csv(stats)))
    print(f"{args.scenario}: statistics of the errors ({stats.distribution} errors, {elapsed:.2f} s)")
    print(format_statistics(stats))
    if stats.earth is not None:
        print(format_earth_statistics(stats))
    print(format_variance_budget(variance, BUDGET_COMPONENTS, top=3))
    if aided:
        print(format_aided(stats))
    if args.plots:
        from sins import plots

        title = str(args.scenario)
        written.append(od.write("stats.png", lambda tmp: plots.save_statistics(tmp, stats, title=title)))
        written.append(
            od.write("variance_budget.png", lambda tmp: plots.save_variance_budget(tmp, variance, title=title))
        )
        if stats.earth is not None:
            written.append(
                od.write("stats_earth.png", lambda tmp: plots.save_earth_statistics(tmp, stats, title=title))
            )
        if aided:
            written.append(od.write("aided.png", lambda tmp: plots.save_aided(tmp, stats, title=title)))
    od.finish()
    print_written(written)
    return EXIT_OK


def is_aided(stats: Any) -> bool:
    """Whether ``stats`` come from a scenario with ``[[aiding]]`` fixes (``Statistics.aided``; a
    wheel from before aiding has no such field: not aided)."""
    return bool(getattr(stats, "aided", False))


#: The blocks of ``aided.csv`` after ``t``, each over the 12 components: (column prefix, field).
AIDED_BLOCKS = (("sigma", "sigma"), ("filter_sigma", "filter_sigma"), ("free_sigma", "free_sigma"))


def aided_csv(stats: Any) -> str:
    """The text of ``aided.csv``: ``t``, then ``sigma_*`` (the true 1-sigma of the aided
    navigation), ``filter_sigma_*`` (the filter's own, formal) and ``free_sigma_*`` (the same
    scenario without aiding), each over the 12 components (m, m/s, rad); numbers in their
    shortest exact form, as the core's CSV files."""
    components = list(stats.components)
    t = np.asarray(stats.t, dtype=float)
    blocks = []
    for _, field in AIDED_BLOCKS:
        values = getattr(stats, field)
        if values is None:
            raise CliError(f"aided statistics without {field}: the wheel and this command disagree")
        blocks.append(np.asarray(values, dtype=float).reshape(len(t), len(components)))
    header = ["t"] + [f"{prefix}_{c}" for prefix, _ in AIDED_BLOCKS for c in components]
    lines = [",".join(header)]
    for i, ti in enumerate(t):
        row = [ti, *(float(v) for block in blocks for v in block[i])]
        lines.append(",".join(repr(float(v)) for v in row))
    return "\n".join(lines) + "\n"


def format_aided(stats: Any) -> str:
    """The final (or only) row of the aided statistics: per component the true 1-sigma, the
    filter's own (formal) one, their ratio true / filter (above 1: the filter is optimistic), and
    the free-inertial 1-sigma of the same scenario; then the fixes applied and the outages."""
    units = ("m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad")
    names = list(stats.components)
    true = np.asarray(stats.sigma, dtype=float)[-1]
    own = None if stats.filter_sigma is None else np.asarray(stats.filter_sigma, dtype=float)[-1]
    free = None if stats.free_sigma is None else np.asarray(stats.free_sigma, dtype=float)[-1]
    header = ["component", "unit", "true", "filter", "true/filter", "free (no aiding)"]
    body = []
    for name, unit in zip(BUDGET_COMPONENTS, units):
        k = names.index(name)
        _, shown_unit = in_shown_unit(0.0, unit)
        f = None if own is None else float(own[k])
        ratio = float(true[k]) / f if f is not None and f > 0.0 else None
        body.append(
            [
                name,
                shown_unit,
                format_number(in_shown_unit(float(true[k]), unit)[0]),
                format_number(None if f is None else in_shown_unit(f, unit)[0]),
                format_number(ratio),
                format_number(None if free is None else in_shown_unit(float(free[k]), unit)[0]),
            ]
        )
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    t_end = format_time(float(np.asarray(stats.t)[-1]))
    lines = [f"aided (true / filter at t = {t_end} s): the true 1-sigma, the filter's own and their ratio"]
    for row in [header, *body]:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    fixes = np.asarray(stats.fix_times, dtype=float).reshape(-1)
    outages = np.asarray(stats.outages, dtype=float).reshape(-1, 2)
    shown = ", ".join(f"[{format_time(a)}, {format_time(b)}) s" for a, b in outages)
    lines.append(f"{fixes.size} fixes applied" + (f"; outages {shown}" if outages.size else ""))
    return "\n".join(lines)


def format_variance_budget(budget: Any, components: Sequence[str] = BUDGET_COMPONENTS, top: int = 3) -> str:
    """The ``top`` largest shares of each component's variance at ``budget.t`` by independent
    source (random constants and noise processes), with the total 1-sigma."""
    lines = [f"variance budget at t = {format_time(budget.t)} s: the largest shares of each variance"]
    names = list(budget.components)
    width = max(len(s) for s in budget.sources)
    for name in components:
        k = names.index(name)
        unit = budget.units[k].removesuffix("^2").strip("()")
        sigma, shown_unit = in_shown_unit(math.sqrt(max(float(budget.total[k]), 0.0)), unit)
        lines.append(f"{name}: 1-sigma {sigma:.4g} {shown_unit}")
        ranked = budget.ranked(name)[:top]
        if not ranked:
            lines.append("    (no source contributes)")
        for i, (source, share) in enumerate(ranked, start=1):
            lines.append(f"  {i:2d}. {source:<{width}}  {100.0 * share:6.1f} %")
    return "\n".join(lines)


#: The Earth-fixed errors printed by ``sins stats`` with a site: name, column, unit.
EARTH_ROWS = (
    ("downrange", "dx", "m"),
    ("crossrange", "dz", "m"),
    ("up (site)", "dy", "m"),
    ("north", "dnorth", "m"),
    ("east", "deast", "m"),
    ("up (vehicle)", "dup", "m"),
)


def format_earth_statistics(stats: Any) -> str:
    """The final (or only) 1-sigma on the ground (launch axes, north/east/up at the vehicle, with
    the Monte Carlos' own when run), then CEP50 and DRMS at the end and the CEP rate."""
    earth = stats.earth
    columns = list(earth.columns)
    header = ["on the ground", "unit", "mean", "sigma (cov.)"]
    blocks = [np.asarray(earth.mean)[-1], np.asarray(earth.sigma)[-1]]
    for attr, label in (
        ("mc_sigma", f"sigma (MC, {format_count(stats.runs)})"),
        ("nl_sigma", f"sigma (exact, {format_count(stats.nonlinear_runs)})"),
    ):
        values = getattr(earth, attr)
        if values is not None:
            header.append(label)
            blocks.append(np.asarray(values)[-1])
    body = [
        [name, unit] + [format_number(float(b[columns.index(column)])) for b in blocks]
        for name, column, unit in EARTH_ROWS
    ]
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    lines = [
        "  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths)))
        for row in [header, *body]
    ]
    cep, drms = float(np.asarray(earth.cep50_m)[-1]), float(np.asarray(earth.drms_m)[-1])
    lines.append(f"horizontal: CEP50 {format_number(cep)} m, DRMS {format_number(drms)} m at the end")
    if len(earth) > 1:
        lines.append(f"CEP rate: {earth.cep_rate_nmi_h:.4g} nmi/h (the slope of CEP50 against time, through zero)")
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
        _, unit = in_shown_unit(0.0, units[k])
        body.append([name, unit] + [format_number(in_shown_unit(float(b[k]), units[k])[0]) for b in blocks])
    widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
    t_end = format_time(float(np.asarray(stats.t)[-1]))
    where = f"at the end, t = {t_end} s" if getattr(stats, "at", "all") in ("all", "end") else f"at t = {t_end} s"
    lines = [where]
    for row in [header, *body]:
        lines.append("  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(row, widths))))
    return "\n".join(lines)


def add_parser(sub: Any) -> None:
    """The ``stats`` subcommand on the parser's subparsers."""
    stats = sub.add_parser(
        "stats",
        help="the statistics of the errors for the scenario's [uncertainty]",
        description="Standard deviation of every error component against time by linear propagation "
        "(covariance) and, with --runs, by a seeded Monte Carlo of the linear model; with --nonlinear-runs "
        "also a Monte Carlo of the exact error: stats.csv and stats.png; with [[aiding]] fixes also aided.csv and "
        "aided.png (the true, the filter's and the free-inertial sigma). A computation estimated to take more "
        f"than {STATS_LIMIT_S:g} s (timed on CPU time, so whatever the load) is refused without --no-time-limit "
        "(on this machine; not with --scheduler or "
        "--workers, whose Dask workers run the samples with the same numbers, bit for bit).",
    )
    stats.add_argument(
        "scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file, with an [uncertainty] section"
    )
    add_out(stats, "the files")
    stats.add_argument(
        "--runs", type=count_flag, default=0, metavar="N", help="linear Monte Carlo samples (0: none; else >= 2)"
    )
    stats.add_argument("--seed", type=count_flag, default=0, metavar="S", help="seed of the samples (default: 0)")
    stats.add_argument(
        "--nonlinear-runs",
        type=count_flag,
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
    add_plots(stats, True, "stats.png")
    add_cluster_options(stats, "the Monte Carlo samples", "default without either: this process")
    stats.set_defaults(handler=cmd_stats)
