"""``sins.statistics`` and ``sins.run_batch`` with ``client=``: the work split over the workers of a
``dask.distributed.Client``, the same numbers as in one process, bit for bit.

- :func:`statistics`: each Monte Carlo is a sequence of units (chunks or blocks of samples, each
  drawing its samples and noise from streams of the seed and the sample index, whoever computes
  it). A task computes the sums of a contiguous range of units (``_sins._monte_carlo_partials``:
  numpy arrays, a unit's sums per evaluated row, never a sample history); the client adds them
  element by element in unit order as they arrive (those that arrive early wait for their turn),
  which is the very order and the very additions of the local run, and finishes the statistics
  (``_sins._statistics_from_sums``: the covariance is computed there once). Memory per task: its
  units' sums.
- :func:`run_batch`: the rows are independent and deterministic; contiguous chunks of them run as
  ``run_batch`` on the workers (``on_error="report"``), concatenated in row order with the row
  indices of the whole batch. Every chunk takes the engine the whole batch would (it depends on the
  scenario, the method and ``final_only`` only), and ``BatchResult.engine`` says it.

Scenarios travel to the workers pickled as their TOML text (``Scenario.__reduce__``): a relative
``flight.csv`` is read from the scenario's folder on the worker, which must see the same files.
Dask is imported only when a client is given (the clients sins opens itself: :mod:`sins._dask`).
"""

from __future__ import annotations

import math
import operator
import uuid
from collections.abc import Iterator, Mapping
from typing import TYPE_CHECKING, Any, Callable, Literal, cast

import numpy as np

from sins import _dask, _sins

if TYPE_CHECKING:  # pragma: no cover
    from sins._sins import _MonteCarloSums

#: What a Monte Carlo samples: the linear model, or the exact error (a batch's methods too).
Sampling = Literal["linear", "nonlinear"]
#: What a batch does with a row that fails.
OnError = Literal["raise", "report"]

#: Tasks per worker thread a Monte Carlo or a batch is split into (more evens out the load, fewer
#: spends less on the scheduler: about a millisecond per task, see the cost table of docs/DESIGN.md).
TASKS_PER_THREAD = 4


def _as_scenario(scenario: Any) -> Any:
    """A ``Scenario`` (a dict becomes one, as the compiled functions take it), which pickles."""
    if isinstance(scenario, dict):
        return _sins.Scenario.from_dict(scenario)
    if not isinstance(scenario, _sins.Scenario):
        raise TypeError(
            f"scenario must be a sins.Scenario or a dict, not {type(scenario).__name__} "
            "(a file: sins.Scenario.from_toml(path))"
        )
    return scenario


def _ranges(count: int, pieces: int) -> list[tuple[int, int]]:
    """``0..count`` split into at most ``pieces`` contiguous ranges of nearly equal length."""
    pieces = max(1, min(pieces, count))
    size = math.ceil(count / pieces)
    return [(start, min(start + size, count)) for start in range(0, count, size)]


def _in_order(client: Any, futures: list[Any]) -> Iterator[tuple[int, Any]]:
    """``(index, result)`` of ``futures`` in index order, each as soon as it and every earlier one
    have finished (later ones that finish first wait in a buffer). Ctrl-C (or any failure) cancels
    the futures not yet finished."""
    from dask.distributed import as_completed

    index = {f.key: i for i, f in enumerate(futures)}
    waiting: dict[int, Any] = {}
    turn = 0
    try:
        for future in as_completed(futures):
            waiting[index[future.key]] = future.result()
            future.release()
            while turn in waiting:
                yield turn, waiting.pop(turn)
                turn += 1
    except BaseException:
        client.cancel(futures)
        raise


def _partials(
    scenario: Any, sampling: Sampling, runs: int, seed: int, at: Any, start: int, stop: int
) -> list[_MonteCarloSums]:
    """A worker's task: the sums of units ``start..stop``."""
    return _sins._monte_carlo_partials(scenario, sampling, runs, seed, at, start, stop)


def _whole(value: Any, name: str) -> int:
    """``value`` as ``sins.statistics`` takes a count (None: 0), with its messages."""
    if value is None:
        return 0
    if not (isinstance(value, int) or hasattr(value, "__index__")):
        raise TypeError(f"{name} must be an integer, not {type(value).__name__} ({value})")
    n = operator.index(value)
    if not 0 <= n < 2**64:
        raise _sins.SinsError(f"{name} = {value} is invalid: must be an integer from 0 to 2**64 - 1")
    if n == 1 and name != "seed":
        raise _sins.SinsError(f"{name} = 1 is invalid: a Monte Carlo needs at least 2 samples (0: none)")
    return n


def _fold(
    client: Any, futures: list[Any], stage: str, runs: int, unit_samples: list[int], progress: Any
) -> dict[str, np.ndarray]:
    """The sums of every unit merged in unit order, from tasks over contiguous unit ranges:
    element-wise float64 additions from zero in the local run's order (``first``, ``second``, and
    ``products`` when a site makes the units sum them)."""
    sums: dict[str, np.ndarray] = {}
    kept: list[np.ndarray] = []
    done = 0
    for task, parts in _in_order(client, futures):
        for part in parts:
            for key in ("first", "second", "products"):
                if key in part:
                    total = sums.setdefault(key, np.zeros_like(part[key]))
                    np.add(total, part[key], out=total)
            if len(part["kept"]):
                kept.append(part["kept"])
        done += unit_samples[task]
        if progress is not None:
            progress(stage, min(done, runs), runs)
    first = sums["first"]
    width = first.shape[0]
    stacked = np.concatenate(kept) if kept else np.zeros((0, width, first.shape[1]))
    return {**sums, "kept": np.ascontiguousarray(stacked, dtype=np.float64)}


def statistics(
    scenario: Any,
    runs: Any = None,
    seed: Any = None,
    nonlinear_runs: Any = None,
    *,
    at: Any = None,
    progress: Callable[[str, int, int], object] | None = None,
    client: Any = None,
) -> Any:
    """The statistics of ``scenario`` with its ``[uncertainty]`` section: the covariance and, with
    ``runs`` (``nonlinear_runs``), a Monte Carlo of the linear model (of the exact error) with
    ``seed``, at the output times ``at`` (``"all"``, ``"end"`` or the output time nearest a number of
    seconds); ``progress(stage, done, total)``, stage ``"linear"`` or ``"nonlinear"``.

    ``client``: a ``dask.distributed.Client``; the Monte Carlo samples then run on its workers in
    tasks of contiguous units of samples, and the result is the one without it, bit for bit (the
    samples come from streams of the seed and the sample index; the sums are merged in the local
    run's order). Without it, the threads of this process."""
    for name, value in (("runs", runs), ("seed", seed), ("nonlinear_runs", nonlinear_runs)):
        # A bool is an int to Python and would run as 0 or 1: refused, as the command line would.
        if isinstance(value, (bool, np.bool_)):
            raise TypeError(f"{name} must be an integer, not bool ({value})")
    if client is None:
        return _sins.statistics(scenario, runs, seed, nonlinear_runs, at=at, progress=progress)
    runs_n, seed_n, nonlinear_n = _whole(runs, "runs"), _whole(seed, "seed"), _whole(nonlinear_runs, "nonlinear_runs")
    if progress is not None and not callable(progress):
        raise TypeError(
            f"progress must be a callable progress(stage, done, total) or None, not {type(progress).__name__}"
        )
    scenario = _as_scenario(scenario)
    # Everything but the Monte Carlos, checked here as the local call checks it (its warnings are
    # those of the result below, issued once there).
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", _sins.SinsWarning)
        _sins.statistics(scenario, 0, seed_n, 0, at=at)
    sums: dict[str, dict[str, np.ndarray] | None] = {"linear": None, "nonlinear": None}
    threads = _dask.threads(client)
    stages: tuple[tuple[Sampling, int], ...] = (("linear", runs_n), ("nonlinear", nonlinear_n))
    for stage, n in stages:
        if n == 0:
            continue
        units, per_unit = _sins._monte_carlo_units(scenario, stage, n)
        ranges = _ranges(units, TASKS_PER_THREAD * threads)
        token = uuid.uuid4().hex  # unique per call: two calls never share a task
        futures = [
            client.submit(_partials, scenario, stage, n, seed_n, at, a, b, pure=False, key=f"sins-{stage}-{a}-{token}")
            for a, b in ranges
        ]
        samples = [min(b * per_unit, n) - a * per_unit for a, b in ranges]
        sums[stage] = _fold(client, futures, stage, n, samples, progress)
    return _sins._statistics_from_sums(scenario, runs_n, seed_n, nonlinear_n, at, sums["linear"], sums["nonlinear"])


def _check_params_type(params: Any) -> None:
    """A ``TypeError`` naming ``params`` for what is no array at all (a string, a dict, a set, a
    scalar, None); an array of the wrong dtype or shape, or with a non-finite entry, stays a
    ``SinsError`` (a wrong value)."""
    if params is None or isinstance(params, (str, bytes, Mapping, set, frozenset, int, float, complex)):
        raise TypeError(
            f"params must be an (N, 24) array of numbers (a numpy array or a list of rows), not {type(params).__name__}"
        )


def _batch_rows(scenario: Any, params: np.ndarray, method: Sampling, final_only: bool) -> dict[str, Any]:
    """A worker's task: ``run_batch`` of one chunk of rows, as plain arrays (which pickle)."""
    b = _sins.run_batch(scenario, params, method=method, on_error="report", final_only=final_only)
    return {
        "dr": np.array(b.dr),
        "dv": np.array(b.dv),
        "dangles": np.array(b.dangles),
        "phi": np.array(b.phi),
        "ok": np.array(b.ok),
        "errors": list(b.errors),
        "engine": b.engine,
    }


def run_batch(
    scenario: Any,
    params: Any,
    *,
    method: str = "linear",
    progress: Callable[[int, int], object] | None = None,
    on_error: str = "raise",
    final_only: bool = False,
    client: Any = None,
) -> Any:
    """N runs of ``scenario``, row ``i`` with the sensor errors ``params[i]`` ((N, 24), SI, in the
    order of ``PARAMETER_NAMES``): see ``sins._sins.run_batch`` for ``method``, ``progress``,
    ``on_error`` and ``final_only``.

    ``client``: a ``dask.distributed.Client``; contiguous chunks of rows then run on its workers and
    are concatenated in row order: the result is the one without it, bit for bit (``engine``
    included); a failed row keeps its index in the whole batch. Without it, the threads of this
    process."""
    _check_params_type(params)
    # The core refuses any other string, naming it; typed here as the core takes them.
    core_method, core_on_error = cast(Sampling, method), cast(OnError, on_error)
    if client is None:
        return _sins.run_batch(
            scenario, params, method=core_method, progress=progress, on_error=core_on_error, final_only=final_only
        )
    scenario = _as_scenario(scenario)
    try:
        array = np.asarray(params)
    except Exception:
        array = None
    if array is None or array.ndim != 2 or array.shape[0] == 0 or array.dtype.kind not in "fiu":
        # The local call says what is wrong with them (or runs no rows).
        return _sins.run_batch(
            scenario, params, method=core_method, progress=progress, on_error=core_on_error, final_only=final_only
        )
    # The scenario, the method, on_error, final_only and the shape, checked as the local call does.
    _sins.run_batch(scenario, array[:0], method=core_method, on_error=core_on_error, final_only=final_only)
    if progress is not None and not callable(progress):
        raise TypeError(f"progress must be a callable progress(done, total) or None, not {type(progress).__name__}")
    array = np.ascontiguousarray(array, dtype=np.float64)
    rows = array.shape[0]
    ranges = _ranges(rows, TASKS_PER_THREAD * _dask.threads(client))
    token = uuid.uuid4().hex
    futures = [
        client.submit(
            _batch_rows, scenario, array[a:b], core_method, final_only, pure=False, key=f"sins-batch-{a}-{token}"
        )
        for a, b in ranges
    ]
    parts: list[dict[str, Any]] = []
    errors: list[tuple[int, str]] = []
    done = 0
    for task, part in _in_order(client, futures):
        start = ranges[task][0]
        errors.extend((start + row, message) for row, message in part["errors"])
        parts.append(part)
        done = ranges[task][1]
        if progress is not None:
            progress(done, rows)
    engines = sorted({p["engine"] for p in parts})
    if len(engines) != 1:
        raise RuntimeError(f"the chunks of the batch ran on different engines ({', '.join(engines)})")
    if on_error == "raise" and errors:
        # The local call refuses a row with a non-finite entry before any runs, else the first
        # row that fails.
        bad = [i for i in range(rows) if not np.all(np.isfinite(array[i]))]
        row = bad[0] if bad else errors[0][0]
        message = dict(errors)[row]
        raise _sins.SinsError(f"params row {row}: {message}")
    stacked = {k: np.concatenate([p[k] for p in parts]) for k in ("dr", "dv", "dangles", "phi", "ok")}
    return _sins._batch_from_parts(
        scenario,
        array.copy(),
        core_method,
        final_only,
        stacked["dr"],
        stacked["dv"],
        stacked["dangles"],
        stacked["phi"],
        stacked["ok"],
        errors,
        engines[0],
    )
