"""Monte Carlo over sensor errors with `sins.run_batch`.

The article's table gives one size for each sensor error (0.01 m/s^2 accelerometer bias, 1 % scale,
1 arcmin non-orthogonality, 1 deg/h gyro bias, ...) and the article applies them all with the same
sign. A real instrument has errors of about that size with unknown signs: here N sensor sets are
drawn as normal deviates with the table's values as standard deviations, run on all cores, and the
spread of the final range error dx is shown beside the article's all-positive case.

Run:  python python/examples/batch_example.py [N]
"""

from __future__ import annotations

import sys
import time

import numpy as np

import sins


def main(n: int = 2000) -> None:
    scenario = sins.article_example()
    table = scenario.sensor_parameters()  # the article's table in SI, in the order of PARAMETER_NAMES
    rng = np.random.default_rng(2018)
    params = rng.normal(0.0, 1.0, size=(n, table.size)) * table  # (N, 24), SI

    started = time.perf_counter()
    batch = sins.run_batch(scenario, params, final_only=True)  # final values only: (N, 3) arrays
    elapsed = time.perf_counter() - started
    article = sins.run(scenario)

    dx = batch.dr[:, 0]
    x = batch.r[0, 0]
    print(
        f"{n} runs of the article's flight ({scenario.duration_s:.0f} s, step {scenario.step_s} s) in {elapsed:.2f} s"
    )
    print(f"final range x = {x:.0f} m; the article's all-positive errors give dx = {article.dr[-1, 0]:.1f} m")
    print()
    print("final dx over the random sensor sets (m):")
    p = np.percentile(dx, [1, 5, 50, 95, 99])
    print(
        f"  mean {dx.mean():8.1f}   std {dx.std():7.1f}   |dx|/x 95th percentile {np.percentile(abs(dx), 95) / x:.2%}"
    )
    print("  percentiles  1 %: {:8.1f}   5 %: {:8.1f}   50 %: {:8.1f}   95 %: {:8.1f}   99 %: {:8.1f}".format(*p))
    print()
    # Which errors drive dx: the share of its variance each parameter explains (the model is
    # nearly linear in the sensor errors, and the draws are independent).
    share = np.array([np.corrcoef(params[:, j], dx)[0, 1] ** 2 for j in range(table.size)])
    print("largest contributions to the variance of dx:")
    for j in np.argsort(share)[::-1][:5]:
        print(f"  {sins.PARAMETER_NAMES[j]:38s} {share[j]:6.1%}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2000)
