"""The overlapping Allan deviation of each axis of a static record (``allantools.oadev``), its
confidence from the EDF, and the fitted noise of each axis as an :class:`AllanResult`."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from sins._sins import SinsError
from sins.allan._fit import fit_axis
from sins.allan._model import gauss_markov_avar
from sins.allan._record import check_static, read_record
from sins.allan._result import AXES, AllanResult

#: A given averaging time within this many samples of a whole number of them is that number.
TAU_TOLERANCE = 1e-3
#: The longest averaging time is at most this fraction of the record (Stable32's stop ratio for oadev).
MAX_TAU_FRACTION = 0.25
#: The two-sided probability of the confidence bounds of each cluster (1 sigma).
CONFIDENCE = 0.6826894921370859
#: The probability that the upper limits which bound a process not resolved hold at every cluster
#: together (each cluster's one-sided limit at 1 - (1 - this) / K for K clusters).
BOUND_CONFIDENCE = 0.95
#: Steps within this fraction of the smallest one from a whole multiple of it are on its grid.
QUANTUM_TOLERANCE = 1e-3


class AllanUnavailable(ImportError):
    """``allantools`` or ``scipy`` is not installed."""


def require_allantools() -> tuple[Any, Any, Any, Any]:
    """``allantools`` and scipy's ``optimize``, ``special`` and ``stats``; without them an
    :class:`AllanUnavailable` saying how to install them (before any work: ``sins allan`` checks
    first)."""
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
    record = read_record(log)
    if not isinstance(gravity_removed, bool):
        raise TypeError(f"gravity_removed must be a bool, not {type(gravity_removed).__name__}")
    rate_hz = check_static(record, gravity_removed)
    allantools, optimize, special, stats = require_allantools()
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
        fits[a], stderr[a], resolved[a], model, dropped = fit_axis(tau, adev[:, a], edf[:, a], optimize, special)
        if model is not None:  # the EDF of the fitted curve's noise type, and a second fit
            alpha2 = _alpha(tau, model)
            if np.any(alpha2 != alpha):
                edf[:, a] = [
                    allantools.edf_greenhall(int(al), 2, int(m), n + 1, overlapping=True) for al, m in zip(alpha2, ms)
                ]
                fits[a], stderr[a], resolved[a], _, dropped = fit_axis(tau, adev[:, a], edf[:, a], optimize, special)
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
