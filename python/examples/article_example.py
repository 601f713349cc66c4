"""The article's example (Ardashov et al. 2018, section "Example") through the Python API.

Runs the embedded scenario (``sins.article_example()``: the reconstructed flight, the article's
sensor table on every axis, zero initial errors) with the linear error model (8) and with the exact
nonlinear error, prints the article's published figures beside the computed ones, and writes
``errors.csv`` (linear), ``errors_nonlinear.csv`` and ``errors.png`` into the output folder.

    python python/examples/article_example.py [--out out/article_example]

The same as ``sins example --out DIR --method both --plots``, written out so that the steps show.
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

import sins


def comparison_table(rows: Sequence[Mapping[str, Any]]) -> str:
    lines = [f"{'figure':<18} {'unit':<5} {'article':>8} {'computed':>9} {'ratio':>7}"]
    for row in rows:
        lines.append(
            f"{row['name']:<18} {row['unit']:<5} {row['article']:>8.4g} {row['computed']:>9.4g} {row['ratio']:>7.2f}"
        )
    return "\n".join(lines)


def error_figure(linear: sins.Result, exact: sins.Result, path: Path) -> None:
    """Position, velocity and pitch errors against time, linear (solid) and exact (dashed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2), dpi=120)
    for c, (name, color) in enumerate(zip("xyz", ("tab:blue", "tab:orange", "tab:green"))):
        axes[0].plot(linear.t, linear.dr[:, c], color=color, label=f"d{name}")
        axes[0].plot(exact.t, exact.dr[:, c], "--", color=color, label=f"d{name}, exact")
        axes[1].plot(linear.t, linear.dv[:, c], color=color, label=f"dV{name}")
        axes[1].plot(exact.t, exact.dv[:, c], "--", color=color, label=f"dV{name}, exact")
    axes[2].plot(linear.t, np.degrees(linear.dangles[:, 1]), color="tab:orange", label="dtheta (9)")
    axes[2].plot(linear.t, np.degrees(linear.phi[:, 2]), ":", color="k", label="phi_z")
    axes[2].plot(exact.t, np.degrees(exact.dangles[:, 1]), "--", color="tab:red", label="dtheta, exact")
    for ax, ylabel, title in zip(
        axes,
        ("m", "m/s", "deg"),
        ("Position errors (cf. Fig. 7)", "Velocity errors (cf. Fig. 8)", "Pitch error (cf. Fig. 9)"),
    ):
        ax.set_xlabel("t, s")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, ncol=2)
    fig.suptitle("The article's example: linear model (8) and the exact error")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("out/article_example"), help="output folder")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    scenario = sins.article_example()
    linear = sins.run(scenario, method="linear")
    exact = sins.run(scenario, method="nonlinear")
    for warning in linear.warnings:
        print(f"warning: {warning}")

    print(f"The article's example: {len(linear.t)} output rows, t = {linear.t[0]:g} .. {linear.t[-1]:g} s")
    print(
        f"end of flight: x = {linear.r[-1, 0] / 1000:.2f} km, y = {linear.r[-1, 1] / 1000:.2f} km, "
        f"z = {linear.r[-1, 2]:.0f} m"
    )
    print()
    print("linear error model (8):")
    print(comparison_table(sins.article_comparison(linear)))
    print()
    print("exact (nonlinear) error:")
    print(comparison_table(sins.article_comparison(exact)))

    linear.to_csv(str(args.out / "errors.csv"))
    exact.to_csv(str(args.out / "errors_nonlinear.csv"))
    written = [args.out / "errors.csv", args.out / "errors_nonlinear.csv"]
    try:
        error_figure(linear, exact, args.out / "errors.png")
        written.append(args.out / "errors.png")
    except ImportError:
        print("matplotlib is not installed: no figure (python -m pip install matplotlib)")
    print()
    print("wrote " + ", ".join(map(str, written)))


if __name__ == "__main__":
    main()
