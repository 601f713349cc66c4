"""SINS error estimation in an inertial frame, after Ardashov et al. (2018).

The numerics live in the Rust core (``sins-core``); this package is its Python face:

- :class:`Scenario` -- everything a run needs (TOML file, TOML text, JSON or a dict);
- :func:`run` -- one run, linear error model (8) or the exact nonlinear error, as a :class:`Result`
  of numpy arrays;
- :func:`run_batch` -- N runs with N sets of sensor errors on all cores, as a :class:`BatchResult`;
- :func:`article_example` and :func:`article_comparison` -- the article's example and its figures;
- :exc:`SinsError` (a :class:`ValueError`) -- every bad input, naming the field, row or time.

Conventions: SI units and radians; vectors in the inertial frame; angle triples are
``(psi, theta, gamma)`` = yaw, pitch, roll of the article's eq. (2); errors are computed minus true.
"""

from sins._sins import (
    CSV_HEADER,
    PARAMETER_NAMES,
    BatchResult,
    Result,
    Scenario,
    SinsError,
    __version__,
    article_comparison,
    article_example,
    run,
    run_batch,
)

__all__ = [
    "CSV_HEADER",
    "PARAMETER_NAMES",
    "BatchResult",
    "Result",
    "Scenario",
    "SinsError",
    "__version__",
    "article_comparison",
    "article_example",
    "run",
    "run_batch",
]
