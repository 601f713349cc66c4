"""Aided navigation (``[[aiding]]``, ``[filter]``): the linear covariance analysis of a SINS
corrected by fixes, held to references computed here with numpy and scipy only.

- No fix (no ``[[aiding]]``, or an outage over the whole flight): the free statistics, bit for bit.
- Gravity off, at rest, accelerometer white noise only, position fixes every T: each axis is a
  double integrator, x = (p, v), Phi = [[1, T], [0, 1]], Qd = q [[T^3/3, T^2/2], [T^2/2, T]] with
  q the white noise's PSD; the Kalman recursion written out here at every row, and its steady state
  the discrete algebraic Riccati solution (``scipy.linalg.solve_discrete_are``), prior and posterior.
- An accelerometer bias left out of the filter: a three-state truth (p, v, b) under the two-state
  filter's gain (Joseph form); in ``consider``: the Schmidt-Kalman filter (the bias's gain zeroed).
- An outage: the free propagation of the last posterior.
- The filter Monte Carlo and its NEES against their sampling bands; the lever arm modelled and not.
- The variance budget with the aiding's measurement noise: its sources sum to the true total.
- Bad input refused naming the key and the ``[[aiding]]`` index.
- ``sins stats`` on ``python/examples/aided.toml``: ``aided.csv`` and ``aided.png``.

The scenarios are dicts with the keys of the TOML file; the references use none of sins's numbers
but the times it reports.
"""

from __future__ import annotations

import copy
import csv
import math
import subprocess
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import scipy.linalg

import sins
from conftest import flight_dict

COMPONENTS = ["dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z"]
EXAMPLE = Path(__file__).resolve().parents[2] / "python" / "examples" / "aided.toml"
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"

#: The white noise on the specific force of the double integrator, m/s/sqrt(h), and its PSD, m^2/s^3.
VRW_M_S_RT_H = 6.0
Q_PSD = (VRW_M_S_RT_H / 60.0) ** 2
#: The 1-sigma of a position fix along x, y, z (inertial: no site), m; each axis its own r.
FIX_SIGMA_M = (1.0, 1.5, 2.0)
#: The fixes' interval, s; the RK4 step, s; the rows every 0.5 s (the fix times and the midpoints).
FIX_EVERY_S = 1.0
STEP_S = 0.01
OUTPUT_EVERY = 50
#: The initial position spread, m (tiny: the filter forgets it after a few fixes).
P0_M = 1e-3


def index(name: str) -> int:
    return COMPONENTS.index(name)


# --- Scenarios --------------------------------------------------------------------------------


def at_rest(
    duration_s: float = 120.0,
    aiding: Sequence[dict[str, Any]] = (),
    filter_section: dict[str, Any] | None = None,
    accelerometer: dict[str, Any] | None = None,
    output_every: int = OUTPUT_EVERY,
) -> dict[str, Any]:
    """Gravity off, at rest, zero angles, accelerometer white noise only (and a tiny initial
    position spread): the x, y and z axes are three independent double integrators."""
    d: dict[str, Any] = {
        "duration_s": duration_s,
        "step_s": STEP_S,
        "output_every": output_every,
        "gravity": {"mu_m3_s2": 0.0},
        "initial": {"attitude_deg": [0.0, 0.0, 0.0]},
        "flight": {"segment": [{"duration_s": duration_s, "accel_m_s2": [0.0, 0.0, 0.0]}]},
        "uncertainty": {
            "distribution": "normal",
            "initial_errors": {"position_m": [P0_M] * 3},
            "accelerometer": {"velocity_random_walk_m_s_rt_h": [VRW_M_S_RT_H] * 3, **(accelerometer or {})},
        },
    }
    if aiding:
        d["aiding"] = [copy.deepcopy(a) for a in aiding]
    if filter_section is not None:
        d["filter"] = copy.deepcopy(filter_section)
    return d


def position_fixes(**extra: Any) -> dict[str, Any]:
    return {"kind": "position", "every_s": FIX_EVERY_S, "sigma_m": list(FIX_SIGMA_M), **extra}


# --- The references ---------------------------------------------------------------------------


@dataclass(frozen=True)
class Model:
    """A linear system over a step dt: x(t + dt) = phi(dt) x(t) + w, cov(w) = qd(dt); a fix
    measures H x + v, var(v) = r; the initial covariance P0."""

    phi: Callable[[float], np.ndarray]
    qd: Callable[[float], np.ndarray]
    H: np.ndarray
    P0: np.ndarray


def double_integrator(q: float, p0: float) -> Model:
    """x = (p, v), v' = white noise of PSD q."""
    return Model(
        phi=lambda dt: np.array([[1.0, dt], [0.0, 1.0]]),
        qd=lambda dt: q * np.array([[dt**3 / 3.0, dt**2 / 2.0], [dt**2 / 2.0, dt]]),
        H=np.array([[1.0, 0.0]]),
        P0=np.diag([p0**2, 0.0]),
    )


def with_bias(q: float, p0: float, b: float) -> Model:
    """x = (p, v, b), v' = b + white noise of PSD q, b a random constant of spread b."""
    return Model(
        phi=lambda dt: np.array([[1.0, dt, dt**2 / 2.0], [0.0, 1.0, dt], [0.0, 0.0, 1.0]]),
        qd=lambda dt: q * np.array([[dt**3 / 3.0, dt**2 / 2.0, 0.0], [dt**2 / 2.0, dt, 0.0], [0.0, 0.0, 0.0]]),
        H=np.array([[1.0, 0.0, 0.0]]),
        P0=np.diag([p0**2, 0.0, b**2]),
    )


def joseph(P: np.ndarray, K: np.ndarray, H: np.ndarray, r: float) -> np.ndarray:
    ImKH = np.eye(P.shape[0]) - K @ H
    return ImKH @ P @ ImKH.T + r * (K @ K.T)


def key(t: float) -> float:
    """A time as the events are matched: to the microsecond (the rows' times carry rounding)."""
    return round(float(t), 6)


def lincov(
    rows_t: np.ndarray,
    fixes: np.ndarray,
    r: float,
    truth: Model,
    filt: Model,
    embed: np.ndarray,
    consider: Sequence[int] = (),
) -> tuple[np.ndarray, np.ndarray]:
    """The true and the filter's covariance at each row: both propagated exactly from event to
    event; at a fix the filter's gain from its own covariance (the ``consider`` rows zeroed, a
    Schmidt filter), both updated with it in the Joseph form, the truth through ``embed`` (the
    filter's states in the truth's). A row at a fix time holds the posterior."""
    fix_keys = {key(t) for t in fixes}
    row_keys = [key(t) for t in rows_t]
    events = sorted(fix_keys | set(row_keys))
    Pt, Pf = truth.P0.copy(), filt.P0.copy()
    kept_t: dict[float, np.ndarray] = {}
    kept_f: dict[float, np.ndarray] = {}
    before = 0.0
    for t in events:
        dt = t - before
        if dt > 0.0:
            Pt = truth.phi(dt) @ Pt @ truth.phi(dt).T + truth.qd(dt)
            Pf = filt.phi(dt) @ Pf @ filt.phi(dt).T + filt.qd(dt)
        if t in fix_keys:
            K = Pf @ filt.H.T / ((filt.H @ Pf @ filt.H.T).item() + r)
            K[list(consider), :] = 0.0
            Pf = joseph(Pf, K, filt.H, r)
            Pt = joseph(Pt, embed @ K, truth.H, r)
        kept_t[t], kept_f[t] = Pt.copy(), Pf.copy()
        before = t
    return np.array([kept_t[k] for k in row_keys]), np.array([kept_f[k] for k in row_keys])


def fixes_every(every_s: float, end_s: float, outages: Sequence[tuple[float, float]] = ()) -> np.ndarray:
    """start 0 + k every_s, k >= 1, up to end_s, without those in an outage [a, b)."""
    n = int(math.floor(end_s / every_s + 1e-9))
    times = np.arange(1, n + 1) * every_s
    keep = [not any(a <= t < b for a, b in outages) for t in times]
    return times[np.array(keep, dtype=bool)]


def block(stats: Any, names: Sequence[str]) -> np.ndarray:
    """The (T, n, n) block of ``stats.covariance`` over the named components."""
    k = [index(n) for n in names]
    return np.asarray(stats.covariance)[:, k][:, :, k]


def assert_covariance_close(core: np.ndarray, ref: np.ndarray, rtol: float) -> None:
    """Each variance to ``rtol`` relative, each covariance to ``rtol`` of the product of the sigmas
    (and 1e-30 absolute: a variance that is zero, at t = 0, must be zero to that)."""
    scale = np.sqrt(np.einsum("...ii->...i", ref))
    product = scale[..., :, None] * scale[..., None, :]
    diff = np.abs(core - ref)
    worst = float(np.max(diff / np.maximum(product, 1e-30)))
    assert np.all(diff <= rtol * product + 1e-30), f"worst relative difference {worst:.3g}"


def row_at(stats: Any, t: float) -> int:
    times = np.asarray(stats.t)
    i = int(np.argmin(np.abs(times - t)))
    assert abs(times[i] - t) < 1e-6, (t, times[i])
    return i


# --- No fix: the free statistics, bit for bit -------------------------------------------------


def generic_uncertain() -> dict[str, Any]:
    """The climbing turn of conftest with every kind of source: constants and noise."""
    d = flight_dict()
    d["uncertainty"] = {
        "distribution": "normal",
        "initial_errors": {"position_m": [3.0, 2.0, 1.0], "velocity_m_s": [0.1, 0.1, 0.1]},
        "accelerometer": {"bias_m_s2": [1e-2] * 3, "scale": [1e-3] * 3, "velocity_random_walk_m_s_rt_h": [0.1] * 3},
        "gyro": {
            "bias_deg_h": [1.0] * 3,
            "nonorthogonality_arcmin": [1.0] * 6,
            "angle_random_walk_deg_rt_h": [0.1] * 3,
        },
    }
    return d


def test_without_aiding_the_statistics_say_so() -> None:
    stats = sins.statistics(generic_uncertain())
    assert stats.aided is False
    assert stats.filter_sigma is None and stats.nees is None and stats.nees_dof is None
    assert stats.free_sigma is None or np.array_equal(stats.free_sigma, stats.sigma)
    assert np.asarray(stats.fix_times).shape == (0,)
    assert np.asarray(stats.outages).shape == (0, 2)


def test_an_outage_over_the_whole_flight_gives_the_free_statistics_bit_for_bit() -> None:
    free = sins.statistics(generic_uncertain())
    d = generic_uncertain()
    d["aiding"] = [{"kind": "position", "every_s": 0.5, "sigma_m": [1.0, 1.0, 1.0], "outages_s": [[0.0, 10.0]]}]
    stats = sins.statistics(d)
    assert stats.aided is True
    assert np.asarray(stats.fix_times).shape == (0,)
    np.testing.assert_array_equal(np.asarray(stats.outages), [[0.0, 10.0]])
    assert np.array_equal(stats.t, free.t)
    assert np.array_equal(stats.sigma, free.sigma)
    assert np.array_equal(stats.covariance, free.covariance)
    assert np.array_equal(stats.mean, free.mean)
    assert stats.free_sigma is not None and np.array_equal(stats.free_sigma, free.sigma)


# --- The double integrator: the Kalman recursion and the Riccati solution --------------------


@pytest.fixture(scope="module")
def double() -> Any:
    return sins.statistics(at_rest(aiding=[position_fixes()]))


def test_position_fixes_on_a_double_integrator_follow_the_kalman_recursion(double: Any) -> None:
    stats = double
    t = np.asarray(stats.t)
    fixes = fixes_every(FIX_EVERY_S, 120.0)
    np.testing.assert_allclose(np.asarray(stats.fix_times), fixes, rtol=0, atol=1e-9)
    model = double_integrator(Q_PSD, P0_M)
    for axis, r_sigma in zip("xyz", FIX_SIGMA_M):
        truth, own = lincov(t, fixes, r_sigma**2, model, model, np.eye(2))
        core = block(stats, [f"d{axis}", f"dv{axis}"])
        assert_covariance_close(core, truth, 1e-9)
        # the filter models every source here: its own covariance is the truth's
        assert stats.filter_sigma is not None
        own_sigma = np.asarray(stats.filter_sigma)[:, [index(f"d{axis}"), index(f"dv{axis}")]]
        np.testing.assert_allclose(own_sigma, np.sqrt(np.einsum("tii->ti", own)), rtol=1e-9, atol=0)
    # sigma is the square root of the covariance's diagonal, the true one
    np.testing.assert_allclose(
        np.asarray(stats.sigma) ** 2, np.einsum("tii->ti", np.asarray(stats.covariance)), rtol=1e-12, atol=0
    )
    # and the fixes bound what grows without them
    assert stats.free_sigma is not None
    assert np.asarray(stats.free_sigma)[-1, index("dx")] > 10 * np.asarray(stats.sigma)[-1, index("dx")]


def test_the_steady_state_is_the_discrete_riccati_solution_prior_and_posterior(double: Any) -> None:
    stats = double
    T = FIX_EVERY_S
    model = double_integrator(Q_PSD, P0_M)
    Phi, Qd, H = model.phi(T), model.qd(T), model.H
    for axis, r_sigma in zip("xyz", FIX_SIGMA_M):
        r = r_sigma**2
        prior = scipy.linalg.solve_discrete_are(Phi.T, H.T, Qd, np.array([[r]]))
        # the Riccati equation itself (the solver's residual), prior = Phi P+ Phi^T + Qd
        gain = prior @ H.T / ((H @ prior @ H.T).item() + r)
        posterior = prior - gain @ H @ prior
        np.testing.assert_allclose(Phi @ posterior @ Phi.T + Qd, prior, rtol=1e-12)
        np.testing.assert_allclose(joseph(prior, gain, H, r), posterior, rtol=1e-12)
        names = [f"d{axis}", f"dv{axis}"]
        core = block(stats, names)
        last_fix = row_at(stats, 120.0)
        # the row at a fix time holds the posterior
        assert_covariance_close(core[last_fix], posterior, 1e-9)
        assert_covariance_close(core[row_at(stats, 119.0)], posterior, 1e-9)
        # the prior: the core's own row half an interval before the fix, carried to the fix
        mid = core[row_at(stats, 119.5)]
        carried = model.phi(T / 2) @ mid @ model.phi(T / 2).T + model.qd(T / 2)
        assert_covariance_close(carried, prior, 1e-9)
        # and the posterior is the Joseph update of that prior with the filter's gain
        assert_covariance_close(core[last_fix], joseph(carried, gain, H, r), 1e-9)


def test_the_row_one_step_before_a_fix_carries_the_prior() -> None:
    """Every step an output row, the row at ``at`` one step before the last fix: one more step of
    the free propagation gives the Riccati prior."""
    stats = sins.statistics(at_rest(aiding=[position_fixes()], output_every=1), at=120.0 - STEP_S)
    assert len(stats) == 1 and abs(float(np.asarray(stats.t)[0]) - (120.0 - STEP_S)) < 1e-9
    model = double_integrator(Q_PSD, P0_M)
    Phi, Qd, H = model.phi(FIX_EVERY_S), model.qd(FIX_EVERY_S), model.H
    r = FIX_SIGMA_M[0] ** 2
    prior = scipy.linalg.solve_discrete_are(Phi.T, H.T, Qd, np.array([[r]]))
    before = block(stats, ["dx", "dvx"])[0]
    carried = model.phi(STEP_S) @ before @ model.phi(STEP_S).T + model.qd(STEP_S)
    assert_covariance_close(carried, prior, 1e-9)


# --- A bias the filter does not estimate, or only considers -----------------------------------

BIAS_M_S2 = 0.05  # 5 mg: at rest, a fifth more position error than the filter believes


def biased(filter_section: dict[str, Any]) -> dict[str, Any]:
    return at_rest(
        duration_s=60.0,
        aiding=[position_fixes()],
        filter_section=filter_section,
        accelerometer={"bias_m_s2": [BIAS_M_S2, 0.0, 0.0]},
    )


def test_an_unestimated_bias_makes_the_truth_worse_than_the_filter_believes() -> None:
    stats = sins.statistics(biased({"estimate": ["position", "velocity", "attitude"]}))
    t = np.asarray(stats.t)
    fixes = fixes_every(FIX_EVERY_S, 60.0)
    r = FIX_SIGMA_M[0] ** 2
    truth3 = with_bias(Q_PSD, P0_M, BIAS_M_S2)
    filter2 = double_integrator(Q_PSD, P0_M)
    embed = np.array([[1.0, 0.0], [0.0, 1.0], [0.0, 0.0]])  # K~ = [K; 0]: the bias is never corrected
    P_true, P_filter = lincov(t, fixes, r, truth3, filter2, embed)
    assert_covariance_close(block(stats, ["dx", "dvx"]), P_true[:, :2, :2], 1e-9)
    assert stats.filter_sigma is not None
    own = np.asarray(stats.filter_sigma)[:, [index("dx"), index("dvx")]]
    np.testing.assert_allclose(own, np.sqrt(np.einsum("tii->ti", P_filter)), rtol=1e-9, atol=0)
    sigma = np.asarray(stats.sigma)
    assert np.all(sigma[-1, [index("dx"), index("dvx")]] > own[-1] * 1.1)
    # the y and z axes have no bias: the filter is right about them
    for axis in "yz":
        k = index(f"d{axis}")
        np.testing.assert_allclose(np.asarray(stats.filter_sigma)[:, k], sigma[:, k], rtol=1e-9)


def test_a_considered_bias_is_the_schmidt_kalman_filter() -> None:
    stats = sins.statistics(
        biased({"estimate": ["position", "velocity", "attitude"], "consider": ["accelerometer.bias"]})
    )
    t = np.asarray(stats.t)
    fixes = fixes_every(FIX_EVERY_S, 60.0)
    r = FIX_SIGMA_M[0] ** 2
    model = with_bias(Q_PSD, P0_M, BIAS_M_S2)
    P_true, P_filter = lincov(t, fixes, r, model, model, np.eye(3), consider=[2])
    np.testing.assert_allclose(P_true, P_filter, rtol=1e-12, atol=0)  # the reference's own claim
    assert_covariance_close(block(stats, ["dx", "dvx"]), P_true[:, :2, :2], 1e-9)
    assert stats.filter_sigma is not None
    np.testing.assert_allclose(
        np.asarray(stats.filter_sigma)[:, [index("dx"), index("dvx")]],
        np.asarray(stats.sigma)[:, [index("dx"), index("dvx")]],
        rtol=1e-9,
    )
    # considering the bias costs less than ignoring it, more than nothing
    ignored = sins.statistics(biased({"estimate": ["position", "velocity", "attitude"]}))
    assert np.asarray(stats.sigma)[-1, index("dx")] < np.asarray(ignored.sigma)[-1, index("dx")]


# --- An outage ----------------------------------------------------------------------------------


def test_during_an_outage_the_sigma_is_the_free_propagation_of_the_last_posterior() -> None:
    outage = (40.0, 60.0)
    stats = sins.statistics(at_rest(duration_s=90.0, aiding=[position_fixes(outages_s=[list(outage)])]))
    fixes = fixes_every(FIX_EVERY_S, 90.0, [outage])
    np.testing.assert_allclose(np.asarray(stats.fix_times), fixes, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(np.asarray(stats.outages), [list(outage)])
    assert not np.any((np.asarray(stats.fix_times) >= 40.0) & (np.asarray(stats.fix_times) < 60.0))
    model = double_integrator(Q_PSD, P0_M)
    t = np.asarray(stats.t)
    core = block(stats, ["dx", "dvx"])
    last = row_at(stats, 39.0)
    inside = [i for i, ti in enumerate(t) if 39.0 < ti < 60.0 - 1e-9]
    assert len(inside) == 41
    for i in inside:
        dt = float(t[i]) - 39.0
        free = model.phi(dt) @ core[last] @ model.phi(dt).T + model.qd(dt)
        assert_covariance_close(core[i], free, 1e-9)
    # and the whole history, the outage included, is the recursion's
    truth, _ = lincov(t, fixes, FIX_SIGMA_M[0] ** 2, model, model, np.eye(2))
    assert_covariance_close(core, truth, 1e-9)
    # the first fix after the outage pulls it back down
    assert core[row_at(stats, 60.0), 0, 0] < 0.5 * core[row_at(stats, 59.5), 0, 0]


# --- The filter Monte Carlo -----------------------------------------------------------------

RUNS = 2000


def band(n: int) -> float:
    """Four standard errors of a sample sigma over its true value, 1/sqrt(2 (N - 1)) each."""
    return 4.0 * math.sqrt(1.0 / (2.0 * (n - 1)))


def modelled_flight(
    lever_arm_m: Sequence[float], model_lever_arm: bool, attitude_deg: float, velocity_fixes: bool = True
) -> dict[str, Any]:
    """The climbing turn with zero present errors, spreads on what the default filter estimates
    (position, velocity, attitude, both biases), the white noises, a Gauss-Markov gyro bias and an
    accelerometer bias random walk; position fixes at 20 Hz from an antenna on a lever arm and
    (``velocity_fixes``) velocity fixes at 10 Hz."""
    d = flight_dict()
    del d["accelerometer"], d["gyro"]
    d["uncertainty"] = {
        "distribution": "normal",
        "initial_errors": {
            "position_m": [5.0, 5.0, 5.0],
            "velocity_m_s": [0.1, 0.1, 0.1],
            "attitude_deg": [attitude_deg] * 3,
        },
        "accelerometer": {
            "bias_m_s2": [1e-2] * 3,
            "velocity_random_walk_m_s_rt_h": [0.3] * 3,
            "acceleration_random_walk_m_s2_rt_h": [1e-2] * 3,
        },
        "gyro": {
            "bias_deg_h": [10.0] * 3,
            "angle_random_walk_deg_rt_h": [0.5] * 3,
            "bias_instability_deg_h": [5.0] * 3,
            "bias_correlation_s": [10.0] * 3,
        },
    }
    d["aiding"] = [
        {"kind": "position", "every_s": 0.05, "sigma_m": [0.1, 0.1, 0.1], "lever_arm_m": list(lever_arm_m)},
    ]
    if velocity_fixes:
        d["aiding"].append({"kind": "velocity", "every_s": 0.1, "sigma_m_s": 0.05})
    d["filter"] = {"model_lever_arm": model_lever_arm}
    return d


@pytest.fixture(scope="module")
def monte_carlo() -> Any:
    return sins.statistics(modelled_flight([1.0, 0.5, -0.3], True, 0.1), runs=RUNS, seed=11)


def test_the_filter_monte_carlo_matches_the_true_sigma(monte_carlo: Any) -> None:
    stats = monte_carlo
    sigma = np.asarray(stats.sigma)
    assert stats.mc_sigma is not None
    mc = np.asarray(stats.mc_sigma)
    rows = len(stats)
    for i in (rows // 4, rows // 2, (3 * rows) // 4, rows - 1):
        ratio = mc[i] / sigma[i]
        assert np.all(np.abs(ratio - 1.0) <= band(RUNS)), (float(np.asarray(stats.t)[i]), ratio)
    # the filter models every source of the truth: its own covariance is the true one
    assert stats.filter_sigma is not None
    np.testing.assert_allclose(np.asarray(stats.filter_sigma), sigma, rtol=1e-9, atol=0)


def test_the_nees_of_a_filter_that_models_everything_is_in_its_band(monte_carlo: Any) -> None:
    stats = monte_carlo
    assert stats.nees is not None and stats.nees_dof is not None
    nees, dof = np.asarray(stats.nees), np.asarray(stats.nees_dof)
    assert nees.shape == dof.shape == (len(stats),)
    # position, velocity, attitude, both biases, the Gauss-Markov gyro bias, the accelerometer's random walk
    n = float(dof[-1])
    assert n == 21
    assert abs(float(nees[-1]) - n) <= 3.0 * math.sqrt(2.0 * n / RUNS), (float(nees[-1]), n)


def test_a_lever_arm_left_out_of_the_filter_shows_the_inconsistency_the_truth_predicts() -> None:
    """A 10 m lever arm and a 1 deg attitude spread on the turning flight, position fixes only: the
    filter that takes the antenna at the IMU misreads skew(A l) phi as position error. Its own
    sigma is wrong where the truth says so, and the Monte Carlo follows the truth, not the filter."""
    stats = sins.statistics(modelled_flight([10.0, 0.0, 0.0], False, 1.0, velocity_fixes=False), runs=RUNS, seed=5)
    sigma = np.asarray(stats.sigma)
    assert stats.filter_sigma is not None and stats.mc_sigma is not None
    assert stats.nees is not None and stats.nees_dof is not None
    own, mc = np.asarray(stats.filter_sigma), np.asarray(stats.mc_sigma)
    n_rows = len(stats)
    # where the truth departs from the filter beyond the sampling band, the Monte Carlo sides with the truth
    apart = np.abs(sigma[1:] / own[1:] - 1.0) > 3.0 * band(RUNS)  # (at t = 0 nothing was measured yet)
    assert apart[:, :3].any(), "the lever arm left out changes nothing: no test"
    for i in (n_rows // 4, n_rows // 2, (3 * n_rows) // 4, n_rows - 1):
        assert np.all(np.abs(mc[i] / sigma[i] - 1.0) <= band(RUNS)), (float(np.asarray(stats.t)[i]), mc[i] / sigma[i])
    closer = np.abs(mc[1:] / sigma[1:] - 1.0) < np.abs(mc[1:] / own[1:] - 1.0)
    assert np.all(closer[apart])
    # and its NEES leaves the band the filter would expect
    nees, dof = np.asarray(stats.nees), np.asarray(stats.nees_dof)
    assert np.any(nees[1:] > dof[1:] + 3.0 * np.sqrt(2.0 * dof[1:] / RUNS))

    # modelled, the same lever arm is consistent: the filter's sigma is the truth's, the NEES in its band
    modelled = sins.statistics(modelled_flight([10.0, 0.0, 0.0], True, 1.0, velocity_fixes=False), runs=RUNS, seed=5)
    assert modelled.nees is not None and modelled.nees_dof is not None and modelled.filter_sigma is not None
    np.testing.assert_allclose(np.asarray(modelled.filter_sigma), np.asarray(modelled.sigma), rtol=1e-9)
    m = float(np.asarray(modelled.nees_dof)[-1])
    assert abs(float(np.asarray(modelled.nees)[-1]) - m) <= 3.0 * math.sqrt(2.0 * m / RUNS)


# --- The variance budget with the measurement noise ----------------------------------------------


def launch_with_every_kind() -> dict[str, Any]:
    """A launch site, 10 s on the pad then 10 s of thrust; one aiding of each kind."""
    return {
        "duration_s": 20.0,
        "step_s": 0.01,
        "output_every": 10,
        "launch": {"latitude_deg": 45.9, "longitude_deg": 63.3, "height_m": 90.0, "azimuth_deg": 65.0},
        "initial": {"attitude_deg": [0.0, 88.0, 0.0]},
        "flight": {
            "segment": [
                {"duration_s": 10.0, "hold": True},
                {"duration_s": 10.0, "accel_m_s2": [25.0, 0.0, 0.0], "rate_deg_s": [0.0, 0.0, -0.35]},
            ]
        },
        "uncertainty": {
            "distribution": "normal",
            "initial_errors": {"position_m": [1.0] * 3, "attitude_deg": [0.05, 0.01, 0.01]},
            "accelerometer": {
                "bias_m_s2": [1e-3] * 3,
                "scale": [1e-4] * 3,
                "velocity_random_walk_m_s_rt_h": [0.03] * 3,
            },
            "gyro": {
                "bias_deg_h": [1.0] * 3,
                "nonorthogonality_arcmin": [0.5] * 6,
                "angle_random_walk_deg_rt_h": [0.05] * 3,
            },
        },
        "aiding": [
            {"kind": "position", "every_s": 1.0, "sigma_m": [3.0, 3.0, 5.0], "lever_arm_m": [2.0, 0.0, 0.0]},
            {"kind": "altitude", "every_s": 0.5, "sigma_m": 2.0},
            {"kind": "attitude", "every_s": 2.0, "sigma_arcsec": [10.0, 10.0, 20.0]},
            {"kind": "velocity", "every_s": 1.0, "sigma_m_s": 0.1},
            {"kind": "zero_velocity", "every_s": 0.1, "sigma_m_s": [0.01, 0.01, 0.01]},
        ],
    }


def test_the_variance_budget_names_the_measurement_noise_and_sums_to_the_true_total() -> None:
    d = launch_with_every_kind()
    budget = sins.variance_budget(d)
    free = dict(d)
    del free["aiding"]
    free_sources = list(sins.variance_budget(free).sources)
    assert len(free_sources) == 51
    aiding_sources = [f"aiding[0].position.{c}" for c in "xyz"] + ["aiding[1].altitude"]
    aiding_sources += [f"aiding[2].attitude.{c}" for c in "xyz"]
    aiding_sources += [f"aiding[3].velocity.{c}" for c in "xyz"]
    aiding_sources += [f"aiding[4].zero_velocity.{c}" for c in "xyz"]
    assert list(budget.sources) == free_sources + aiding_sources
    variance, total = np.asarray(budget.variance), np.asarray(budget.total)
    assert variance.shape == (len(budget.sources), 12)
    assert np.all(variance >= -1e-12 * total)  # each source alone: a covariance of its own
    assert np.all(total > 0)
    np.testing.assert_allclose(variance.sum(axis=0), total, rtol=1e-12, atol=0)
    # every aiding's noise costs something in position
    for name in ("aiding[0].position.x", "aiding[1].altitude", "aiding[3].velocity.x"):
        assert variance[list(budget.sources).index(name), :3].sum() > 0, name
    # the total is the true variance of the statistics at the end
    stats = sins.statistics(d, at="end")
    np.testing.assert_allclose(total, np.asarray(stats.sigma)[-1] ** 2, rtol=1e-9)
    # and on the ground too
    assert budget.earth is not None and budget.earth_total is not None
    np.testing.assert_allclose(np.asarray(budget.earth).sum(axis=0), np.asarray(budget.earth_total), rtol=1e-12)


# --- Bad input ----------------------------------------------------------------------------------


def refused(d: dict[str, Any], *words: str, nonlinear_runs: int = 0) -> str:
    with pytest.raises(sins.SinsError) as caught:
        sins.statistics(d, nonlinear_runs=nonlinear_runs)
    message = str(caught.value)
    for word in words:
        assert word in message, (word, message)
    return message


def test_a_fix_off_the_step_grid_is_refused() -> None:
    refused(at_rest(duration_s=2.0, aiding=[position_fixes(every_s=0.015)]), "aiding[0].every_s")
    # the second aiding's fixes at 1.005, 2.005 s: named by its index
    refused(at_rest(duration_s=3.0, aiding=[position_fixes(), position_fixes(start_s=0.005)]), "aiding[1]")


def test_an_unknown_kind_is_refused() -> None:
    refused(at_rest(duration_s=2.0, aiding=[position_fixes(kind="gps")]), "aiding[0].kind", "gps")


@pytest.mark.parametrize("bad", [0.0, -1.0, math.nan, math.inf])
def test_a_sigma_that_is_not_positive_and_finite_is_refused(bad: float) -> None:
    refused(at_rest(duration_s=2.0, aiding=[position_fixes(sigma_m=[1.0, bad, 1.0])]), "aiding[0].sigma_m")
    velocity = {"kind": "velocity", "every_s": 1.0, "sigma_m_s": bad}
    refused(at_rest(duration_s=2.0, aiding=[position_fixes(), velocity]), "aiding[1].sigma_m_s")


@pytest.mark.parametrize("outage", [[5.0, 5.0], [5.0, 4.0]])
def test_an_outage_that_ends_before_it_starts_is_refused(outage: list[float]) -> None:
    refused(at_rest(duration_s=10.0, aiding=[position_fixes(outages_s=[outage])]), "aiding[0].outages_s")


def test_an_unknown_state_name_is_refused() -> None:
    d = at_rest(duration_s=2.0, aiding=[position_fixes()], filter_section={"estimate": ["position", "positon"]})
    refused(d, "filter.estimate", "positon")
    d = at_rest(duration_s=2.0, aiding=[position_fixes()], filter_section={"consider": ["gyro.bais"]})
    refused(d, "filter.consider", "gyro.bais")


def test_an_explicit_state_without_a_spread_is_refused() -> None:
    d = at_rest(
        duration_s=2.0,
        aiding=[position_fixes()],
        filter_section={"estimate": ["position", "velocity", "attitude", "gyro.scale"]},
    )
    refused(d, "filter.estimate", "gyro.scale")


def test_attitude_fixes_need_the_attitude_states() -> None:
    attitude = {"kind": "attitude", "every_s": 1.0, "sigma_arcsec": 10.0}
    d = at_rest(duration_s=2.0, aiding=[attitude], filter_section={"estimate": ["position", "velocity"]})
    refused(d, "aiding[0]", "attitude")


def test_zero_velocity_fixes_outside_a_hold_without_a_start_are_refused() -> None:
    zupt = {"kind": "zero_velocity", "every_s": 0.1, "sigma_m_s": 0.01}
    refused(at_rest(duration_s=2.0, aiding=[position_fixes(), zupt]), "aiding[1]", "zero_velocity")


def test_the_exact_error_monte_carlo_with_aiding_is_refused_saying_why() -> None:
    message = refused(at_rest(duration_s=2.0, aiding=[position_fixes()]), "nonlinear", nonlinear_runs=8)
    assert "aiding" in message, message


# --- sins stats ---------------------------------------------------------------------------------


def run_module(*args: str | Path) -> subprocess.CompletedProcess[str]:
    cmd = [sys.executable, "-W", "error", "-m", "sins", *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=600, check=False)


def test_sins_stats_writes_the_aided_table_and_figure(tmp_path: Path) -> None:
    proc = run_module("stats", EXAMPLE, "--out", tmp_path, "--plots")
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    with (tmp_path / "aided.csv").open(newline="", encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header = ["t"] + [f"{block}_{c}" for block in ("sigma", "filter_sigma", "free_sigma") for c in COMPONENTS]
    assert rows[0] == header
    data = np.array(rows[1:], dtype=float)
    stats = sins.statistics(sins.Scenario.from_toml(EXAMPLE))
    assert data.shape == (len(stats), 37)
    np.testing.assert_array_equal(data[:, 0], np.asarray(stats.t))
    np.testing.assert_array_equal(data[:, 1:13], np.asarray(stats.sigma))
    assert stats.filter_sigma is not None and stats.free_sigma is not None
    np.testing.assert_array_equal(data[:, 13:25], np.asarray(stats.filter_sigma))
    np.testing.assert_array_equal(data[:, 25:37], np.asarray(stats.free_sigma))
    png = tmp_path / "aided.png"
    assert png.is_file() and png.stat().st_size > 10_000 and png.read_bytes()[:8] == PNG_MAGIC
    assert "aided (true / filter at t = 210 s)" in proc.stdout
    # the fixes bound the error the free flight lets grow; the outage shows in the middle
    assert data[-1, 1] < data[-1, 25]
    fixes = np.asarray(stats.fix_times)
    assert not np.any((fixes >= 120.0) & (fixes < 150.0)) and len(fixes) == 210 - 30


def test_sins_stats_without_aiding_writes_no_aided_table(tmp_path: Path) -> None:
    scenario = tmp_path / "free.toml"
    d = at_rest(duration_s=2.0)
    sins.Scenario.from_dict(d).to_toml(scenario)
    proc = run_module("stats", scenario, "--out", tmp_path / "out", "--no-plot")
    assert proc.returncode == 0, proc.stderr
    assert not (tmp_path / "out" / "aided.csv").exists()
    assert "aided (true / filter" not in proc.stdout


def test_plot_aided_draws_the_statistics_at_every_row_and_at_one(double: Any, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    from sins import plots

    fig = plots.plot_aided(double, title="double integrator")
    assert len([ax for ax in fig.axes if ax.get_visible()]) == 9
    assert fig.axes[0].get_yscale() == "log"
    plots.save_aided(tmp_path / "aided.png", double)
    assert (tmp_path / "aided.png").read_bytes()[:8] == PNG_MAGIC
    one = sins.statistics(at_rest(duration_s=10.0, aiding=[position_fixes()]), at="end")
    plots.save_aided(tmp_path / "one.png", one)
    with pytest.raises(ValueError, match="aiding"):
        plots.plot_aided(sins.statistics(at_rest(duration_s=2.0)))
