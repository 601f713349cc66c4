"""The result of an Allan analysis: the measured deviation with its confidence, the fitted noise
with its standard errors and bounds, as ``allan.csv``, the scenario's ``[uncertainty.*]`` tables
and a printed table."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from sins.allan._model import process_avars
from sins.allan._units import (
    RAD_PER_S_PER_DEG_H,
    RAD_PER_S_RT_S_PER_DEG_H_RT_H,
    RAD_PER_S_RT_S_PER_DEG_RT_H,
    SI_PER_PER_RT_H,
)

#: The six axes, in the order of the columns of :attr:`AllanResult.adev`.
AXES = ("ax", "ay", "az", "wx", "wy", "wz")
#: The SI unit of each axis's deviation.
AXIS_UNITS = ("m_s2", "m_s2", "m_s2", "rad_s", "rad_s", "rad_s")
#: The processes of the fit, in the order of :attr:`AllanResult.stderr`'s last axis (gm: s, T).
PROCESSES = ("white", "gauss_markov", "random_walk")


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
            out[:, :, a] = np.sqrt(process_avars(self.tau_s, p))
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
