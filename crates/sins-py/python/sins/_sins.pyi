"""Type stubs of the compiled module ``sins._sins`` (hand-written, checked by ``mypy.stubtest``)."""

import os
from collections.abc import Callable, Mapping
from typing import Any, ClassVar, Final, Literal, TypedDict, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "COMPONENTS",
    "CSV_HEADER",
    "PARAMETER_NAMES",
    "BatchResult",
    "Budget",
    "EarthErrors",
    "EarthStatistics",
    "Imu",
    "InfluenceTable",
    "NedErrors",
    "NedStatistics",
    "Result",
    "Scenario",
    "Sensitivity",
    "SinsError",
    "SinsWarning",
    "Statistics",
    "VarianceBudget",
    "Verdict",
    "__version__",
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
    "variance_budget",
    "_batch_from_parts",
    "_monte_carlo_partials",
    "_monte_carlo_units",
    "_statistics_from_sums",
]

__version__: Final[str]

PARAMETER_NAMES: Final[tuple[str, ...]]
"""The 24 sensor parameters of a ``run_batch`` row, in order: ``accelerometer.bias.x`` .. ``.z``
(m/s^2), ``accelerometer.scale.x`` .. ``.z``, ``accelerometer.nonorthogonality.phi1`` .. ``phi6``
(rad), then the same for ``gyro`` (bias in rad/s)."""

CSV_HEADER: Final[tuple[str, ...]]
"""The columns of ``Result.to_csv`` and ``Result.to_pandas``: t, dx..dz, dvx..dvz, dpsi, dtheta,
dgamma, phi_x..phi_z, x..z, vx..vz, psi, theta, gamma (SI units and radians)."""

COMPONENTS: Final[tuple[str, ...]]
"""The 12 error components of a budget and of the statistics, in order: dx, dy, dz (m), dvx, dvy,
dvz (m/s), dpsi, dtheta, dgamma (eq. (9), rad), phi_x, phi_y, phi_z (small rotation, rad)."""

_Method = Literal["linear", "nonlinear"]
_Path = str | os.PathLike[str]

class SinsError(ValueError):
    """Every bad value and every failed run: the message names the field, the row or the time.
    An argument of the wrong Python type raises ``TypeError`` instead."""

class SinsWarning(UserWarning):
    """What a run or a statistic found that the numbers alone do not say (a pass near pitch
    +-90 deg, errors beyond the linear model's validity); the same texts are in
    ``Result.warnings`` and ``Statistics.warnings``."""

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
        dicts; or ``csv``, a path; or a trajectory (inertial position and attitude, the sensor
        truth derived from smooth curves through them): ``t_s`` (N,), ``position_m`` (N, 3) and
        ``attitude_deg`` (N, 3) or ``quaternion`` (N, 4, scalar first, body to inertial),
        optionally ``velocity_m_s`` (3,), or ``trajectory_csv``, a path (inertial or geodetic, by
        its header); or a geodetic (aircraft) trajectory: ``t_s``, ``lat_deg``, ``lon_deg``,
        ``alt_m``, ``roll_deg``, ``pitch_deg``, ``heading_deg``, optionally ``vn_m_s``,
        ``ve_m_s``, ``vd_m_s``, each (N,), or the same under pyins's names (``time``, ``lat``,
        ``lon``, ``alt``, ``roll``, ``pitch``, ``heading``, ``VN``, ``VE``, ``VD``). Unknown keys
        are errors; ``None`` means "not given"."""
    def to_dict(self) -> dict[str, Any]:
        """The dict form; inline flight arrays as numpy arrays."""
    def to_toml(self, path: _Path | None = None) -> str:
        """The TOML text; with ``path``, also written there."""
    def to_json(self) -> str:
        """The JSON text (NaN and infinity become null)."""
    def validate(self) -> None:
        """Checks everything a run checks, raising ``SinsError`` naming the field."""
    @property
    def has_site(self) -> bool:
        """A site on the Earth: ``[launch]``, or a geodetic trajectory (loads the flight)."""
    @property
    def is_geodetic(self) -> bool:
        """The flight is a geodetic (aircraft) trajectory (loads the flight)."""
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
    def closure(self) -> dict[str, float] | None:
        """For a trajectory flight, how closely the integrated nominal reproduces the trajectory
        over every step: ``max_position_gap_m``, ``position_gap_t_s``, ``max_attitude_gap_rad``,
        ``attitude_gap_t_s``; None for other flights."""
    @property
    def trajectory_fit(self) -> dict[str, float | int | str] | None:
        """For a trajectory flight, what its samples do to the derived sensor truth: ``source``,
        ``samples``, ``fit`` ("interpolant"), ``residual_position_m``, ``residual_attitude_rad``,
        ``sample_noise_position_m``, ``sample_noise_attitude_rad``, ``implied_accel_noise_m_s2``,
        ``implied_rate_noise_rad_s``, ``accel_signal_m_s2``, ``accel_noise_ratio``,
        ``warning_ratio``; None for other flights."""
    @property
    def earth(self) -> EarthErrors | None:
        """For a run from a ``[launch]`` site, the errors in the Earth-fixed frame; None otherwise."""
    @property
    def ned(self) -> NedErrors | None:
        """For a geodetic (aircraft) flight over a ``[launch]`` site, the errors in the local level
        (north, east, down; roll, pitch, heading); None otherwise."""
    @property
    def max_abs(self) -> NDArray[np.float64]:
        """The largest |value| of dx .. phi_z over every RK4 step, whatever ``output_every``
        kept (m, m/s, rad), (12,)."""
    @property
    def max_abs_t(self) -> NDArray[np.float64]:
        """The time of each maximum, s, (12,)."""
    @property
    def warnings(self) -> list[str]:
        """Warnings that did not stop the run (also issued as ``SinsWarning``)."""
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
    @property
    def engine(self) -> str:
        """How the rows were computed: ``"lanes/<simd>"``, ``"sensitivities/<simd>"`` or ``"scalar"``."""
    def to_csv(self, path: _Path) -> None:
        """Writes ``row,t,<PARAMETER_NAMES>,dx,..,phi_z,error``: one line per row (per row and
        output time without ``final_only``); a failed row has NaN errors and its message."""
    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` with the columns of ``to_csv``."""
    def __len__(self) -> int: ...

class _Figure(TypedDict):
    name: str
    unit: str
    article: float
    computed: float
    ratio: float

def run(scenario: Scenario | dict[str, Any], method: _Method = "linear") -> Result:
    """One run (the interpreter is released while it integrates)."""

@final
class EarthErrors:
    """The errors of a launch-site run in the Earth-fixed launch frame, with the columns of
    errors_earth.csv: t; dx, dy, dz (X downrange, Y up, Z crossrange, m); dvx, dvy, dvz (velocity
    relative to the Earth, m/s); dnorth, deast, dup (at the vehicle's geodetic position, m)."""

    columns: ClassVar[list[str]]
    @property
    def t(self) -> NDArray[np.float64]: ...
    @property
    def dx(self) -> NDArray[np.float64]: ...
    @property
    def dy(self) -> NDArray[np.float64]: ...
    @property
    def dz(self) -> NDArray[np.float64]: ...
    @property
    def dvx(self) -> NDArray[np.float64]: ...
    @property
    def dvy(self) -> NDArray[np.float64]: ...
    @property
    def dvz(self) -> NDArray[np.float64]: ...
    @property
    def dnorth(self) -> NDArray[np.float64]: ...
    @property
    def deast(self) -> NDArray[np.float64]: ...
    @property
    def dup(self) -> NDArray[np.float64]: ...
    @property
    def latitude(self) -> NDArray[np.float64]:
        """Geodetic latitude of the nominal vehicle, rad, (T,)."""
    @property
    def longitude(self) -> NDArray[np.float64]:
        """Longitude of the nominal vehicle, rad, (T,)."""
    @property
    def height(self) -> NDArray[np.float64]:
        """Height of the nominal vehicle above the WGS84 ellipsoid, m, (T,)."""
    @property
    def final(self) -> dict[str, float | None]:
        """The errors at the end: downrange_m, crossrange_m, up_m, north_m, east_m, local_up_m,
        latitude_error_rad, longitude_error_rad (None at a pole), height_error_m, and the vehicle's
        latitude_deg, longitude_deg, height_m."""
    def to_csv(self, path: _Path) -> None:
        """Writes errors_earth.csv."""
    def to_pandas(self) -> Any:
        """A pandas.DataFrame with the columns of errors_earth.csv (needs pandas)."""
    def __len__(self) -> int: ...

@final
class NedErrors:
    """The errors of a geodetic (aircraft) flight in the local level, with the columns of
    errors_ned.csv: t; dnorth_m, deast_m, ddown_m (at the vehicle); dvn_m_s, dve_m_s, dvd_m_s (the
    velocity relative to the Earth, each in the NED of its own position); droll_deg, dpitch_deg,
    dheading_deg (against the local level of each position; heading in (-180, 180]). Indicated
    minus true, to first order; NaN where undefined (roll and heading within 1 deg of pitch
    +-90 deg; north and east velocity and heading at a pole)."""

    columns: ClassVar[list[str]]
    @property
    def t(self) -> NDArray[np.float64]: ...
    @property
    def dnorth_m(self) -> NDArray[np.float64]: ...
    @property
    def deast_m(self) -> NDArray[np.float64]: ...
    @property
    def ddown_m(self) -> NDArray[np.float64]: ...
    @property
    def dvn_m_s(self) -> NDArray[np.float64]: ...
    @property
    def dve_m_s(self) -> NDArray[np.float64]: ...
    @property
    def dvd_m_s(self) -> NDArray[np.float64]: ...
    @property
    def droll_deg(self) -> NDArray[np.float64]: ...
    @property
    def dpitch_deg(self) -> NDArray[np.float64]: ...
    @property
    def dheading_deg(self) -> NDArray[np.float64]: ...
    @property
    def latitude(self) -> NDArray[np.float64]:
        """Geodetic latitude of the nominal vehicle, rad, (T,)."""
    @property
    def longitude(self) -> NDArray[np.float64]:
        """Longitude of the nominal vehicle, rad, (T,)."""
    @property
    def height(self) -> NDArray[np.float64]:
        """Height of the nominal vehicle above the WGS84 ellipsoid, m, (T,)."""
    @property
    def attitude(self) -> NDArray[np.float64]:
        """The nominal vehicle's roll, pitch and heading, rad, (T, 3)."""
    def to_csv(self, path: _Path) -> None:
        """Writes errors_ned.csv."""
    def to_pandas(self) -> Any:
        """A pandas.DataFrame with the columns of errors_ned.csv (needs pandas)."""
    def __len__(self) -> int: ...

@final
class Imu:
    """The sensor truth a run uses on its step grid: ideal accelerometer and gyro outputs, body
    axes, SI."""

    @property
    def t_s(self) -> NDArray[np.float64]:
        """Times, s, (T,)."""
    @property
    def accel_m_s2(self) -> NDArray[np.float64]:
        """Apparent acceleration W, m/s^2, (T, 3)."""
    @property
    def rate_rad_s(self) -> NDArray[np.float64]:
        """Absolute angular rate omega, rad/s, (T, 3)."""
    @property
    def increment_t_s(self) -> NDArray[np.float64]:
        """The end of each RK4 step of the run, s, (K,)."""
    @property
    def dv_m_s(self) -> NDArray[np.float64]:
        """Velocity increment int W dt over each step, body axes, m/s, (K, 3)."""
    @property
    def dtheta_rad(self) -> NDArray[np.float64]:
        """Angle increment int omega dt over each step, body axes, rad, (K, 3)."""
    @property
    def trajectory_fit(self) -> dict[str, float | int | str] | None:
        """For a trajectory flight, what its samples do to the derived sensor truth (the dict of
        ``Result.trajectory_fit``); None for other flights."""
    @property
    def warnings(self) -> list[str]:
        """Warnings about the sensor truth (also issued as ``SinsWarning``): trajectory samples
        whose scatter puts noise above ``warning_ratio`` of the flight's acceleration into W."""
    @property
    def body(self) -> Literal["sins", "frd"]:
        """The body axes of the vectors: "sins" (X forward, Y up, Z right) or "frd" (forward,
        right, down)."""
    def to_csv(self, path: _Path) -> None:
        """Writes imu.csv (t_s,ax_m_s2,..,wz_rad_s), the flight CSV format sins reads."""
    def to_increments_csv(self, path: _Path) -> None:
        """Writes imu_increments.csv (t_s,dvx_m_s,dvy_m_s,dvz_m_s,dthx_rad,dthy_rad,dthz_rad)."""
    def __len__(self) -> int: ...

def imu(scenario: Scenario | dict[str, Any], *, body: Literal["sins", "frd"] = "sins") -> Imu:
    """The sensor truth at every step time of the scenario's run; for a trajectory flight, the
    derived W and omega. ``body="frd"``: in forward-right-down axes, (x, y, z) = (X, Z, -Y) of
    sins's body axes (X forward, Y up, Z right)."""

def closure(scenario: Scenario | dict[str, Any]) -> dict[str, float] | None:
    """For a trajectory flight, how closely the nominal its derived inputs fly reproduces the
    trajectory (the dict of ``Result.closure``), its warnings, and those of the samples' noise
    (``Result.trajectory_fit``), issued as ``SinsWarning``; None for other flights."""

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
    ``PARAMETER_NAMES``), on all cores with the interpreter released, in SIMD lanes along a
    nominal computed once: equal bit for bit to N calls of ``run``, except linear ``final_only``
    batches (superposed sensitivities, to rounding: at most about 4e-13 of each row's final values).
    ``BatchResult.engine`` says which."""

def article_example() -> Scenario:
    """The embedded default scenario: the article's example."""

def article_comparison(result: Result) -> list[_Figure]:
    """The article's published figures beside the same figures of ``result``."""

@final
class Sensitivity:
    """The sensitivities S(t) = d(dV, dR, dA)/dp of the error model (8) to its 39 linear
    parameters p, at the T output times of ``run``: ``matrix[i] @ parameters`` is the linear run's
    state (dV, dR, dA) at ``t[i]``."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Output times, s, (T,)."""
    @property
    def matrix(self) -> NDArray[np.float64]:
        """S(t), (T, 15, 39): rows ``state_names``, columns ``parameter_names``."""
    @property
    def parameters(self) -> NDArray[np.float64]:
        """The scenario's own p, (39,), SI."""
    @property
    def parameter_names(self) -> list[str]:
        """The 39 linear parameters: ``accelerometer.bias.x`` .. (m/s^2), ``accelerometer.m11`` ..
        ``m33`` (entries of M = (I+K)(I+N) - I), the same for ``gyro`` (bias in rad/s),
        ``initial.position.*`` (m), ``initial.velocity.*`` (m/s), ``initial.dcm.a11`` .. ``a33``."""
    @property
    def state_names(self) -> list[str]:
        """The 15 state rows: dvx, dvy, dvz (m/s), dx, dy, dz (m), da11 .. da33."""
    def __len__(self) -> int: ...

@final
class InfluenceTable:
    """First-order change of every component per engineering unit of each source (per m/s^2,
    ppm, arcmin, deg/h, m, m/s, deg), about zero error."""

    @property
    def t(self) -> float:
        """The output time used, s."""
    @property
    def sources(self) -> list[str]: ...
    @property
    def units(self) -> list[str]:
        """The engineering unit of each source."""
    @property
    def components(self) -> list[str]: ...
    @property
    def coefficients(self) -> NDArray[np.float64]:
        """(33, 12): m, m/s, rad per unit of each source."""
    def to_csv(self, path: _Path) -> None:
        """Writes ``source,unit,dx,..,phi_z``."""
    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` indexed by source: ``unit`` and one column per component."""

@final
class Budget:
    """The error budget at one output time: each of the 33 sources alone at its present value,
    their sum beside the total (every source at once), the nine groups; m, m/s, rad."""

    @property
    def t(self) -> float:
        """The output time used, s."""
    @property
    def row(self) -> int:
        """Its output row."""
    @property
    def sources(self) -> list[str]:
        """``accelerometer.bias.x`` .. ``gyro.nonorthogonality.phi6``, ``initial.position.x`` ..
        ``initial.attitude.gamma`` (33)."""
    @property
    def components(self) -> list[str]:
        """dx .. dgamma, phi_x .. phi_z (12)."""
    @property
    def units(self) -> list[str]:
        """The unit of each component: m, m/s, rad."""
    @property
    def present(self) -> NDArray[np.float64]:
        """The present value of each source, SI, (33,)."""
    @property
    def contributions(self) -> NDArray[np.float64]:
        """(33, 12): each source alone."""
    @property
    def sum(self) -> NDArray[np.float64]:
        """(12,): the sum of the contributions."""
    @property
    def total(self) -> NDArray[np.float64]:
        """(12,): every source at once (the linear run at ``t``)."""
    @property
    def earth(self) -> NDArray[np.float64] | None:
        """With a site: (33, 9), each source's contribution to the errors on the ground
        (``earth_columns``, m, m/s); None without."""
    @property
    def earth_sum(self) -> NDArray[np.float64] | None:
        """With a site: (9,), the sum of ``earth``."""
    @property
    def earth_total(self) -> NDArray[np.float64] | None:
        """With a site: (9,), every source at once on the ground."""
    @property
    def earth_columns(self) -> list[str]:
        """``dx, dy, dz, dvx, dvy, dvz, dnorth, deast, dup`` (errors_earth.csv after ``t``)."""
    @property
    def group_names(self) -> list[str]:
        """The nine groups, ``accelerometer.bias`` .. ``initial.attitude``."""
    @property
    def groups(self) -> NDArray[np.float64]:
        """(9, 12): each group alone."""
    @property
    def influence(self) -> InfluenceTable: ...
    def ranked(self, component: str) -> list[tuple[str, float]]:
        """``(source, contribution)`` to ``component``, largest magnitude first."""
    def ranked_groups(self, component: str) -> list[tuple[str, float]]:
        """``(group, value)`` for ``component``, largest magnitude first."""
    def to_csv(self, path: _Path) -> None:
        """Writes ``source,dx,..,dgamma``: one row per source, then ``sum`` and ``total``."""
    def to_groups_csv(self, path: _Path) -> None:
        """Writes ``group,dx,..,phi_z``: one row per group, then ``total``."""
    def to_earth_csv(self, path: _Path) -> None:
        """Writes ``budget_earth.csv``: ``source,dx,..,dup``, then ``sum`` and ``total``; a
        ``SinsError`` without a site."""
    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame`` indexed by source (then ``sum``, ``total``), 12 columns."""

@final
class VarianceBudget:
    """The variance of each of the 12 components at one time from every independent source alone:
    the 33 random constants of ``[uncertainty]``, then the 18 noise processes
    (``gyro.angle_random_walk.x`` ..); the sources sum to the total. m^2, (m/s)^2, rad^2."""

    @property
    def t(self) -> float:
        """The output time used, s."""
    @property
    def sources(self) -> list[str]: ...
    @property
    def components(self) -> list[str]: ...
    @property
    def units(self) -> list[str]: ...
    @property
    def variance(self) -> NDArray[np.float64]:
        """(S, 12): each source's variance of each component."""
    @property
    def total(self) -> NDArray[np.float64]:
        """(12,): every source at once."""
    @property
    def earth(self) -> NDArray[np.float64] | None:
        """With a site: (S, 9), each source's variance of the errors on the ground
        (``earth_columns``, m^2, (m/s)^2); None without."""
    @property
    def earth_total(self) -> NDArray[np.float64] | None:
        """With a site: (9,), every source at once on the ground."""
    @property
    def earth_columns(self) -> list[str]: ...
    @property
    def warnings(self) -> list[str]:
        """Where the total spread passes the linear model's validity at ``t``."""
    def ranked(self, component: str) -> list[tuple[str, float]]:
        """``(source, share of the total variance)``, largest first."""
    def to_csv(self, path: _Path) -> None:
        """Writes ``source,dx,..,phi_z``, one row per source, then ``total``."""
    def to_earth_csv(self, path: _Path) -> None:
        """Writes ``variance_budget_earth.csv``: ``source,dx,..,dup``, then ``total``; a
        ``SinsError`` without a site."""
    def to_pandas(self) -> Any: ...

def variance_budget(scenario: Scenario | dict[str, Any], at_s: float | None = None) -> VarianceBudget:
    """The variance budget of ``scenario`` (with ``[uncertainty]``) at ``at_s`` (the nearest output
    time; None: the end)."""

@final
class EarthStatistics:
    """The statistics in the Earth-fixed frame of the site, arrays (T, 9) over ``columns`` (m,
    m/s): the covariance mapped, the Monte Carlos' own Earth-fixed errors, and the horizontal
    CEP50, DRMS and CEP rate."""

    @property
    def columns(self) -> list[str]:
        """``dx, dy, dz, dvx, dvy, dvz, dnorth, deast, dup`` (errors_earth.csv after ``t``)."""
    @property
    def t(self) -> NDArray[np.float64]: ...
    @property
    def sigma(self) -> NDArray[np.float64]: ...
    @property
    def covariance(self) -> NDArray[np.float64]:
        """(T, 9, 9)."""
    @property
    def mean(self) -> NDArray[np.float64]: ...
    @property
    def mc_mean(self) -> NDArray[np.float64] | None: ...
    @property
    def mc_sigma(self) -> NDArray[np.float64] | None: ...
    @property
    def nl_mean(self) -> NDArray[np.float64] | None: ...
    @property
    def nl_sigma(self) -> NDArray[np.float64] | None: ...
    @property
    def cep50_m(self) -> NDArray[np.float64]:
        """The radius about the truth holding 50 % of the horizontal Gaussian, m, (T,)."""
    @property
    def drms_m(self) -> NDArray[np.float64]:
        """The root-mean-square horizontal error about the truth, m, (T,)."""
    @property
    def cep_rate_nmi_h(self) -> float:
        """The least-squares slope of CEP50 against elapsed time through the origin, nmi/h."""
    def to_csv(self, path: _Path) -> None:
        """Writes ``stats_earth.csv``: ``t``, ``sigma_*``, ``cep50_m``, ``drms_m``, ``mean_*``, then
        the Monte Carlo blocks present."""
    def to_pandas(self) -> Any: ...
    def __len__(self) -> int: ...

@final
class NedStatistics:
    """The statistics of a geodetic flight in the local level, arrays (T, 9) over ``columns``
    (m, m/s, rad): the covariance mapped as the runs' ``errors_ned.csv``, and the Monte Carlos'
    own."""

    @property
    def columns(self) -> list[str]: ...
    @property
    def t(self) -> NDArray[np.float64]: ...
    @property
    def sigma(self) -> NDArray[np.float64]: ...
    @property
    def covariance(self) -> NDArray[np.float64]: ...
    @property
    def mean(self) -> NDArray[np.float64]: ...
    @property
    def mc_mean(self) -> NDArray[np.float64] | None: ...
    @property
    def mc_sigma(self) -> NDArray[np.float64] | None: ...
    @property
    def nl_mean(self) -> NDArray[np.float64] | None: ...
    @property
    def nl_sigma(self) -> NDArray[np.float64] | None: ...
    def __len__(self) -> int: ...

@final
class Statistics:
    """Statistics of the errors for the scenario's ``[uncertainty]``; arrays (T, 12) over
    ``components`` (m, m/s, rad)."""

    @property
    def t(self) -> NDArray[np.float64]:
        """Output times, s, (T,)."""
    @property
    def sigma(self) -> NDArray[np.float64]:
        """1-sigma from the covariance S Sigma S^T, (T, 12)."""
    @property
    def mean(self) -> NDArray[np.float64]:
        """The linear model at the mean (the present values), (T, 12)."""
    @property
    def covariance(self) -> NDArray[np.float64]:
        """The covariance of the components (constants and noise), (T, 12, 12)."""
    @property
    def earth(self) -> EarthStatistics | None:
        """The statistics on the ground, with a site; None without."""
    @property
    def ned(self) -> NedStatistics | None:
        """The statistics in the local level, for a geodetic (aircraft) flight; None otherwise."""
    @property
    def mc_mean(self) -> NDArray[np.float64] | None: ...
    @property
    def mc_sigma(self) -> NDArray[np.float64] | None:
        """Sample standard deviation of the linear Monte Carlo, (T, 12); None without runs."""
    @property
    def samples(self) -> NDArray[np.float64] | None:
        """The first (up to 50) linear Monte Carlo samples, (K, T, 12)."""
    @property
    def nl_mean(self) -> NDArray[np.float64] | None: ...
    @property
    def nl_sigma(self) -> NDArray[np.float64] | None:
        """Sample standard deviation of the exact-error Monte Carlo, (T, 12); None without."""
    @property
    def nl_samples(self) -> NDArray[np.float64] | None:
        """The first (up to 50) exact-error samples, (K, T, 12)."""
    @property
    def distribution(self) -> Literal["normal", "uniform"]: ...
    @property
    def runs(self) -> int: ...
    @property
    def nonlinear_runs(self) -> int: ...
    @property
    def seed(self) -> int: ...
    @property
    def at(self) -> str:
        """The output times evaluated: ``"all"``, ``"end"`` or the time asked for, s."""
    @property
    def components(self) -> list[str]: ...
    @property
    def warnings(self) -> list[str]:
        """Spreads beyond the linear model's validity (also issued as ``SinsWarning``)."""
    @property
    def aided(self) -> bool:
        """True with ``[[aiding]]``: ``sigma`` is then the true sigma of the corrected error."""
    @property
    def filter_sigma(self) -> NDArray[np.float64] | None:
        """The filter's own 1-sigma, (T, 12); None without aiding."""
    @property
    def free_sigma(self) -> NDArray[np.float64] | None:
        """The 1-sigma of the same scenario without aiding, (T, 12); None without aiding."""
    @property
    def fix_times(self) -> NDArray[np.float64]:
        """The fixes applied (after the outages), s, (F,); empty without aiding."""
    @property
    def outages(self) -> NDArray[np.float64]:
        """Every aiding's outages ``[a, b)``, s, (K, 2)."""
    @property
    def nees(self) -> NDArray[np.float64] | None:
        """The filter Monte Carlo's mean NEES at each row, (T,); None without runs or aiding."""
    @property
    def nees_dof(self) -> NDArray[np.int64] | None:
        """The states the NEES is taken over at each row, (T,)."""
    def to_csv(self, path: _Path) -> None:
        """Writes ``t, sigma_dx .. sigma_phi_z, mean_*`` (then ``mc_mean_*, mc_sigma_*``,
        ``nl_mean_*, nl_sigma_*`` when present)."""
    def to_pandas(self) -> Any:
        """A ``pandas.DataFrame``: ``t`` and every block present, for all 12 components."""
    def __len__(self) -> int: ...

class _RequirementResult(TypedDict):
    name: str
    label: str
    quantity: str
    at: Literal["end", "max"]
    basis: Literal["value", "3sigma"]
    unit: str
    achieved: float
    limit: float
    margin: float
    ratio: float
    met: bool
    t_s: float
    t: float

class _Allocation(TypedDict):
    group: str
    status: Literal["limited", "unbounded", "infeasible"]
    multiple: float
    binding: str | None
    binding_index: int | None

@final
class Verdict:
    """The verdict on a requirements file, with the allocation of the error groups."""

    @property
    def all_met(self) -> bool: ...
    @property
    def results(self) -> list[_RequirementResult]: ...
    @property
    def allocation(self) -> list[_Allocation]: ...
    @property
    def uniform(self) -> _Allocation: ...
    @property
    def warnings(self) -> list[str]:
        """Where the spread of a ``3sigma`` requirement passes the linear model's validity."""
    def to_json(self) -> str:
        """The verdict as JSON (``check.json``)."""
    def __str__(self) -> str:
        """The printed table: one line per requirement, then the allocation."""

def sensitivity(scenario: Scenario | dict[str, Any]) -> Sensitivity:
    """The sensitivities of the linear error model (8) along the nominal flight."""

def budget(scenario: Scenario | dict[str, Any], at_s: float | None = None) -> Budget:
    """The error budget at the output time nearest ``at_s`` (None: the end)."""

def statistics(
    scenario: Scenario | dict[str, Any],
    runs: int = 0,
    seed: int = 0,
    nonlinear_runs: int = 0,
    *,
    at: Literal["all", "end"] | float = "all",
    progress: Callable[[str, int, int], object] | None = None,
) -> Statistics:
    """Covariance and (with runs) Monte Carlo statistics for the scenario's ``[uncertainty]`` at
    the output times ``at`` (every one, the end, or the one nearest a time in s);
    ``progress(stage, done, total)`` with stage ``"linear"`` or ``"nonlinear"``."""

def check(scenario: Scenario | dict[str, Any], requirements: _Path | dict[str, Any]) -> Verdict:
    """The verdict on ``requirements``: a path (``os.PathLike``, or a ``str`` without a newline),
    TOML text (a ``str`` with a newline) or a dict ``{"requirement": [...]}``."""

# The pieces of ``client=`` (``sins._distributed``): private, for the Dask tasks and the client.
class _MonteCarloSums(TypedDict):
    unit: int
    first: NDArray[np.float64]
    second: NDArray[np.float64]
    kept: NDArray[np.float64]

def _monte_carlo_units(
    scenario: Scenario | dict[str, Any], sampling: Literal["linear", "nonlinear"], runs: int
) -> tuple[int, int]:
    """``(units, samples per unit)`` of a Monte Carlo of the statistics."""

def _monte_carlo_partials(
    scenario: Scenario | dict[str, Any],
    sampling: Literal["linear", "nonlinear"],
    runs: int,
    seed: int,
    at: Literal["all", "end"] | float | None,
    start: int,
    stop: int,
) -> list[_MonteCarloSums]:
    """The sums of units ``start..stop``, one dict per unit in order."""

def _statistics_from_sums(
    scenario: Scenario | dict[str, Any],
    runs: int,
    seed: int,
    nonlinear_runs: int,
    at: Literal["all", "end"] | float | None,
    linear: Mapping[str, NDArray[np.float64]] | None,
    nonlinear: Mapping[str, NDArray[np.float64]] | None,
) -> Statistics:
    """The statistics with their Monte Carlos finished from the merged sums of every unit."""

def _batch_from_parts(
    scenario: Scenario | dict[str, Any],
    params: NDArray[np.float64],
    method: _Method,
    final_only: bool,
    dr: NDArray[np.float64],
    dv: NDArray[np.float64],
    dangles: NDArray[np.float64],
    phi: NDArray[np.float64],
    ok: NDArray[np.bool_],
    errors: list[tuple[int, str]],
    engine: str,
) -> BatchResult:
    """A ``BatchResult`` from rows computed elsewhere, with the nominal of one run here."""
