"""What the commands of the ``sins`` command line share: the error reported as one line with exit
code 2 and the other exit codes, numbers as printed, the flags several commands take (``--out`` and
``--force``, ``--plots``/``--no-plot``, ``--method``, ``--scheduler``/``--workers``) with the
argparse types of their values, and the report of a trajectory flight's closure on stderr."""

from __future__ import annotations

import argparse
import math
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable

import sins
from sins import _dask

EXIT_OK = 0
EXIT_NOT_MET = 1
EXIT_ERROR = 2

#: The methods of ``--method``; ``both`` runs the linear model (8) and the exact nonlinear error.
METHODS = ("linear", "nonlinear", "both")

#: The components the budget prints and plots, dx .. dgamma (the columns of budget.csv).
BUDGET_COMPONENTS = ("dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma")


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


def in_shown_unit(value: float, unit: str) -> tuple[float, str]:
    """A component's value in the unit it is shown in: radians as degrees."""
    return (value * 180.0 / math.pi, "deg") if unit == "rad" else (value, unit)


def at_flag_message(e: Exception) -> str:
    """A core message about ``at_s`` (or ``at``) as one about the ``--at`` flag."""
    text = str(e)
    for name in ("at_s", "at"):
        if text.startswith(name + " ") or text.startswith(name + ":"):
            return "--at" + text[len(name) :]
    return text


def print_written(paths: Sequence[Path]) -> None:
    print("wrote " + ", ".join(str(p) for p in paths))


# --------------------------------------------------------------------------------------------
# The values of flags


def integer_flag(low: int, high: int | None, invalid: str) -> Callable[[str], int]:
    """The argparse type of an integer flag: its text as an integer from ``low`` up to (without)
    ``high``; outside, the message ``{value} {invalid}``, in the words the Python API uses for
    the same count."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
        if value < low or (high is not None and value >= high):
            raise argparse.ArgumentTypeError(f"{value} {invalid}")
        return value

    return parse


#: A sample count or a seed (``--runs``, ``--seed``): the words of ``sins.statistics(runs=-1)``.
count_flag = integer_flag(0, 2**64, "is invalid: must be an integer from 0 to 2**64 - 1")
#: ``--workers``: the words of ``sins.study(workers=0)``.
workers_flag = integer_flag(1, None, _dask.WORKERS_INVALID)


def seconds_flag(text: str) -> float:
    """A finite number of seconds (``nan`` and ``inf`` are refused here, naming the flag)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number of seconds")
    return value


# --------------------------------------------------------------------------------------------
# Flags several commands take


def add_out(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("--out", type=Path, required=True, metavar="DIR", help=f"folder for {what} (created if missing)")
    p.add_argument(
        "--force",
        action="store_true",
        help="overwrite files in DIR that sins did not write or that changed since it wrote them (refused otherwise)",
    )


def add_plots(p: argparse.ArgumentParser, default: bool, figures: str) -> None:
    """``--plots`` and ``--no-plot`` (also ``--no-plots``) on every command, with this command's
    default (the one it always had)."""
    group = p.add_mutually_exclusive_group()
    state = "default" if default else "not by default"
    group.add_argument(
        "--plots", dest="plots", action="store_true", help=f"write {figures} ({state}; needs matplotlib)"
    )
    group.add_argument("--no-plot", "--no-plots", dest="plots", action="store_false", help=f"do not write {figures}")
    p.set_defaults(plots=default)


def add_method(p: argparse.ArgumentParser, choices: Sequence[str] = METHODS) -> None:
    p.add_argument(
        "--method",
        choices=choices,
        default="linear",
        help="linear: the error model (8); nonlinear: the exact error (two navigation runs)"
        + ("; both: errors.csv = linear and errors_nonlinear.csv" if "both" in choices else "")
        + " (default: linear)",
    )


def require_figures(make_plots: bool, default_on: bool, figure: str) -> None:
    """Fails before any computation when a figure is asked for and matplotlib is missing."""
    if not make_plots:
        return
    from sins.plots import require_matplotlib

    if default_on:
        require_matplotlib(figure, "pass --no-plot to skip it")
    else:
        require_matplotlib("--plots", "run without --plots")


# --------------------------------------------------------------------------------------------
# A Dask cluster (sins stats and sins study)


def add_cluster_options(p: argparse.ArgumentParser, what: str, default_workers: str) -> None:
    """``--scheduler ADDRESS`` and ``--workers N``, one or the other, on a command whose ``what``
    runs on a Dask cluster."""
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help=f"a running Dask scheduler (tcp://host:8786), whose workers run {what}",
    )
    where.add_argument(
        "--workers",
        type=workers_flag,
        metavar="N",
        default=None,
        help=f"worker processes of a Dask LocalCluster started for {what} ({default_workers})",
    )


def open_client(scheduler: str | None, workers: int | None, what: str) -> Any:
    """A Dask client (:func:`sins._dask.open_client`): connected to ``scheduler``, or on a
    LocalCluster of ``workers`` one-thread processes (default: the cores), with a line on stderr
    saying where ``what`` runs; a :class:`CliError` without Dask or when the scheduler does not
    answer. Closed by :func:`sins._dask.close_client`."""
    if _dask.missing() is not None:
        flag = "--scheduler" if scheduler is not None else "--workers"
        raise CliError(f"{flag} needs Dask, which is not installed: pip install 'sins[dask]'")
    if scheduler is not None:
        try:
            client = _dask.open_client(scheduler=scheduler)
        except OSError as e:
            raise CliError(f"--scheduler {scheduler}: cannot connect ({e})") from None
        print(f"sins: {what} runs on the Dask scheduler {scheduler}", file=sys.stderr)
        return client
    n = workers if workers is not None else _dask.default_workers()
    client = _dask.open_client(workers=n)
    print(f"sins: {what} runs on a Dask LocalCluster of {n} workers", file=sys.stderr)
    return client


# --------------------------------------------------------------------------------------------
# A trajectory flight's closure


def print_closure(c: dict[str, float]) -> None:
    print(
        f"sins: trajectory closure: {c['max_position_gap_m']:.3e} m at t = {c['position_gap_t_s']:g} s, "
        f"{c['max_attitude_gap_rad']:.3e} rad at t = {c['attitude_gap_t_s']:g} s",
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
    print_closure(closure)
    for w in caught:
        print(f"sins: warning: {w.message}", file=sys.stderr)


def has_site(scenario: Any) -> bool:
    """Whether the scenario has a site on the Earth: a ``[launch]`` section, or a geodetic
    trajectory (whose first sample is the site)."""
    return bool(scenario.has_site)


def has_aiding(scenario: Any) -> bool:
    """Whether the scenario has ``[[aiding]]`` fixes (its dict form lists them): ``sins stats``
    then also writes ``aided.csv`` (and ``aided.png``)."""
    return bool(scenario.to_dict().get("aiding"))
