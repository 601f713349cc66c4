"""Which sensor error makes which navigation error, and does the SINS meet its requirements?

The article's example (Ardashov et al. 2018) applies its sensor table -- 0.01 m/s^2 accelerometer
bias, 1 % scale-factor errors, 1 arcmin non-orthogonality, 1 deg/h gyro bias -- all at once and
with the same sign, and reports about 350 m of range error, 25 m of lateral error and 1 deg of
pitch error at the end of the flight. The error budget splits those figures by source (each
source alone at its present value, on the linear error model (8)).

A real instrument has errors of about the table's size with unknown signs. The second half takes
the table as 1-sigma of zero-mean normal errors and checks two requirements at 3 sigma: the final
position error norm within 1500 m and the pitch error within 3.5 deg over the whole flight; the
allocation says how much each group of sensor errors could grow (or must shrink).

Run:  python python/examples/budget_example.py
"""

from __future__ import annotations

import math
import time

import sins

DEG = 180.0 / math.pi

REQUIREMENTS = """
[[requirement]]
name = "final position, 3 sigma"
quantity = "position_error_norm"
at = "end"
basis = "3sigma"
limit = 1500.0

[[requirement]]
name = "pitch over the flight, 3 sigma"
quantity = "dtheta"
at = "max"
basis = "3sigma"
limit = 3.5
"""


def shown(value: float, unit: str) -> tuple[float, str]:
    return (value * DEG, "deg") if unit == "rad" else (value, unit)


def main() -> None:
    scenario = sins.article_example()

    started = time.perf_counter()
    budget = sins.budget(scenario)
    elapsed = time.perf_counter() - started
    print(f"Error budget of the article's example at t = {budget.t:.0f} s ({elapsed * 1e3:.0f} ms)")
    for component in ("dx", "dz", "dtheta"):
        k = budget.components.index(component)
        total, unit = shown(float(budget.total[k]), budget.units[k])
        summed, _ = shown(float(budget.sum[k]), budget.units[k])
        print(f"  {component}: {total:+.4g} {unit} (sum of the sources alone {summed:+.4g} {unit})")
        for name, value in [r for r in budget.ranked(component) if r[1] != 0.0][:3]:
            v, _ = shown(value, budget.units[k])
            print(f"      {name:38s} {v:+10.4g} {unit}  {100 * value / float(budget.total[k]):6.1f} %")
    print("  by group, dx:", ", ".join(f"{g} {v:+.1f} m" for g, v in budget.ranked_groups("dx")[:3]))

    influence = budget.influence
    j = influence.sources.index("accelerometer.scale.x")
    print(f"  influence: dx per {influence.units[j]} of accelerometer.scale.x = {influence.coefficients[j, 0]:.4g} m")
    j = influence.sources.index("gyro.scale.z")
    print(
        f"  influence: dtheta per {influence.units[j]} of gyro.scale.z = {influence.coefficients[j, 7] * DEG:.4g} deg"
    )
    print()

    # The table as 1-sigma of zero-mean errors: the present values go to zero, the spread to [uncertainty].
    d = scenario.to_dict()
    table = {"accelerometer": d.pop("accelerometer"), "gyro": d.pop("gyro")}
    d["uncertainty"] = {"distribution": "normal", **table}
    uncertain = sins.Scenario.from_dict(d)

    started = time.perf_counter()
    stats = sins.statistics(uncertain)
    elapsed = time.perf_counter() - started
    final = dict(zip(stats.components, stats.sigma[-1]))
    print(
        f"1-sigma at the end by linear propagation ({elapsed * 1e3:.0f} ms): "
        f"dx {final['dx']:.1f} m, dz {final['dz']:.1f} m, dtheta {final['dtheta'] * DEG:.3f} deg"
    )

    verdict = sins.check(uncertain, REQUIREMENTS)
    print(verdict)
    print("all requirements met" if verdict.all_met else "NOT all requirements met")


if __name__ == "__main__":
    main()
