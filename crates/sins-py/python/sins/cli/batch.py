"""``sins batch``: one run per row of a parameters CSV, ``batch.csv`` with each row's final
errors (and ``batch.png``); a bad row is kept with its message, and exits 1."""

from __future__ import annotations

import argparse
import csv
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

import sins
from sins._output import OutputDir
from sins.cli._common import (
    EXIT_NOT_MET,
    EXIT_OK,
    CliError,
    add_method,
    add_out,
    add_plots,
    print_written,
    report_closure,
    require_figures,
)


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
    require_figures(args.plots, False, "--plots")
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
    print_written(written)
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


def add_parser(sub: Any) -> None:
    """The ``batch`` subcommand on the parser's subparsers."""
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
    add_out(batch, "batch.csv")
    add_method(batch, ("linear", "nonlinear"))
    add_plots(batch, False, "batch.png (histograms of the final errors)")
    batch.set_defaults(handler=cmd_batch)
