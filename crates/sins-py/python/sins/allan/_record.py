"""The static record an Allan analysis reads: a flight-format CSV or a dict of arrays, every value
finite, the times uniform, the sensor at rest; each failure a :class:`sins.SinsError` naming the
column and the file's line (or the array's index)."""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from sins._sins import SinsError
from sins.allan._units import DEG

#: Standard gravity, m/s^2: the static test's reference for |a|.
G0_M_S2 = 9.80665
#: A record needs at least this many samples (octave clusters up to a quarter of the record: 8 taus).
MIN_SAMPLES = 1000
#: Every time step within this fraction of the median step.
STEP_TOLERANCE = 0.05
#: The static test's windows: 1 s, and at least this many samples.
WINDOW_MIN_SAMPLES = 10
#: | |a| - g | of every window mean at most this, m/s^2 (~0.1 g: local gravity, bias and scale of any accelerometer).
STATIC_ACCEL_M_S2 = 1.0
#: The direction of every window's mean specific force within this of the record's mean direction, deg.
STATIC_TILT_DEG = 5.0
#: Every window's mean rate within this of the record's mean rate, deg/s.
STATIC_RATE_DEG_S = 1.0
#: The magnitude of the record's mean rate at most this, deg/s (Earth's rate is 0.004 deg/s: above
#: this the record turns, or its gyro bias is beyond any sensor worth an Allan analysis).
MEAN_RATE_DEG_S = 5.0

_CSV_ACCEL = ("t_s", "ax_m_s2", "ay_m_s2", "az_m_s2")


@dataclass(frozen=True)
class Record:
    t: np.ndarray  # (T,)
    data: np.ndarray  # (T, 6): accel m/s^2, rate rad/s
    columns: tuple[str, ...]  # 7 names: t, then the six axes as the source calls them
    where: Any  # index -> "line 12" / "index 10"
    prefix: str  # "flight CSV path: " / "log: "
    source: str | None

    def error(self, index: int | None, column: str | None, reason: str) -> SinsError:
        parts = []
        if index is not None:
            parts.append(self.where(index))
        if column:
            parts.append(f"column {column}")
        place = ", ".join(parts)
        return SinsError(f"{self.prefix}{place + ': ' if place else ''}{reason}")


def _short(value: float) -> str:
    return format(float(value), ".10g")


def _read_csv(path: Path) -> Record:
    shown = str(path)
    prefix = f"flight CSV {shown}: "

    def fail(line: int | None, column: str | None, reason: str) -> SinsError:
        parts = ([f"line {line}"] if line is not None else []) + ([f"column {column}"] if column else [])
        place = ", ".join(parts)
        return SinsError(f"{prefix}{place + ': ' if place else ''}{reason}")

    try:
        raw = path.read_bytes()
    except OSError as e:
        raise SinsError(f"{shown}: {e.strerror or e}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        raise fail(raw[: e.start].count(b"\n") + 1, None, f"not valid UTF-8 ({e.reason})") from None
    header: list[str] | None = None
    header_line = 0
    rows: list[str] = []
    numbers: list[int] = []
    for number, line in enumerate(text.replace("\r\n", "\n").replace("\r", "\n").split("\n"), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if header is None:
            header = [c.strip() for c in stripped.split(",")]
            header_line = number
            continue
        rows.append(stripped)
        numbers.append(number)
    rate_unit = None
    for unit in ("_rad_s", "_deg_s"):
        if header == [*_CSV_ACCEL, f"wx{unit}", f"wy{unit}", f"wz{unit}"]:
            rate_unit = unit
    if header is None or rate_unit is None:
        found = ",".join(header) if header is not None else "no header"
        raise fail(
            header_line or 1,
            "header",
            f"expected t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s (or wx_deg_s,...), found {found}",
        )
    values = _parse_rows(rows, numbers, header, fail)
    if not np.all(np.isfinite(values)):
        i, c = (int(v) for v in np.argwhere(~np.isfinite(values))[0])
        cell = rows[i].split(",")[c].strip()
        raise fail(numbers[i], header[c], f"{cell!r} is not finite")
    if rate_unit == "_deg_s":
        values[:, 4:] *= DEG
    lines = np.asarray(numbers)
    return Record(
        t=values[:, 0].copy(),
        data=values[:, 1:].copy(),
        columns=tuple(header),
        where=lambda i: f"line {int(lines[i])}" if 0 <= i < len(lines) else f"line {header_line}",
        prefix=prefix,
        source=shown,
    )


def _parse_rows(rows: list[str], numbers: list[int], header: list[str], fail: Any) -> np.ndarray:
    """The (T, 7) numbers of the data rows: numpy's parser, and on its failure a row-by-row pass
    that names the line and the column at fault."""
    if not rows:
        return np.empty((0, 7))
    try:
        values = np.loadtxt(rows, delimiter=",", dtype=float, ndmin=2)
        if values.shape[1] == 7:
            return values
    except ValueError:
        pass
    for number, row in zip(numbers, rows):
        cells = [c.strip() for c in row.split(",")]
        if len(cells) != 7:
            raise fail(number, None, f"{len(cells)} fields, expected 7")
        for c, cell in enumerate(cells):
            try:
                float(cell)
            except ValueError:
                raise fail(number, header[c], f"{cell!r} is not a number") from None
    raise fail(None, None, "cannot be read as numbers")  # pragma: no cover (numpy refused what float() takes)


def _array(log: Mapping[str, Any], key: str, shape: tuple[int, ...]) -> np.ndarray:
    value = log[key]
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"log[{key!r}] must be an array of numbers, not {type(value).__name__}") from None
    if a.ndim != len(shape) or (len(shape) == 2 and a.shape[1] != shape[1]):
        want = "(T,)" if len(shape) == 1 else f"(T, {shape[1]})"
        raise SinsError(f"log: {key} has shape {a.shape}; expected {want}")
    return a


def _from_dict(log: Mapping[str, Any]) -> Record:
    for key in log:
        if not isinstance(key, str):
            raise TypeError(f"the keys of log must be str, not {type(key).__name__}")
    known = {"t_s", "accel_m_s2", "rate_rad_s", "rate_deg_s"}
    unknown = [k for k in log if k not in known]
    if unknown:
        raise SinsError(f"log: unknown key {unknown[0]!r}; expected t_s, accel_m_s2 and rate_rad_s (or rate_deg_s)")
    rate_keys = [k for k in ("rate_rad_s", "rate_deg_s") if k in log]
    for key in ("t_s", "accel_m_s2"):
        if key not in log:
            raise SinsError(f"log: missing {key}; expected t_s, accel_m_s2 and rate_rad_s (or rate_deg_s)")
    if len(rate_keys) != 1:
        raise SinsError("log: give exactly one of rate_rad_s, rate_deg_s")
    rate_key = rate_keys[0]
    t = _array(log, "t_s", (0,))
    accel = _array(log, "accel_m_s2", (0, 3))
    rate = _array(log, rate_key, (0, 3))
    if not (len(t) == len(accel) == len(rate)):
        raise SinsError(
            f"log: t_s, accel_m_s2 and {rate_key} have {len(t)}, {len(accel)} and {len(rate)} rows; expected one length"
        )
    columns = ("t_s", *(f"accel_m_s2[:, {i}]" for i in range(3)), *(f"{rate_key}[:, {i}]" for i in range(3)))
    values = np.column_stack([t, accel, rate])
    if not np.all(np.isfinite(values)):
        i, c = (int(v) for v in np.argwhere(~np.isfinite(values))[0])
        raise SinsError(f"log: index {i}, column {columns[c]}: {float(values[i, c])!r} is not finite")
    data = values[:, 1:].copy()
    if rate_key == "rate_deg_s":
        data[:, 3:] *= DEG
    return Record(t=t.copy(), data=data, columns=columns, where=lambda i: f"index {i}", prefix="log: ", source=None)


def read_record(log: Any) -> Record:
    if isinstance(log, (str, os.PathLike)):
        return _read_csv(Path(log))
    if isinstance(log, Mapping):
        return _from_dict(log)
    raise TypeError(
        f"log must be a path (str or os.PathLike) or a dict of arrays (t_s, accel_m_s2, rate_rad_s), "
        f"not {type(log).__name__}"
    )


def check_static(record: Record, gravity_removed: bool) -> float:
    """Checks length, times and stillness (gravity measured, or removed); returns the rate, Hz."""
    rate_hz = _uniform_rate(record)
    means, where_window = _window_means(record, rate_hz)
    _check_specific_force(record, means, where_window, gravity_removed)
    _check_rate(record, means, where_window)
    return rate_hz


def _uniform_rate(record: Record) -> float:
    """The rate of a record long enough, with times increasing at a uniform step, Hz."""
    t, columns = record.t, record.columns
    n = len(t)
    if n < MIN_SAMPLES:
        raise record.error(
            n - 1 if n else None,
            None,
            f"{n} samples; the Allan deviation needs at least {MIN_SAMPLES} (and hours of them for the slow processes)",
        )
    dt = np.diff(t)
    bad = np.flatnonzero(dt <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise record.error(i, columns[0], f"time {_short(t[i])} s does not increase after {_short(t[i - 1])} s")
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - step) > STEP_TOLERANCE * step)
    if off.size:
        i = int(off[0]) + 1
        raise record.error(
            i,
            columns[0],
            f"the step from {_short(t[i - 1])} s to {_short(t[i])} s is {_short(dt[i - 1])} s, the record's is "
            f"{_short(step)} s: the Allan deviation needs a uniform rate (every step within "
            f"{100 * STEP_TOLERANCE:g} % of the median; a gap or jitter)",
        )
    return (n - 1) / float(t[-1] - t[0])  # the mean step: closer than the median of rounded times


def _window_means(record: Record, rate_hz: float) -> tuple[np.ndarray, Callable[[int], tuple[int, str]]]:
    """The means of the six axes over the windows of the static test (1 s, at least
    :data:`WINDOW_MIN_SAMPLES` samples), and ``where(k)``: window k's first sample and its span
    in words."""
    t, data = record.t, record.data
    n = len(t)
    window = max(WINDOW_MIN_SAMPLES, int(round(rate_hz)))
    count = n // window
    if count >= 1:
        means = data[: count * window].reshape(count, window, 6).mean(axis=1)
    else:  # pragma: no cover (n >= MIN_SAMPLES > WINDOW_MIN_SAMPLES unless the rate is above 1 kHz)
        means = data.mean(axis=0, keepdims=True)
        window = n
    rows = np.arange(count) * window  # each window's first sample

    def where_window(k: int) -> tuple[int, str]:
        i = int(rows[k])
        j = min(i + window - 1, n - 1)
        return i, f"the samples {i}..{j} (t = {_short(t[i])}..{_short(t[j])} s)"

    return means, where_window


def _check_specific_force(
    record: Record, means: np.ndarray, where_window: Callable[[int], tuple[int, str]], gravity_removed: bool
) -> None:
    """The specific force of a sensor at rest: gravity (or 0 with gravity removed) over the whole
    record and every window, in one direction."""
    data, columns = record.data, record.columns
    accel = means[:, :3]
    magnitude = np.linalg.norm(accel, axis=1)
    reference = 0.0 if gravity_removed else G0_M_S2
    named = "0" if gravity_removed else f"g = {G0_M_S2} m/s^2"
    overall = float(np.linalg.norm(data[:, :3].mean(axis=0)))
    if abs(overall - reference) > STATIC_ACCEL_M_S2:
        # the whole record is off, not one stretch of it: named at its first line
        if not gravity_removed and overall <= STATIC_ACCEL_M_S2:
            why = (
                "gravity looks removed (a gravity-compensated record): say so with gravity_removed=True "
                "(sins allan --gravity-removed)"
            )
        elif gravity_removed and abs(overall - G0_M_S2) <= STATIC_ACCEL_M_S2:
            why = "the record measures gravity: gravity_removed is for a record with gravity taken out"
        else:
            why = "not a static record (a sensor at rest measures gravity)"
        raise record.error(
            0,
            f"{columns[1]}..{columns[3]}",
            f"the record's mean specific force has |a| = {overall:.4g} m/s^2, more than {STATIC_ACCEL_M_S2:g} m/s^2 "
            f"from {named}: {why}",
        )
    k = int(np.argmax(np.abs(magnitude - reference)))
    if abs(magnitude[k] - reference) > STATIC_ACCEL_M_S2:
        i, span = where_window(k)
        raise record.error(
            i,
            f"{columns[1]}..{columns[3]}",
            f"the mean specific force over {span} has |a| = {magnitude[k]:.4g} m/s^2, more than "
            f"{STATIC_ACCEL_M_S2:g} m/s^2 from {named}: not a static record (a sensor at rest "
            + ("with gravity removed measures about 0)" if gravity_removed else "measures gravity)"),
        )
    if not gravity_removed:  # the direction of gravity: the sensor did not tilt
        direction = accel.mean(axis=0)
        direction /= np.linalg.norm(direction)
        tilt = np.degrees(np.arccos(np.clip(accel @ direction / magnitude, -1.0, 1.0)))
        k = int(np.argmax(tilt))
        if tilt[k] > STATIC_TILT_DEG:
            i, span = where_window(k)
            raise record.error(
                i,
                f"{columns[1]}..{columns[3]}",
                f"the specific force over {span} points {tilt[k]:.3g} deg away from the record's mean direction, "
                f"more than {STATIC_TILT_DEG:g} deg: the sensor moved; not a static record",
            )


def _check_rate(record: Record, means: np.ndarray, where_window: Callable[[int], tuple[int, str]]) -> None:
    """The rate of a sensor at rest: a small mean over the record, every window's near it."""
    data, columns = record.data, record.columns
    rates = means[:, 3:]
    mean_rate = data[:, 3:].mean(axis=0)
    if np.linalg.norm(mean_rate) > MEAN_RATE_DEG_S * DEG:
        c = int(np.argmax(np.abs(mean_rate)))
        raise record.error(
            None,
            columns[4 + c],
            f"the record's mean rate is {np.linalg.norm(mean_rate) / DEG:.4g} deg/s, more than {MEAN_RATE_DEG_S:g} "
            "deg/s: the sensor turns; not a static record",
        )
    excess = np.abs(rates - mean_rate) / DEG
    k, c = (int(v) for v in np.unravel_index(int(np.argmax(excess)), excess.shape))
    if excess[k, c] > STATIC_RATE_DEG_S:
        i, span = where_window(k)
        raise record.error(
            i,
            columns[4 + c],
            f"the mean rate over {span} differs from the record's mean by {excess[k, c]:.4g} deg/s, more than "
            f"{STATIC_RATE_DEG_S:g} deg/s: the sensor turned; not a static record",
        )
