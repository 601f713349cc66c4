"""The numpy baseline of `sins.run_batch`: what a user would write in numpy, vectorised over N runs.

Two functions, each integrating N runs of one scenario's flight at once with the classic RK4 of
docs/METHOD.md section 4 (the step of `step_s`, a shorter last step, a step split at a segment
boundary, the inputs at `t`, `t + h/2`, `t + h`), the N rows of sensor errors `params` ((N, 24),
SI, the order of `sins.PARAMETER_NAMES`) against the scenario's own initial state and errors:

- `linear_batch`: the error model (8), the errors `dV`, `dR` (N, 3) and `dA` (N, 3, 3) of the N
  runs, with the nominal position, velocity and DCM integrated alongside once (shared by the runs);
- `exact_batch`: the exact error, the SINS's navigation equations (7) driven by the measured inputs
  `W + b_a + M_a W`, `omega + b_g + M_g omega` for the N runs, minus the true solution (once).

Both return the final `dR`, `dV`, (N, 3) each; with `history=True`, also at every output time
(`output_every`), as `(t (T,), dR (N, T, 3), dV (N, T, 3))`. The sensor model is section 3:
`M = (I + K)(I + N) - I`, `N = [[0, phi1, -phi2], [-phi3, 0, phi4], [phi5, -phi6, 0]]`.

The flight is read from `scenario.to_dict()`: segments (piecewise-constant inputs) or inline arrays
(linearly interpolated). A flight CSV is not read here, nor J2 gravity (point mass only).

This is a baseline for the benchmark (python/bench_python.py) and is checked against
`sins.run_batch` by tests/python/test_numpy_baseline.py; it does none of the checks a `sins` run does
(finiteness, distance to the Earth's centre, attitude drift, warnings).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

import sins

Array = NDArray[np.float64]

DEG = math.pi / 180.0  # the crate's DEG and DEG_PER_S (crates/sins-core/src/units.rs)

#: skew(e_k) for the unit vectors e_k: skew(w) = sum_k w_k E[k], skew(w) x = w x x.
E = np.zeros((3, 3, 3))
E[0, 2, 1], E[0, 1, 2] = 1.0, -1.0
E[1, 0, 2], E[1, 2, 0] = 1.0, -1.0
E[2, 1, 0], E[2, 0, 1] = 1.0, -1.0


def dcm_from_angles(psi: float, theta: float, gamma: float) -> Array:
    """Eq. (2): A = R_Y(psi) R_Z(theta) R_X(gamma), body to inertial."""
    sp, cp = math.sin(psi), math.cos(psi)
    st, ct = math.sin(theta), math.cos(theta)
    sg, cg = math.sin(gamma), math.cos(gamma)
    return np.array(
        [
            [ct * cp, sg * sp - cg * cp * st, sg * cp * st + cg * sp],
            [st, cg * ct, -sg * ct],
            [-ct * sp, cg * sp * st + sg * cp, cg * cp - sg * sp * st],
        ]
    )


def rotation_exp(phi: Array) -> Array:
    """exp(skew(phi)) by Rodrigues' formula."""
    angle = float(np.linalg.norm(phi))
    s = np.einsum("k,kij->ij", phi, E)
    if angle == 0.0:
        return np.eye(3)
    return np.eye(3) + math.sin(angle) / angle * s + (1.0 - math.cos(angle)) / angle**2 * (s @ s)


def skew_stack(w: Array) -> Array:
    """skew(w) for each row of w (N, 3): (N, 3, 3)."""
    s = np.zeros((w.shape[0], 3, 3))
    s[:, 0, 1], s[:, 0, 2] = -w[:, 2], w[:, 1]
    s[:, 1, 0], s[:, 1, 2] = w[:, 2], -w[:, 0]
    s[:, 2, 0], s[:, 2, 1] = -w[:, 1], w[:, 0]
    return s


def sensor_matrices(params: Array) -> tuple[Array, Array, Array, Array]:
    """`b_a` (N, 3), `M_a` (N, 3, 3), `b_g`, `M_g` from the parameter rows (N, 24)."""
    params = np.asarray(params, dtype=np.float64)
    if params.ndim != 2 or params.shape[1] != 24:
        raise ValueError(f"params must be (N, 24), not {params.shape}")
    out = []
    for p in (params[:, :12], params[:, 12:]):
        phi = p[:, 6:12]
        n_mat = np.zeros((p.shape[0], 3, 3))
        n_mat[:, 0, 1], n_mat[:, 0, 2] = phi[:, 0], -phi[:, 1]
        n_mat[:, 1, 0], n_mat[:, 1, 2] = -phi[:, 2], phi[:, 3]
        n_mat[:, 2, 0], n_mat[:, 2, 1] = phi[:, 4], -phi[:, 5]
        # (I + K)(I + N) - I: row i of I + N scaled by 1 + k_i.
        m = (1.0 + p[:, 3:6])[:, :, None] * (np.eye(3) + n_mat) - np.eye(3)
        out += [p[:, 0:3].copy(), m]
    return out[0], out[1], out[2], out[3]


class Setup:
    """What both functions read from the scenario: the RK4 schedule and the initial states.

    `h` (S,) are the RK4 steps in order (a grid step split at a segment boundary gives two);
    `accel`, `rate` (S, 3, 3) the true inputs at the start, middle and end of each; `output` (S,)
    marks the steps that end at an output time, `t_out` (T,) the output times (with the start).
    """

    def __init__(self, scenario: sins.Scenario) -> None:
        d: dict[str, Any] = scenario.to_dict()
        step, duration = float(d["step_s"]), float(d["duration_s"])
        every = int(d.get("output_every") or 1)
        gravity = d.get("gravity") or {}
        if gravity.get("model", "point_mass") != "point_mass":
            # A baseline of the point mass only: computing a J2 scenario without J2 would be wrong.
            model = gravity["model"]
            raise NotImplementedError(f"numpy_batch has point-mass gravity only, not gravity.model = {model!r}")
        self.mu = float(gravity.get("mu_m3_s2", 3.986e14))
        self.center = np.array(gravity.get("earth_center_m", [0.0, -6_371_000.0, 0.0]), dtype=np.float64)

        initial = d.get("initial") or {}
        self.r0 = np.array(initial.get("position_m", [0.0] * 3), dtype=np.float64)
        self.v0 = np.array(initial.get("velocity_m_s", [0.0] * 3), dtype=np.float64)
        if initial.get("dcm") is not None:
            self.a0 = np.array(initial["dcm"], dtype=np.float64)
            a = self.a0
            angles = np.array(
                [math.atan2(-a[2, 0], a[0, 0]), math.asin(min(1.0, max(-1.0, a[1, 0]))), math.atan2(-a[1, 2], a[1, 1])]
            )
        else:
            angles = np.array(initial.get("attitude_deg") or [0.0] * 3, dtype=np.float64) * DEG
            self.a0 = dcm_from_angles(*angles)
        errors = d.get("initial_errors") or {}
        self.dr0 = np.array(errors.get("position_m", [0.0] * 3), dtype=np.float64)
        self.dv0 = np.array(errors.get("velocity_m_s", [0.0] * 3), dtype=np.float64)
        if errors.get("rotation_rad") is not None:
            a0_sins = rotation_exp(np.array(errors["rotation_rad"], dtype=np.float64)) @ self.a0
        else:
            dangles = np.array(errors.get("attitude_deg") or [0.0] * 3, dtype=np.float64) * DEG
            a0_sins = self.a0 + (dcm_from_angles(*(angles + dangles)) - dcm_from_angles(*angles))
        self.da0 = a0_sins - self.a0

        flight = d["flight"]
        if flight.get("segment") is not None:
            ends, inputs, end = [], [], 0.0
            for s in flight["segment"]:
                end += float(s["duration_s"])
                ends.append(end)
                rate = s.get("rate_rad_s")
                rate = (
                    np.array(rate, dtype=np.float64)
                    if rate is not None
                    else np.array(s.get("rate_deg_s") or [0.0] * 3, dtype=np.float64) * DEG
                )
                inputs.append((np.array(s["accel_m_s2"], dtype=np.float64), rate))
            start = 0.0
            self._ends, self._inputs, self._table = ends, inputs, None
        elif flight.get("t_s") is not None:
            samples = np.asarray(flight["t_s"], dtype=np.float64)
            rate = flight.get("rate_rad_s")
            rate = (
                np.asarray(rate, dtype=np.float64)
                if rate is not None
                else np.asarray(flight["rate_deg_s"], dtype=np.float64) * DEG
            )
            self._table = (samples, np.asarray(flight["accel_m_s2"], dtype=np.float64), rate)
            self._ends, self._inputs = [], []
            start = float(samples[0])
        else:
            raise NotImplementedError("numpy_batch reads segments or inline flight arrays, not a flight CSV")

        # The grid of Problem::validate: a whole number of steps to rounding, else a shorter last one.
        ratio = duration / step
        steps = max(1, round(ratio) if abs(ratio - round(ratio)) <= 1e-9 * ratio else math.ceil(ratio))
        last = duration - (steps - 1) * step

        # The loop of problem.rs `integrate`: split a grid step at a boundary strictly inside it.
        h: list[float] = []
        starts: list[float] = []
        output: list[bool] = []
        t_out = [start]
        cursor = 0
        for k in range(steps):
            t0 = start + k * step
            hk = last if k + 1 == steps else step
            end = t0 + hk
            from_s = t0
            while True:
                boundary, cursor = self._boundary_within(cursor, from_s, end)
                if boundary is None:
                    break
                h.append(boundary - from_s)
                starts.append(from_s)
                output.append(False)
                from_s = boundary
                hk = end - from_s
            h.append(hk)
            starts.append(from_s)
            is_output = (k + 1) % every == 0 or k + 1 == steps
            output.append(is_output)
            if is_output:
                t_out.append(end)
        self.h = np.array(h)
        self.output = np.array(output)
        self.t_out = np.array(t_out)
        accel = np.empty((len(h), 3, 3))
        rate_s = np.empty((len(h), 3, 3))
        for i, (t0, hi) in enumerate(zip(starts, h)):
            for j, (t, left) in enumerate(((t0, False), (t0 + 0.5 * hi, False), (t0 + hi, True))):
                accel[i, j], rate_s[i, j] = self._inputs_at(t, left)
        self.accel, self.rate = accel, rate_s

    def _boundary_within(self, cursor: int, from_s: float, to_s: float) -> tuple[float | None, int]:
        """flight.rs `Segments::boundary_within`: the first boundary strictly inside (from, to)."""
        inner = len(self._ends) - 1
        i = cursor
        while i < inner and self._ends[i] <= from_s + 1e-9 * max(abs(from_s), 1.0):
            i += 1
        inside = i < inner and self._ends[i] < to_s - 1e-9 * max(abs(to_s), 1.0)
        return (self._ends[i] if inside else None), i

    def _inputs_at(self, t: float, left: bool) -> tuple[Array, Array]:
        """The true (W, omega) at t: a time on a segment boundary belongs to the segment before it
        at the end of a step (`left`), to the one after it otherwise (flight.rs `Segments::at`)."""
        if self._table is not None:
            ts, accel, rate = self._table
            i = int(np.clip(np.searchsorted(ts, t, side="right") - 1, 0, len(ts) - 1))
            if i == len(ts) - 1:
                return accel[i], rate[i]
            f = (t - ts[i]) / (ts[i + 1] - ts[i])
            return accel[i] + f * (accel[i + 1] - accel[i]), rate[i] + f * (rate[i + 1] - rate[i])
        tolerance = 1e-9 * max(abs(t), 1.0)
        i = 0
        while i < len(self._ends) - 1 and (t > self._ends[i] + tolerance if left else t >= self._ends[i] - tolerance):
            i += 1
        return self._inputs[i]


def _gravity(setup: Setup, r: Array) -> tuple[Array, Array]:
    """g(R) (3,) and its gradient G (3, 3) at one position (sections 2 and 4)."""
    if setup.mu == 0.0:
        return np.zeros(3), np.zeros((3, 3))
    rho = r - setup.center
    r2 = rho @ rho
    mu_r3 = setup.mu / (r2 * math.sqrt(r2))
    return -mu_r3 * rho, (3.0 * mu_r3 / r2) * np.outer(rho, rho) - mu_r3 * np.eye(3)


def _nominal_derivative(setup: Setup, x: Array, w: Array, omega: Array) -> tuple[Array, Array]:
    """Eq. (7) for one state x = [V, R, A (row-major)] (15,), and G at its R."""
    a = x[6:].reshape(3, 3)
    g, grad = _gravity(setup, x[3:6])
    return np.concatenate((a @ w + g, x[0:3], (a @ np.einsum("k,kij->ij", omega, E)).ravel())), grad


def _columns(params: Array) -> Array:
    """The runs' sensor errors as columns Q (24, N): b_a, M_a (row-major), b_g, M_g."""
    b_a, m_a, b_g, m_g = sensor_matrices(params)
    n = b_a.shape[0]
    return np.ascontiguousarray(np.concatenate((b_a, m_a.reshape(n, 9), b_g, m_g.reshape(n, 9)), axis=1).T)


def _error_map(w: Array, omega: Array) -> Array:
    """P (6, 24) with P @ Q = [dW; d omega] (6, N), the sensor errors b + M x at the inputs w, omega."""
    p = np.zeros((6, 24))
    p[0:3, 0:3] = p[3:6, 12:15] = np.eye(3)
    for i in range(3):  # (M x)_i = sum_j M_ij x_j
        p[i, 3 + 3 * i : 6 + 3 * i] = w
        p[3 + i, 15 + 3 * i : 18 + 3 * i] = omega
    return p


def _rk4(x: Array, h: float, f: Any) -> Array:
    """One classic RK4 step of x' = f(x, stage), stages 0..3 at t, t + h/2, t + h/2, t + h."""
    k1 = f(x, 0)
    k2 = f(x + 0.5 * h * k1, 1)
    k3 = f(x + 0.5 * h * k2, 2)
    k4 = f(x + h * k3, 3)
    return x + h / 6.0 * k1 + h / 3.0 * k2 + h / 3.0 * k3 + h / 6.0 * k4


#: The input time (0: start, 1: middle, 2: end of the step) of each RK4 stage.
STAGE_TIME = (0, 1, 1, 2)


def linear_batch(scenario: sins.Scenario, params: Array, *, history: bool = False) -> Any:
    """The linear error model (8) for N runs by RK4: the final dR, dV (N, 3) (see the module).

    The N error states are the columns of Y (15, N) = [dV; dR; dA (row-major)]. Model (8) is
    linear in them and in the sensor errors Q (24, N), so each RK4 stage is two matrix products,
    Y' = L Y + C Q, with L (15, 15) and C (15, 24) built from the shared nominal state of that stage
    (A, G) and the inputs (W, omega).
    """
    setup = Setup(scenario)
    q = _columns(params)
    n = q.shape[1]
    y = np.empty((15, n))
    y[0:3], y[3:6], y[6:] = setup.dv0[:, None], setup.dr0[:, None], setup.da0.reshape(9, 1)
    nominal = np.concatenate((setup.v0, setup.r0, setup.a0.ravel()))
    eye = np.eye(3)
    dr_out, dv_out = ([y[3:6].T.copy()], [y[0:3].T.copy()]) if history else ([], [])
    for i, h in enumerate(setup.h):
        w3, om3 = setup.accel[i], setup.rate[i]
        # The nominal's four stages first (shared by every run): their A and G enter L and C.
        stages: list[tuple[Array, Array]] = []
        k: list[Array] = []
        for s in range(4):
            x = nominal if s == 0 else nominal + (h if s == 3 else 0.5 * h) * k[-1]
            dx, grad = _nominal_derivative(setup, x, w3[STAGE_TIME[s]], om3[STAGE_TIME[s]])
            stages.append((x[6:].reshape(3, 3), grad))
            k.append(dx)
        nominal = nominal + h / 6.0 * k[0] + h / 3.0 * k[1] + h / 3.0 * k[2] + h / 6.0 * k[3]
        operators = []
        for s, (a, grad) in enumerate(stages):
            w, omega = w3[STAGE_TIME[s]], om3[STAGE_TIME[s]]
            lin = np.zeros((15, 15))
            lin[0:3, 3:6] = grad  # G dR
            lin[3:6, 0:3] = eye  # d(dR)/dt = dV
            skew_t = np.einsum("k,kij->ji", omega, E)
            for r in range(3):
                lin[r, 6 + 3 * r : 9 + 3 * r] = w  # dA W: row r of dA times W
                lin[6 + 3 * r : 9 + 3 * r, 6 + 3 * r : 9 + 3 * r] = skew_t  # dA skew(omega), row r of dA
            forcing = np.zeros((15, 6))
            forcing[0:3, 0:3] = a  # A dW
            forcing[6:15, 3:6] = (a @ E).reshape(3, 9).T  # A skew(d omega) = sum_k d omega_k A E_k
            operators.append((lin, forcing @ _error_map(w, omega)))
        y = _rk4(y, h, lambda z, s: operators[s][0] @ z + operators[s][1] @ q)  # noqa: B023
        if history and setup.output[i]:
            dr_out.append(y[3:6].T.copy())
            dv_out.append(y[0:3].T.copy())
    if history:
        return setup.t_out, np.stack(dr_out, axis=1), np.stack(dv_out, axis=1)
    return y[3:6].T.copy(), y[0:3].T.copy()


def exact_batch(scenario: sins.Scenario, params: Array, *, history: bool = False) -> Any:
    """The exact error for N runs: the SINS's navigation equations with the measured inputs minus
    the true solution, by the same RK4: the final dR, dV (N, 3) (see the module).

    The N SINS states are the columns of X (15, N) = [V; R; A (row-major)]; the true solution is
    integrated once.
    """
    setup = Setup(scenario)
    q = _columns(params)
    n = q.shape[1]
    x = np.empty((15, n))
    x[0:3] = (setup.v0 + setup.dv0)[:, None]
    x[3:6] = (setup.r0 + setup.dr0)[:, None]
    x[6:] = (setup.a0 + setup.da0).reshape(9, 1)
    truth = np.concatenate((setup.v0, setup.r0, setup.a0.ravel()))
    dr_out = [(x[3:6].T - truth[3:6])] if history else []
    dv_out = [(x[0:3].T - truth[0:3])] if history else []
    center = setup.center[:, None]

    def derivative(y: Array, measured: Array) -> Array:
        """Eq. (7) for every column, with the measured W', omega' (6, N)."""
        out = np.empty_like(y)
        a = y[6:].reshape(3, 3, n)
        w, om = measured[0:3], measured[3:6]
        out[0:3] = np.einsum("ijn,jn->in", a, w)  # A W'
        if setup.mu != 0.0:
            rho = y[3:6] - center
            r2 = np.einsum("in,in->n", rho, rho)
            out[0:3] -= setup.mu / (r2 * np.sqrt(r2)) * rho  # + g(R)
        out[3:6] = y[0:3]
        # A skew(omega'), column by column as crates/sins-core/src/attitude.rs mul_skew
        da = out[6:].reshape(3, 3, n)
        c0, c1, c2 = a[:, 0], a[:, 1], a[:, 2]
        da[:, 0] = c1 * om[2] - c2 * om[1]
        da[:, 1] = c2 * om[0] - c0 * om[2]
        da[:, 2] = c0 * om[1] - c1 * om[0]
        return out

    for i, h in enumerate(setup.h):
        w3, om3 = setup.accel[i], setup.rate[i]
        # The measured inputs at the step's three times: x + b + M x for every run.
        measured = [np.concatenate((w3[j], om3[j]))[:, None] + _error_map(w3[j], om3[j]) @ q for j in range(3)]
        k: list[Array] = []
        for s in range(4):
            xt = truth if s == 0 else truth + (h if s == 3 else 0.5 * h) * k[-1]
            k.append(_nominal_derivative(setup, xt, w3[STAGE_TIME[s]], om3[STAGE_TIME[s]])[0])
        truth = truth + h / 6.0 * k[0] + h / 3.0 * k[1] + h / 3.0 * k[2] + h / 6.0 * k[3]
        x = _rk4(x, h, lambda z, s: derivative(z, measured[STAGE_TIME[s]]))  # noqa: B023
        if history and setup.output[i]:
            dr_out.append(x[3:6].T - truth[3:6])
            dv_out.append(x[0:3].T - truth[0:3])
    if history:
        return setup.t_out, np.stack(dr_out, axis=1), np.stack(dv_out, axis=1)
    return x[3:6].T - truth[3:6], x[0:3].T - truth[0:3]
