"""``sins check``: the verdict on a requirements file, with the allocation: ``check.json`` and a
printed table (``check.png``); exit 1 when a requirement is not met."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import sins
from sins._output import OutputDir
from sins.cli._common import (
    EXIT_NOT_MET,
    EXIT_OK,
    add_out,
    add_plots,
    print_written,
    report_closure,
    require_figures,
)


def cmd_check(args: argparse.Namespace) -> int:
    require_figures(args.plots, False, "--plots")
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
    print_written(written)
    return EXIT_OK if verdict.all_met else EXIT_NOT_MET


def add_parser(sub: Any) -> None:
    """The ``check`` subcommand on the parser's subparsers."""
    check = sub.add_parser(
        "check",
        help="the verdict on a requirements file (exit 1 when one is not met)",
        description="Each requirement's achieved value, limit, margin and verdict on the linear model (8), "
        "and the allocation of the error groups: check.json and a printed table. Exit 0 when every requirement "
        "is met, 1 otherwise, 2 for bad input.",
    )
    check.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file")
    check.add_argument("--requirements", type=Path, required=True, metavar="REQ.toml", help="the requirements file")
    add_out(check, "check.json")
    add_plots(check, False, "check.png (achieved / limit per requirement)")
    check.set_defaults(handler=cmd_check)
