"""``sins budget``: which error source makes which error, at the end or at ``--at``:
``budget.csv``, ``budget_groups.csv``, ``influence.csv`` and ``budget.png``, and the largest
sources of each component printed (``sins example`` prints its own with :func:`format_budget`)."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import sins
from sins._output import OutputDir
from sins.cli._common import (
    BUDGET_COMPONENTS,
    EXIT_OK,
    CliError,
    add_out,
    add_plots,
    at_flag_message,
    format_number,
    format_time,
    has_site,
    in_shown_unit,
    print_written,
    report_closure,
    require_figures,
    seconds_flag,
)
from sins.plots import TOP_INVALID


def format_budget(budget: Any, components: Sequence[str] = BUDGET_COMPONENTS, top: int = 3) -> str:
    """The ``top`` largest sources of each component with their signed contributions (m, m/s,
    deg) and their share of the total, then the sum of all contributions beside the total."""
    names = list(budget.components)
    lines = [f"t = {format_time(budget.t)} s"]
    for name in components:
        k = names.index(name)
        total, unit = in_shown_unit(float(budget.total[k]), budget.units[k])
        summed, _ = in_shown_unit(float(budget.sum[k]), budget.units[k])
        lines.append(
            f"{name} [{unit}]: total {format_number(total, '+.4g')}, "
            f"sum of the sources alone {format_number(summed, '+.4g')}"
        )
        ranked = [(s, v) for s, v in budget.ranked(name) if v != 0.0][:top]
        if not ranked:
            lines.append("    (no source contributes)")
        width = max(len(s) for s in budget.sources)
        for i, (source, value) in enumerate(ranked, start=1):
            shown, _ = in_shown_unit(value, budget.units[k])
            share = ""
            if budget.total[k] != 0:
                percent = 100.0 * value / float(budget.total[k])
                share = f"  {0.0 if round(percent, 1) == 0 else percent:6.1f} % of the total"  # never -0.0
            lines.append(f"  {i:2d}. {source:<{width}}  {format_number(shown, '+.4g'):>12}{share}")
    return "\n".join(lines)


def cmd_budget(args: argparse.Namespace) -> int:
    require_figures(args.plots, True, "budget.png")
    if args.top < 1:
        raise CliError(f"--top {args.top} {TOP_INVALID}")
    od = OutputDir(args.out, force=args.force, inputs=[args.scenario])
    scenario = sins.Scenario.from_toml(str(args.scenario))
    site = ["budget_earth.csv"] if has_site(scenario) else []
    od.check(["budget.csv", "budget_groups.csv", "influence.csv"] + site + (["budget.png"] if args.plots else []))
    report_closure(scenario)
    try:
        budget = sins.budget(scenario, at_s=args.at)
    except sins.SinsError as e:
        raise CliError(at_flag_message(e)) from None
    written = [
        od.write("budget.csv", budget.to_csv),
        od.write("budget_groups.csv", budget.to_groups_csv),
        od.write("influence.csv", budget.influence.to_csv),
    ]
    if budget.earth is not None:
        written.append(od.write("budget_earth.csv", budget.to_earth_csv))
    print(f"{args.scenario}: error budget (linear model (8), each source alone at its present value)")
    print(format_budget(budget, BUDGET_COMPONENTS, top=args.top))
    if args.plots:
        from sins import plots

        written.append(od.write("budget.png", lambda tmp: plots.save_budget(tmp, budget, title=str(args.scenario))))
    od.finish()
    print_written(written)
    return EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``budget`` subcommand on the parser's subparsers."""
    budget = sub.add_parser(
        "budget",
        help="the error budget: which error source makes which error",
        description="The contribution of each error source alone (linear model (8)) to every error component, "
        "their sum beside the total, the groups and the influence coefficients: budget.csv, budget_groups.csv, "
        "influence.csv and budget.png.",
    )
    budget.add_argument("scenario", type=Path, metavar="SCENARIO.toml", help="the scenario file")
    add_out(budget, "the files")
    budget.add_argument(
        "--at",
        type=seconds_flag,
        default=None,
        metavar="SECONDS",
        help="the time of the budget: the nearest output time (default: the end)",
    )
    budget.add_argument("--top", type=int, default=3, metavar="N", help="sources printed per component (default: 3)")
    add_plots(budget, True, "budget.png")
    budget.set_defaults(handler=cmd_budget)
