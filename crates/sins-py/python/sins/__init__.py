"""SINS error estimation in an inertial frame, after Ardashov et al. (2018).

The numerics live in the Rust core (``sins-core``); this package is its Python face:

- :class:`Scenario` -- everything a run needs (TOML file, TOML text, JSON or a dict);
- :func:`run` -- one run, linear error model (8) or the exact nonlinear error, as a :class:`Result`
  of numpy arrays;
- :func:`run_batch` -- N runs with N sets of sensor errors on all cores, as a :class:`BatchResult`;
- :func:`article_example` and :func:`article_comparison` -- the article's example and its figures;
- :func:`sensitivity` -- the sensitivities of the error model (8) to its 39 linear parameters;
- :func:`budget` -- which error source makes which error (a :class:`Budget`, with influence
  coefficients);
- :func:`statistics` -- the spread of the errors for the scenario's ``[uncertainty]``: covariance and
  Monte Carlo (a :class:`Statistics`);
- :func:`variance_budget` -- the variance of each error from each random constant and each noise
  process alone (a :class:`VarianceBudget`);
- :func:`study` -- a trade study: many scenarios (paths and a grid of alternatives) checked against
  the requirements and given their statistics, in this process or on a Dask cluster (a
  :class:`StudyResult`; a study file that cannot be read raises :exc:`StudyError`, a
  :exc:`SinsError`); ``client=`` on :func:`statistics` and :func:`run_batch` spreads their
  samples or rows over a ``dask.distributed.Client``'s workers, with the same numbers bit for bit;
- :func:`check` -- the verdict on a requirements file, with the allocation (a :class:`Verdict`);
- :func:`allan` -- sensor noise from a static record: the overlapping Allan deviation per axis and
  its fitted white noise, Gauss-Markov bias and random walk (an :class:`AllanResult`, with the
  ``[uncertainty.*]`` block to paste into a scenario); needs the extra ``sins[allan]`` (the module
  is ``importlib.import_module("sins.allan")``: the function shadows its name here);
- :exc:`SinsError` (a :class:`ValueError`) -- every bad value, naming the field, row or time (also
  inside a scenario dict, TOML text, a file or an array); an argument of the wrong Python type
  raises :class:`TypeError` naming the argument instead;
- :exc:`SinsWarning` (a :class:`UserWarning`) -- what a run or a statistic found that the numbers
  alone do not say (a pass near pitch +-90 deg, errors beyond the linear model's validity);
- :mod:`sins.plots` -- the figures of the command line as matplotlib figures and PNG files
  (``save_all``, ``plot_budget``, ``plot_statistics``, ``plot_check``, ``plot_batch``, ...).

Result arrays are read-only (the results' ``to_csv`` and ``to_pandas`` read the computed values);
every file is written to a temporary file in its folder and renamed, so a failed write leaves an
earlier file intact.

Conventions: SI units and radians; vectors in the inertial frame; angle triples are
``(psi, theta, gamma)`` = yaw, pitch, roll of the article's eq. (2); errors are computed minus true.
"""

from sins._distributed import run_batch, statistics
from sins._sins import (
    COMPONENTS,
    CSV_HEADER,
    PARAMETER_NAMES,
    BatchResult,
    Budget,
    EarthErrors,
    EarthStatistics,
    Imu,
    InfluenceTable,
    NedErrors,
    NedStatistics,
    Result,
    Scenario,
    Sensitivity,
    SinsError,
    SinsWarning,
    Statistics,
    VarianceBudget,
    Verdict,
    __version__,
    article_comparison,
    article_example,
    budget,
    check,
    closure,
    imu,
    run,
    sensitivity,
    variance_budget,
)
from sins.allan import AllanResult, AllanUnavailable, allan
from sins.study import StudyError, StudyInterrupted, StudyResult, study

__all__ = [
    "AllanResult",
    "AllanUnavailable",
    "COMPONENTS",
    "CSV_HEADER",
    "PARAMETER_NAMES",
    "BatchResult",
    "Budget",
    "EarthErrors",
    "EarthStatistics",
    "NedStatistics",
    "Imu",
    "InfluenceTable",
    "NedErrors",
    "Result",
    "Scenario",
    "Sensitivity",
    "SinsError",
    "SinsWarning",
    "Statistics",
    "StudyError",
    "StudyInterrupted",
    "StudyResult",
    "VarianceBudget",
    "Verdict",
    "__version__",
    "allan",
    "article_comparison",
    "article_example",
    "budget",
    "check",
    "closure",
    "imu",
    "run",
    "run_batch",
    "sensitivity",
    "statistics",
    "study",
    "variance_budget",
]
