"""Sensor noise from a static record: the overlapping Allan deviation and its noise model.

:func:`allan` reads a static IMU record (the flight CSV format, ``t_s,ax_m_s2,ay_m_s2,az_m_s2,
wx_rad_s,wy_rad_s,wz_rad_s`` or ``wx_deg_s,..``, or a dict of numpy arrays), computes the
overlapping Allan deviation of each of the six axes at octave averaging times with ``allantools``
(``oadev``), and fits per axis the sum of three processes (docs/METHOD.md section 8, IEEE Std 952):

=====================  ==========================================================  ===============
process                Allan variance                                              parameters (SI)
=====================  ==========================================================  ===============
white noise            ``N^2 / tau``                                               N: m/s/sqrt(s), rad/sqrt(s)
Gauss-Markov bias      ``(2 s^2 T / tau)(1 - (T/(2 tau))(3 - 4 e^(-tau/T) + e^(-2 tau/T)))``  s: m/s^2, rad/s; T: s
random walk            ``K^2 tau / 3``                                             K: m/s^2/sqrt(s), rad/s/sqrt(s)
=====================  ==========================================================  ===============

**The fit.** Least squares on the log of the Allan variance, each cluster weighted by its
confidence: the equivalent degrees of freedom ``nu`` of the overlapping estimate (Greenhall's
algorithm, ``allantools.edf_greenhall``, for the noise type of the local slope) make the measured
variance ``sigma^2 chi2_nu / nu``, whose log has the standard deviation ``sqrt(trigamma(nu/2))``
and the bias ``digamma(nu/2) - ln(nu/2)`` (a few tenths at the longest taus, where ``nu`` is a
few): the residual of a cluster is ``(ln model + bias - ln measured) / sqrt(trigamma(nu/2))``. The
parameters are fitted as logs (so they stay positive) with ``scipy.optimize.least_squares``. The
fit is first *profiled* over the correlation time: at each of :data:`PROFILE_POINTS` values of T
from the shortest tau to 4 times the longest, the variances are linear in ``N^2, s^2, K^2`` (a
non-negative linear start, then the log fit); the best of them starts the fit with T free. Then
it is refitted once with the EDF of the fitted curve's slope. N and K are the fitted lines' values
at ``tau = 1 s`` and ``tau = 3 s``, never the measured curve there.

**What the data cannot see.** The three processes are fitted together, then dropped one at a
time (backward elimination): a process can go when its fitted curve never reaches
:data:`VISIBLE_FRACTION` of the fitted total, or when the fit gives it to no better than
:data:`RESOLVED_REL_ERROR` relative standard error (for the Gauss-Markov process: s or T) *and*
the others, fitted again without it, fit the clusters less than :data:`DROP_CHI2` worse
(chi-square in the fit's own scale) *and* move by at most :data:`DROP_SHIFT` of their standard
errors (else the data need it: the others would absorb it); the one whose removal costs least
goes first. The processes left are *resolved* (:attr:`AllanResult.resolved`); a dropped one is
reported as **0** (``T = 0`` with ``s = 0``), and :attr:`AllanResult.upper_bound` gives the
largest value the measured curve allows: the largest whose curve alone stays at or under every
cluster's upper limit, simultaneous at :data:`BOUND_CONFIDENCE` (for the Gauss-Markov sigma, the largest
over every T from the shortest to the longest tau), and never below a fitted value. A dropped
process that made :data:`WARN_SHARE` of the curve somewhere, or whose removal moved another
parameter by more than :data:`WARN_SHIFT` of its standard error, is named in
:attr:`AllanResult.warnings`, with how far the others moved.

**Accuracy.** Every fitted parameter comes with a standard error (:attr:`AllanResult.stderr`,
1-sigma, of ``ln p`` times ``p``): the covariance of the weighted fit, ``(J^T J)^-1`` in the log
parameters, scaled by the reduced chi-square when above 1 and by :data:`CORRELATION_INFLATION`
(neighbouring octave clusters share their data), and at least a third of the largest move of the
parameter along the T profile within :data:`DROP_CHI2` of the best (a second minimum, a flat
valley: what the curvature at the best fit cannot see); where a process was dropped, the move of
the others without it is added in quadrature. Measured on synthetic records in
``tests/python/test_allan.py``.

**Input.** At least :data:`MIN_SAMPLES` samples; times strictly increasing and uniform (every step
within :data:`STEP_TOLERANCE` of the median step: the Allan deviation needs one rate); every value
finite; and a static record: the 1 s means (or :data:`WINDOW_MIN_SAMPLES` samples, whichever is
longer) of the specific force have ``| |a| - g |`` at most :data:`STATIC_ACCEL_M_S2` and stay
within :data:`STATIC_TILT_DEG` of the record's mean direction, those of the rate stay within
:data:`STATIC_RATE_DEG_S` of the record's mean rate, whose magnitude is at most
:data:`MEAN_RATE_DEG_S`. Each failure is a :class:`sins.SinsError` naming the column and the
file's line (or the array's index); an argument of the wrong Python type is a :class:`TypeError`.

``allantools`` and ``scipy`` are the optional extra ``sins[allan]``; without them :func:`allan`
raises :class:`AllanUnavailable` (an :class:`ImportError`) saying how to install them.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sins._sins import SinsError

#: The six axes, in the order of the columns of :attr:`AllanResult.adev`.
AXES = ("ax", "ay", "az", "wx", "wy", "wz")
#: The SI unit of each axis's deviation.
AXIS_UNITS = ("m_s2", "m_s2", "m_s2", "rad_s", "rad_s", "rad_s")
#: The processes of the fit, in the order of :attr:`AllanResult.stderr`'s last axis (gm: s, T).
PROCESSES = ("white", "gauss_markov", "random_walk")

#: Standard gravity, m/s^2: the static test's reference for |a|.
G0_M_S2 = 9.80665
#: A record needs at least this many samples (octave clusters up to a quarter of the record: 8 taus).
MIN_SAMPLES = 1000
#: Every time step within this fraction of the median step.
STEP_TOLERANCE = 0.05
#: The static test's windows: 1 s, and at least this many samples.
WINDOW_MIN_SAMPLES = 10
#: | |a| - g | of every window mean at most this, m/s^2 (~0.1 g: local gravity, bias and scale of any accelerometer).
STATIC_ACCEL_M_S2 = 1.0
#: The direction of every window's mean specific force within this of the record's mean direction, deg.
STATIC_TILT_DEG = 5.0
#: Every window's mean rate within this of the record's mean rate, deg/s.
STATIC_RATE_DEG_S = 1.0
#: The magnitude of the record's mean rate at most this, deg/s (Earth's rate is 0.004 deg/s: above
#: this the record turns, or its gyro bias is beyond any sensor worth an Allan analysis).
MEAN_RATE_DEG_S = 5.0
#: A given averaging time within this many samples of a whole number of them is that number.
TAU_TOLERANCE = 1e-3
#: The longest averaging time is at most this fraction of the record (Stable32's stop ratio for oadev).
MAX_TAU_FRACTION = 0.25
#: A process is kept only where its variance reaches this share of the fitted total at some tau ...
VISIBLE_FRACTION = 0.05
#: ... and either the fit gives it to at most this relative standard error ...
RESOLVED_REL_ERROR = 0.5
#: ... or the fit without it is worse by at least this chi-square (in the fit's scale: the reduced
#: chi-square when above 1, times CORRELATION_INFLATION^2): 3 sigma for one parameter ...
DROP_CHI2 = 9.0
#: ... or, without it, another parameter moves by more than this many of its standard errors
#: (the data need it: the others would absorb it).
DROP_SHIFT = 1.0
#: A dropped process is warned of when its curve made at least this share of the fitted total at
#: some tau, or when the others moved by more than this many standard errors without it.
WARN_SHARE = 0.5
WARN_SHIFT = 0.5
#: The fit's covariance scaled by this (squared) for the correlation of the overlapping octave
#: clusters: on 120 axis-fits of synthetic 4 h records at 10 Hz (white + Gauss-Markov T = 100 s +
#: random walk), the 68th percentile of |fitted - true| / stderr was 1.3 (N, K) to 1.5 (s, T).
CORRELATION_INFLATION = 1.5
#: The two-sided probability of the confidence bounds of each cluster (1 sigma).
CONFIDENCE = 0.6826894921370859
#: The correlation times at which the fit is profiled (from the shortest tau to 4 times the longest).
PROFILE_POINTS = 24
#: The probability that the upper limits which bound a process not resolved hold at every cluster
#: together (each cluster's one-sided limit at 1 - (1 - this) / K for K clusters).
BOUND_CONFIDENCE = 0.95
#: Steps within this fraction of the smallest one from a whole multiple of it are on its grid.
QUANTUM_TOLERANCE = 1e-3

_DEG = math.pi / 180.0
#: SI per scenario-key unit (docs/METHOD.md section 8).
RAD_PER_S_RT_S_PER_DEG_RT_H = _DEG / 60.0
RAD_PER_S_PER_DEG_H = _DEG / 3600.0
RAD_PER_S_RT_S_PER_DEG_H_RT_H = _DEG / 3600.0 / 60.0
SI_PER_PER_RT_H = 1.0 / 60.0  # m/s/sqrt(h) -> m/s/sqrt(s), m/s^2/sqrt(h) -> m/s^2/sqrt(s)

_CSV_ACCEL = ("t_s", "ax_m_s2", "ay_m_s2", "az_m_s2")
#: The process of each parameter (N; s and T; K), their names in the warnings.
_OWNER = np.array([0, 1, 1, 2])
_PARAMETERS = ("N", "s", "T", "K")
_PROCESS_NAMES = ("white noise", "the Gauss-Markov bias", "the random walk")


class AllanUnavailable(ImportError):
    """``allantools`` or ``scipy`` is not installed."""


def _require() -> tuple[Any, Any, Any, Any]:
    try:
        import allantools
        import scipy.optimize
        import scipy.special
        import scipy.stats
    except ImportError as e:
        raise AllanUnavailable(
            f"sins.allan needs allantools and scipy, which cannot be imported ({e}); install them with "
            "`python -m pip install 'sins[allan]'` (or allantools scipy)"
        ) from None
    return allantools, scipy.optimize, scipy.special, scipy.stats


# --------------------------------------------------------------------------------------------
# The record


@dataclass(frozen=True)
class _Record:
    t: np.ndarray  # (T,)
    data: np.ndarray  # (T, 6): accel m/s^2, rate rad/s
    columns: tuple[str, ...]  # 7 names: t, then the six axes as the source calls them
    where: Any  # index -> "line 12" / "index 10"
    prefix: str  # "flight CSV path: " / "log: "
    source: str | None

    def error(self, index: int | None, column: str | None, reason: str) -> SinsError:
        parts = []
        if index is not None:
            parts.append(self.where(index))
        if column:
            parts.append(f"column {column}")
        place = ", ".join(parts)
        return SinsError(f"{self.prefix}{place + ': ' if place else ''}{reason}")


def _short(value: float) -> str:
    return format(float(value), ".10g")


def _read_csv(path: Path) -> _Record:
    shown = str(path)
    prefix = f"flight CSV {shown}: "

    def fail(line: int | None, column: str | None, reason: str) -> SinsError:
        parts = ([f"line {line}"] if line is not None else []) + ([f"column {column}"] if column else [])
        place = ", ".join(parts)
        return SinsError(f"{prefix}{place + ': ' if place else ''}{reason}")

    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SinsError(f"{shown}: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise fail(raw[: e.start].count(b"\n") + 1, None, f"not valid UTF-8 ({e.reason})") from None
    header: list[str] | None = None
    header_line = 0
    rows: list[str] = []
    numbers: list[int] = []
    for number, line in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if header is None:
            header = [c.strip() for c in stripped.split(",")]
            header_line = number
            continue
        rows.append(stripped)
        numbers.append(number)
    rate_unit = None
    for unit in ("_rad_s", "_deg_s"):
        if header == [*_CSV_ACCEL, f"wx{unit}", f"wy{unit}", f"wz{unit}"]:
            rate_unit = unit
    if header is None or rate_unit is None:
        found = ",".join(header) if header is not None else "no header"
        raise fail(
            header_line or 1,
            "header",
            f"expected t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s (or wx_deg_s,...), found {found}",
        )
    values = _parse_rows(rows, numbers, header, fail)
    if not np.all(np.isfinite(values)):
        i, c = (int(v) for v in np.argwhere(~np.isfinite(values))[0])
        cell = rows[i].split(",")[c].strip()
        raise fail(numbers[i], header[c], f"{cell!r} is not finite")
    if rate_unit == "_deg_s":
        values[:, 4:] *= _DEG
    lines = np.asarray(numbers)
    return _Record(
        t=values[:, 0].copy(),
        data=values[:, 1:].copy(),
        columns=tuple(header),
        where=lambda i: f"line {int(lines[i])}" if 0 <= i < len(lines) else f"line {header_line}",
        prefix=prefix,
        source=shown,
    )


def _parse_rows(rows: list[str], numbers: list[int], header: list[str], fail: Any) -> np.ndarray:
    """The (T, 7) numbers of the data rows: numpy's parser, and on its failure a row-by-row pass
    that names the line and the column at fault."""
    if not rows:
        return np.empty((0, 7))
    try:
        values = np.loadtxt(rows, delimiter=",", dtype=float, ndmin=2)
        if values.shape[1] == 7:
            return values
    except ValueError:
        pass
    for number, row in zip(numbers, rows):
        cells = [c.strip() for c in row.split(",")]
        if len(cells) != 7:
            raise fail(number, None, f"{len(cells)} fields, expected 7")
        for c, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                raise fail(number, header[c], f"{cell!r} is not a number") from None
    raise fail(None, None, "cannot be read as numbers")  # pragma: no cover (numpy refused what float() takes)


def _array(log: Mapping[str, Any], key: str, shape: tuple[int, ...]) -> np.ndarray:
    value = log[key]
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"log[{key!r}] must be an array of numbers, not {type(value).__name__}") from None
    if a.ndim != len(shape) or (len(shape) == 2 and a.shape[1] != shape[1]):
        want = "(T,)" if len(shape) == 1 else f"(T, {shape[1]})"
        raise SinsError(f"log: {key} has shape {a.shape}; expected {want}")
    return a


def _from_dict(log: Mapping[str, Any]) -> _Record:
    for key in log:
        if not isinstance(key, str):
            raise TypeError(f"the keys of log must be str, not {type(key).__name__}")
    known = {"t_s", "accel_m_s2", "rate_rad_s", "rate_deg_s"}
    unknown = [k for k in log if k not in known]
    if unknown:
        raise SinsError(f"log: unknown key {unknown[0]!r}; expected t_s, accel_m_s2 and rate_rad_s (or rate_deg_s)")
    rate_keys = [k for k in ("rate_rad_s", "rate_deg_s") if k in log]
    for key in ("t_s", "accel_m_s2"):
        if key not in log:
            raise SinsError(f"log: missing {key}; expected t_s, accel_m_s2 and rate_rad_s (or rate_deg_s)")
    if len(rate_keys) != 1:
        raise SinsError("log: give exactly one of rate_rad_s, rate_deg_s")
    rate_key = rate_keys[0]
    t = _array(log, "t_s", (0,))
    accel = _array(log, "accel_m_s2", (0, 3))
    rate = _array(log, rate_key, (0, 3))
    if not (len(t) == len(accel) == len(rate)):
        raise SinsError(
            f"log: t_s, accel_m_s2 and {rate_key} have {len(t)}, {len(accel)} and {len(rate)} rows; expected one length"
        )
    columns = ("t_s", *(f"accel_m_s2[:, {i}]" for i in range(3)), *(f"{rate_key}[:, {i}]" for i in range(3)))
    values = np.column_stack([t, accel, rate])
    if not np.all(np.isfinite(values)):
        i, c = (int(v) for v in np.argwhere(~np.isfinite(values))[0])
        raise SinsError(f"log: index {i}, column {columns[c]}: {float(values[i, c])!r} is not finite")
    data = values[:, 1:].copy()
    if rate_key == "rate_deg_s":
        data[:, 3:] *= _DEG
    return _Record(t=t.copy(), data=data, columns=columns, where=lambda i: f"index {i}", prefix="log: ", source=None)


def _read(log: Any) -> _Record:
    if isinstance(log, (str, os.PathLike)):
        return _read_csv(Path(log))
    if isinstance(log, Mapping):
        return _from_dict(log)
    raise TypeError(
        f"log must be a path (str or os.PathLike) or a dict of arrays (t_s, accel_m_s2, rate_rad_s), "
        f"not {type(log).__name__}"
    )


def _check(record: _Record, gravity_removed: bool) -> float:
    """Checks length, times and stillness (gravity measured, or removed); returns the rate, Hz."""
    t, data, columns = record.t, record.data, record.columns
    n = len(t)
    if n < MIN_SAMPLES:
        raise record.error(
            n - 1 if n else None,
            None,
            f"{n} samples; the Allan deviation needs at least {MIN_SAMPLES} (and hours of them for the slow processes)",
        )
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise record.error(i, columns[0], f"time {_short(t[i])} s does not increase after {_short(t[i - 1])} s")
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - step) > STEP_TOLERANCE * step)
    if off.size:
        i = int(off[0]) + 1
        raise record.error(
            i,
            columns[0],
            f"the step from {_short(t[i - 1])} s to {_short(t[i])} s is {_short(dt[i - 1])} s, the record's is "
            f"{_short(step)} s: the Allan deviation needs a uniform rate (every step within "
            f"{100 * STEP_TOLERANCE:g} % of the median; a gap or jitter)",
        )
    rate_hz = (n - 1) / float(t[-1] - t[0])  # the mean step: closer than the median of rounded times
    window = max(WINDOW_MIN_SAMPLES, int(round(rate_hz)))
    count = n // window
    if count >= 1:
        means = data[: count * window].reshape(count, window, 6).mean(axis=1)
    else:  # pragma: no cover (n >= MIN_SAMPLES > WINDOW_MIN_SAMPLES unless the rate is above 1 kHz)
        means = data.mean(axis=0, keepdims=True)
        window = n
    rows = np.arange(count) * window  # each window's first sample

    def where_window(k: int) -> tuple[int, str]:
        i = int(rows[k])
        j = min(i + window - 1, n - 1)
        return i, f"the samples {i}..{j} (t = {_short(t[i])}..{_short(t[j])} s)"

    accel = means[:, :3]
    magnitude = np.linalg.norm(accel, axis=1)
    reference = 0.0 if gravity_removed else G0_M_S2
    named = "0" if gravity_removed else f"g = {G0_M_S2} m/s^2"
    overall = float(np.linalg.norm(data[:, :3].mean(axis=0)))
    if abs(overall - reference) > STATIC_ACCEL_M_S2:
        # the whole record is off, not one stretch of it: named at its first line
        if not gravity_removed and overall <= STATIC_ACCEL_M_S2:
            why = (
                "gravity looks removed (a gravity-compensated record): say so with gravity_removed=True "
                "(sins allan --gravity-removed)"
            )
        elif gravity_removed and abs(overall - G0_M_S2) <= STATIC_ACCEL_M_S2:
            why = "the record measures gravity: gravity_removed is for a record with gravity taken out"
        else:
            why = "not a static record (a sensor at rest measures gravity)"
        raise record.error(
            0,
            f"{columns[1]}..{columns[3]}",
            f"the record's mean specific force has |a| = {overall:.4g} m/s^2, more than {STATIC_ACCEL_M_S2:g} m/s^2 "
            f"from {named}: {why}",
        )
    k = int(np.argmax(np.abs(magnitude - reference)))
    if abs(magnitude[k] - reference) > STATIC_ACCEL_M_S2:
        i, span = where_window(k)
        raise record.error(
            i,
            f"{columns[1]}..{columns[3]}",
            f"the mean specific force over {span} has |a| = {magnitude[k]:.4g} m/s^2, more than "
            f"{STATIC_ACCEL_M_S2:g} m/s^2 from {named}: not a static record (a sensor at rest "
            + ("with gravity removed measures about 0)" if gravity_removed else "measures gravity)"),
        )
    if not gravity_removed:  # the direction of gravity: the sensor did not tilt
        direction = accel.mean(axis=0)
        direction /= np.linalg.norm(direction)
        tilt = np.degrees(np.arccos(np.clip(accel @ direction / magnitude, -1.0, 1.0)))
        k = int(np.argmax(tilt))
        if tilt[k] > STATIC_TILT_DEG:
            i, span = where_window(k)
            raise record.error(
                i,
                f"{columns[1]}..{columns[3]}",
                f"the specific force over {span} points {tilt[k]:.3g} deg away from the record's mean direction, "
                f"more than {STATIC_TILT_DEG:g} deg: the sensor moved; not a static record",
            )
    rates = means[:, 3:]
    mean_rate = data[:, 3:].mean(axis=0)
    if np.linalg.norm(mean_rate) > MEAN_RATE_DEG_S * _DEG:
        c = int(np.argmax(np.abs(mean_rate)))
        raise record.error(
            None,
            columns[4 + c],
            f"the record's mean rate is {np.linalg.norm(mean_rate) / _DEG:.4g} deg/s, more than {MEAN_RATE_DEG_S:g} "
            "deg/s: the sensor turns; not a static record",
        )
    excess = np.abs(rates - mean_rate) / _DEG
    k, c = (int(v) for v in np.unravel_index(int(np.argmax(excess)), excess.shape))
    if excess[k, c] > STATIC_RATE_DEG_S:
        i, span = where_window(k)
        raise record.error(
            i,
            columns[4 + c],
            f"the mean rate over {span} differs from the record's mean by {excess[k, c]:.4g} deg/s, more than "
            f"{STATIC_RATE_DEG_S:g} deg/s: the sensor turned; not a static record",
        )
    return rate_hz


# --------------------------------------------------------------------------------------------
# The model curves


def gauss_markov_avar(tau_s: Any, sigma: float, time_s: float) -> np.ndarray:
    """The Allan variance of a first-order Gauss-Markov process of sigma ``sigma`` and correlation
    time ``time_s`` at the averaging times ``tau_s``: ``(2 s^2 T / tau)(1 - (T / (2 tau))(3 -
    4 e^(-tau/T) + e^(-2 tau/T)))``, by its series where ``tau << T`` (the closed form cancels)."""
    tau = np.asarray(tau_s, dtype=float)
    if sigma == 0.0 or time_s <= 0.0:
        return np.zeros_like(tau)
    u = tau / time_s
    out = np.empty_like(u)
    small = u < 0.1
    big = ~small
    ub = u[big]
    out[big] = 1.0 / ub - (-np.expm1(-ub)) * (3.0 - np.exp(-ub)) / (2.0 * ub * ub)
    us = u[small]
    # g(u) = -sum_{n>=3} (-1)^n (2^n - 4) / (2 n!) u^(n-2)
    series = np.zeros_like(us)
    for n in range(3, 14):
        series -= (-1) ** n * (2.0**n - 4.0) / (2.0 * math.factorial(n)) * us ** (n - 2)
    out[small] = series
    return 2.0 * sigma * sigma * out


def model_avar(tau_s: Any, white: float, gm_sigma: float, gm_time_s: float, random_walk: float) -> np.ndarray:
    """The Allan variance of the three processes together (they add)."""
    tau = np.asarray(tau_s, dtype=float)
    return white**2 / tau + gauss_markov_avar(tau, gm_sigma, gm_time_s) + random_walk**2 * tau / 3.0


def _parts(tau: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(3, K): the Allan variance of white, Gauss-Markov and random walk for p = (N, s, T, K)."""
    return np.stack([p[0] ** 2 / tau, gauss_markov_avar(tau, p[1], p[2]), p[3] ** 2 * tau / 3.0])


# --------------------------------------------------------------------------------------------
# The result


@dataclass(frozen=True)
class AllanResult:
    """The overlapping Allan deviation of a static record and its fitted noise model.

    Arrays over the K averaging times and the six axes (``ax, ay, az`` in m/s^2, ``wx, wy, wz`` in
    rad/s, :data:`AXES`); per-axis parameters are (6,) arrays in SI, the accelerometers first:

    - ``white``: N, m/s/sqrt(s) and rad/sqrt(s) (the white line's value at tau = 1 s);
    - ``gm_sigma``, ``gm_time_s``: the Gauss-Markov bias's sigma (m/s^2, rad/s) and correlation time, s;
    - ``random_walk``: K, m/s^2/sqrt(s) and rad/s/sqrt(s) (the random-walk line's value at tau = 3 s);
    - ``stderr``: (6, 4) 1-sigma standard errors of (N, s, T, K) (``inf`` where not determined);
    - ``resolved``: (6, 3) bool, white / Gauss-Markov / random walk seen by the data (else reported 0);
    - ``upper_bound``: (6, 3) the largest N, s, K the measured curve allows (for the unresolved;
      never below a fitted value);
    - ``warnings``: what the fit could not do, one line each, starting with the axis: a process
      the curve shows but the record cannot resolve (and how far the others moved without it),
      samples quantised as coarsely as their noise.
    """

    tau_s: np.ndarray
    adev: np.ndarray
    adev_low: np.ndarray
    adev_high: np.ndarray
    edf: np.ndarray
    white: np.ndarray
    gm_sigma: np.ndarray
    gm_time_s: np.ndarray
    random_walk: np.ndarray
    stderr: np.ndarray
    resolved: np.ndarray
    upper_bound: np.ndarray
    rate_hz: float
    samples: int
    source: str | None = None
    fitted: np.ndarray = field(repr=False, default_factory=lambda: np.empty(0))  # (6, 4) as fitted
    warnings: tuple[str, ...] = ()

    @property
    def duration_s(self) -> float:
        return self.samples / self.rate_hz

    def fit_parts(self) -> np.ndarray:
        """(3, K, 6): the Allan deviation of each reported process alone (white, Gauss-Markov,
        random walk) at every tau and axis."""
        out = np.empty((3, len(self.tau_s), 6))
        for a in range(6):
            p = np.array([self.white[a], self.gm_sigma[a], self.gm_time_s[a], self.random_walk[a]])
            out[:, :, a] = np.sqrt(_parts(self.tau_s, p))
        return out

    def fit_adev(self) -> np.ndarray:
        """(K, 6): the Allan deviation of the reported model (the sum of the processes' variances)."""
        return np.sqrt(np.sum(self.fit_parts() ** 2, axis=0))

    def csv_header(self) -> list[str]:
        names = [f"{a}_{u}" for a, u in zip(AXES, AXIS_UNITS)]
        header = ["tau_s"]
        for block in ("adev", "adev_low", "adev_high", "fit", "fit_white", "fit_gm", "fit_rw"):
            header += [f"{block}_{n}" for n in names]
        return header + ["edf_" + a for a in AXES]

    def to_csv(self, path: str | os.PathLike[str]) -> None:
        """Writes ``allan.csv`` (atomically): ``tau_s``, then per block the six axes
        ``ax_m_s2 .. wz_rad_s``: ``adev_*`` (measured), ``adev_low_*``, ``adev_high_*`` (its 68 %
        confidence), ``fit_*`` (the reported model), ``fit_white_*``, ``fit_gm_*``, ``fit_rw_*`` (each
        process alone), then ``edf_ax .. edf_wz`` (the clusters' equivalent degrees of freedom)."""
        if not isinstance(path, (str, os.PathLike)):
            raise TypeError(f"path must be str or os.PathLike, not {type(path).__name__}")
        from sins._output import atomic_write

        parts = self.fit_parts()
        blocks = [self.adev, self.adev_low, self.adev_high, self.fit_adev(), parts[0], parts[1], parts[2], self.edf]
        table = np.column_stack([self.tau_s, *blocks])

        def write(tmp: Path) -> None:
            with tmp.open("w", encoding="utf-8", newline="") as f:
                f.write(",".join(self.csv_header()) + "\n")
                for row in table:
                    f.write(",".join(repr(float(v)) for v in row) + "\n")

        atomic_write(Path(path), write)

    def uncertainty(self) -> dict[str, dict[str, list[float]]]:
        """The fitted model in the scenario's ``[uncertainty.gyro]`` and ``[uncertainty.accelerometer]``
        keys and units (per axis x, y, z; unresolved processes 0)."""
        g, a = slice(3, 6), slice(0, 3)
        return {
            "gyro": {
                "angle_random_walk_deg_rt_h": list(self.white[g] / RAD_PER_S_RT_S_PER_DEG_RT_H),
                "bias_instability_deg_h": list(self.gm_sigma[g] / RAD_PER_S_PER_DEG_H),
                "bias_correlation_s": list(self.gm_time_s[g]),
                "rate_random_walk_deg_h_rt_h": list(self.random_walk[g] / RAD_PER_S_RT_S_PER_DEG_H_RT_H),
            },
            "accelerometer": {
                "velocity_random_walk_m_s_rt_h": list(self.white[a] / SI_PER_PER_RT_H),
                "bias_instability_m_s2": list(self.gm_sigma[a]),
                "bias_correlation_s": list(self.gm_time_s[a]),
                "acceleration_random_walk_m_s2_rt_h": list(self.random_walk[a] / SI_PER_PER_RT_H),
            },
        }

    def uncertainty_toml(self) -> str:
        """The ``[uncertainty.gyro]`` and ``[uncertainty.accelerometer]`` tables to paste into a
        scenario (4 significant digits), with comments for the processes the record cannot see."""
        u = self.uncertainty()
        scale = {
            "gyro": (1.0 / RAD_PER_S_RT_S_PER_DEG_RT_H, 1.0 / RAD_PER_S_PER_DEG_H, 1.0 / RAD_PER_S_RT_S_PER_DEG_H_RT_H),
            "accelerometer": (1.0 / SI_PER_PER_RT_H, 1.0, 1.0 / SI_PER_PER_RT_H),
        }
        lines = [
            f"# Fitted by sins allan to the overlapping Allan deviation of {self.source or 'a static record'} "
            f"({self.samples} samples at {self.rate_hz:.6g} Hz, {self.duration_s:.6g} s).",
            "# Merge into the scenario's [uncertainty] (beside distribution = ...); a process the record cannot",
            "# see is 0, with the largest value its Allan deviation allows in a comment.",
        ]
        for triad, offset in (("gyro", 3), ("accelerometer", 0)):
            lines.append(f"[uncertainty.{triad}]")
            keys = list(u[triad])
            for key in keys:
                lines.append(f"{key} = [{', '.join(_toml_float(v) for v in u[triad][key])}]")
            for p, key in enumerate((keys[0], keys[1], keys[3])):
                missing = [i for i in range(3) if not self.resolved[offset + i, p]]
                if not missing:
                    continue
                bounds = ", ".join(
                    f"{'xyz'[i]} <= {_toml_float(self.upper_bound[offset + i, p] * scale[triad][p])}" for i in missing
                )
                what = "the Gauss-Markov bias" if p == 1 else key
                lines.append(f"# {what}: not resolved on {', '.join('xyz'[i] for i in missing)} ({bounds})")
            lines.append("")
        return "\n".join(lines)

    def table(self) -> str:
        """The fitted parameters per axis in the scenario's units, each with its standard error."""
        deg_rt_h, deg_h, deg_h_rt_h = RAD_PER_S_RT_S_PER_DEG_RT_H, RAD_PER_S_PER_DEG_H, RAD_PER_S_RT_S_PER_DEG_H_RT_H
        units = [
            ("m/s/rt(h)", "m/s^2", "m/s^2/rt(h)", SI_PER_PER_RT_H, 1.0, SI_PER_PER_RT_H),
            ("deg/rt(h)", "deg/h", "deg/h/rt(h)", deg_rt_h, deg_h, deg_h_rt_h),
        ]
        header = ["axis", "white N", "unit", "GM sigma", "unit", "GM T [s]", "random walk K", "unit"]
        body = []
        for a, name in enumerate(AXES):
            un, us, uk, sn, ss, sk = units[a // 3]
            values = (self.white[a], self.gm_sigma[a], self.gm_time_s[a], self.random_walk[a])
            scales = (sn, ss, 1.0, sk)
            cells = []
            for j, (v, s) in enumerate(zip(values, scales)):
                p = j if j < 2 else (1 if j == 2 else 2)
                if not self.resolved[a, p]:
                    bound = self.upper_bound[a, p] / s if j != 2 else None
                    cells.append("-" if bound is None else f"0 (<= {bound:.3g})")
                else:
                    err = self.stderr[a, j] / s
                    cells.append(f"{v / s:.4g} +- {err:.2g}")
            body.append([name, cells[0], un, cells[1], us, cells[2], cells[3], uk])
        widths = [max(len(r[c]) for r in [header, *body]) for c in range(len(header))]
        out = ["  ".join(c.ljust(w) for c, w in zip(row, widths)).rstrip() for row in [header, *body]]
        return "\n".join(out)


def _toml_float(value: float) -> str:
    text = format(float(value), ".4g")
    if not any(ch in text for ch in ".en"):  # "1000" would be a TOML integer; "inf"/"nan" never reach here
        text += ".0"
    return text


# --------------------------------------------------------------------------------------------
# The computation


def _taus(taus: Any, n: int, rate_hz: float) -> np.ndarray:
    """The averaging factors m (samples per cluster)."""
    top = int(math.floor(MAX_TAU_FRACTION * n))
    if taus is None:
        return 2 ** np.arange(int(math.floor(math.log2(top))) + 1)
    if isinstance(taus, (str, bytes)) or not isinstance(taus, (Sequence, np.ndarray)):
        raise TypeError(f"taus must be a sequence of numbers (s) or None, not {type(taus).__name__}")
    try:
        values = np.asarray(taus, dtype=float)
    except (TypeError, ValueError):
        raise TypeError("taus must be a sequence of numbers (s)") from None
    if values.ndim != 1 or values.size == 0:
        raise SinsError(f"taus has shape {values.shape}; expected a non-empty list of times, s")
    for i, v in enumerate(values):
        m = round(v * rate_hz) if math.isfinite(v) else 0
        if not math.isfinite(v) or m < 1 or m > top:
            raise SinsError(
                f"taus[{i}] = {float(v)!r} s is outside {1 / rate_hz:.6g}..{top / rate_hz:.6g} s (one sample to "
                f"{MAX_TAU_FRACTION:g} of the record)"
            )
        # a cluster is whole samples: refused rather than moved to a tau the caller did not ask for
        if abs(v * rate_hz - m) > TAU_TOLERANCE:
            below, above = math.floor(v * rate_hz), math.ceil(v * rate_hz)
            nearest = " or ".join(f"{k / rate_hz:.6g} s" for k in (below, above) if 1 <= k <= top)
            raise SinsError(
                f"taus[{i}] = {float(v)!r} s is {v * rate_hz:.6g} samples at {rate_hz:.6g} Hz; an averaging time is a "
                f"whole number of samples (here {nearest})"
            )
    return np.unique(np.round(values * rate_hz).astype(np.int64))


def _alpha(tau: np.ndarray, var: np.ndarray) -> np.ndarray:
    """The power-law noise type (frequency PSD ~ f^alpha) of the local slope of the Allan
    variance (var ~ tau^mu, alpha = -1 - mu), as an integer in -2..0."""
    lt, lv = np.log(tau), np.log(np.maximum(var, np.finfo(float).tiny))
    mu = np.gradient(lv, lt) if len(tau) > 1 else np.array([-1.0])
    return np.clip(np.round(-1.0 - mu), -2, 0).astype(int)


def allan(log: Any, *, taus: Any = None, gravity_removed: bool = False) -> AllanResult:
    """The overlapping Allan deviation of each axis of a static record and its fitted noise
    model (white noise, first-order Gauss-Markov bias, random walk): see the module's doc.

    ``log`` is a path (``str`` or ``os.PathLike``) to a CSV in the flight format
    (``t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s`` or ``wx_deg_s,..``; ``#`` lines and
    blank lines skipped), or a dict with ``t_s`` (T,), ``accel_m_s2`` (T, 3) and ``rate_rad_s``
    (or ``rate_deg_s``) (T, 3). ``taus``: the averaging times, s (each a whole number of samples,
    else refused; default the octaves 1, 2, 4, .. samples up to a quarter of the record).
    ``gravity_removed``: the record's specific force has gravity taken out (a gravity-compensated
    record, |a| near 0 instead of g at rest).

    What the fit could not do is in :attr:`AllanResult.warnings`: a process the curve shows but
    the record cannot resolve (and how far the others moved without it), samples quantised as
    coarsely as their noise."""
    record = _read(log)
    if not isinstance(gravity_removed, bool):
        raise TypeError(f"gravity_removed must be a bool, not {type(gravity_removed).__name__}")
    rate_hz = _check(record, gravity_removed)
    allantools, optimize, special, stats = _require()
    n = len(record.t)
    ms = _taus(taus, n, rate_hz)
    tau = ms / rate_hz
    k_count = len(tau)
    adev = np.zeros((k_count, 6))
    edf = np.zeros((k_count, 6))
    for a in range(6):
        x = record.data[:, a] - record.data[:, a].mean()  # an offset leaves the deviation as it is
        taus_used, dev, _, _ = allantools.oadev(x, rate=rate_hz, data_type="freq", taus=tau)
        if len(taus_used) != k_count:  # pragma: no cover (allantools drops a tau with one difference only)
            raise SinsError(f"allantools returned {len(taus_used)} of {k_count} averaging times")
        adev[:, a] = dev
    fits = np.zeros((6, 4))
    stderr = np.full((6, 4), np.inf)
    resolved = np.zeros((6, 3), dtype=bool)
    warnings: list[str] = []
    for a in range(6):
        alpha = _alpha(tau, adev[:, a] ** 2)
        edf[:, a] = [allantools.edf_greenhall(int(al), 2, int(m), n + 1, overlapping=True) for al, m in zip(alpha, ms)]
        fits[a], stderr[a], resolved[a], model, dropped = _fit(tau, adev[:, a], edf[:, a], optimize, special)
        if model is not None:  # the EDF of the fitted curve's noise type, and a second fit
            alpha2 = _alpha(tau, model)
            if np.any(alpha2 != alpha):
                edf[:, a] = [
                    allantools.edf_greenhall(int(al), 2, int(m), n + 1, overlapping=True) for al, m in zip(alpha2, ms)
                ]
                fits[a], stderr[a], resolved[a], _, dropped = _fit(tau, adev[:, a], edf[:, a], optimize, special)
        warnings += [f"{AXES[a]}: {note}" for note in dropped]
        quantum = _quantum(record.data[:, a])
        if quantum is not None:
            warnings.append(f"{AXES[a]}: {quantum}" + ("" if resolved[a, 0] else "; white noise N is not resolved"))
    chi = stats.chi2
    low = adev * np.sqrt(edf / chi.ppf(0.5 + CONFIDENCE / 2.0, edf))
    high = adev * np.sqrt(edf / chi.ppf(0.5 - CONFIDENCE / 2.0, edf))
    # simultaneous over the clusters (Bonferroni): whichever cluster binds, a bound is below the
    # truth with probability at most 1 - BOUND_CONFIDENCE
    limit = adev * np.sqrt(edf / chi.ppf((1.0 - BOUND_CONFIDENCE) / k_count, edf))
    upper = _bounds(tau, limit)
    # a bound is what the curve allows: never below what the fit found in it
    upper = np.maximum(upper, np.where(resolved, fits[:, [0, 1, 3]], 0.0))
    white = np.where(resolved[:, 0], fits[:, 0], 0.0)
    gm_sigma = np.where(resolved[:, 1], fits[:, 1], 0.0)
    gm_time = np.where(resolved[:, 1], fits[:, 2], 0.0)
    rw = np.where(resolved[:, 2], fits[:, 3], 0.0)
    return AllanResult(
        tau_s=_frozen(tau),
        adev=_frozen(adev),
        adev_low=_frozen(low),
        adev_high=_frozen(high),
        edf=_frozen(edf),
        white=_frozen(white),
        gm_sigma=_frozen(gm_sigma),
        gm_time_s=_frozen(gm_time),
        random_walk=_frozen(rw),
        stderr=_frozen(stderr),
        resolved=_frozen(resolved),
        upper_bound=_frozen(upper),
        rate_hz=float(rate_hz),
        samples=int(n),
        source=record.source,
        fitted=_frozen(fits),
        warnings=tuple(warnings),
    )


def _bounds(tau: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """(6, 3): the largest N, s and K whose curve alone stays at or under ``limit`` (K, 6) at every
    cluster; for s, the largest over every correlation time T from the shortest to the longest tau
    (a bias with T outside them looks like white noise or a random walk, bounded by their lines)."""
    times = np.geomspace(tau[0], tau[-1], 400)
    shape = np.stack([gauss_markov_avar(tau, 1.0, time) for time in times])  # (T, K): s = 1
    out = np.empty((limit.shape[1], 3))
    for a in range(limit.shape[1]):
        c = limit[:, a]
        out[a, 0] = np.min(c * np.sqrt(tau))
        out[a, 1] = np.max(np.min(c[None, :] / np.sqrt(shape), axis=1))
        out[a, 2] = np.min(c * np.sqrt(3.0 / tau))
    return out


def _quantum(x: np.ndarray) -> str | None:
    """A warning when the samples sit on a grid (quantised) as coarse as the deviation of one
    sample: then the short-tau Allan deviation is the quantiser's, not the sensor's white noise."""
    steps = np.diff(x)
    moved = np.abs(steps[steps != 0.0])
    if moved.size == 0:
        return "every sample is the same value: nothing to fit, every process reported 0"
    quantum = float(np.min(moved))
    on_grid = np.abs(moved / quantum - np.round(moved / quantum)) <= QUANTUM_TOLERANCE
    per_sample = float(np.std(steps)) / math.sqrt(2.0)
    if not np.all(on_grid) or quantum < per_sample:
        return None
    return (
        f"the values are quantised to {quantum:.3g} (every step between samples a multiple of it), as coarse as the "
        f"deviation of one sample ({per_sample:.3g}); the short averaging times measure the quantiser, not the "
        "sensor's white noise"
    )


def _frozen(a: np.ndarray) -> np.ndarray:
    a = np.array(a)
    a.setflags(write=False)
    return a


def _fit(
    tau: np.ndarray, dev: np.ndarray, edf: np.ndarray, optimize: Any, special: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray | None, list[str]]:
    """(N, s, T, K), their standard errors, which processes the record resolves, and the fitted
    Allan variance at every tau (None when the axis has too few usable clusters).

    All three processes are fitted, then dropped one at a time by backward elimination: a process
    can go when its curve never reaches :data:`VISIBLE_FRACTION` of the total, or when the fit
    determines it to no better than :data:`RESOLVED_REL_ERROR` and the others, fitted again
    without it, fit the clusters less than :data:`DROP_CHI2` worse (chi-square, in the fit's own
    scale); the one whose removal costs least goes first. The processes left are the resolved ones."""
    use = np.isfinite(dev) & (dev > 0.0) & np.isfinite(edf) & (edf > 0.0)
    if np.count_nonzero(use) < 5:  # a constant column (or nearly): nothing to fit
        return np.zeros(4), np.full(4, np.inf), np.zeros(3, dtype=bool), None, []
    t, y, nu = tau[use], dev[use] ** 2, edf[use]
    weight = 1.0 / np.sqrt(special.polygamma(1, nu / 2.0))
    bias = special.digamma(nu / 2.0) - np.log(nu / 2.0)
    ly = np.log(y)
    sd = np.sqrt(y)
    hi = np.array(
        [
            10.0 * np.max(sd * np.sqrt(t)),
            10.0 * np.max(sd) / 0.617,
            4.0 * t[-1],
            10.0 * np.max(sd * np.sqrt(3.0 / t)),
        ]
    )
    lo = np.array([hi[0] * 1e-6, hi[1] * 1e-6, t[0], hi[3] * 1e-6])
    owner = _OWNER

    def first_guess(k: int) -> np.ndarray:
        return np.array(
            [0.9 * sd[0] * math.sqrt(t[0]), 0.5 * sd[k] / 0.617, t[k] / 1.89, 0.5 * sd[-1] * math.sqrt(3.0 / t[-1])]
        )

    def solve(active: np.ndarray, guesses: list[np.ndarray]) -> tuple[Any, np.ndarray]:
        """The best least-squares fit of the active processes over the starting points."""
        free = active[owner]
        held = np.zeros(4)
        lb, ub = np.log(lo[free]), np.log(hi[free])

        def residuals(x: np.ndarray) -> np.ndarray:
            p = held.copy()
            p[free] = np.exp(x)
            model = np.sum(_parts(t, p), axis=0)
            return (np.log(np.maximum(model, np.finfo(float).tiny)) + bias - ly) * weight

        best = None
        for guess in guesses:
            x0 = np.clip(np.log(np.maximum(guess[free], lo[free])), lb + 1e-9, ub - 1e-9)
            r = optimize.least_squares(residuals, x0, bounds=(lb, ub), method="trf")
            if best is None or r.cost < best.cost:
                best = r
        assert best is not None
        p = held.copy()
        p[free] = np.exp(best.x)
        return best, p

    def held_fit(active: np.ndarray, time_s: float) -> tuple[float, np.ndarray]:
        """The fit of the active processes with T held at ``time_s`` (cost, (N, s, T, K)): the
        variances are then linear in N^2, s^2, K^2, so it starts from their linear least squares
        (relative, >= 0) and has an exact Jacobian."""
        shapes = np.stack([1.0 / t, gauss_markov_avar(t, 1.0, time_s), t / 3.0], axis=1)[:, active]
        top = np.array([hi[0], hi[1], hi[3]])[active]
        bottom = np.array([lo[0], lo[1], lo[3]])[active]
        squares, _ = optimize.nnls(shapes / y[:, None], np.ones_like(y))
        x0 = np.clip(0.5 * np.log(np.maximum(squares, bottom**2)), np.log(bottom) + 1e-9, np.log(top) - 1e-9)

        def residuals(x: np.ndarray) -> np.ndarray:
            return (np.log(shapes @ np.exp(2.0 * x)) + bias - ly) * weight

        def jacobian(x: np.ndarray) -> np.ndarray:
            each = shapes * np.exp(2.0 * x)[None, :]
            return 2.0 * each / np.sum(each, axis=1, keepdims=True) * weight[:, None]

        r = optimize.least_squares(residuals, x0, jac=jacobian, bounds=(np.log(bottom), np.log(top)), method="trf")
        values = np.zeros(3)
        values[active] = np.exp(r.x)
        return float(r.cost), np.array([values[0], values[1], time_s, values[2]])

    def profile(active: np.ndarray) -> list[tuple[float, np.ndarray]]:
        """The fit at every correlation time of the grid (cost, parameters): its global minimum,
        and how far the parameters go over the correlation times the data do not reject."""
        return [held_fit(active, float(time_s)) for time_s in np.geomspace(lo[2], hi[2], PROFILE_POINTS)]

    def best_fit(active: np.ndarray) -> tuple[Any, np.ndarray, list[tuple[float, np.ndarray]]]:
        """The fit of the active processes from the best point of the T profile (and afresh)."""
        if not active[1]:
            fit, q = solve(active, [first_guess(0)])
            return fit, q, []
        curve = profile(active)
        start = min(curve, key=lambda point: point[0])[1]
        fit, q = solve(active, [start, first_guess(0)])
        return fit, q, curve

    def profile_floor(fit: Any, p: np.ndarray, active: np.ndarray, curve: list[tuple[float, np.ndarray]]) -> np.ndarray:
        """A third of the largest move of each ln p over the correlation times that fit the clusters
        within DROP_CHI2 (3 sigma) of the best: the standard error is at least that, whatever the
        curvature at the best fit says (a second minimum, a flat valley)."""
        floor = np.zeros(4)
        scale = scale_of(fit, active)
        for cost, q in curve:
            if 2.0 * (cost - fit.cost) / scale <= DROP_CHI2:
                ok = (q > 0) & (p > 0)
                floor[ok] = np.maximum(floor[ok], np.abs(np.log(q[ok]) - np.log(p[ok])) / 3.0)
        return floor

    def scale_of(fit: Any, active: np.ndarray) -> float:
        dof = max(len(t) - int(np.count_nonzero(active[owner])), 1)
        return max(1.0, 2.0 * fit.cost / dof) * CORRELATION_INFLATION**2

    def relative_errors(fit: Any, active: np.ndarray) -> np.ndarray:
        """The standard errors of ln p of the active parameters (inf elsewhere, or undetermined)."""
        free = active[owner]
        rel = np.full(4, np.inf)
        if len(t) > np.count_nonzero(free):
            # columns scaled to unit length, so that a parameter the clusters barely see (a
            # process at the floor of its range) does not swamp the others' precision
            norms = np.linalg.norm(fit.jac, axis=0)
            if np.any(norms == 0.0):
                return rel
            try:
                unit = np.linalg.inv((fit.jac / norms).T @ (fit.jac / norms))
            except np.linalg.LinAlgError:
                return rel
            cov = unit / np.outer(norms, norms) * scale_of(fit, active)
            if np.all(np.isfinite(cov)):
                rel[free] = np.sqrt(np.maximum(np.diag(cov), 0.0))
        return rel

    active = np.ones(3, dtype=bool)
    best, p, curve = best_fit(active)
    rel = np.maximum(relative_errors(best, active), profile_floor(best, p, active, curve))
    full_p = p.copy()
    carried = np.zeros(4)
    notes: list[str] = []
    while np.count_nonzero(active) > 1:
        parts = _parts(t, p)
        share = np.max(parts / np.sum(parts, axis=0), axis=1)
        loose = np.array([rel[0], max(rel[1], rel[2]), rel[3]]) > RESOLVED_REL_ERROR
        scale = scale_of(best, active)
        trials = []
        for candidate in np.flatnonzero(active & (loose | (share < VISIBLE_FRACTION))):
            proc = int(candidate)
            fewer = active.copy()
            fewer[proc] = False
            fit, q = solve(fewer, [p.copy(), first_guess(0)])  # from the fit with it, and afresh
            worse = 2.0 * (fit.cost - best.cost) / scale
            # how far the others move without it, in their standard errors (of ln p) with it
            kept = fewer[owner] & (p > 0) & (q > 0)
            moved = np.abs(np.log(q[kept]) - np.log(p[kept])) / rel[kept]
            shift = float(np.max(moved)) if moved.size else 0.0
            invisible = share[proc] < VISIBLE_FRACTION
            if invisible or (worse < DROP_CHI2 and shift <= DROP_SHIFT):
                trials.append((not invisible, worse, proc, fit, q, float(share[proc]), shift))
        if not trials:
            break
        trials.sort(key=lambda trial: (trial[0], trial[1]))
        _, _, proc, best, q, seen, shift = trials[0]
        if seen >= WARN_SHARE or shift > WARN_SHIFT:  # the curve showed it, or the others took some of it
            notes.append(_drop_note(proc, seen, rel, p, q, active))
        # the slow processes' precision with it is what the data give: no better without it (N
        # is fixed by the first clusters, which a slow process barely touches)
        known = np.isfinite(rel) & (owner > 0)
        carried[known] = np.maximum(carried[known], rel[known])
        active[proc] = False
        if active[1]:  # the profile over T again, without the process dropped
            best, q, curve = best_fit(active)
        else:
            curve = []
        p = q
        rel = np.maximum(relative_errors(best, active), profile_floor(best, p, active, curve))
    # What the dropped processes did to the others is part of their error: the move from the fit
    # with every process, added in quadrature (0 when nothing was dropped), and for s, T and K no
    # less than their error in the fits that had the dropped processes.
    free = active[owner] & np.isfinite(rel) & (full_p > 0) & (p > 0)
    rel[free] = np.maximum(np.hypot(rel[free], np.log(p[free]) - np.log(full_p[free])), carried[free])
    # delta method: the standard error of p from that of ln p
    finite = np.isfinite(rel)
    err = np.full(4, np.inf)
    err[finite] = p[finite] * rel[finite]
    model = np.sum(_parts(tau, p), axis=0)
    return p, err, active.copy(), model, notes


def _drop_note(proc: int, share: float, rel: np.ndarray, p: np.ndarray, q: np.ndarray, active: np.ndarray) -> str:
    """What dropping a process that the curve shows did: its share, its precision in the fit that
    had it, and how far the others moved without it (in their standard errors with it)."""
    own = [j for j in range(4) if _OWNER[j] == proc]
    precision = max(rel[j] for j in own)
    moves = [
        f"{_PARAMETERS[j]} {100.0 * (q[j] / p[j] - 1.0):+.3g} % ({abs(math.log(q[j] / p[j])) / rel[j]:.2g} sigma)"
        for j in range(4)
        if active[_OWNER[j]] and _OWNER[j] != proc and p[j] > 0 and q[j] > 0 and math.isfinite(rel[j])
    ]
    given = f"+- {100.0 * precision:.3g} %" if math.isfinite(precision) else "undetermined"
    return (
        f"{_PROCESS_NAMES[proc]} (up to {100.0 * share:.2g} % of the Allan variance) is not resolved ({given} in the "
        f"fit with it) and is reported 0; without it {', '.join(moves) or 'nothing else moved'}: their standard "
        "errors include the move"
    )
