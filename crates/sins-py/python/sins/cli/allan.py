"""``sins allan``: sensor noise from a static record (:mod:`sins.allan`): ``allan.csv``,
``allan.png``, the fitted parameters and the ``[uncertainty.*]`` block to paste into a scenario."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from sins._output import OutputDir
from sins.allan import AllanUnavailable, allan
from sins.allan._deviation import require_allantools
from sins.cli._common import (
    EXIT_OK,
    CliError,
    add_out,
    add_plots,
    format_number,
    format_time,
    print_written,
    require_figures,
)


def cmd_allan(args: argparse.Namespace) -> int:
    require_figures(args.plots, True, "allan.png")
    try:
        require_allantools()
    except AllanUnavailable as e:
        raise CliError(str(e).replace("sins.allan needs", "sins allan needs")) from None
    od = OutputDir(args.out, force=args.force, inputs=[args.log])
    od.check(["allan.csv"] + (["allan.png"] if args.plots else []))
    result = allan(args.log, gravity_removed=args.gravity_removed)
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
    print_written(written)
    return EXIT_OK


def add_parser(sub: Any) -> None:
    """The ``allan`` subcommand on the parser's subparsers."""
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
    add_out(allan, "allan.csv and allan.png")
    add_plots(allan, True, "allan.png")
    allan.set_defaults(handler=cmd_allan)
