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
``earth_errors.png``          for a run from a ``[launch]`` site: the position errors in the
                              Earth-fixed launch frame (downrange, up, crossrange) and at the
                              vehicle (north, east, up), :func:`plot_earth_errors`
``errors_ned.png``            for a geodetic (aircraft) flight: the errors in the local level,
                              north, east, down position and velocity, roll, pitch, heading,
                              :func:`plot_ned_errors`
============================  =============================================================

and for the error budget and the statistics (``sins budget``, ``sins stats``):

============================  =============================================================
``budget.png``                :func:`plot_budget`: per component, the largest contributions
                              of single sources as ranked signed horizontal bars
``stats.png``                 :func:`plot_statistics`: per component, the +-3 sigma envelope of
                              the covariance with Monte Carlo sample trajectories over it
                              (statistics at one time: error bars side by side)
``stats_earth.png``           :func:`plot_earth_statistics`: with a site, the 3-sigma of the
                              errors on the ground (launch axes, north/east/up at the vehicle,
                              the velocity relative to the Earth) and the horizontal CEP50
``aided.png``                 :func:`plot_aided`: with ``[[aiding]]``, per component the true
                              1-sigma of the aided navigation, the filter's own and the
                              free-inertial one (dashed), log scale, the fixes as ticks at the
                              bottom and the outages shaded
``check.png``                 :func:`plot_check`: achieved / limit per requirement
``batch.png``                 :func:`plot_batch`: histograms of a batch's final errors
``allan.png``                 :func:`plot_allan`: the Allan deviation per axis, log-log, with
                              each fitted process and their sum (``sins allan``)
``study.png``                 :func:`plot_study`: a trade study's cases against the limits
                              (``sins study``; also ``sins.study.plot_study``)
============================  =============================================================

Each ``plot_*`` returns a :class:`matplotlib.figure.Figure`; :func:`save_figure` writes one (to a
temporary file in the same folder, then renamed, so a failed save leaves an earlier PNG intact) and
each ``save_*`` plots and saves. Without matplotlib they raise :class:`PlotsUnavailable`.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from sins import _counts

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


def require_matplotlib(what: str = "--plots", without: str = "run without --plots") -> None:
    """Raises :class:`PlotsUnavailable` with an install hint when matplotlib cannot be imported;
    the message says that ``what`` needs it and how to do ``without``."""
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: F401
    except ImportError as e:
        raise PlotsUnavailable(
            f"{what} needs matplotlib, which cannot be imported ({e}); install it with "
            f"`python -m pip install matplotlib`, or {without}"
        ) from None


def _new_figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (8.0, 4.8)) -> tuple[Figure, Any]:
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, dpi=DPI, layout="tight")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False)
    return fig, axes


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Saves ``fig`` as a PNG at :data:`DPI` and releases it. The PNG goes to a temporary file in
    the same folder, then is renamed onto ``path``: a failed save leaves an earlier file intact."""
    from sins._output import atomic_write

    path = Path(path)
    try:
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
    finally:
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
        _normalise(results),
        "dr",
        (r"$\delta x$", r"$\delta y$", r"$\delta z$"),
        1.0,
        "position error, m",
        "Position errors, inertial frame (cf. Fig. 7)",
        title,
    )


def plot_velocity_errors(results: Any, title: str = "") -> Figure:
    """Fig. 8: velocity errors dvx, dvy, dvz, m/s."""
    return _plot_triad(
        _normalise(results),
        "dv",
        (r"$\delta V_x$", r"$\delta V_y$", r"$\delta V_z$"),
        1.0,
        "velocity error, m/s",
        "Velocity errors, inertial frame (cf. Fig. 8)",
        title,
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
def plot_earth_errors(results: Any, title: str = "") -> Figure:
    """The position errors of a launch-site run on the ground: in the Earth-fixed launch frame
    (dx downrange, dy up, dz crossrange) and in north, east, up at the vehicle's geodetic position,
    m; a second (nonlinear) result dashed."""
    styled = [(label, r, style) for label, r, style in _styled(_normalise(results)) if r.earth is not None]
    if not styled:
        raise ValueError("no result has Earth-fixed errors (the scenario has no [launch] site)")
    fig, axes = _new_figure(1, 2, (11.0, 4.4))
    panels = (
        (("dx", "dy", "dz"), (r"downrange $\delta x$", r"up $\delta y$", r"crossrange $\delta z$"), "Earth-fixed"),
        (("dnorth", "deast", "dup"), ("north", "east", "up"), "local level at the vehicle"),
    )
    for ax, (columns, names, where) in zip(axes[0], panels):
        for i, (_, result, style) in enumerate(styled):
            earth = result.earth
            for c, column in enumerate(columns):
                ax.plot(earth.t, getattr(earth, column), style, color=COLORS[c], label=names[c] if i == 0 else None)
        caption = f"Position errors, {where}"
        _finish(ax, "t, s", "position error, m", caption if len(styled) > 1 else f"{caption}, {styled[0][0]}")
        if len(styled) > 1:
            _style_legend(ax, [(label, style, 1.5) for label, _, style in styled])
    _suptitle(fig, title)
    return fig


def plot_ned_errors(results: Any, title: str = "") -> Figure:
    """The errors of a geodetic (aircraft) flight in the local level (``Result.ned``): position
    north, east, down (m), velocity relative to the Earth (m/s), roll, pitch, heading (deg); a
    second (nonlinear) result dashed."""
    styled = [(label, r, style) for label, r, style in _styled(_normalise(results)) if r.ned is not None]
    if not styled:
        raise ValueError("no result has errors in the local level (the flight is not a geodetic one)")
    fig, axes = _new_figure(1, 3, (15.0, 4.4))
    panels = (
        (("dnorth_m", "deast_m", "ddown_m"), ("north", "east", "down"), "Position errors", "position error, m"),
        (("dvn_m_s", "dve_m_s", "dvd_m_s"), ("north", "east", "down"), "Velocity errors", "velocity error, m/s"),
        (
            ("droll_deg", "dpitch_deg", "dheading_deg"),
            ("roll", "pitch", "heading"),
            "Attitude errors",
            "attitude error, deg",
        ),
    )
    for ax, (columns, names, what, ylabel) in zip(axes[0], panels):
        for i, (_, result, style) in enumerate(styled):
            ned = result.ned
            for c, column in enumerate(columns):
                ax.plot(ned.t, getattr(ned, column), style, color=COLORS[c], label=names[c] if i == 0 else None)
        caption = f"{what}, local level"
        _finish(ax, "t, s", ylabel, caption if len(styled) > 1 else f"{caption}, {styled[0][0]}")
        if len(styled) > 1:
            _style_legend(ax, [(label, style, 1.5) for label, _, style in styled])
    _suptitle(fig, title)
    return fig


FIGURES = (
    ("inputs.png", "inputs"),
    ("trajectory.png", "trajectory"),
    ("position_errors.png", "position"),
    ("velocity_errors.png", "velocity"),
    ("attitude_errors.png", "attitude"),
)
#: The figure a run from a ``[launch]`` site adds.
EARTH_FIGURE = ("earth_errors.png", "earth")
#: The figure a geodetic (aircraft) flight adds.
NED_FIGURE = ("errors_ned.png", "ned")


def save_all(
    out_dir: str | Path,
    results: Any,
    title: str = "",
    save: Callable[[str, Figure], Path] | None = None,
) -> list[Path]:
    """Writes the five figures (six with ``earth_errors.png`` for a launch-site run, seven with
    ``errors_ned.png`` for a geodetic flight) into ``out_dir`` and returns their paths. ``results`` is one result
    or a mapping from method name to result (the nominal inputs and trajectory come from the
    first). ``save(name, figure)``, if given, writes each figure instead of :func:`save_figure`
    (the command line records what it wrote)."""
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
    figures = list(FIGURES)
    if first.earth is not None:
        makers["earth"] = lambda: plot_earth_errors(results, title)
        figures.append(EARTH_FIGURE)
    if first.ned is not None:
        makers["ned"] = lambda: plot_ned_errors(results, title)
        figures.append(NED_FIGURE)
    if save is None:
        return [save_figure(makers[key](), out / name) for name, key in figures]
    return [save(name, makers[key]()) for name, key in figures]


# --------------------------------------------------------------------------------------------
# Error budget and statistics

#: The components drawn by :func:`plot_budget` and :func:`plot_statistics` (a 3 x 3 grid).
ANALYSIS_COMPONENTS = ("dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma")
#: At most this many Monte Carlo sample trajectories are drawn per panel.
MAX_SAMPLE_LINES = 30
#: The SI unit of each component.
COMPONENT_UNITS = {
    "dx": "m",
    "dy": "m",
    "dz": "m",
    "dvx": "m/s",
    "dvy": "m/s",
    "dvz": "m/s",
    "dpsi": "rad",
    "dtheta": "rad",
    "dgamma": "rad",
    "phi_x": "rad",
    "phi_y": "rad",
    "phi_z": "rad",
}
#: The colour of a source's bar by its group's triad.
SOURCE_COLORS = {"accelerometer": "tab:blue", "gyro": "tab:orange", "initial": "tab:green"}
_LABELS = {
    "dx": r"$\delta x$",
    "dy": r"$\delta y$",
    "dz": r"$\delta z$",
    "dvx": r"$\delta V_x$",
    "dvy": r"$\delta V_y$",
    "dvz": r"$\delta V_z$",
    "dpsi": r"$\delta\psi$ (yaw)",
    "dtheta": r"$\delta\vartheta$ (pitch)",
    "dgamma": r"$\delta\gamma$ (roll)",
    "phi_x": r"$\phi_x$",
    "phi_y": r"$\phi_y$",
    "phi_z": r"$\phi_z$",
}


def display_unit(unit: str) -> tuple[str, float]:
    """The unit a component is shown in and the factor from its SI unit: radians as degrees."""
    return ("deg", DEG) if unit == "rad" else (unit, 1.0)


def _grid(count: int) -> tuple[int, int]:
    cols = 3 if count > 4 else count
    return max(1, math.ceil(count / max(cols, 1))), max(cols, 1)


#: Why a number of sources shown below 1 is refused (the words of ``sins budget --top``).
TOP_INVALID = "is invalid: must be >= 1"


def plot_budget(
    budget: Any,
    components: Sequence[str] = ANALYSIS_COMPONENTS,
    top: int = 8,
    title: str = "",
) -> Figure:
    """Per component (a panel each), the ``top`` largest contributions of single sources to the
    error at ``budget.t``, as signed horizontal bars ranked by magnitude (largest at the top),
    coloured by triad (accelerometer, gyro, initial errors), in m, m/s or deg; the panel's title
    gives the total (every source at once) and the sum of all contributions."""
    top = _counts.at_least_one(top, "top", TOP_INVALID)
    rows, cols = _grid(len(components))
    fig, axes = _new_figure(rows, cols, (5.2 * cols, 3.1 * rows))
    from matplotlib.patches import Patch

    names = list(budget.components)

    for i, ax in enumerate(axes.flat):
        if i >= len(components):
            ax.set_visible(False)
            continue
        name = components[i]
        k = names.index(name)
        unit, scale = display_unit(budget.units[k])
        ranked = [(s, v * scale) for s, v in budget.ranked(name) if v != 0.0][:top]
        total, summed = float(budget.total[k]) * scale, float(budget.sum[k]) * scale
        ax.set_title(f"{_LABELS.get(name, name)}: total {total:.4g} {unit}, sum {summed:.4g}", fontsize=9)
        ax.set_xlabel(f"contribution, {unit}", fontsize=8)
        ax.grid(True, axis="x", alpha=0.3)
        ax.axvline(0.0, color="0.3", lw=0.8)
        if not ranked:
            ax.text(0.5, 0.5, "no source contributes", ha="center", va="center", transform=ax.transAxes, fontsize=8)
            ax.set_yticks([])
            continue
        labels = [s for s, _ in ranked][::-1]
        values = np.array([v for _, v in ranked][::-1])
        colors = [SOURCE_COLORS.get(s.split(".")[0], "0.5") for s in labels]
        ax.barh(np.arange(len(values)), values, color=colors, height=0.7)
        ax.set_ylim(len(values) - max(top, len(values)) - 0.5, len(values) - 0.5)  # same bar height in every panel
        ax.set_yticks(np.arange(len(values)), [s.replace("nonorthogonality", "nonorth") for s in labels], fontsize=7)
        ax.tick_params(axis="x", labelsize=7)
        lim = float(np.max(np.abs(values))) * 1.15
        ax.set_xlim(-lim if np.any(values < 0) else -0.02 * lim, lim if np.any(values > 0) else 0.02 * lim)
    handles = [Patch(color=c, label=f"{g} errors") for g, c in SOURCE_COLORS.items()]
    fig.legend(handles=handles, loc="lower center", ncol=3, fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.0))
    suffix = f"at t = {budget.t:.4g} s: each source alone at its present value (linear model (8))"
    _suptitle(fig, f"{title}: error budget {suffix}" if title else f"Error budget {suffix}")
    fig.set_layout_engine("tight", rect=(0.0, 0.04, 1.0, 1.0))
    return fig


def plot_variance_budget(
    budget: Any,
    components: Sequence[str] = ANALYSIS_COMPONENTS,
    top: int = 8,
    title: str = "",
) -> Figure:
    """Per component (a panel each), the ``top`` largest shares of the total variance at
    ``budget.t`` from single independent sources (random constants and noise processes), ranked
    (largest at the top), coloured by triad; the noise processes hatched. The panel's title gives
    the total 1-sigma (m, m/s or deg)."""
    top = _counts.at_least_one(top, "top", TOP_INVALID)
    rows, cols = _grid(len(components))
    fig, axes = _new_figure(rows, cols, (5.2 * cols, 3.1 * rows))
    from matplotlib.patches import Patch

    names = list(budget.components)
    noise_kinds = ("random_walk", "bias_instability")
    for i, ax in enumerate(axes.flat):
        if i >= len(components):
            ax.set_visible(False)
            continue
        name = components[i]
        k = names.index(name)
        unit, scale = display_unit(budget.units[k].removesuffix("^2").strip("()"))
        ranked = budget.ranked(name)[:top]
        sigma = math.sqrt(max(float(budget.total[k]), 0.0)) * scale
        ax.set_title(f"{_LABELS.get(name, name)}: 1-sigma {sigma:.4g} {unit}", fontsize=9)
        ax.set_xlabel("share of the variance, %", fontsize=8)
        ax.grid(True, axis="x", alpha=0.3)
        if not ranked:
            ax.text(0.5, 0.5, "no source contributes", ha="center", va="center", transform=ax.transAxes, fontsize=8)
            ax.set_yticks([])
            continue
        labels = [s for s, _ in ranked][::-1]
        values = 100.0 * np.array([v for _, v in ranked][::-1])
        colors = [SOURCE_COLORS.get(s.split(".")[0], "0.5") for s in labels]
        hatches = ["//" if any(n in s for n in noise_kinds) else "" for s in labels]
        bars = ax.barh(np.arange(len(values)), values, color=colors, height=0.7)
        for bar, hatch in zip(bars, hatches):
            bar.set_hatch(hatch)
        ax.set_ylim(len(values) - max(top, len(values)) - 0.5, len(values) - 0.5)
        ax.set_yticks(np.arange(len(values)), [s.replace("nonorthogonality", "nonorth") for s in labels], fontsize=7)
        ax.tick_params(axis="x", labelsize=7)
        ax.set_xlim(0.0, max(100.0, float(values.max())) * 1.05)
    handles = [Patch(color=c, label=f"{g} errors") for g, c in SOURCE_COLORS.items()]
    handles.append(Patch(facecolor="white", edgecolor="0.3", hatch="//", label="noise processes"))
    fig.legend(handles=handles, loc="lower center", ncol=4, fontsize=8, frameon=False, bbox_to_anchor=(0.5, 0.0))
    suffix = f"at t = {budget.t:.4g} s: each independent source alone (linear model (8))"
    _suptitle(fig, f"{title}: variance budget {suffix}" if title else f"Variance budget {suffix}")
    fig.set_layout_engine("tight", rect=(0.0, 0.04, 1.0, 1.0))
    return fig


def plot_statistics(
    statistics: Any,
    components: Sequence[str] = ANALYSIS_COMPONENTS,
    title: str = "",
) -> Figure:
    """Per component (a panel each), the mean (the linear model at the present values) with the
    +-3 sigma envelope of the covariance shaded, the Monte Carlo sample trajectories over it (grey,
    the exact error's samples orange) and the sample +-3 sigma (dashed; the exact error's
    dotted), in m, m/s or deg."""
    rows, cols = _grid(len(components))
    fig, axes = _new_figure(rows, cols, (5.0 * cols, 3.1 * rows))
    names = list(statistics.components)
    t = np.asarray(statistics.t)
    sigma, mean = np.asarray(statistics.sigma), np.asarray(statistics.mean)
    samples = None if statistics.samples is None else np.asarray(statistics.samples)
    nl_samples = None if statistics.nl_samples is None else np.asarray(statistics.nl_samples)
    for i, ax in enumerate(axes.flat):
        if i >= len(components):
            ax.set_visible(False)
            continue
        name = components[i]
        k = names.index(name)
        unit, scale = display_unit(COMPONENT_UNITS[name])
        m, s = mean[:, k] * scale, sigma[:, k] * scale
        if t.size == 1:  # statistics at one time (at="end" or a time): error bars, not curves
            _one_time_panel(ax, statistics, samples, k, scale, unit, name)
            continue
        ax.fill_between(t, m - 3 * s, m + 3 * s, color="tab:blue", alpha=0.18, lw=0, label=r"$\pm 3\sigma$, covariance")
        if samples is not None:
            for j in range(min(samples.shape[0], MAX_SAMPLE_LINES)):
                label = "linear MC samples" if j == 0 else None
                ax.plot(t, samples[j, :, k] * scale, color="0.4", lw=0.6, alpha=0.7, label=label)
        if nl_samples is not None:  # the same samples (same seed), their exact error dashed over them
            for j in range(min(nl_samples.shape[0], MAX_SAMPLE_LINES)):
                label = "exact error, same samples" if j == 0 else None
                ax.plot(t, nl_samples[j, :, k] * scale, "--", color="tab:orange", lw=0.7, alpha=0.9, label=label)
        ax.plot(t, m, color="tab:blue", lw=1.4, label="mean (present values)")
        for attr_mean, attr_sigma, style, label in (
            ("mc_mean", "mc_sigma", "--", r"$\pm 3\sigma$, linear MC"),
            ("nl_mean", "nl_sigma", ":", r"$\pm 3\sigma$, exact-error MC"),
        ):
            mm, ss = getattr(statistics, attr_mean), getattr(statistics, attr_sigma)
            if mm is None or ss is None:
                continue
            mm, ss = np.asarray(mm)[:, k] * scale, np.asarray(ss)[:, k] * scale
            ax.plot(t, mm + 3 * ss, style, color="k", lw=0.9, label=label)
            ax.plot(t, mm - 3 * ss, style, color="k", lw=0.9)
        ax.set_title(f"{_LABELS.get(name, name)}: final $3\\sigma$ = {3 * s[-1]:.4g} {unit}", fontsize=9)
        ax.set_xlabel("t, s", fontsize=8)
        ax.set_ylabel(f"{name}, {unit}", fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
        if i == 0:
            ax.legend(fontsize=6.5, loc="upper left")
    runs = f"{statistics.runs} linear" + (
        f", {statistics.nonlinear_runs} exact-error" if statistics.nonlinear_runs else ""
    )
    what = (
        f"{statistics.distribution} errors, Monte Carlo: {runs} samples (seed {statistics.seed})"
        if statistics.runs or statistics.nonlinear_runs
        else f"{statistics.distribution} errors, covariance only"
    )
    _suptitle(fig, f"{title}: {what}" if title else what)
    return fig


def _one_time_panel(ax: Axes, statistics: Any, samples: Any, k: int, scale: float, unit: str, name: str) -> None:
    """One component of statistics at a single time: mean +- 3 sigma of the covariance and of
    each Monte Carlo as error bars side by side, the kept samples as dots."""
    bars = [("covariance", statistics.mean, statistics.sigma, "tab:blue")]
    bars += [("linear MC", statistics.mc_mean, statistics.mc_sigma, "k")]
    bars += [("exact-error MC", statistics.nl_mean, statistics.nl_sigma, "tab:orange")]
    shown = [(label, m, s, c) for label, m, s, c in bars if m is not None and s is not None]
    for x, (label, m, s, color) in enumerate(shown):
        mm, ss = float(np.asarray(m)[0, k]) * scale, float(np.asarray(s)[0, k]) * scale
        ax.errorbar([x], [mm], yerr=[3 * ss], fmt="o", color=color, capsize=4, label=label)
    if samples is not None:
        values = samples[:MAX_SAMPLE_LINES, 0, k] * scale
        ax.plot(np.full(values.shape, 1.25), values, ".", color="0.4", ms=3, label="linear MC samples")
    ax.set_xticks(range(len(shown)), [label for label, *_ in shown], fontsize=7)
    s0 = float(np.asarray(statistics.sigma)[0, k]) * scale
    ax.set_title(
        f"{_LABELS.get(name, name)} at t = {float(np.asarray(statistics.t)[0]):.6g} s: "
        f"$3\\sigma$ = {3 * s0:.4g} {unit}",
        fontsize=9,
    )
    ax.set_ylabel(f"{name}, {unit}", fontsize=8)
    ax.tick_params(labelsize=7)
    ax.grid(True, axis="y", alpha=0.3)


def plot_check(verdict: Any, title: str = "") -> Figure:
    """The requirements verdict: one horizontal bar per requirement, its ratio achieved / limit,
    green where met and red where not, with the limit (ratio 1) as a line."""
    results = list(verdict.results)
    fig, axes = _new_figure(1, 1, (8.0, 1.2 + 0.45 * max(len(results), 1)))
    ax = axes[0, 0]
    names = [str(r["name"]) for r in results][::-1]
    ratios = np.array([float(r["ratio"]) for r in results][::-1])
    colors = ["tab:green" if r["met"] else "tab:red" for r in results][::-1]
    ax.barh(np.arange(len(ratios)), ratios, color=colors, height=0.6)
    ax.axvline(1.0, color="k", lw=1.0, ls="--", label="limit")
    ax.set_yticks(np.arange(len(ratios)), names, fontsize=8)
    ax.set_xlabel("achieved / limit")
    ax.grid(True, axis="x", alpha=0.3)
    met = sum(1 for r in results if r["met"])
    _suptitle(
        fig,
        f"{title}: {met} of {len(results)} requirements met" if title else f"{met} of {len(results)} requirements met",
    )
    return fig


def plot_batch(batch: Any, components: Sequence[str] = ANALYSIS_COMPONENTS, title: str = "") -> Figure:
    """The final errors of a batch (``final_only``), a histogram per component over the rows that
    ran, in m, m/s or deg."""
    rows, cols = _grid(len(components))
    fig, axes = _new_figure(rows, cols, (5.0 * cols, 3.0 * rows))
    ok = np.asarray(batch.ok, dtype=bool)
    finals = np.hstack(
        [np.asarray(a).reshape(len(ok), -1)[:, -3:] for a in (batch.dr, batch.dv, batch.dangles, batch.phi)]
    )
    order = ("dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z")
    for i, ax in enumerate(axes.flat):
        if i >= len(components):
            ax.set_visible(False)
            continue
        name = components[i]
        unit, scale = display_unit(COMPONENT_UNITS[name])
        values = finals[ok, order.index(name)] * scale
        if values.size:
            ax.hist(values, bins=min(50, max(5, values.size // 5)), color="tab:blue", alpha=0.8)
        ax.set_title(f"{_LABELS.get(name, name)} at the end, {unit}", fontsize=9)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    what = f"final errors of {int(ok.sum())} of {len(ok)} rows"
    _suptitle(fig, f"{title}: {what}" if title else what)
    return fig


def save_check(path: str | Path, verdict: Any, title: str = "") -> Path:
    """Writes :func:`plot_check` to ``path``."""
    return save_figure(plot_check(verdict, title=title), path)


def save_batch(path: str | Path, batch: Any, title: str = "") -> Path:
    """Writes :func:`plot_batch` to ``path``."""
    return save_figure(plot_batch(batch, title=title), path)


def save_budget(path: str | Path, budget: Any, title: str = "", top: int = 8) -> Path:
    """Writes :func:`plot_budget` to ``path``."""
    return save_figure(plot_budget(budget, top=top, title=title), path)


def save_statistics(path: str | Path, statistics: Any, title: str = "") -> Path:
    """Writes :func:`plot_statistics` to ``path``."""
    return save_figure(plot_statistics(statistics, title=title), path)


def plot_earth_statistics(statistics: Any, title: str = "") -> Figure:
    """The statistics on the ground of a :class:`sins.Statistics` with a site (its ``earth``): four
    panels of 3 sigma against time, the Earth-fixed launch axes (downrange, up, crossrange), north,
    east and up at the vehicle, the velocity relative to the Earth, and the horizontal CEP50 with
    its DRMS; a Monte Carlo's own 3 sigma dashed (the exact error's dotted). At one time: bars."""
    earth = statistics.earth
    if earth is None:
        raise ValueError("these statistics have no Earth-fixed part: the scenario has no site")
    fig, axes = _new_figure(2, 2, (11.0, 7.0))
    t = np.asarray(earth.t)
    columns = list(earth.columns)
    sigma = np.asarray(earth.sigma)
    panels = (
        ("Earth-fixed launch axes", ("dx", "dy", "dz"), ("downrange", "up", "crossrange"), "m"),
        ("at the vehicle", ("dnorth", "deast", "dup"), ("north", "east", "up"), "m"),
        ("velocity relative to the Earth", ("dvx", "dvy", "dvz"), ("downrange", "up", "crossrange"), "m/s"),
    )
    for ax, (name, keys, labels, unit) in zip(axes.flat, panels):
        for c, (key, label) in enumerate(zip(keys, labels)):
            k = columns.index(key)
            if t.size == 1:
                ax.bar(c, 3 * sigma[0, k], color=COLORS[c], label=label)
                continue
            ax.plot(t, 3 * sigma[:, k], color=COLORS[c], lw=1.3, label=f"{label}, covariance")
            for attr, style in (("mc_sigma", "--"), ("nl_sigma", ":")):
                values = getattr(earth, attr)
                if values is not None:
                    ax.plot(t, 3 * np.asarray(values)[:, k], style, color=COLORS[c], lw=0.9)
        ax.set_title(f"{name}: $3\\sigma$", fontsize=9)
        ax.set_ylabel(f"$3\\sigma$, {unit}", fontsize=8)
        ax.set_xlabel("t, s" if t.size > 1 else "", fontsize=8)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=6.5, loc="upper left")
    ax = axes.flat[3]
    cep, drms = np.asarray(earth.cep50_m), np.asarray(earth.drms_m)
    if t.size == 1:
        ax.bar([0, 1], [cep[0], drms[0]], color=COLORS[:2])
        ax.set_xticks([0, 1], ["CEP50", "DRMS"])
    else:
        ax.plot(t, cep, color="tab:blue", lw=1.4, label="CEP50")
        ax.plot(t, drms, "--", color="tab:gray", lw=1.0, label="DRMS")
        elapsed = t - t[0]
        ax.plot(t, earth.cep_rate_nmi_h * 1852.0 / 3600.0 * elapsed, ":", color="k", lw=0.9, label="CEP rate fit")
        ax.legend(fontsize=6.5, loc="upper left")
        ax.set_xlabel("t, s", fontsize=8)
    ax.set_title(f"horizontal: CEP rate {earth.cep_rate_nmi_h:.3g} nmi/h", fontsize=9)
    ax.set_ylabel("m", fontsize=8)
    ax.grid(True, alpha=0.3)
    what = "errors on the ground"
    _suptitle(fig, f"{title}: {what}" if title else what)
    return fig


def save_earth_statistics(path: str | Path, statistics: Any, title: str = "") -> Path:
    """Writes :func:`plot_earth_statistics` to ``path``."""
    return save_figure(plot_earth_statistics(statistics, title=title), path)


#: The line of each sigma of :func:`plot_aided`: (field, label, colour, style, width).
AIDED_LINES = (
    ("sigma", "true (aided)", "tab:blue", "-", 1.6),
    ("filter_sigma", "filter's own", "tab:green", "-", 1.1),
    ("free_sigma", "free inertial (no aiding)", "0.35", "--", 1.1),
    ("mc_sigma", "filter Monte Carlo", "k", ":", 1.1),
)


def _positive(values: Any) -> Any:
    """``values`` with the zeros (and negatives) as NaN: not drawn on a log scale."""
    out = np.array(values, dtype=float)
    out[~(out > 0.0)] = np.nan
    return out


def plot_aided(statistics: Any, components: Sequence[str] = ANALYSIS_COMPONENTS, title: str = "") -> Figure:
    """The statistics of an aided navigation (a :class:`sins.Statistics` of a scenario with
    ``[[aiding]]``): per component (a panel each) the true 1-sigma (the filter's gain applied to
    every source of the truth), the filter's own formal 1-sigma, the free-inertial 1-sigma of the
    same scenario (dashed) and, with ``runs``, the filter Monte Carlo's sample 1-sigma (dotted), on
    a log scale, in m, m/s or deg; the fixes applied as ticks along the bottom, the outages shaded.
    At one time: bars."""
    if not getattr(statistics, "aided", False):
        raise ValueError("these statistics have no aiding: the scenario has no [[aiding]] fixes")
    rows, cols = _grid(len(components))
    fig, axes = _new_figure(rows, cols, (5.0 * cols, 3.1 * rows))
    names = list(statistics.components)
    t = np.asarray(statistics.t, dtype=float)
    lines = [
        (np.asarray(values, dtype=float), label, color, style, width)
        for field, label, color, style, width in AIDED_LINES
        if (values := getattr(statistics, field)) is not None
    ]
    fixes = np.asarray(statistics.fix_times, dtype=float).reshape(-1)
    outages = np.asarray(statistics.outages, dtype=float).reshape(-1, 2)
    if t.size > 1:  # what falls inside the flight drawn (the x axis stays the flight's)
        fixes = fixes[(fixes >= t[0]) & (fixes <= t[-1])]
        outages = np.clip(outages, t[0], t[-1])
        outages = outages[outages[:, 1] > outages[:, 0]]
    for i, ax in enumerate(axes.flat):
        if i >= len(components):
            ax.set_visible(False)
            continue
        name = components[i]
        k = names.index(name)
        unit, scale = display_unit(COMPONENT_UNITS[name])
        if t.size == 1:
            for x, (values, label, color, _, _) in enumerate(lines):
                ax.bar(x, values[0, k] * scale, color=color, label=label)
            ax.set_xticks(range(len(lines)), [label for _, label, *_ in lines], fontsize=6.5, rotation=15)
            if all(values[0, k] > 0.0 for values, *_ in lines):
                ax.set_yscale("log")  # the free-inertial bar is often orders of magnitude taller
                ax.set_ylim(bottom=0.2 * min(float(values[0, k]) for values, *_ in lines) * scale)
        else:
            for j, (a, b) in enumerate(outages):
                ax.axvspan(a, b, color="tab:red", alpha=0.12, lw=0, label="outage" if j == 0 else None)
            for values, label, color, style, width in lines:
                ax.plot(t, _positive(values[:, k] * scale), style, color=color, lw=width, label=label)
            if fixes.size:  # a rug along the bottom, in axes coordinates: not a line per fix
                ax.plot(
                    fixes,
                    np.zeros_like(fixes),
                    "|",
                    color="k",
                    ms=5,
                    alpha=0.5,
                    transform=ax.get_xaxis_transform(),
                    label="fixes",
                )
            if np.any(np.isfinite(_positive(lines[0][0][:, k]))):
                ax.set_yscale("log")
            ax.set_xlabel("t, s", fontsize=8)
        true_end = lines[0][0][-1, k] * scale
        own = statistics.filter_sigma
        own_end = None if own is None else float(np.asarray(own)[-1, k]) * scale
        caption = f"{_LABELS.get(name, name)}: $\\sigma$ = {true_end:.3g} {unit}"
        if own_end is not None:
            caption += f" (filter {own_end:.3g})"
        ax.set_title(caption, fontsize=9)
        ax.set_ylabel(f"1-sigma {name}, {unit}", fontsize=8)
        ax.tick_params(which="both", labelsize=7)  # a log axis over less than a decade labels its minor ticks
        ax.grid(True, which="both" if t.size > 1 else "major", axis="both" if t.size > 1 else "y", alpha=0.3)
        if i == 0:
            ax.legend(fontsize=6.5, loc="best")
    what = f"aided navigation, 1-sigma: {fixes.size} fixes" + (
        f", {len(outages)} outage" + ("s" if len(outages) != 1 else "") if len(outages) else ""
    )
    _suptitle(fig, f"{title}: {what}" if title else what)
    return fig


def save_aided(path: str | Path, statistics: Any, title: str = "") -> Path:
    """Writes :func:`plot_aided` to ``path``."""
    return save_figure(plot_aided(statistics, title=title), path)


def save_variance_budget(path: str | Path, budget: Any, title: str = "", top: int = 8) -> Path:
    """Writes :func:`plot_variance_budget` to ``path``."""
    return save_figure(plot_variance_budget(budget, top=top, title=title), path)


def plot_allan(result: Any, title: str = "") -> Figure:
    """The overlapping Allan deviation of a :class:`sins.AllanResult`, log-log, accelerometers
    (m/s^2) and gyros (deg/h) in two panels: the measured points with their 68 % confidence as
    error bars, the fitted sum solid, and each resolved process alone (white noise dashed,
    Gauss-Markov dash-dotted, random walk dotted), one colour per axis."""
    fig, axes = _new_figure(1, 2, (12.0, 4.8))
    tau = np.asarray(result.tau_s, dtype=float)
    adev = np.asarray(result.adev, dtype=float)
    low = np.asarray(result.adev_low, dtype=float)
    high = np.asarray(result.adev_high, dtype=float)
    fit = np.asarray(result.fit_adev(), dtype=float)
    parts = np.asarray(result.fit_parts(), dtype=float)
    resolved = np.asarray(result.resolved, dtype=bool)
    styles = (("--", "white noise"), ("-.", "Gauss-Markov"), (":", "random walk"))
    deg_h = 180.0 / math.pi * 3600.0
    panels = (
        (0, "accelerometers", "Allan deviation, m/s^2", 1.0, ("ax", "ay", "az")),
        (3, "gyros", "Allan deviation, deg/h", deg_h, ("wx", "wy", "wz")),
    )
    for ax, (offset, name, ylabel, scale, labels) in zip(axes[0], panels):
        for i in range(3):
            a = offset + i
            color = COLORS[i]
            y = adev[:, a] * scale
            err = np.vstack([y - low[:, a] * scale, high[:, a] * scale - y])
            ax.errorbar(tau, y, yerr=err, fmt="o", ms=3, color=color, lw=0.8, capsize=2, label=labels[i])
            if np.any(fit[:, a] > 0):
                ax.plot(tau, fit[:, a] * scale, "-", color=color, lw=1.2)
            for p, (style, _) in enumerate(styles):
                if resolved[a, p]:
                    ax.plot(tau, parts[p, :, a] * scale, style, color=color, lw=0.9, alpha=0.8)
        ax.set_xscale("log")
        ax.set_yscale("log")
        shown = low[:, offset : offset + 3] * scale
        shown = shown[shown > 0]
        if shown.size:  # the processes' lines run far below the data at the other end: not shown
            ax.set_ylim(0.3 * float(shown.min()), 2.0 * float(np.max(high[:, offset : offset + 3] * scale)))
        handles, names = ax.get_legend_handles_labels()
        from matplotlib.lines import Line2D

        handles += [Line2D([], [], color="black", ls="-", lw=1.2)] + [
            Line2D([], [], color="black", ls=s, lw=0.9) for s, _ in styles
        ]
        names += ["fitted sum"] + [label for _, label in styles]
        ax.legend(handles, names, fontsize=7, ncol=2)
        ax.grid(True, which="both", alpha=0.3)
        ax.set_xlabel("averaging time tau, s")
        ax.set_ylabel(ylabel)
        ax.set_title(name, fontsize=10)
    what = "overlapping Allan deviation and the fitted noise"
    _suptitle(fig, f"{title}: {what}" if title else what)
    return fig


def save_allan(path: str | Path, result: Any, title: str = "") -> Path:
    """Writes :func:`plot_allan` to ``path``."""
    return save_figure(plot_allan(result, title=title), path)


# --------------------------------------------------------------------------------------------
# Trade studies


def plot_study(result: Any, title: str = "") -> Figure:
    """The cases against the limits: one panel per requirement, its achieved value per case as a
    bar (green met, red not; a failed case marked "error") and the limit as a dashed line; without
    requirements one panel per position, velocity and angle component of the final 3-sigma
    (covariance); ``result`` is a :class:`sins.StudyResult`."""
    names = [r["case"] for r in result.rows]
    panels: list[tuple[str, str, str | None, str | None]]
    if result.requirements:
        panels = [(stem, f"{stem}_achieved", f"{stem}_limit", f"{stem}_verdict") for stem in result.requirements]
    else:
        panels = [(f"3-sigma {c}", f"3sigma_{c}", None, None) for c in ANALYSIS_COMPONENTS]
    cols = 1 if len(panels) == 1 else 2 if len(panels) <= 4 else 3
    rows_n = math.ceil(len(panels) / cols)
    fig, axes = _new_figure(rows_n, cols, (5.0 * cols, 1.5 + 0.35 * max(len(names), 1) * rows_n))
    for i, ax in enumerate(axes.flat):
        if i >= len(panels):
            ax.set_visible(False)
            continue
        label, value_key, limit_key, verdict_key = panels[i]
        scale, unit = 1.0, ""
        if limit_key is None:
            component = value_key.removeprefix("3sigma_")
            unit, scale = display_unit(
                "m" if component[:2] in ("dx", "dy", "dz") else "m/s" if component.startswith("dv") else "rad"
            )
        values = [float(r.get(value_key, math.nan)) * scale for r in result.rows]
        colors = [
            "tab:gray"
            if r["status"] != "ok"
            else "tab:green"
            if verdict_key is None or r.get(verdict_key) == "met"
            else "tab:red"
            for r in result.rows
        ]
        y = list(range(len(names)))[::-1]
        ax.barh(y, values, color=colors, height=0.6)
        if limit_key is not None:
            unit = next((str(r[f"{label}_unit"]) for r in result.rows if f"{label}_unit" in r), "")
        for yi, r in zip(y, result.rows):
            if r["status"] != "ok":
                ax.text(0.0, yi, " error", va="center", fontsize=7, color="tab:gray")
        limits = {float(r[limit_key]) for r in result.rows if limit_key is not None and limit_key in r}
        for limit in sorted(limits):
            ax.axvline(limit, color="k", lw=1.0, ls="--")
        ax.set_yticks(y, names, fontsize=7)
        ax.set_title(f"{label}" + (f", {unit}" if unit else "") + (" (dashed: limit)" if limits else ""), fontsize=9)
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(True, axis="x", alpha=0.3)
    what = f"{len(result.rows)} of {result.cases} cases"
    _suptitle(fig, f"{title}: {what}" if title else what)
    return fig


def save_study(path: str | os.PathLike[str], result: Any, title: str = "") -> Path:
    """Writes :func:`plot_study` to ``path``."""
    return save_figure(plot_study(result, title=title), path)
