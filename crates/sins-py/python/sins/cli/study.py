"""``sins study STUDY.toml --out DIR [--scheduler ADDRESS | --workers N]`` (:mod:`sins.study`):
``DIR/study.csv`` (one row per case) and ``DIR/study.png`` (the cases against the limits), a line on
stderr per finished case. ``--workers N`` (default: the cores of this machine) starts a Dask
``LocalCluster`` of N one-thread worker processes; ``--scheduler`` connects to a running scheduler
(``dask scheduler`` and ``dask worker ADDRESS`` on the machines). Without Dask installed the study
runs in this process, with the same numbers, and says so. Ctrl-C cancels the cases not finished,
writes the finished rows to ``DIR/study_interrupted.csv`` (``study.csv`` and ``study.png`` stay the
last complete study's) and exits 130. Exit 0 when every case ran and met every requirement, 1
when one failed or did not, 2 for bad input."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from sins import _dask
from sins._output import OutputDir
from sins.cli._common import (
    EXIT_NOT_MET,
    EXIT_OK,
    CliError,
    add_cluster_options,
    add_out,
    add_plots,
    format_number,
    open_client,
    print_written,
    require_figures,
)
from sins.plots import save_study
from sins.study import StudyError, StudyInterrupted, load, run_study


class _CaseProgress:
    """One line on stderr per finished case, with the time since ``started`` (the study's start,
    the one its closing total counts from)."""

    def __init__(self, started: float) -> None:
        self.started = started

    def __call__(self, row: dict[str, Any], done: int, total: int) -> None:
        if row["status"] != "ok":
            what = f"error: {row['error']}"
        else:
            verdicts = [v for k, v in row.items() if k.endswith("_verdict")]
            met = sum(1 for v in verdicts if v == "met")
            what = f"{met} of {len(verdicts)} requirements met" if verdicts else "done"
        print(
            f"sins: case {done}/{total} {row['case']}: {what} ({format_number(row['seconds'], '.3g')} s; "
            f"{time.perf_counter() - self.started:.1f} s so far)",
            file=sys.stderr,
            flush=True,
        )


#: Where an interrupted study writes its finished rows: study.csv and study.png stay the last
#: complete study's.
INTERRUPTED_CSV = "study_interrupted.csv"


def cmd_study(args: argparse.Namespace) -> int:
    require_figures(args.plots, True, "study.png")
    od = OutputDir(args.out, force=args.force, inputs=[args.study])
    od.check(["study.csv", INTERRUPTED_CSV] + (["study.png"] if args.plots else []))
    try:
        spec = load(args.study)
    except StudyError as e:
        raise CliError(str(e)) from None
    interrupted = False
    have_dask = _dask.missing() is None
    if not have_dask:
        if args.scheduler is not None:
            raise CliError("--scheduler needs Dask, which is not installed: pip install 'sins[dask]'")
        print(
            "sins: Dask is not installed (pip install 'sins[dask]'): the study runs in this process, with the same "
            "results",
            file=sys.stderr,
        )
    # The study's time, of its cases and of the closing total, counts from here: the cluster's
    # start included, as sins.study(workers=N) counts it.
    started = time.perf_counter()
    client = open_client(args.scheduler, args.workers, "the study") if have_dask else None
    try:
        try:
            result = run_study(spec, client, _CaseProgress(started), started)
        except StudyInterrupted as e:
            result = e.result
            interrupted = True
    finally:
        if client is not None:
            _dask.close_client(client)
    if interrupted:
        # The finished rows beside the earlier complete study, which stays as it was.
        written = [od.write(INTERRUPTED_CSV, result.to_csv)]
    else:
        written = [od.write("study.csv", result.to_csv)]
        if args.plots:
            title = str(args.study)
            written.append(od.write("study.png", lambda tmp: save_study(tmp, result, title=title)))
    failed = [r for r in result.rows if r["status"] != "ok"]
    not_met = [r for r in result.rows if any(v == "not met" for k, v in r.items() if k.endswith("_verdict"))]
    print(
        f"{args.study}: {len(result.rows)} of {result.cases} cases in {result.seconds:.2f} s ({result.engine}): "
        f"{len(failed)} failed, {len(not_met)} not meeting every requirement"
    )
    od.finish(keep_earlier=interrupted)
    print_written(written)
    if interrupted:
        kept = [n for n in ("study.csv", "study.png") if od.path(n).is_file()]
        print(
            f"sins: interrupted: {len(result.rows)} finished cases written to {od.path(INTERRUPTED_CSV)}"
            + (f"; the earlier {' and '.join(kept)} kept" if kept else ""),
            file=sys.stderr,
        )
        return 130
    return EXIT_OK if not failed and not not_met else EXIT_NOT_MET


def add_parser(sub: Any) -> None:
    """The ``study`` subcommand on the parser's subparsers."""
    p = sub.add_parser(
        "study",
        help="a trade study: many scenarios checked and given their statistics, on a Dask cluster",
        description="Every case of STUDY.toml (scenario paths, and a grid of a base scenario crossed with named "
        "alternatives of its sections): the final 3-sigma of each component, every requirement's achieved value, "
        "margin and verdict, and its time: study.csv and study.png. On a Dask LocalCluster (--workers, default: "
        "the cores) or a running scheduler (--scheduler); in this process without Dask, with the same numbers. "
        "Exit 0 when every case ran and met every requirement, 1 otherwise, 2 for bad input.",
    )
    p.add_argument("study", type=Path, metavar="STUDY.toml", help="the study file (docs/STUDY.md)")
    add_out(p, "study.csv and study.png")
    add_cluster_options(p, "the cases", "default: the cores of this machine")
    add_plots(p, True, "study.png")
    p.set_defaults(handler=cmd_study)
