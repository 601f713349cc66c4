"""How accurate is the article's flight with a real tactical-grade IMU, datasheet noise included?

The article's sensor table is a set of constant errors. A datasheet also quotes random processes:
angle and velocity random walk (white noise on the rates and specific forces), bias instability
(here a first-order Gauss-Markov bias) and rate / acceleration random walk. This example takes the
article's flight (``sins.article_example()``) with zero present errors and, as the spread of the
errors, a tactical IMU's datasheet: turn-on bias, scale-factor and misalignment as 1-sigma random
constants, plus the noise processes. It prints the final 1-sigma of each error and the variance
budget (which independent source makes how much of each variance), and writes the sigma
envelopes (``stats.png``) and the ranked variance budget (``variance_budget.png``).

Run:  python python/examples/noise_example.py [OUT_DIR]   (default out/noise_example)
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any

import sins
from sins import plots

DEG = 180.0 / math.pi

#: A tactical-grade IMU (the order of an FOG/RLG tactical unit's datasheet), 1-sigma, per axis.
TACTICAL_IMU: dict[str, Any] = {
    "distribution": "normal",
    "gyro": {
        "bias_deg_h": [1.0] * 3,  # turn-on bias repeatability
        "scale": [150e-6] * 3,  # 150 ppm
        "nonorthogonality_arcmin": [0.5] * 6,
        "angle_random_walk_deg_rt_h": [0.1] * 3,
        "bias_instability_deg_h": [0.5] * 3,
        "bias_correlation_s": [100.0] * 3,
        "rate_random_walk_deg_h_rt_h": [0.5] * 3,
    },
    "accelerometer": {
        "bias_m_s2": [1e-2] * 3,  # about 1 mg
        "scale": [300e-6] * 3,  # 300 ppm
        "nonorthogonality_arcmin": [0.5] * 6,
        "velocity_random_walk_m_s_rt_h": [0.05] * 3,
        "bias_instability_ug": [50.0] * 3,
        "bias_correlation_s": [300.0] * 3,
        "acceleration_random_walk_m_s2_rt_h": [1e-3] * 3,
    },
}


def scenario_with_noise() -> sins.Scenario:
    """The article's flight, no present errors, the tactical IMU as the spread."""
    d = sins.article_example().to_dict()
    for section in ("accelerometer", "gyro"):
        d.pop(section, None)
    d["uncertainty"] = TACTICAL_IMU
    return sins.Scenario.from_dict(d)


def main(out: Path) -> None:
    scenario = scenario_with_noise()
    stats = sins.statistics(scenario)
    variance = sins.variance_budget(scenario)
    print(f"The article's flight with a tactical IMU: 1-sigma at t = {float(stats.t[-1]):.0f} s")
    for component in ("dx", "dy", "dz", "dvx", "dtheta"):
        k = variance.components.index(component)
        unit = variance.units[k].removesuffix("^2").strip("()")
        scale, shown_unit = (DEG, "deg") if unit == "rad" else (1.0, unit)
        sigma = math.sqrt(float(variance.total[k])) * scale
        top = ", ".join(f"{name} {100.0 * share:.0f} %" for name, share in variance.ranked(component)[:3])
        print(f"  {component:<6} {sigma:9.4g} {shown_unit:<4} largest shares: {top}")
    out.mkdir(parents=True, exist_ok=True)
    written = [
        plots.save_statistics(out / "stats.png", stats, title="article flight, tactical IMU"),
        plots.save_variance_budget(out / "variance_budget.png", variance, title="article flight, tactical IMU"),
    ]
    variance.to_csv(out / "variance_budget.csv")
    print("wrote " + ", ".join(str(p) for p in written) + f", {out / 'variance_budget.csv'}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out/noise_example"))
