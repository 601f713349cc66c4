"""``sins.allan`` and ``sins allan``: the overlapping Allan deviation of a static record and the
fit of white noise, a first-order Gauss-Markov bias and a random walk (docs/METHOD.md section 8).

The synthetic records are made here with numpy (seeded): white noise of density N (samples of
variance N^2 f at rate f), an exact AR(1) Gauss-Markov bias (``b+ = e^(-h/T) b + s sqrt(1 -
e^(-2h/T)) eta``, started in its stationary law) and a random walk (steps of variance K^2 h), plus
gravity on z. The accuracy a fit must meet is its own standard error (the clusters' confidence
propagated through the fit, inflated for the clusters' correlation as measured on 120 axis-fits):
within 3 of them, and the standard errors themselves as small as the README says for that length.
"""

from __future__ import annotations

import importlib
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import sins
from sins import cli

pytest.importorskip("allantools")
signal = pytest.importorskip("scipy.signal")

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    tomllib = pytest.importorskip("tomli")

allan_module = importlib.import_module("sins.allan")

G = 9.80665
DEG = math.pi / 180.0
HEADER = "t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s"
AXES = ("ax", "ay", "az", "wx", "wy", "wz")

#: The synthetic sensor, SI per axis (ax, ay, az, wx, wy, wz): a Gauss-Markov sigma s, white noise
#: N = 1.27 s sqrt(s) (its line meets the hump at a sixth of its height), T = 100 s, and a random
#: walk K = 0.04 s / sqrt(s) (rising above the hump's tail beyond ~1000 s).
SIGMA = np.array([1e-3, 1e-3, 1e-3, 1e-4, 1e-4, 1e-4])
TRUTH = {"N": 1.27 * SIGMA, "s": SIGMA, "T": np.full(6, 100.0), "K": 0.04 * SIGMA}


def synthesize(
    n: int, rate_hz: float, white: Any, sigma: Any, time_s: Any, walk: Any, seed: int = 0
) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    h = 1.0 / rate_hz
    data = np.zeros((n, 6))
    for a in range(6):
        data[:, a] = white[a] * math.sqrt(rate_hz) * rng.standard_normal(n)
        if sigma[a] > 0:
            phi = math.exp(-h / time_s[a])
            drive = sigma[a] * math.sqrt(1.0 - phi * phi) * rng.standard_normal(n)
            drive[0] = sigma[a] * rng.standard_normal()
            data[:, a] += signal.lfilter([1.0], [1.0, -phi], drive)
        if walk[a] > 0:
            data[:, a] += np.cumsum(walk[a] * math.sqrt(h) * rng.standard_normal(n))
    data[:, 2] += G
    return {"t_s": np.arange(n) * h, "accel_m_s2": data[:, :3], "rate_rad_s": data[:, 3:]}


def write_csv(path: Path, log: dict[str, np.ndarray], header: str = HEADER, rate_scale: float = 1.0) -> Path:
    table = np.column_stack([log["t_s"], log["accel_m_s2"], log["rate_rad_s"] * rate_scale])
    with path.open("w", encoding="utf-8") as f:
        f.write("# a static record\n" + header + "\n")
        np.savetxt(f, table, delimiter=",", fmt="%.12g")
    return path


def white_log(n: int = 36_000, seed: int = 2) -> dict[str, np.ndarray]:
    return synthesize(n, 10.0, TRUTH["N"], np.zeros(6), np.ones(6), np.zeros(6), seed=seed)


@pytest.fixture(scope="module")
def full() -> Any:
    """8 h at 5 Hz (144 000 samples) with all three processes on every axis."""
    return sins.allan(synthesize(144_000, 5.0, TRUTH["N"], TRUTH["s"], TRUTH["T"], TRUTH["K"], seed=1))


@pytest.fixture(scope="module")
def white() -> Any:
    """1 h at 10 Hz of white noise alone."""
    return sins.allan(white_log())


# --------------------------------------------------------------------------------------------
# The deviation and the model curves


def test_oadev_of_white_noise_is_n_over_sqrt_tau(white: Any) -> None:
    """Every cluster within 4 of its own standard deviations (from its EDF) of N / sqrt(tau)."""
    expected = TRUTH["N"][None, :] / np.sqrt(white.tau_s)[:, None]
    relative_sigma = 1.0 / np.sqrt(2.0 * white.edf)  # of the deviation, from chi2 with edf dof
    z = (white.adev / expected - 1.0) / relative_sigma
    assert np.all(np.abs(z) < 4.0), z
    assert np.allclose(white.tau_s, 2.0 ** np.arange(len(white.tau_s)) / 10.0)
    assert white.tau_s[-1] <= 0.25 * 36_000 / 10.0
    # the 68 % bounds bracket the estimate and narrow with the clusters' count
    assert np.all(white.adev_low < white.adev) and np.all(white.adev < white.adev_high)
    width = (white.adev_high - white.adev_low) / white.adev
    assert np.all(np.diff(width, axis=0) > 0)


def test_gauss_markov_curve_peaks_at_0_617_sigma_at_1_89_t_and_is_smooth_where_the_series_takes_over() -> None:
    tau = np.logspace(-3, 3, 2001)
    dev = np.sqrt(allan_module.gauss_markov_avar(tau, 2.0, 1.0))
    k = int(np.argmax(dev))
    assert tau[k] == pytest.approx(1.89, rel=0.01)
    assert dev[k] / 2.0 == pytest.approx(0.617, abs=0.001)
    # the series below tau/T = 0.1 meets the closed form
    u = np.array([0.0999999, 0.1000001])
    closed = 2.0 * (1.0 / u - (3.0 - 4.0 * np.exp(-u) + np.exp(-2.0 * u)) / (2.0 * u * u))
    assert np.allclose(allan_module.gauss_markov_avar(u, 1.0, 1.0), closed, rtol=1e-6)
    # tau << T: a random walk of K^2 = 2 s^2 / T; tau >> T: white noise of N^2 = 2 s^2 T
    assert allan_module.gauss_markov_avar(1e-6, 1.0, 1.0) == pytest.approx(2.0 / 3.0 * 1e-6, rel=1e-5)
    assert allan_module.gauss_markov_avar(1e6, 1.0, 1.0) == pytest.approx(2.0 / 1e6, rel=1e-5)


# --------------------------------------------------------------------------------------------
# The fit


def test_the_fit_gives_back_white_noise_gauss_markov_and_random_walk_within_its_accuracy(full: Any) -> None:
    assert full.resolved.all(), full.resolved
    fitted = {"N": full.white, "s": full.gm_sigma, "T": full.gm_time_s, "K": full.random_walk}
    # The accuracy the README documents for 8 h (1-sigma relative standard errors, at most).
    documented = {"N": 0.005, "s": 0.2, "T": 0.5, "K": 0.4}
    for j, name in enumerate(("N", "s", "T", "K")):
        err = full.stderr[:, j]
        assert np.all(err / TRUTH[name] < documented[name]), (name, err / TRUTH[name])
        off = np.abs(fitted[name] - TRUTH[name]) / err
        assert np.all(off < 3.0), (name, off, fitted[name] / TRUTH[name])
    # N from the white line: its 1-sigma is the first cluster's, 1 / sqrt(2 n) relative (x1.5 for the
    # correlation inflation), not a number picked to pass.
    assert np.allclose(full.stderr[:, 0] / full.white, 1.5 / math.sqrt(2 * 144_000), rtol=0.3)


def test_pure_white_noise_gives_n_and_nothing_else(white: Any) -> None:
    n = 36_000
    assert white.resolved[:, 0].all() and not white.resolved[:, 1:].any()
    assert np.all(np.abs(white.white / TRUTH["N"] - 1.0) < 3.0 * white.stderr[:, 0] / TRUTH["N"])
    assert np.all(white.stderr[:, 0] / TRUTH["N"] < 3.0 / math.sqrt(2 * n))
    # the other processes are reported 0, with upper bounds the measured curve allows
    assert np.all(white.gm_sigma == 0) and np.all(white.gm_time_s == 0) and np.all(white.random_walk == 0)
    ub = white.upper_bound
    # a bound is what the curve allows, so never below what the fit found in it
    assert np.all(ub[:, 0] >= white.white), (ub[:, 0], white.white)
    # The bounds' definition, computed here: each cluster's upper limit from its EDF, 95 % for all
    # K clusters together (Bonferroni: 1 - 0.05 / K each);
    # K: the largest whose line stays under it; s: for some T between the shortest and the longest
    # tau the hump of the bound stays under it, and 1 % more rises above it for every such T.
    stats = pytest.importorskip("scipy.stats")
    limit = white.adev * np.sqrt(white.edf / stats.chi2.ppf(0.05 / len(white.tau_s), white.edf))
    assert np.allclose(ub[:, 2], np.min(limit * np.sqrt(3.0 / white.tau_s)[:, None], axis=0), rtol=1e-9)
    times = np.geomspace(white.tau_s[0], white.tau_s[-1], 3000)
    for a in range(6):
        humps = np.array([np.sqrt(allan_module.gauss_markov_avar(white.tau_s, 1.0, time)) for time in times])
        fits = np.all(ub[a, 1] * 0.999 * humps <= limit[:, a], axis=1)
        assert fits.any() and not np.all(ub[a, 1] * 1.01 * humps <= limit[:, a], axis=1).any(), a
    text = white.uncertainty_toml()
    assert "# the Gauss-Markov bias: not resolved on x, y, z" in text
    assert "# rate_random_walk_deg_h_rt_h: not resolved on x, y, z" in text
    assert "0 (<=" in white.table()


def test_an_offset_and_degrees_per_second_columns_change_nothing(tmp_path: Path) -> None:
    log = white_log(n=4096, seed=5)
    base = sins.allan(log)
    shifted = dict(log, rate_rad_s=log["rate_rad_s"] + 0.01, accel_m_s2=log["accel_m_s2"] + 0.2)
    assert np.allclose(sins.allan(shifted).adev, base.adev, rtol=1e-7)
    header = HEADER.replace("_rad_s", "_deg_s")
    from_csv = sins.allan(write_csv(tmp_path / "deg.csv", log, header=header, rate_scale=1.0 / DEG))
    assert np.allclose(from_csv.adev, base.adev, rtol=1e-9)
    assert from_csv.source == str(tmp_path / "deg.csv")
    assert np.allclose(sins.allan(dict(log, rate_deg_s=log.pop("rate_rad_s") / DEG)).adev, base.adev, rtol=1e-12)


def test_given_taus_are_whole_samples_and_others_are_refused() -> None:
    log = white_log(n=4096, seed=5)
    r = sins.allan(log, taus=[0.1, 0.4, 10.0])
    assert list(r.tau_s) == pytest.approx([0.1, 0.4, 10.0])
    # 0.15 s at 10 Hz is 1.5 samples: refused, not quietly moved to 0.2 s
    with pytest.raises(
        sins.SinsError,
        match=r"taus\[1\] = 0.15 s is 1.5 samples at 10 Hz; .*whole number of samples "
        r"\(here 0.1 s or 0.2 s\)",
    ):
        sins.allan(log, taus=[0.1, 0.15])


# --------------------------------------------------------------------------------------------
# What a record cannot resolve: over seeds, against the truth


#: The sensor of issue 17: the Gauss-Markov bias's hump (at 1.89 T = 570 s) near the random walk's
#: rise, in 3 h: the two slow processes are hard to tell apart, and the fit must say how hard.
HARD = {"N": 1.27 * SIGMA, "s": SIGMA, "T": np.full(6, 300.0), "K": 0.04 * SIGMA}
HARD_SEEDS = (11, 12, 13)


@pytest.fixture(scope="module")
def hard() -> list[Any]:
    """3 h at 10 Hz of the hard sensor, three seeds: 18 axis fits."""
    return [
        sins.allan(synthesize(108_000, 10.0, HARD["N"], HARD["s"], HARD["T"], HARD["K"], seed=seed))
        for seed in HARD_SEEDS
    ]


def test_standard_errors_cover_the_truth_over_seeds(hard: list[Any]) -> None:
    """The error of every reported parameter in its own standard errors, of ln p (the fit's
    parameters are logs, stderr / value their standard deviation): a spread near 1 and the truth
    within 3 of them (one case in the lot allowed beyond, 0.3 % of a normal law's)."""
    z: dict[str, list[float]] = {name: [] for name in TRUTH}
    for r in hard:
        fitted = {"N": r.white, "s": r.gm_sigma, "T": r.gm_time_s, "K": r.random_walk}
        for j, name in enumerate(("N", "s", "T", "K")):
            kept = r.resolved[:, (0, 1, 1, 2)[j]]
            value, err = fitted[name][kept], r.stderr[kept, j]
            z[name] += list(np.log(value / HARD[name][kept]) / (err / value))
    every = np.concatenate([np.array(v) for v in z.values()])
    assert len(z["N"]) == 18 and len(z["s"]) >= 12, {k: len(v) for k, v in z.items()}
    for name, values in z.items():
        if len(values) >= 6:
            assert math.sqrt(np.mean(np.square(values))) <= 1.3, (name, np.round(values, 2))
    assert np.count_nonzero(np.abs(every) > 3.0) <= 1, {k: np.round(v, 2) for k, v in z.items()}


def test_a_bound_is_below_the_truth_only_at_its_confidence_rate(hard: list[Any]) -> None:
    """Every process reported 0 has a bound (the clusters' upper limits, 95 % for all of them
    together; for the Gauss-Markov sigma, over every T from the shortest to the longest tau): here
    every process is there, so a bound below its truth may happen in at most 5 % of the cases."""
    below, unresolved = 0, 0
    for r in hard:
        truth = np.column_stack([HARD["N"], HARD["s"], HARD["K"]])
        missing = ~r.resolved
        unresolved += int(np.count_nonzero(missing))
        below += int(np.count_nonzero(missing & (r.upper_bound < truth)))
        assert np.all(r.upper_bound >= np.column_stack([r.white, r.gm_sigma, r.random_walk]))
    assert below <= max(1, round(0.05 * unresolved)), (below, unresolved)


def test_a_dropped_process_is_said_with_what_it_did_to_the_others(
    hard: list[Any], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    said = [w for r in hard for w in r.warnings if "is not resolved" in w]
    assert said, "no fit of the hard sensor dropped a process it shows"
    names = {"white noise": 0, "the Gauss-Markov bias": 1, "the random walk": 2}
    for r in hard:
        for w in r.warnings:
            if "is not resolved" not in w:
                continue
            axis, rest = w.split(": ", 1)
            process = next(p for name, p in names.items() if rest.startswith(name))
            assert not r.resolved[AXES.index(axis), process], w
            assert "reported 0; without it " in rest and "sigma)" in rest and "standard errors include the move" in rest
    # the command prints them
    seed = HARD_SEEDS[next(i for i, r in enumerate(hard) if any("is not resolved" in w for w in r.warnings))]
    path = write_csv(
        tmp_path / "hard.csv", synthesize(108_000, 10.0, HARD["N"], HARD["s"], HARD["T"], HARD["K"], seed=seed)
    )
    assert cli.main(["allan", str(path), "--out", str(tmp_path / "out"), "--no-plot"]) == 0
    printed = capsys.readouterr().out
    assert "warning: " in printed and "is not resolved" in printed


#: A still sensor for 10 s, to run the pasted block through the statistics.
STILL = """
duration_s = 10.0
step_s = 0.01
output_every = 100

[initial]
attitude_deg = [0.0, 0.0, 0.0]
velocity_m_s = [0.0, 0.0, 0.0]

[[flight.segment]]
duration_s = 10.0
accel_m_s2 = [0.0, 0.0, 0.0]
rate_deg_s = [0.0, 0.0, 0.0]

[uncertainty]
distribution = "normal"
"""


@pytest.mark.parametrize("which", ["white", "full"])
def test_the_printed_block_is_taken_by_sins_stats(
    which: str, request: pytest.FixtureRequest, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The block of a white-noise record (every bias 0, T 0) and of one with every process resolved,
    from uncertainty_toml() into sins.statistics and from the command's output into sins stats."""
    result = request.getfixturevalue(which)
    scenario = sins.Scenario.from_toml_str(STILL + "\n" + result.uncertainty_toml())
    stats = sins.statistics(scenario, at="end")
    assert stats is not None
    log = synthesize(
        18_000, 10.0, TRUTH["N"], TRUTH["s"] if which == "full" else np.zeros(6), TRUTH["T"], np.zeros(6), seed=21
    )
    path = write_csv(tmp_path / "static.csv", log)
    assert cli.main(["allan", str(path), "--out", str(tmp_path / "allan"), "--no-plot"]) == 0
    printed = capsys.readouterr().out
    block = printed[printed.index("# Fitted by sins allan") : printed.index("wrote ")]
    toml_path = tmp_path / "still.toml"
    toml_path.write_text(STILL + "\n" + block, encoding="utf-8")
    assert cli.main(["stats", str(toml_path), "--out", str(tmp_path / "stats"), "--no-plot"]) == 0, capsys.readouterr()


# --------------------------------------------------------------------------------------------
# The block to paste and the files


def test_the_uncertainty_block_parses_and_converts_back_to_the_si_fit(full: Any) -> None:
    doc = tomllib.loads(full.uncertainty_toml())
    gyro, accel = doc["uncertainty"]["gyro"], doc["uncertainty"]["accelerometer"]
    assert list(gyro) == [
        "angle_random_walk_deg_rt_h",
        "bias_instability_deg_h",
        "bias_correlation_s",
        "rate_random_walk_deg_h_rt_h",
    ]
    assert list(accel) == [
        "velocity_random_walk_m_s_rt_h",
        "bias_instability_m_s2",
        "bias_correlation_s",
        "acceleration_random_walk_m_s2_rt_h",
    ]
    # the conversions of docs/METHOD.md section 8, written out here
    si = {
        "angle_random_walk_deg_rt_h": (DEG / 60.0, full.white[3:]),
        "bias_instability_deg_h": (DEG / 3600.0, full.gm_sigma[3:]),
        "rate_random_walk_deg_h_rt_h": (DEG / 3600.0 / 60.0, full.random_walk[3:]),
    }
    for key, (factor, expected) in si.items():
        assert np.allclose(np.array(gyro[key]) * factor, expected, rtol=6e-4), key
    assert np.allclose(gyro["bias_correlation_s"], full.gm_time_s[3:], rtol=6e-4)
    assert np.allclose(np.array(accel["velocity_random_walk_m_s_rt_h"]) / 60.0, full.white[:3], rtol=6e-4)
    assert np.allclose(accel["bias_instability_m_s2"], full.gm_sigma[:3], rtol=6e-4)
    assert np.allclose(accel["bias_correlation_s"], full.gm_time_s[:3], rtol=6e-4)
    assert np.allclose(np.array(accel["acceleration_random_walk_m_s2_rt_h"]) / 60.0, full.random_walk[:3], rtol=6e-4)
    for table in (gyro, accel):
        assert all(isinstance(v, float) for values in table.values() for v in values)


def test_allan_csv_has_the_documented_header_and_the_fit(tmp_path: Path, full: Any) -> None:
    path = tmp_path / "allan.csv"
    full.to_csv(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    header = lines[0].split(",")
    axes = ["ax_m_s2", "ay_m_s2", "az_m_s2", "wx_rad_s", "wy_rad_s", "wz_rad_s"]
    expected = ["tau_s"]
    for block in ("adev", "adev_low", "adev_high", "fit", "fit_white", "fit_gm", "fit_rw"):
        expected += [f"{block}_{a}" for a in axes]
    expected += [f"edf_{a}" for a in ("ax", "ay", "az", "wx", "wy", "wz")]
    assert header == expected
    table = np.loadtxt(lines[1:], delimiter=",")
    assert table.shape == (len(full.tau_s), len(expected))
    column = {name: table[:, i] for i, name in enumerate(header)}
    assert np.array_equal(column["tau_s"], full.tau_s)
    assert np.array_equal(column["adev_wy_rad_s"], full.adev[:, 4])
    parts = [column[f"fit_{p}_az_m_s2"] for p in ("white", "gm", "rw")]
    assert np.allclose(column["fit_az_m_s2"] ** 2, sum(p**2 for p in parts))
    # the white line at 1 s is N, the random-walk line at 3 s is K
    assert np.allclose(column["fit_white_wx_rad_s"] * np.sqrt(column["tau_s"]), full.white[3])
    assert np.allclose(column["fit_rw_wx_rad_s"] * np.sqrt(3.0 / column["tau_s"]), full.random_walk[3])


def test_results_are_read_only(white: Any) -> None:
    with pytest.raises(ValueError):
        white.adev[0, 0] = 1.0
    with pytest.raises(AttributeError):
        white.white = np.zeros(6)


# --------------------------------------------------------------------------------------------
# Bad input


def _csv_text(rows: int = 1200, rate_hz: float = 10.0, seed: int = 3) -> tuple[list[str], dict[str, np.ndarray]]:
    log = white_log(n=rows, seed=seed)
    table = np.column_stack([log["t_s"], log["accel_m_s2"], log["rate_rad_s"]])
    return ["# static", HEADER, *(",".join(f"{v:.12g}" for v in row) for row in table)], log


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda lines: lines.__setitem__(12, lines[12].replace(lines[12].split(",")[5], "nan", 1)), "line 13, column"),
        (lambda lines: lines.__setitem__(12, "0.5," + ",".join(lines[12].split(",")[1:])), "line 13, column t_s"),
        (lambda lines: lines.pop(500), "line 501, column t_s: the step from 49.7 s to 49.9 s is 0.2 s"),
        (lambda lines: lines.__setitem__(40, lines[40] + ",1"), "line 41: 8 fields, expected 7"),
        (lambda lines: lines.__setitem__(40, lines[40].replace(",", ",x", 1)), "line 41, column ax_m_s2"),
        (lambda lines: lines.__setitem__(1, HEADER.replace("wz_rad_s", "wz")), "line 2, column header: expected"),
        (lambda lines: lines.__delitem__(slice(900, None)), "898 samples; the Allan deviation needs at least 1000"),
    ],
    ids=["non-finite", "negative-step", "gap", "fields", "not-a-number", "header", "too-short"],
)
def test_a_bad_csv_is_a_sins_error_naming_the_line_and_column(tmp_path: Path, edit: Any, message: str) -> None:
    lines, _ = _csv_text()
    edit(lines)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(sins.SinsError, match="flight CSV .*bad.csv: ") as e:
        sins.allan(path)
    assert message in str(e.value)


def test_a_negative_step_names_the_times(tmp_path: Path) -> None:
    lines, _ = _csv_text()
    lines[12] = "0.5," + ",".join(lines[12].split(",")[1:])
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(sins.SinsError, match=r"line 13, column t_s: time 0\.5 s does not increase after 0\.9 s"):
        sins.allan(path)


def _moved(log: dict[str, np.ndarray], what: str) -> dict[str, np.ndarray]:
    accel, rate = log["accel_m_s2"].copy(), log["rate_rad_s"].copy()
    if what == "tilted":  # turned by 30 deg about x half way
        c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
        half = len(accel) // 2
        accel[half:, 1], accel[half:, 2] = (
            c * accel[half:, 1] - s * accel[half:, 2],
            s * accel[half:, 1] + c * accel[half:, 2],
        )
    elif what == "turning":  # 10 deg/s about y for 3 s
        rate[600:630, 1] += 10.0 * DEG
    elif what == "spinning":  # 6 deg/s all along
        rate[:, 2] += 6.0 * DEG
    elif what == "accelerating":
        accel[300:320, 2] += 3.0
    return dict(log, accel_m_s2=accel, rate_rad_s=rate)


@pytest.mark.parametrize(
    ("what", "message"),
    [
        (
            "tilted",
            r"column accel_m_s2\[:, 0\]..accel_m_s2\[:, 2\]: the specific force over the samples \d+..\d+ "
            r"\(t = [\d.]+..[\d.]+ s\) points 15 deg away from the record's mean direction, more than 5 deg",
        ),
        ("turning", r"index 6[01]0, column rate_rad_s\[:, 1\]: the mean rate over the samples 6[01]0..6[01]9"),
        ("spinning", r"column rate_rad_s\[:, 2\]: the record's mean rate is 6 deg/s, more than 5 deg/s"),
        ("accelerating", r"index 3[01]0, column accel_m_s2.*\|a\| = 12.8"),
    ],
)
def test_a_record_that_is_not_static_is_refused(what: str, message: str) -> None:
    _, log = _csv_text()
    with pytest.raises(sins.SinsError, match=message) as e:
        sins.allan(_moved(log, what))
    assert "not a static record" in str(e.value)


def test_a_gravity_compensated_record_is_named_at_its_first_line_and_accepted_when_said(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines, log = _csv_text()
    compensated = dict(log, accel_m_s2=log["accel_m_s2"] - [0.0, 0.0, G])
    path = write_csv(tmp_path / "compensated.csv", compensated)  # line 1 a comment, 2 the header
    with pytest.raises(
        sins.SinsError,
        match=r"compensated.csv: line 3, column ax_m_s2..az_m_s2: the record's mean "
        r"specific force has \|a\| = 0.0\d+ m/s\^2, .*gravity looks removed.*gravity_removed=True "
        r"\(sins allan --gravity-removed\)",
    ):
        sins.allan(path)
    base = sins.allan(log)
    said = sins.allan(path, gravity_removed=True)
    assert np.allclose(said.adev, base.adev, rtol=1e-6)
    # a record with gravity said to have none is refused the other way round
    with pytest.raises(
        sins.SinsError,
        match=r"line 3, .*\|a\| = 9.8\d* m/s\^2, more than 1 m/s\^2 from 0: the record "
        "measures gravity",
    ):
        sins.allan(write_csv(tmp_path / "plain.csv", log), gravity_removed=True)
    with pytest.raises(TypeError, match="gravity_removed must be a bool"):
        sins.allan(log, gravity_removed="yes")
    # and the command line
    assert cli.main(["allan", str(path), "--out", str(tmp_path / "a"), "--no-plot"]) == 2
    assert "--gravity-removed" in capsys.readouterr().err
    assert cli.main(["allan", str(path), "--out", str(tmp_path / "b"), "--no-plot", "--gravity-removed"]) == 0


def test_samples_quantised_as_coarsely_as_their_noise_are_warned() -> None:
    log = white_log(n=8000, seed=6)
    coarse = dict(log, accel_m_s2=np.round(log["accel_m_s2"] / 0.01) * 0.01)  # 0.01 m/s^2 steps, noise 0.004
    r = sins.allan(coarse)
    quantised = [w for w in r.warnings if "quantised" in w]
    assert [w.split(":")[0] for w in quantised] == ["ax", "ay", "az"], r.warnings
    assert "quantised to 0.01 " in quantised[0]
    # a fine grid (a 1e-7 LSB under a 4e-3 noise) is the sensor's noise, not the quantiser's
    fine = dict(log, accel_m_s2=np.round(log["accel_m_s2"] / 1e-7) * 1e-7)
    assert not [w for w in sins.allan(fine).warnings if "quantised" in w]


@pytest.mark.parametrize(
    ("log", "error", "message"),
    [
        (
            {"t_s": np.arange(2000.0), "accel_m_s2": np.zeros((2000, 2)), "rate_rad_s": np.zeros((2000, 3))},
            sins.SinsError,
            r"log: accel_m_s2 has shape \(2000, 2\); expected \(T, 3\)",
        ),
        (
            {"t_s": np.arange(2000.0), "accel_m_s2": np.zeros((2000, 3)), "rate_rad_s": np.zeros((1999, 3))},
            sins.SinsError,
            "have 2000, 2000 and 1999 rows",
        ),
        ({"t_s": np.arange(2000.0), "accel_m_s2": np.zeros((2000, 3))}, sins.SinsError, "exactly one of rate_rad_s"),
        ({"t_s": np.arange(2000.0), "accel": 1, "rate_rad_s": 1}, sins.SinsError, "unknown key 'accel'"),
        (
            {"t_s": "abc", "accel_m_s2": np.zeros((2000, 3)), "rate_rad_s": np.zeros((2000, 3))},
            TypeError,
            r"log\['t_s'\] must be an array of numbers",
        ),
        (42, TypeError, "log must be a path"),
        ([1.0, 2.0], TypeError, "not list"),
    ],
    ids=["shape", "lengths", "no-rate", "unknown-key", "not-numbers", "int", "list"],
)
def test_bad_dicts_and_types(log: Any, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        sins.allan(log)


def test_non_finite_values_in_a_dict_name_the_index_and_column() -> None:
    _, log = _csv_text()
    log["rate_rad_s"][77, 2] = np.inf
    with pytest.raises(sins.SinsError, match=r"log: index 77, column rate_rad_s\[:, 2\]: inf is not finite"):
        sins.allan(log)


def test_bad_taus() -> None:
    _, log = _csv_text(rows=2000)
    with pytest.raises(TypeError, match="taus must be a sequence"):
        sins.allan(log, taus="octave")
    with pytest.raises(sins.SinsError, match=r"taus\[1\] = 100.0 s is outside 0.1..50 s"):
        sins.allan(log, taus=[1.0, 100.0])
    with pytest.raises(sins.SinsError, match=r"taus\[0\] = 0.01 s is outside"):
        sins.allan(log, taus=[0.01])


def test_a_missing_file_is_a_sins_error(tmp_path: Path) -> None:
    with pytest.raises(sins.SinsError, match="missing.csv: No such file"):
        sins.allan(tmp_path / "missing.csv")


# --------------------------------------------------------------------------------------------
# The command line


@pytest.fixture(scope="module")
def log_csv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """30 min at 10 Hz with all three processes (enough for the command; not an accuracy test)."""
    folder = tmp_path_factory.mktemp("allan")
    return write_csv(
        folder / "static.csv", synthesize(18_000, 10.0, TRUTH["N"], TRUTH["s"], np.full(6, 30.0), TRUTH["K"], seed=4)
    )


def test_the_command_writes_allan_csv_and_png_and_prints_the_block(
    tmp_path: Path, log_csv: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    pytest.importorskip("matplotlib")
    out = tmp_path / "out"
    assert cli.main(["allan", str(log_csv), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert (out / "allan.csv").read_text(encoding="utf-8").startswith("tau_s,adev_ax_m_s2,")
    assert (out / "allan.png").read_bytes().startswith(b"\x89PNG")
    assert "18000 samples at 10 Hz (1800 s)" in printed
    assert "axis  white N" in printed
    block = printed[printed.index("# Fitted by sins allan") : printed.index("wrote ")]
    doc = tomllib.loads(block)
    assert set(doc["uncertainty"]) == {"gyro", "accelerometer"}
    # --no-plot: the csv only, and the earlier figure is removed (one run's results per folder)
    assert cli.main(["allan", str(log_csv), "--out", str(out), "--no-plot"]) == 0
    assert (out / "allan.csv").exists() and not (out / "allan.png").exists()


def test_the_command_exits_2_on_a_bad_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lines, _ = _csv_text()
    lines[100] = lines[100].replace(lines[100].split(",")[4], "inf", 1)
    path = tmp_path / "bad.csv"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    assert cli.main(["allan", str(path), "--out", str(tmp_path / "out"), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "sins: error: flight CSV" in err and "line 101, column wx_rad_s: 'inf' is not finite" in err
    assert "Traceback" not in err
    assert not (tmp_path / "out" / "allan.csv").exists()


def test_without_allantools_the_command_exits_2_saying_how_to_install_it(
    tmp_path: Path, log_csv: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setitem(sys.modules, "allantools", None)  # import allantools raises ImportError
    assert cli.main(["allan", str(log_csv), "--out", str(tmp_path / "out"), "--no-plot"]) == 2
    err = capsys.readouterr().err
    assert "sins: error: sins allan needs allantools and scipy" in err and "sins[allan]" in err
    with pytest.raises(sins.AllanUnavailable, match="pip install 'sins\\[allan\\]'"):
        sins.allan(white_log(n=2000))
