"""The units of the Allan analysis: degrees, and the scenario's ``[uncertainty.*]`` units in SI."""

from __future__ import annotations

import math

#: Radians per degree.
DEG = math.pi / 180.0
#: SI per scenario-key unit (docs/METHOD.md section 8).
RAD_PER_S_RT_S_PER_DEG_RT_H = DEG / 60.0
RAD_PER_S_PER_DEG_H = DEG / 3600.0
RAD_PER_S_RT_S_PER_DEG_H_RT_H = DEG / 3600.0 / 60.0
SI_PER_PER_RT_H = 1.0 / 60.0  # m/s/sqrt(h) -> m/s/sqrt(s), m/s^2/sqrt(h) -> m/s^2/sqrt(s)
