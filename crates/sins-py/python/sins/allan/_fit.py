"""The fit of the noise model to one axis's Allan deviation: least squares on the log of the Allan
variance weighted by each cluster's EDF, profiled over the correlation time, then backward
elimination of the processes the record does not resolve (the module doc of :mod:`sins.allan`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from sins.allan._model import gauss_markov_avar, process_avars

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
#: The correlation times at which the fit is profiled (from the shortest tau to 4 times the longest).
PROFILE_POINTS = 24

#: The process of each parameter (N; s and T; K), their names in the warnings.
_OWNER = np.array([0, 1, 1, 2])
_PARAMETERS = ("N", "s", "T", "K")
_PROCESS_NAMES = ("white noise", "the Gauss-Markov bias", "the random walk")


def fit_axis(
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
    axis = _AxisFit(tau[use], dev[use] ** 2, edf[use], optimize, special)
    owner = _OWNER

    active = np.ones(3, dtype=bool)
    best, p, curve = axis.best_fit(active)
    rel = axis.standard_errors(best, p, active, curve)
    full_p = p.copy()
    carried = np.zeros(4)
    notes: list[str] = []
    while np.count_nonzero(active) > 1:
        drop = axis.cheapest_drop(best, p, rel, active)
        if drop is None:
            break
        proc, best, q, seen, shift = drop
        if seen >= WARN_SHARE or shift > WARN_SHIFT:  # the curve showed it, or the others took some of it
            notes.append(_drop_note(proc, seen, rel, p, q, active))
        # the slow processes' precision with it is what the data give: no better without it (N
        # is fixed by the first clusters, which a slow process barely touches)
        known = np.isfinite(rel) & (owner > 0)
        carried[known] = np.maximum(carried[known], rel[known])
        active[proc] = False
        if active[1]:  # the profile over T again, without the process dropped
            best, q, curve = axis.best_fit(active)
        else:
            curve = []
        p = q
        rel = axis.standard_errors(best, p, active, curve)
    # What the dropped processes did to the others is part of their error: the move from the fit
    # with every process, added in quadrature (0 when nothing was dropped), and for s, T and K no
    # less than their error in the fits that had the dropped processes.
    free = active[owner] & np.isfinite(rel) & (full_p > 0) & (p > 0)
    rel[free] = np.maximum(np.hypot(rel[free], np.log(p[free]) - np.log(full_p[free])), carried[free])
    # delta method: the standard error of p from that of ln p
    finite = np.isfinite(rel)
    err = np.full(4, np.inf)
    err[finite] = p[finite] * rel[finite]
    model = np.sum(process_avars(tau, p), axis=0)
    return p, err, active.copy(), model, notes


class _AxisFit:
    """The fits of one axis's usable clusters (averaging times ``t``, Allan variances ``y``, their
    EDF ``nu``) with any subset of the processes (``active``, white / Gauss-Markov / random walk):
    the residual of a cluster is ``(ln model + bias - ln measured) * weight``, the parameters
    (N, s, T, K) fitted as logs within ``lo``..``hi``."""

    def __init__(self, t: np.ndarray, y: np.ndarray, nu: np.ndarray, optimize: Any, special: Any) -> None:
        self.t, self.y = t, y
        self.optimize = optimize
        self.weight = 1.0 / np.sqrt(special.polygamma(1, nu / 2.0))
        self.bias = special.digamma(nu / 2.0) - np.log(nu / 2.0)
        self.ly = np.log(y)
        sd = np.sqrt(y)
        self.sd = sd
        self.hi = np.array(
            [
                10.0 * np.max(sd * np.sqrt(t)),
                10.0 * np.max(sd) / 0.617,
                4.0 * t[-1],
                10.0 * np.max(sd * np.sqrt(3.0 / t)),
            ]
        )
        self.lo = np.array([self.hi[0] * 1e-6, self.hi[1] * 1e-6, t[0], self.hi[3] * 1e-6])

    def first_guess(self, k: int) -> np.ndarray:
        t, sd = self.t, self.sd
        return np.array(
            [0.9 * sd[0] * math.sqrt(t[0]), 0.5 * sd[k] / 0.617, t[k] / 1.89, 0.5 * sd[-1] * math.sqrt(3.0 / t[-1])]
        )

    def solve(self, active: np.ndarray, guesses: list[np.ndarray]) -> tuple[Any, np.ndarray]:
        """The best least-squares fit of the active processes over the starting points."""
        t, bias, ly, weight, lo, hi = self.t, self.bias, self.ly, self.weight, self.lo, self.hi
        free = active[_OWNER]
        held = np.zeros(4)
        lb, ub = np.log(lo[free]), np.log(hi[free])

        def residuals(x: np.ndarray) -> np.ndarray:
            p = held.copy()
            p[free] = np.exp(x)
            model = np.sum(process_avars(t, p), axis=0)
            return (np.log(np.maximum(model, np.finfo(float).tiny)) + bias - ly) * weight

        best = None
        for guess in guesses:
            x0 = np.clip(np.log(np.maximum(guess[free], lo[free])), lb + 1e-9, ub - 1e-9)
            r = self.optimize.least_squares(residuals, x0, bounds=(lb, ub), method="trf")
            if best is None or r.cost < best.cost:
                best = r
        assert best is not None
        p = held.copy()
        p[free] = np.exp(best.x)
        return best, p

    def held_fit(self, active: np.ndarray, time_s: float) -> tuple[float, np.ndarray]:
        """The fit of the active processes with T held at ``time_s`` (cost, (N, s, T, K)): the
        variances are then linear in N^2, s^2, K^2, so it starts from their linear least squares
        (relative, >= 0) and has an exact Jacobian."""
        t, y, bias, ly, weight, lo, hi = self.t, self.y, self.bias, self.ly, self.weight, self.lo, self.hi
        optimize = self.optimize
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

    def profile(self, active: np.ndarray) -> list[tuple[float, np.ndarray]]:
        """The fit at every correlation time of the grid (cost, parameters): its global minimum,
        and how far the parameters go over the correlation times the data do not reject."""
        return [self.held_fit(active, float(time_s)) for time_s in np.geomspace(self.lo[2], self.hi[2], PROFILE_POINTS)]

    def best_fit(self, active: np.ndarray) -> tuple[Any, np.ndarray, list[tuple[float, np.ndarray]]]:
        """The fit of the active processes from the best point of the T profile (and afresh)."""
        if not active[1]:
            fit, q = self.solve(active, [self.first_guess(0)])
            return fit, q, []
        curve = self.profile(active)
        start = min(curve, key=lambda point: point[0])[1]
        fit, q = self.solve(active, [start, self.first_guess(0)])
        return fit, q, curve

    def standard_errors(
        self, fit: Any, p: np.ndarray, active: np.ndarray, curve: list[tuple[float, np.ndarray]]
    ) -> np.ndarray:
        """The standard errors of ln p: the fit's curvature, and no less than the profile's floor."""
        return np.maximum(self.relative_errors(fit, active), self.profile_floor(fit, p, active, curve))

    def profile_floor(
        self, fit: Any, p: np.ndarray, active: np.ndarray, curve: list[tuple[float, np.ndarray]]
    ) -> np.ndarray:
        """A third of the largest move of each ln p over the correlation times that fit the clusters
        within DROP_CHI2 (3 sigma) of the best: the standard error is at least that, whatever the
        curvature at the best fit says (a second minimum, a flat valley)."""
        floor = np.zeros(4)
        scale = self.scale_of(fit, active)
        for cost, q in curve:
            if 2.0 * (cost - fit.cost) / scale <= DROP_CHI2:
                ok = (q > 0) & (p > 0)
                floor[ok] = np.maximum(floor[ok], np.abs(np.log(q[ok]) - np.log(p[ok])) / 3.0)
        return floor

    def scale_of(self, fit: Any, active: np.ndarray) -> float:
        dof = max(len(self.t) - int(np.count_nonzero(active[_OWNER])), 1)
        return max(1.0, 2.0 * fit.cost / dof) * CORRELATION_INFLATION**2

    def relative_errors(self, fit: Any, active: np.ndarray) -> np.ndarray:
        """The standard errors of ln p of the active parameters (inf elsewhere, or undetermined)."""
        free = active[_OWNER]
        rel = np.full(4, np.inf)
        if len(self.t) > np.count_nonzero(free):
            # columns scaled to unit length, so that a parameter the clusters barely see (a
            # process at the floor of its range) does not swamp the others' precision
            norms = np.linalg.norm(fit.jac, axis=0)
            if np.any(norms == 0.0):
                return rel
            try:
                unit = np.linalg.inv((fit.jac / norms).T @ (fit.jac / norms))
            except np.linalg.LinAlgError:
                return rel
            cov = unit / np.outer(norms, norms) * self.scale_of(fit, active)
            if np.all(np.isfinite(cov)):
                rel[free] = np.sqrt(np.maximum(np.diag(cov), 0.0))
        return rel

    def cheapest_drop(
        self, best: Any, p: np.ndarray, rel: np.ndarray, active: np.ndarray
    ) -> tuple[int, Any, np.ndarray, float, float] | None:
        """The next process to drop, of those the data let go (never visible, or loosely determined
        and not needed by the others), the one whose removal costs least first: ``(process, fit
        without it, its parameters, the process's largest share of the curve, the others' largest
        move in their standard errors)``; None when the data need every active process."""
        owner = _OWNER
        parts = process_avars(self.t, p)
        share = np.max(parts / np.sum(parts, axis=0), axis=1)
        loose = np.array([rel[0], max(rel[1], rel[2]), rel[3]]) > RESOLVED_REL_ERROR
        scale = self.scale_of(best, active)
        trials = []
        for candidate in np.flatnonzero(active & (loose | (share < VISIBLE_FRACTION))):
            proc = int(candidate)
            fewer = active.copy()
            fewer[proc] = False
            fit, q = self.solve(fewer, [p.copy(), self.first_guess(0)])  # from the fit with it, and afresh
            worse = 2.0 * (fit.cost - best.cost) / scale
            # how far the others move without it, in their standard errors (of ln p) with it
            kept = fewer[owner] & (p > 0) & (q > 0)
            moved = np.abs(np.log(q[kept]) - np.log(p[kept])) / rel[kept]
            shift = float(np.max(moved)) if moved.size else 0.0
            invisible = share[proc] < VISIBLE_FRACTION
            if invisible or (worse < DROP_CHI2 and shift <= DROP_SHIFT):
                trials.append((not invisible, worse, proc, fit, q, float(share[proc]), shift))
        if not trials:
            return None
        trials.sort(key=lambda trial: (trial[0], trial[1]))
        _, _, proc, fit, q, seen, shift = trials[0]
        return proc, fit, q, seen, shift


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
