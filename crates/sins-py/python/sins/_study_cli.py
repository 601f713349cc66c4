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
import importlib
import os
import sys
import time
from pathlib import Path
from typing import Any

from sins._output import OutputDir
from sins.cli import EXIT_NOT_MET, EXIT_OK, CliError, _add_out, _add_plots, _require_figures, _wrote, format_number

# The module, not the function sins.study that shadows its name in the package.
study_module = importlib.import_module("sins.study")


def _workers(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} {study_module.WORKERS_INVALID}")
    return value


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
    _add_out(p, "study.csv and study.png")
    add_cluster_options(p, "the cases", "default: the cores of this machine")
    _add_plots(p, True, "study.png")
    p.set_defaults(handler=cmd_study)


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
        type=_workers,
        metavar="N",
        default=None,
        help=f"worker processes of a Dask LocalCluster started for {what} ({default_workers})",
    )


def open_client(scheduler: str | None, workers: int | None, what: str) -> Any:
    """A Dask client: connected to ``scheduler``, or on a LocalCluster of ``workers`` one-thread
    processes (default: the cores), with a line on stderr saying where ``what`` runs; a
    :class:`CliError` without Dask or when the scheduler does not answer."""
    if not _have_dask():
        flag = "--scheduler" if scheduler is not None else "--workers"
        raise CliError(f"{flag} needs Dask, which is not installed: pip install 'sins[dask]'")
    from dask.distributed import Client

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=30)
        except OSError as e:
            raise CliError(f"--scheduler {scheduler}: cannot connect ({e})") from None
        print(f"sins: {what} runs on the Dask scheduler {scheduler}", file=sys.stderr)
        return client
    n = workers or os.cpu_count() or 1
    client = Client(study_module.local_cluster(n))
    print(f"sins: {what} runs on a Dask LocalCluster of {n} workers", file=sys.stderr)
    return client


def close_client(client: Any, scheduler: str | None) -> None:
    """Closes ``client``, and the LocalCluster it started (never a running scheduler's cluster)."""
    cluster = getattr(client, "cluster", None)
    client.close()
    if cluster is not None and scheduler is None:
        cluster.close()


def _have_dask() -> bool:
    try:
        import dask.distributed  # noqa: F401
    except ImportError:
        return False
    return True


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
    _require_figures(args.plots, True, "study.png")
    od = OutputDir(args.out, force=args.force, inputs=[args.study])
    od.check(["study.csv", INTERRUPTED_CSV] + (["study.png"] if args.plots else []))
    try:
        spec = study_module.load(args.study)
    except study_module.StudyError as e:
        raise CliError(str(e)) from None
    interrupted = False
    if not _have_dask():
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
    client_cm = open_client(args.scheduler, args.workers, "the study") if _have_dask() else None
    try:
        try:
            result = study_module._run(spec, client_cm, _CaseProgress(started), started)
        except study_module.StudyInterrupted as e:
            result = e.result
            interrupted = True
    finally:
        if client_cm is not None:
            close_client(client_cm, args.scheduler)
    if interrupted:
        # The finished rows beside the earlier complete study, which stays as it was.
        written = [od.write(INTERRUPTED_CSV, result.to_csv)]
    else:
        written = [od.write("study.csv", result.to_csv)]
        if args.plots:
            title = str(args.study)
            written.append(od.write("study.png", lambda tmp: study_module.save_study(tmp, result, title=title)))
    failed = [r for r in result.rows if r["status"] != "ok"]
    not_met = [r for r in result.rows if any(v == "not met" for k, v in r.items() if k.endswith("_verdict"))]
    print(
        f"{args.study}: {len(result.rows)} of {result.cases} cases in {result.seconds:.2f} s ({result.engine}): "
        f"{len(failed)} failed, {len(not_met)} not meeting every requirement"
    )
    od.finish(keep_earlier=interrupted)
    _wrote(written)
    if interrupted:
        kept = [n for n in ("study.csv", "study.png") if od.path(n).is_file()]
        print(
            f"sins: interrupted: {len(result.rows)} finished cases written to {od.path(INTERRUPTED_CSV)}"
            + (f"; the earlier {' and '.join(kept)} kept" if kept else ""),
            file=sys.stderr,
        )
        return 130
    return EXIT_OK if not failed and not not_met else EXIT_NOT_MET
