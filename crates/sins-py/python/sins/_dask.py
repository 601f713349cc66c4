"""The Dask clients sins opens itself, and the counts of their workers: for ``sins.study(workers=N)``,
``sins study`` and ``sins stats --scheduler/--workers``. A client is connected to a running
scheduler, or runs on a ``LocalCluster`` of one-thread worker processes started for it;
:func:`close_client` closes it with the cluster it started (never a running scheduler's). A client
the caller passes in (``client=``) is the caller's: sins only submits work to it.

Dask is the extra ``sins[dask]``: it is imported only inside these functions, when a cluster is
asked for."""

from __future__ import annotations

import os
from typing import Any

from sins import _counts

#: Why a worker count below 1 is refused (the words of ``sins study --workers`` too).
WORKERS_INVALID = "is invalid: at least 1 worker"

#: How long a client waits for a running scheduler to answer, s.
CONNECT_TIMEOUT_S = 30


def missing() -> str | None:
    """Why ``dask.distributed`` cannot be imported (the import error's text), or None when it can."""
    try:
        import dask.distributed  # noqa: F401
    except ImportError as e:
        return str(e)
    return None


def worker_count(value: Any, name: str = "workers") -> int:
    """``value`` as a number of worker processes, at least 1: a ``TypeError`` for what is not an
    integer (a bool, a float, a string), a :class:`sins.SinsError` below 1, with the words of
    ``sins study --workers``."""
    return _counts.at_least_one(value, name, WORKERS_INVALID)


def default_workers() -> int:
    """The workers of a LocalCluster when none are asked for: the cores of this machine."""
    return os.cpu_count() or 1


def threads(client: Any) -> int:
    """The worker threads of ``client``'s cluster (at least 1): what a computation is split for."""
    try:
        return max(1, sum(client.nthreads().values()))
    except Exception:  # a client without a cluster yet: one task per unit range is still right
        return 1


def local_cluster(workers: int) -> Any:
    """A ``dask.distributed.LocalCluster`` of ``workers`` processes of one thread each (each
    case's own threads: one per worker, ``RAYON_NUM_THREADS=1``, so the workers share the cores)."""
    import logging

    from dask.distributed import LocalCluster

    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        env={"RAYON_NUM_THREADS": "1"},
        # The workers' own log lines (a task cancelled by Ctrl-C, say) are not the user's business.
        silence_logs=logging.CRITICAL,
    )


def open_client(scheduler: str | None = None, workers: int | None = None) -> Any:
    """A ``dask.distributed.Client``: connected to the running scheduler at ``scheduler``, else on a
    :func:`local_cluster` of ``workers`` (default: :func:`default_workers`) started for it. An
    ``OSError`` when the scheduler does not answer within :data:`CONNECT_TIMEOUT_S`; an
    ``ImportError`` without Dask (see :func:`missing`)."""
    from dask.distributed import Client

    if scheduler is not None:
        return Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    cluster = local_cluster(workers if workers is not None else default_workers())
    try:
        return Client(cluster)
    except BaseException:
        cluster.close()
        raise


def close_client(client: Any) -> None:
    """Closes a client of :func:`open_client`, then the LocalCluster it started (a client connected
    to a scheduler's address has no cluster object: a running scheduler's cluster stays up)."""
    cluster = client.cluster
    client.close()
    if cluster is not None:
        cluster.close()
