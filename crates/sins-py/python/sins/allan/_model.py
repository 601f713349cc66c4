"""The Allan variance of each process of the noise model, and of their sum."""

from __future__ import annotations

import math
from typing import Any

import numpy as np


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


def process_avars(tau: np.ndarray, p: np.ndarray) -> np.ndarray:
    """(3, K): the Allan variance of white, Gauss-Markov and random walk for p = (N, s, T, K)."""
    return np.stack([p[0] ** 2 / tau, gauss_markov_avar(tau, p[1], p[2]), p[3] ** 2 * tau / 3.0])
