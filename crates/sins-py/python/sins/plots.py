"""PNG figures of a run, like the article's Fig. 3-9 (Ardashov et al. 2018).

matplotlib is optional: this module imports it only when a figure is made, and then draws on the
Agg (file-only) canvas through the object-oriented ``Figure`` API, so it never touches pyplot's
global state or an interactive backend and is safe to call from scripts, tests and threads.

``save_all(out_dir, results)`` writes, for one result or a mapping ``{"linear": r, "nonlinear": r}``
(the first is drawn solid; a nonlinear result beside a linear one is overlaid dashed, dotted for the
angle errors where dashed already marks ``phi``):

============================  =============================================================
``inputs.png``                body-frame apparent acceleration W(t) and angular rate omega(t)
                              (the article's Fig. 3 and 4)
``trajectory.png``            the nominal trajectory in the XY and XZ planes of the inertial
                              frame, km (Fig. 5 and 6)
``position_errors.png``       dx, dy, dz (Fig. 7)
``velocity_errors.png``       dvx, dvy, dvz (Fig. 8)
``attitude_errors.png``       dpsi, dtheta, dgamma of eq. (9), deg, and the small rotation phi,
                              deg, dashed (Fig. 9)
============================  =============================================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

DPI = 120
DEG = 180.0 / math.pi
#: One colour per axis / angle, the same in every figure.
COLORS = ("tab:blue", "tab:orange", "tab:green")
#: The components of phi (inertial axes), distinct from the angles' colours.
PHI_COLORS = ("tab:red", "tab:purple", "tab:brown")
METHOD_LABELS = {"linear": "linear model (8)", "nonlinear": "exact (nonlinear)"}
ARTICLE = "Ardashov et al. 2018"


class PlotsUnavailable(RuntimeError):
    """matplotlib is not installed."""


def require_matplotlib() -> None:
    """Raises :class:`PlotsUnavailable` with an install hint when matplotlib cannot be imported."""
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
    except ImportError as e:
        raise PlotsUnavailable(
            f"--plots needs matplotlib, which cannot be imported ({e}); install it with "
            "`python -m pip install matplotlib`, or run without --plots"
        ) from None


def _new_figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (8.0, 4.8)) -> tuple[Figure, Any]:
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI, layout="tight")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Saves ``fig`` as a PNG at :data:`DPI` and releases it."""
    path = Path(path)
    fig.savefig(path, dpi=DPI, format="png")
    fig.clear()
    return path


def _normalise(results: Any) -> dict[str, Any]:
    if isinstance(results, Mapping):
        if not results:
            raise ValueError("no results to plot")
        return dict(results)
    return {"linear": results}


def _styled(results: Mapping[str, Any]) -> list[tuple[str, Any, str]]:
    """(label, result, line style): the first result solid, the others dashed."""
    out = []
    for i, (method, result) in enumerate(results.items()):
        out.append((METHOD_LABELS.get(method, method), result, "-" if i == 0 else "--"))
    return out


def _style_legend(ax: Axes, entries: Sequence[tuple[str, Any, float]], ncol: int = 1) -> None:
    """A legend of the components (the lines already labelled) followed by one black proxy line
    per line style, so that each method or quantity is named once, not on every component."""
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    for label, style, width in entries:
        handles.append(Line2D([], [], color="k", linestyle=style, lw=width))
        labels.append(label)
    ax.legend(handles, labels, fontsize=8, loc="best", ncol=ncol)


def _finish(ax: Axes, xlabel: str, ylabel: str, title: str) -> None:
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.axhline(0.0, color="0.5", lw=0.6, zorder=0)
    ax.legend(fontsize=8, loc="best")


def _suptitle(fig: Figure, title: str) -> None:
    if title:
        fig.suptitle(title, fontsize=11)


def plot_inputs(result: Any, title: str = "") -> Figure:
    """Fig. 3 and 4: the nominal body-frame inputs W(t), m/s^2, and omega(t), deg/s."""
    fig, axes = _new_figure(1, 2, (11.0, 4.4))
    t = np.asarray(result.t)
    accel, rate = np.asarray(result.accel), np.asarray(result.rate)
    for c, name in enumerate("xyz"):
        axes[0, 0].plot(t, accel[:, c], color=COLORS[c], label=f"$W_{name}$")
        axes[0, 1].plot(t, rate[:, c] * DEG, color=COLORS[c], label=rf"$\omega_{name}$")
    _finish(axes[0, 0], "t, s", "apparent acceleration W, m/s$^2$", "Body-frame apparent acceleration (cf. Fig. 3)")
    _finish(axes[0, 1], "t, s", r"angular rate $\omega$, deg/s", "Body-frame absolute angular rate (cf. Fig. 4)")
    _suptitle(fig, title)
    return fig


def plot_trajectory(result: Any, title: str = "") -> Figure:
    """Fig. 5 and 6: the nominal trajectory in the XY and XZ planes of the inertial frame, km."""
    fig, axes = _new_figure(1, 2, (11.0, 4.4))
    r = np.asarray(result.r) / 1000.0
    for ax, c, name, caption in ((axes[0, 0], 1, "Y", "Fig. 5"), (axes[0, 1], 2, "Z", "Fig. 6")):
        ax.plot(r[:, 0], r[:, c], color="tab:blue", label="nominal trajectory")
        ax.plot(r[:1, 0], r[:1, c], "o", color="tab:green", label="start")
        ax.plot(r[-1:, 0], r[-1:, c], "s", color="tab:red", label=f"end ({r[-1, 0]:.3g}, {r[-1, c]:.3g}) km")
        _finish(ax, "X, km", f"{name}, km", f"Trajectory in the X{name} plane, inertial frame (cf. {caption})")
    _suptitle(fig, title)
    return fig


def _plot_triad(
    results: Mapping[str, Any],
    attribute: str,
    names: tuple[str, str, str],
    scale: float,
    ylabel: str,
    caption: str,
    title: str,
) -> Figure:
    fig, axes = _new_figure(1, 1, (8.0, 4.8))
    ax = axes[0, 0]
    styled = _styled(results)
    for i, (_, result, style) in enumerate(styled):
        t, y = np.asarray(result.t), np.asarray(getattr(result, attribute)) * scale
        for c in range(3):
            ax.plot(t, y[:, c], style, color=COLORS[c], label=names[c] if i == 0 else None)
    _finish(ax, "t, s", ylabel, caption if len(styled) > 1 else f"{caption}, {styled[0][0]}")
    if len(styled) > 1:
        _style_legend(ax, [(label, style, 1.5) for label, _, style in styled])
    _suptitle(fig, title)
    return fig


def plot_position_errors(results: Any, title: str = "") -> Figure:
    """Fig. 7: position errors dx, dy, dz, m."""
    return _plot_triad(
        _normalise(results), "dr", (r"$\delta x$", r"$\delta y$", r"$\delta z$"), 1.0, "position error, m",
        "Position errors, inertial frame (cf. Fig. 7)", title,
    )


def plot_velocity_errors(results: Any, title: str = "") -> Figure:
    """Fig. 8: velocity errors dvx, dvy, dvz, m/s."""
    return _plot_triad(
        _normalise(results), "dv", (r"$\delta V_x$", r"$\delta V_y$", r"$\delta V_z$"), 1.0, "velocity error, m/s",
        "Velocity errors, inertial frame (cf. Fig. 8)", title,
    )


def plot_attitude_errors(results: Any, title: str = "") -> Figure:
    """Fig. 9: attitude errors dpsi, dtheta, dgamma of eq. (9) (solid), and the small rotation phi
    with A + dA ~ (I + skew(phi)) A (dashed, its own colours: phi is about the inertial axes, not
    about the axes of the angles), deg; a second (nonlinear) result's angle errors dotted."""
    results = _normalise(results)
    fig, axes = _new_figure(1, 1, (9.0, 4.8))
    ax = axes[0, 0]
    angle_names = (r"$\delta\psi$ (yaw)", r"$\delta\vartheta$ (pitch)", r"$\delta\gamma$ (roll)")
    phi_names = (r"$\phi_x$", r"$\phi_y$", r"$\phi_z$")
    items = list(results.items())
    labels = [METHOD_LABELS.get(m, m) for m, _ in items]
    for i, (_, result) in enumerate(items):
        t = np.asarray(result.t)
        dangles, phi = np.asarray(result.dangles) * DEG, np.asarray(result.phi) * DEG
        if i == 0:  # the angles first, then phi: one legend column each
            for c in range(3):
                ax.plot(t, dangles[:, c], "-", color=COLORS[c], label=angle_names[c])
            for c in range(3):
                ax.plot(t, phi[:, c], "--", color=PHI_COLORS[c], lw=1.2, label=phi_names[c])
        else:
            for c in range(3):
                ax.plot(t, dangles[:, c], ":", color=COLORS[c], lw=2.2)
    caption = "Attitude errors (cf. Fig. 9)"
    entries = [(f"eq. (9), {labels[0]}", "-", 1.5), (f"$\\phi$, {labels[0]}", "--", 1.2)]
    if len(items) > 1:
        entries += [(f"eq. (9), {label}", ":", 2.2) for label in labels[1:]]
    _finish(ax, "t, s", "attitude error, deg", caption)
    _style_legend(ax, entries, ncol=3)
    _suptitle(fig, title)
    return fig


#: The files of :func:`save_all`, in order, with the function that draws each.
FIGURES = (
    ("inputs.png", "inputs"),
    ("trajectory.png", "trajectory"),
    ("position_errors.png", "position"),
    ("velocity_errors.png", "velocity"),
    ("attitude_errors.png", "attitude"),
)


def save_all(out_dir: str | Path, results: Any, title: str = "") -> list[Path]:
    """Writes the five figures into ``out_dir`` and returns their paths. ``results`` is one result
    or a mapping from method name to result (the nominal inputs and trajectory come from the
    first)."""
    results = _normalise(results)
    first = next(iter(results.values()))
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers = {
        "inputs": lambda: plot_inputs(first, title),
        "trajectory": lambda: plot_trajectory(first, title),
        "position": lambda: plot_position_errors(results, title),
        "velocity": lambda: plot_velocity_errors(results, title),
        "attitude": lambda: plot_attitude_errors(results, title),
    }
    return [save_figure(makers[key](), out / name) for name, key in FIGURES]
