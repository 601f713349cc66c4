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

The package: the record read and checked (``_record``), the deviation, its confidence and the
result of :func:`allan` (``_deviation``), the fit (``_fit``) of the processes' curves
(``_model``), and :class:`AllanResult` with its files and tables (``_result``).
"""

from sins.allan._deviation import (
    BOUND_CONFIDENCE,
    CONFIDENCE,
    MAX_TAU_FRACTION,
    QUANTUM_TOLERANCE,
    TAU_TOLERANCE,
    AllanUnavailable,
    allan,
)
from sins.allan._fit import (
    CORRELATION_INFLATION,
    DROP_CHI2,
    DROP_SHIFT,
    PROFILE_POINTS,
    RESOLVED_REL_ERROR,
    VISIBLE_FRACTION,
    WARN_SHARE,
    WARN_SHIFT,
)
from sins.allan._model import gauss_markov_avar, model_avar
from sins.allan._record import (
    G0_M_S2,
    MEAN_RATE_DEG_S,
    MIN_SAMPLES,
    STATIC_ACCEL_M_S2,
    STATIC_RATE_DEG_S,
    STATIC_TILT_DEG,
    STEP_TOLERANCE,
    WINDOW_MIN_SAMPLES,
)
from sins.allan._result import AXES, AXIS_UNITS, PROCESSES, AllanResult
from sins.allan._units import (
    RAD_PER_S_PER_DEG_H,
    RAD_PER_S_RT_S_PER_DEG_H_RT_H,
    RAD_PER_S_RT_S_PER_DEG_RT_H,
    SI_PER_PER_RT_H,
)

__all__ = [
    "AXES",
    "AXIS_UNITS",
    "BOUND_CONFIDENCE",
    "CONFIDENCE",
    "CORRELATION_INFLATION",
    "DROP_CHI2",
    "DROP_SHIFT",
    "G0_M_S2",
    "MAX_TAU_FRACTION",
    "MEAN_RATE_DEG_S",
    "MIN_SAMPLES",
    "PROCESSES",
    "PROFILE_POINTS",
    "QUANTUM_TOLERANCE",
    "RAD_PER_S_PER_DEG_H",
    "RAD_PER_S_RT_S_PER_DEG_H_RT_H",
    "RAD_PER_S_RT_S_PER_DEG_RT_H",
    "RESOLVED_REL_ERROR",
    "SI_PER_PER_RT_H",
    "STATIC_ACCEL_M_S2",
    "STATIC_RATE_DEG_S",
    "STATIC_TILT_DEG",
    "STEP_TOLERANCE",
    "TAU_TOLERANCE",
    "VISIBLE_FRACTION",
    "WARN_SHARE",
    "WARN_SHIFT",
    "WINDOW_MIN_SAMPLES",
    "AllanResult",
    "AllanUnavailable",
    "allan",
    "gauss_markov_avar",
    "model_avar",
]
