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

Each command is a module of this package that adds its own subparser and handler (``run`` with
``example`` and ``imu``, ``budget``, ``stats``, ``check``, ``batch``, ``allan``, ``study``); what
they share (flags, number formats, the Dask client's flags) is in ``_common``.
"""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from collections.abc import Sequence

import sins
from sins._output import OutputError, discard_unfinished
from sins.cli import allan, batch, budget, check, run, stats, study
from sins.cli._common import EXIT_ERROR, CliError

# The names the tests use from here, where they were before the commands had modules of their own.
from sins.cli._common import format_number as format_number
from sins.cli._common import format_time as format_time
from sins.cli.stats import Progress as Progress
from sins.cli.stats import estimate_stats_seconds as estimate_stats_seconds
from sins.plots import PlotsUnavailable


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
    # Each command adds its own subparser, in the order of the help.
    for command in (run, budget, stats, check, batch, allan, study):
        command.add_parser(sub)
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
