"""Type stubs of the compiled module ``sins._sins`` (hand-written, checked by ``mypy.stubtest``)."""

import os
from collections.abc import Callable
from typing import Any, Final, Literal, TypedDict, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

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

__version__: Final[str]

PARAMETER_NAMES: Final[tuple[str, ...]]
"""The 24 sensor parameters of a ``run_batch`` row, in order: ``accelerometer.bias.x`` .. ``.z``
(m/s^2), ``accelerometer.scale.x`` .. ``.z``, ``accelerometer.nonorthogonality.phi1`` .. ``phi6``
(rad), then the same for ``gyro`` (bias in rad/s)."""

CSV_HEADER: Final[tuple[str, ...]]
"""The columns of ``Result.to_csv`` and ``Result.to_pandas``: t, dx..dz, dvx..dvz, dpsi, dtheta,
dgamma, phi_x..phi_z, x..z, vx..vz, psi, theta, gamma (SI units and radians)."""

_Method = Literal["linear", "nonlinear"]
_Path = str | os.PathLike[str]

class SinsError(ValueError):
    """Every bad input and every failed run: the message names the field, the row or the time."""

@final
class Scenario:
    """A whole scenario: flight, initial state and errors, sensor errors, step and duration.

    The dict form mirrors the TOML file (same keys). Reading checks the structure (unknown keys,
    types, array shapes); ``run`` and ``validate`` check the values.
    """

    @staticmethod
    def from_toml(path: _Path) -> Scenario:
        """Reads a TOML file (``.json``: JSON); a relative CSV path is taken from its folder."""
    @staticmethod
    def from_toml_str(text: str, base_dir: _Path | None = None) -> Scenario:
        """Parses TOML text; a relative CSV path is taken from ``base_dir``."""
    @staticmethod
    def from_json(text: str, base_dir: _Path | None = None) -> Scenario:
        """Parses JSON text (the form of ``to_json``)."""
    @staticmethod
    def from_dict(d: dict[str, Any], base_dir: _Path | None = None) -> Scenario:
        """From a dict with the keys of the TOML file. ``d["flight"]`` may hold numpy arrays
        ``t_s`` (N,), ``accel_m_s2`` (N, 3), ``rate_rad_s`` (N, 3); or ``segment``, a list of
        dicts; or ``csv``, a path. Unknown keys are errors; ``None`` means "not given"."""
    def to_dict(self) -> dict[str, Any]:
        """The dict form; inline flight arrays as numpy arrays."""
    def to_toml(self, path: _Path | None = None) -> str:
        """The TOML text; with ``path``, also written there."""
    def to_json(self) -> str:
        """The JSON text (NaN and infinity become null)."""
    def validate(self) -> None:
        """Checks everything a run checks, raising ``SinsError`` naming the field."""
    def sensor_parameters(self) -> NDArray[np.float64]:
        """The scenario's sensor errors as one ``run_batch`` row, (24,), SI."""
    @property
    def duration_s(self) -> float:
        """Simulated time from the flight's first sample, s."""
    @duration_s.setter
    def duration_s(self, value: float) -> None: ...
    @property
    def step_s(self) -> float:
        """RK4 step, s."""
    @step_s.setter
    def step_s(self, value: float) -> None: ...
    @property
    def output_every(self) -> int:
        """Keep every n-th step (the first and last times are always kept)."""
    @output_every.setter
    def output_every(self, value: int) -> None: ...
    @property
    def base_dir(self) -> str | None:
        """The folder a relative ``flight.csv`` path is taken from (None: the working folder)."""
    def __eq__(self, value: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

@final
class Result:
    """One run: errors (computed minus true, inertial frame) and the nominal flight at the T
    output times, as numpy float64 arrays."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Time, s, (T,)."""
    @property
    def dr(self) -> NDArray[np.float64]:
        """Position error dR, m, (T, 3)."""
    @property
    def dv(self) -> NDArray[np.float64]:
        """Velocity error dV, m/s, (T, 3)."""
    @property
    def dangles(self) -> NDArray[np.float64]:
        """Angle errors (dpsi, dtheta, dgamma) of eq. (9), rad, (T, 3)."""
    @property
    def phi(self) -> NDArray[np.float64]:
        """Small rotation phi (inertial axes), rad, (T, 3)."""
    @property
    def r(self) -> NDArray[np.float64]:
        """Nominal position R, m, (T, 3)."""
    @property
    def v(self) -> NDArray[np.float64]:
        """Nominal velocity V, m/s, (T, 3)."""
    @property
    def angles(self) -> NDArray[np.float64]:
        """Nominal angles (psi, theta, gamma), rad, (T, 3)."""
    @property
    def accel(self) -> NDArray[np.float64]:
        """Nominal body apparent acceleration W, m/s^2, (T, 3)."""
    @property
    def rate(self) -> NDArray[np.float64]:
        """Nominal body angular rate omega, rad/s, (T, 3)."""
    @property
    def warnings(self) -> list[str]:
        """Warnings that did not stop the run."""
    @property
    def method(self) -> _Method: ...
    def to_csv(self, path: _Path) -> None:
        """Writes the CSV (header ``CSV_HEADER``)."""
    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` with the columns of ``CSV_HEADER`` (ImportError without pandas)."""
    def __len__(self) -> int: ...

@final
class BatchResult:
    """N runs stacked: errors (N, T, 3), or (N, 3) with ``final_only``; the nominal flight
    broadcast to the same shape (read-only views); failed rows NaN with ``ok`` False."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Output times, s, (T,); with ``final_only``, (1,)."""
    @property
    def dr(self) -> NDArray[np.float64]: ...
    @property
    def dv(self) -> NDArray[np.float64]: ...
    @property
    def dangles(self) -> NDArray[np.float64]: ...
    @property
    def phi(self) -> NDArray[np.float64]: ...
    @property
    def r(self) -> NDArray[np.float64]: ...
    @property
    def v(self) -> NDArray[np.float64]: ...
    @property
    def angles(self) -> NDArray[np.float64]: ...
    @property
    def accel(self) -> NDArray[np.float64]: ...
    @property
    def rate(self) -> NDArray[np.float64]: ...
    @property
    def params(self) -> NDArray[np.float64]:
        """The parameter rows used, (N, 24), SI."""
    @property
    def ok(self) -> NDArray[np.bool_]:
        """(N,): True where the row ran."""
    @property
    def errors(self) -> list[tuple[int, str]]:
        """``(row, message)`` of each failed row (``on_error="report"``)."""
    @property
    def warnings(self) -> list[str]: ...
    @property
    def method(self) -> _Method: ...
    @property
    def final_only(self) -> bool: ...
    def __len__(self) -> int: ...

class _Figure(TypedDict):
    name: str
    unit: str
    article: float
    computed: float
    ratio: float

def run(scenario: Scenario | dict[str, Any], method: _Method = "linear") -> Result:
    """One run (the interpreter is released while it integrates)."""

def run_batch(
    scenario: Scenario | dict[str, Any],
    params: ArrayLike,
    *,
    method: _Method = "linear",
    progress: Callable[[int, int], object] | None = None,
    on_error: Literal["raise", "report"] = "raise",
    final_only: bool = False,
) -> BatchResult:
    """N runs, row i with the sensor errors ``params[i]`` ((N, 24), SI, order of
    ``PARAMETER_NAMES``), on all cores with the interpreter released."""

def article_example() -> Scenario:
    """The embedded default scenario: the article's example."""

def article_comparison(result: Result) -> list[_Figure]:
    """The article's published figures beside the same figures of ``result``."""
