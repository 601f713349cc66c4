"""Writes aircraft_trajectory.csv, the geodetic trajectory of python/examples/aircraft.toml: an hour of an
airliner-like flight from 45 N, 5 E, sampled at 1 Hz.

The flight: two minutes level at 1500 m and 140 m/s on heading 320 deg; a climb to 11 000 m while it
speeds up to 230 m/s; a cruise with a right turn through north to heading 20 deg (60 deg in two
minutes, banked up to 22 deg); then straight and level to the end. Every change is a smooth step
(all its derivatives continuous), so the samples are a smooth curve. The attitude is that of a
coordinated flight: the heading along the track, the pitch the flight-path angle plus an angle of
attack that falls with the speed, the roll the bank of a turn without sideslip (tan roll = V
heading_rate / g).

Run it from anywhere: ``python python/examples/make_aircraft_trajectory.py``; it needs numpy only.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

A_M, F = 6378137.0, 1.0 / 298.257223563  # WGS84
E2 = F * (2.0 - F)
G = 9.81  # for the bank angle only
HZ = 1.0
DURATION_S = 3600.0


def smooth_step(t: NDArray[np.float64], start: float, end: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """0 before ``start``, 1 after ``end``, between them ``1 / (1 + exp(1/x - 1/(1-x)))`` of
    ``x = (t - start) / (end - start)``, with its derivative in t (1/s): smooth to every order."""
    x = np.clip((t - start) / (end - start), 0.0, 1.0)
    inside = (x > 0.0) & (x < 1.0)
    xi = np.where(inside, x, 0.5)
    s = np.where(inside, 1.0 / (1.0 + np.exp(np.clip(1.0 / xi - 1.0 / (1.0 - xi), -700.0, 700.0))), x)
    ds = np.where(inside, s * (1.0 - s) * (1.0 / xi**2 + 1.0 / (1.0 - xi) ** 2), 0.0) / (end - start)
    return s, ds


def flight(t: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
    """Speed, height, heading and their rates at times t."""
    climb, climb_rate = smooth_step(t, 120.0, 1320.0)
    faster, faster_rate = smooth_step(t, 120.0, 1500.0)
    turn, turn_rate = smooth_step(t, 1800.0, 1920.0)
    return {
        "speed": 140.0 + 90.0 * faster,
        "speed_rate": 90.0 * faster_rate,
        "height": 1500.0 + 9500.0 * climb,
        "climb": 9500.0 * climb_rate,
        "heading": np.radians(320.0 + 60.0 * turn),
        "heading_rate": np.radians(60.0 * turn_rate),
    }


def scalar_step(t: float, start: float, end: float) -> tuple[float, float]:
    """``smooth_step`` at one time (the RK4 below calls it a million times: numpy would take minutes)."""
    x = (t - start) / (end - start)
    if x <= 0.0 or x >= 1.0:
        return (0.0 if x <= 0.0 else 1.0), 0.0
    s = 1.0 / (1.0 + math.exp(min(1.0 / x - 1.0 / (1.0 - x), 700.0)))
    return s, s * (1.0 - s) * (1.0 / x**2 + 1.0 / (1.0 - x) ** 2) / (end - start)


def position_rates(t: float, lat: float) -> tuple[float, float]:
    """d(lat)/dt and d(lon)/dt, rad/s: the ground velocity over the meridian and prime-vertical radii
    (the scalar form of ``flight``)."""
    v = 140.0 + 90.0 * scalar_step(t, 120.0, 1500.0)[0]
    climb, climb_rate = scalar_step(t, 120.0, 1320.0)
    h, vertical = 1500.0 + 9500.0 * climb, 9500.0 * climb_rate
    psi = math.radians(320.0 + 60.0 * scalar_step(t, 1800.0, 1920.0)[0])
    horizontal = math.sqrt(v * v - vertical * vertical)
    s2 = math.sin(lat) ** 2
    n = A_M / math.sqrt(1.0 - E2 * s2)
    m = A_M * (1.0 - E2) / (1.0 - E2 * s2) ** 1.5
    return horizontal * math.cos(psi) / (m + h), horizontal * math.sin(psi) / ((n + h) * math.cos(lat))


def main() -> None:
    t = np.arange(0.0, DURATION_S + 0.5 / HZ, 1.0 / HZ)
    # Latitude and longitude by RK4 at 0.05 s (the longitude's rate depends on the latitude only).
    substeps, lat, lon = 20, np.radians(45.0), np.radians(5.0)
    lats, lons = [lat], [lon]
    h = 1.0 / HZ / substeps
    for k in range(len(t) - 1):
        for j in range(substeps):
            tau = t[k] + j * h
            k1 = position_rates(tau, lat)
            k2 = position_rates(tau + h / 2, lat + h / 2 * k1[0])
            k3 = position_rates(tau + h / 2, lat + h / 2 * k2[0])
            k4 = position_rates(tau + h, lat + h * k3[0])
            lat += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            lon += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        lats.append(lat)
        lons.append(lon)
    f = flight(t)
    path_angle = np.arcsin(f["climb"] / f["speed"])
    attack = np.radians(2.5) * (140.0 / f["speed"]) ** 2
    roll = np.arctan(f["speed"] * f["heading_rate"] / G)
    heading = np.degrees(f["heading"]) % 360.0
    columns = [t, np.degrees(lats), np.degrees(lons), f["height"], np.degrees(roll)]
    columns += [np.degrees(path_angle + attack), heading]
    out = Path(__file__).with_name("aircraft_trajectory.csv")
    header = "t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg"
    # 1e-14 deg of latitude is 1e-9 m, the rounding of the positions' own doubles.
    formats = ["%.0f", "%.14f", "%.14f", "%.6f", "%.10f", "%.10f", "%.10f"]
    np.savetxt(out, np.column_stack(columns), fmt=formats, delimiter=",", header=header, comments="")
    print(f"wrote {out} ({len(t)} samples)")


if __name__ == "__main__":
    main()
