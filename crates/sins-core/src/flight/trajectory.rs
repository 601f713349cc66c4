//! A flight given as a trajectory: inertial position `R(t)` and attitude `A(t)` samples, fitted with
//! smooth curves, from which the sensor truth follows as `W = A^T (R'' - g(R))` and
//! `omega = vee(A^T A')` (docs/METHOD.md section 9).
//!
//! Finite differences of the samples would lose two orders for `R''`, and the rounding of the
//! samples (1e-9 m at 7000 km) divided by the squared spacing would swamp it. Instead each piece
//! between samples k and k+1 blends the degree-5 polynomials `P_k`, `P_k+1` through the six
//! samples nearest each end (their coefficients from Fornberg's weights):
//! `R = P_k + beta(u) (P_k+1 - P_k)`, `u = (t - t_k)/dt`, `beta = 10u^3 - 15u^4 + 6u^5`. Since
//! `beta'` and `beta''` vanish at both ends, the pieces share value, slope and curvature at every
//! knot (those of the local polynomial there): `R''`, and hence `W`, is continuous. Both
//! polynomials are accurate to O(dt^6), so `R` is, and `R''` to O(dt^4); and because the two share
//! five samples, their difference, which `beta''` multiplies by `1/dt^2`, carries little of the
//! samples' rounding (a quintic Hermite built from the knot derivatives alone amplified it 60-fold).
//!
//! The attitude lives on SO(3): on the piece from sample k, `A(t) = A_k exp(skew(r(t)))` with `r` a
//! quintic Hermite in the rotation vector, `r(t_k) = 0`, `r(t_k+1) = log(A_k^T A_k+1)`. Its knot
//! derivatives are the body rate `omega_k` and its derivative, taken once per knot from the degree-5
//! polynomial through the rotation vectors `log(A_k^T A_j)` of the six nearest samples (at
//! `r = 0`, `omega = r'` and `omega' = r''`), and carried to the far end through the right Jacobian
//! `J_r` of the exponential (`omega = J_r(r) r'`). So `omega` and `omega'` are continuous at every
//! knot, and `omega` is evaluated from the curve's analytic derivative, never from differences.
use crate::error::{finite, Result, SinsError};
use crate::model::BodyInputs;
use crate::model::Gravity;
use crate::model::NavState;
use crate::model::{rotation_exp, rotation_log};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};
use std::sync::Arc;

/// The fewest samples a trajectory needs: one six-point stencil for the knot derivatives.
pub const MIN_TRAJECTORY_SAMPLES: usize = 6;
/// Points in the stencil of the knot derivatives (a degree-5 polynomial).
const STENCIL: usize = 6;
/// Largest accepted `| |q| - 1 |` of a given quaternion.
pub const QUATERNION_NORM_TOLERANCE: f64 = 1e-6;
/// Largest rotation between consecutive attitude samples, rad (30 deg). A stencil spans five
/// intervals, and its rotation vectors relative to its knot must stay below pi to be unique.
pub const MAX_SAMPLE_ROTATION_RAD: f64 = std::f64::consts::PI / 6.0;

/// The attitude samples of a trajectory, body to inertial.
#[derive(Debug, Clone, Copy)]
pub enum AttitudeSamples<'a> {
    /// `[psi, theta, gamma]` of eq. (2), rad.
    AnglesRad(&'a [[f64; 3]]),
    /// Unit quaternions `[q0, q1, q2, q3]`, scalar first, body to inertial (`v_I = q v_B q*`).
    Quaternions(&'a [[f64; 4]]),
    /// Body-to-inertial direction-cosine matrices (each checked to be a rotation).
    Dcm(&'a [Matrix3<f64>]),
}

/// The fitted state at one instant, inertial frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrajectoryPoint {
    /// Position `R`, m.
    pub r_m: Vector3<f64>,
    /// Velocity `R'`, m/s.
    pub v_m_s: Vector3<f64>,
    /// Kinematic acceleration `R''`, m/s^2.
    pub accel_m_s2: Vector3<f64>,
    /// Attitude `A`, body to inertial.
    pub a: Matrix3<f64>,
    /// Body rate `omega = vee(A^T A')`, rad/s (body axes).
    pub rate_rad_s: Vector3<f64>,
}

/// One piece between samples k and k+1: polynomial coefficients in `tau = t - t_k`, lowest first.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Piece {
    t0_s: f64,
    /// `1 / (t_k+1 - t_k)`, 1/s.
    inverse_length: f64,
    /// Per axis, `P_k` and the difference `P_k+1 - P_k`.
    position: [[[f64; 6]; 2]; 3],
    rotation: [[f64; 6]; 3],
    a0: Matrix3<f64>,
}

/// Smooth curves through trajectory samples; see the module doc for the fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    pieces: Vec<Piece>,
    end_s: f64,
    initial_velocity_m_s: Vector3<f64>,
    noise: SampleNoise,
    /// The largest gap between the fit and its own samples, in position (m) and attitude (rad).
    residual: (f64, f64),
    /// What the samples came from, for messages (the CSV's path, or the inline arrays).
    source: String,
}

/// How far the samples scatter about a smooth curve, estimated from the samples themselves, and
/// what that scatter becomes in the derived sensor truth (docs/METHOD.md section 9).
///
/// The fit interpolates: it passes through every sample (its residual there is zero by
/// construction), so it follows any noise or rounding of the samples and its second derivative
/// amplifies it by about `1/dt^2`. The scatter is estimated from the sixth divided differences of
/// seven consecutive samples, normalised to unit noise gain: they annihilate every polynomial of
/// degree 5, so a smooth flight leaves almost nothing in them (`dt^6 R^(6)`) and white noise of
/// sigma `s` leaves sigma `s`. The median of their `|value|`, over 0.6745 (the median of `|N(0, 1)|`),
/// is robust to a few places where the flight itself changes abruptly.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SampleNoise {
    /// The sigma of the position samples about a smooth curve, m: the largest over the three axes.
    pub position_m: f64,
    /// The same for the attitude samples (each component of the rotation vector), rad.
    pub attitude_rad: f64,
    /// The RMS error of the fitted `R''` (and so of `W`, in magnitude) that white noise of the
    /// estimated sigma on each axis gives through the fit's own weights, over the pieces at
    /// `u = 0, 1/4, 1/2, 3/4`, m/s^2.
    pub accel_m_s2: f64,
    /// The RMS error of the fitted body rate at the samples from white attitude noise of the
    /// estimated sigma (the weights of the knot rates), rad/s.
    pub rate_rad_s: f64,
}

/// Fewest samples for an estimate of the scatter: one window of seven (six give no redundancy).
const NOISE_WINDOW: usize = 7;
/// The median of `|N(0, 1)|`: a robust sigma is the median of `|x|` over it.
const HALF_NORMAL_MEDIAN: f64 = 0.674_489_750_196_081_7;

/// The weights of the sixth divided difference of seven samples at `x`, scaled to unit Euclidean
/// norm: `sum_j c_j p(x_j) = 0` for every polynomial `p` of degree 5, and white noise of sigma `s`
/// gives sigma `s`.
fn annihilator(x: &[f64; NOISE_WINDOW]) -> [f64; NOISE_WINDOW] {
    let mut c: [f64; NOISE_WINDOW] =
        std::array::from_fn(|j| 1.0 / (0..NOISE_WINDOW).filter(|&i| i != j).map(|i| x[j] - x[i]).product::<f64>());
    let norm = c.iter().map(|v| v * v).sum::<f64>().sqrt();
    for v in &mut c {
        *v /= norm;
    }
    c
}

/// The robust sigma of `values` (median of `|v|` over [`HALF_NORMAL_MEDIAN`]); 0 for none.
fn robust_sigma(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    let middle = values.len() / 2;
    let (_, median, _) = values.select_nth_unstable_by(middle, |a, b| a.abs().total_cmp(&b.abs()));
    median.abs() / HALF_NORMAL_MEDIAN
}

/// The per-axis sigmas of the scatter of `samples` about a smooth curve (see [`SampleNoise`]):
/// each window of seven is taken relative to its middle sample, which keeps the rounding of the
/// sums below that of the samples.
fn scatter_per_axis(t_s: &[f64], samples: &[Vector3<f64>]) -> [f64; 3] {
    let windows = samples.len().saturating_sub(NOISE_WINDOW - 1);
    let mut per_axis: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(windows));
    for k in 0..windows {
        let mid = k + NOISE_WINDOW / 2;
        let c = annihilator(&std::array::from_fn(|j| t_s[k + j] - t_s[mid]));
        let d: Vector3<f64> = (0..NOISE_WINDOW).map(|j| c[j] * (samples[k + j] - samples[mid])).sum();
        for (axis, values) in per_axis.iter_mut().enumerate() {
            values.push(d[axis]);
        }
    }
    per_axis.map(|mut v| robust_sigma(&mut v))
}

/// The root-mean-square gain of the fitted `R''` to white noise of unit sigma on one axis's
/// samples, 1/s^2: the fit is linear in the samples, so on each piece `R''(t) = sum_m g_m(t) x_m`
/// over the samples of its two stencils, and the noise's variance is `sum_m g_m^2`; averaged over
/// the pieces at `u = 0, 1/4, 1/2, 3/4`.
fn accel_noise_gain(t_s: &[f64]) -> f64 {
    let n = t_s.len();
    let factorial = [1.0, 1.0, 2.0, 6.0, 24.0, 120.0];
    let mut sum_squares = 0.0;
    let mut points = 0.0;
    for k in 0..n - 1 {
        let (near, far) = (stencil_start(k, n), stencil_start(k + 1, n));
        let coefficients = |j0: usize| {
            let w = fornberg_weights(&std::array::from_fn(|j| t_s[j0 + j] - t_s[k]), 0.0);
            move |m: usize| -> [f64; 6] {
                if (j0..j0 + STENCIL).contains(&m) {
                    std::array::from_fn(|p| w[m - j0][p] / factorial[p])
                } else {
                    [0.0; 6]
                }
            }
        };
        let (p_of, q_of) = (coefficients(near), coefficients(far));
        let inverse_length = 1.0 / (t_s[k + 1] - t_s[k]);
        for u in [0.0, 0.25, 0.5, 0.75] {
            let tau = u / inverse_length;
            let beta = blend(u, inverse_length);
            for m in near..far + STENCIL {
                let (p, q) = (p_of(m), q_of(m));
                let d: [f64; 6] = std::array::from_fn(|i| q[i] - p[i]);
                let (p, d) = (horner(&p, tau), horner(&d, tau));
                let g = p[2] + beta[2] * d[0] + 2.0 * beta[1] * d[1] + beta[0] * d[2];
                sum_squares += g * g;
            }
            points += 1.0;
        }
    }
    (sum_squares / points).sqrt()
}

/// The root-mean-square gain of the knot rates to white noise of unit sigma on one component of
/// the attitude samples' rotation vectors, 1/s (the first-derivative weights of each knot's stencil).
fn rate_noise_gain(t_s: &[f64]) -> f64 {
    let n = t_s.len();
    let sum_squares: f64 = (0..n)
        .map(|k| {
            let j0 = stencil_start(k, n);
            let w = fornberg_weights(&std::array::from_fn(|j| t_s[j0 + j] - t_s[k]), 0.0);
            w.iter().map(|wj| wj[1] * wj[1]).sum::<f64>()
        })
        .sum();
    (sum_squares / n as f64).sqrt()
}

/// The [`SampleNoise`] of a trajectory's samples.
fn sample_noise(t_s: &[f64], position_m: &[[f64; 3]], dcm: &[Matrix3<f64>]) -> SampleNoise {
    let positions: Vec<Vector3<f64>> = position_m.iter().map(|r| Vector3::from(*r)).collect();
    let position = scatter_per_axis(t_s, &positions);
    // The attitudes as rotation vectors relative to each window's middle sample: a window of
    // seven turns by at most 90 deg (the 30 deg limit between samples), so they are unique.
    let windows = t_s.len().saturating_sub(NOISE_WINDOW - 1);
    let mut per_axis: [Vec<f64>; 3] = std::array::from_fn(|_| Vec::with_capacity(windows));
    for k in 0..windows {
        let mid = k + NOISE_WINDOW / 2;
        let c = annihilator(&std::array::from_fn(|j| t_s[k + j] - t_s[mid]));
        let d: Vector3<f64> =
            (0..NOISE_WINDOW).map(|j| c[j] * rotation_log(&(dcm[mid].transpose() * dcm[k + j]))).sum();
        for (axis, values) in per_axis.iter_mut().enumerate() {
            values.push(d[axis]);
        }
    }
    let attitude = per_axis.map(|mut v| robust_sigma(&mut v));
    let norm = |s: [f64; 3]| s.iter().map(|v| v * v).sum::<f64>().sqrt();
    SampleNoise {
        position_m: position.iter().copied().fold(0.0, f64::max),
        attitude_rad: attitude.iter().copied().fold(0.0, f64::max),
        accel_m_s2: accel_noise_gain(t_s) * norm(position),
        rate_rad_s: rate_noise_gain(t_s) * norm(attitude),
    }
}

/// The weights of the derivatives 0..=5 at `z` of the polynomial through `(x_j, f_j)`
/// (B. Fornberg, "Generation of finite difference formulas on arbitrarily spaced grids", Math.
/// Comp. 51, 1988): `f^(m)(z) = sum_j w[j][m] f_j`, exact for the degree-5 polynomial.
fn fornberg_weights(x: &[f64; STENCIL], z: f64) -> [[f64; STENCIL]; STENCIL] {
    let mut c = [[0.0; STENCIL]; STENCIL];
    let (mut c1, mut c4) = (1.0, x[0] - z);
    c[0][0] = 1.0;
    for i in 1..STENCIL {
        let mn = i.min(STENCIL - 1);
        let (mut c2, c5) = (1.0, c4);
        c4 = x[i] - z;
        for j in 0..i {
            let c3 = x[i] - x[j];
            c2 *= c3;
            if j == i - 1 {
                for k in (1..=mn).rev() {
                    c[i][k] = c1 * (k as f64 * c[i - 1][k - 1] - c5 * c[i - 1][k]) / c2;
                }
                c[i][0] = -c1 * c5 * c[i - 1][0] / c2;
            }
            for k in (1..=mn).rev() {
                c[j][k] = (c4 * c[j][k] - k as f64 * c[j][k - 1]) / c3;
            }
            c[j][0] = c4 * c[j][0] / c3;
        }
        c1 = c2;
    }
    c
}

/// First index of the six-sample stencil of knot `k` among `n` samples: centred as far as the ends
/// allow.
fn stencil_start(k: usize, n: usize) -> usize {
    k.saturating_sub(2).min(n - STENCIL)
}

/// The quintic on `[0, h]` with value, slope and curvature `(y0, v0, a0)` at 0 and `(y1, v1, a1)`
/// at `h`, as coefficients of `tau^0 .. tau^5`.
fn quintic_hermite(h: f64, [y0, v0, a0]: [f64; 3], [y1, v1, a1]: [f64; 3]) -> [f64; 6] {
    let d = y1 - (y0 + v0 * h + 0.5 * a0 * h * h);
    let e = v1 - (v0 + a0 * h);
    let f = a1 - a0;
    let (h2, h3) = (h * h, h * h * h);
    [
        y0,
        v0,
        0.5 * a0,
        (20.0 * d - 8.0 * e * h + f * h2) / (2.0 * h3),
        (-30.0 * d + 14.0 * e * h - 2.0 * f * h2) / (2.0 * h3 * h),
        (12.0 * d - 6.0 * e * h + f * h2) / (2.0 * h3 * h2),
    ]
}

/// The coefficients in `tau = t - t_s[k]` (lowest first) of the degree-5 polynomial through the
/// samples `j0 .. j0 + 6` of one axis. The sums run over the samples' offsets from sample k: the
/// weights of a derivative sum to zero, and offsets of a few hundred metres, not positions of
/// 7000 km, keep the rounding of the sums below that of the samples themselves.
fn local_polynomial(t_s: &[f64], values: &[[f64; 3]], axis: usize, j0: usize, k: usize) -> [f64; 6] {
    let x: [f64; STENCIL] = std::array::from_fn(|j| t_s[j0 + j] - t_s[k]);
    let w = fornberg_weights(&x, 0.0);
    let factorial = [1.0, 1.0, 2.0, 6.0, 24.0, 120.0];
    let origin = values[k][axis];
    let mut c: [f64; 6] = std::array::from_fn(|m| {
        (0..STENCIL).map(|j| w[j][m] * (values[j0 + j][axis] - origin)).sum::<f64>() / factorial[m]
    });
    c[0] += origin;
    c
}

/// The blend `beta(u) = 10u^3 - 15u^4 + 6u^5` and its first two derivatives in `tau = u dt`.
#[inline]
fn blend(u: f64, inverse_length: f64) -> [f64; 3] {
    let v = 1.0 - u;
    [
        u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * v * v * inverse_length,
        60.0 * u * v * (1.0 - 2.0 * u) * inverse_length * inverse_length,
    ]
}

/// Value and first two derivatives of a quintic at `tau` (Horner).
#[inline]
fn horner(c: &[f64; 6], tau: f64) -> [f64; 3] {
    let p = ((((c[5] * tau + c[4]) * tau + c[3]) * tau + c[2]) * tau + c[1]) * tau + c[0];
    let d1 = (((5.0 * c[5] * tau + 4.0 * c[4]) * tau + 3.0 * c[3]) * tau + 2.0 * c[2]) * tau + c[1];
    let d2 = ((20.0 * c[5] * tau + 12.0 * c[4]) * tau + 6.0 * c[3]) * tau + 2.0 * c[2];
    [p, d1, d2]
}

/// The coefficients of the right Jacobian `J_r(r) w = w - a r x w + b r x (r x w)`,
/// `a = (1 - cos t)/t^2`, `b = (t - sin t)/t^3`, with `alpha = a'(t)/t`, `beta = b'(t)/t` for its
/// derivative; series below 0.01 rad, where the closed forms cancel (truncation there ~1e-13).
fn jacobian_coefficients(theta: f64) -> (f64, f64, f64, f64) {
    let t2 = theta * theta;
    if theta < 1e-2 {
        (
            0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0,
            -1.0 / 12.0 + t2 / 180.0 - t2 * t2 / 6720.0,
            -1.0 / 60.0 + t2 / 1260.0 - t2 * t2 / 60480.0,
        )
    } else {
        let (s, c) = theta.sin_cos();
        let (t3, t4) = (t2 * theta, t2 * t2);
        let a = (1.0 - c) / t2;
        let b = (theta - s) / t3;
        let alpha = (s / t2 - 2.0 * (1.0 - c) / t3) / theta;
        let beta = ((1.0 - c) / t3 - 3.0 * (theta - s) / t4) / theta;
        (a, b, alpha, beta)
    }
}

/// `omega = J_r(r) r'`: the body rate of `A_k exp(skew(r))`.
#[inline]
fn right_jacobian_times(r: &Vector3<f64>, w: &Vector3<f64>) -> Vector3<f64> {
    let (a, b, _, _) = jacobian_coefficients(r.norm());
    let rw = r.cross(w);
    w - a * rw + b * r.cross(&rw)
}

/// The matrix `J_r(r)`.
fn right_jacobian(r: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_columns(&[
        right_jacobian_times(r, &Vector3::x()),
        right_jacobian_times(r, &Vector3::y()),
        right_jacobian_times(r, &Vector3::z()),
    ])
}

/// `(d/dt J_r(r(t))) r'` for `r' = v`: the term of `omega' = J_r r'' + (dJ_r/dt) r'` that the
/// curvature of the exponential adds.
fn jacobian_rate_term(r: &Vector3<f64>, v: &Vector3<f64>) -> Vector3<f64> {
    let (_, b, alpha, beta) = jacobian_coefficients(r.norm());
    let rv = r.cross(v);
    let along = r.dot(v);
    -alpha * along * rv + beta * along * r.cross(&rv) + b * v.cross(&rv)
}

/// The DCMs of the attitude samples, checking finite values and unit quaternions.
fn attitude_dcms(attitude: AttitudeSamples<'_>) -> Result<Vec<Matrix3<f64>>> {
    match attitude {
        AttitudeSamples::AnglesRad(angles) => angles
            .iter()
            .enumerate()
            .map(|(row, a)| {
                for (c, v) in a.iter().enumerate() {
                    finite(|| format!("flight.attitude_deg[{row}][{c}]"), *v)?;
                }
                Ok(crate::model::dcm_from_angles(&Vector3::from(*a)))
            })
            .collect(),
        AttitudeSamples::Quaternions(quaternions) => quaternions
            .iter()
            .enumerate()
            .map(|(row, q)| {
                for (c, v) in q.iter().enumerate() {
                    finite(|| format!("flight.quaternion[{row}][{c}]"), *v)?;
                }
                let q = Quaternion::new(q[0], q[1], q[2], q[3]);
                let norm = q.norm();
                if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
                    return Err(SinsError::OutOfRange {
                        field: format!("flight.quaternion[{row}]"),
                        value: norm,
                        reason: format!("a body-to-inertial quaternion has norm 1 (to {QUATERNION_NORM_TOLERANCE:e})"),
                    });
                }
                Ok(UnitQuaternion::from_quaternion(q).to_rotation_matrix().into_inner())
            })
            .collect(),
        AttitudeSamples::Dcm(dcms) => dcms
            .iter()
            .enumerate()
            .map(|(row, a)| {
                crate::model::check_rotation(&format!("flight.attitude[{row}]"), a)?;
                Ok(*a)
            })
            .collect(),
    }
}

impl Trajectory {
    /// Fits the curves through `position_m` (inertial, m) and `attitude` at `t_s` (s). Checks: at
    /// least [`MIN_TRAJECTORY_SAMPLES`], equal lengths, finite values, strictly increasing time,
    /// unit quaternions (to [`QUATERNION_NORM_TOLERANCE`]), and at most
    /// [`MAX_SAMPLE_ROTATION_RAD`] between consecutive attitudes. Errors name the 0-based sample.
    pub fn new(t_s: &[f64], position_m: &[[f64; 3]], attitude: AttitudeSamples<'_>) -> Result<Self> {
        let n = t_s.len();
        if n < MIN_TRAJECTORY_SAMPLES {
            return Err(SinsError::Invalid {
                field: "flight.t_s".into(),
                reason: format!("a trajectory has {n} sample(s); at least {MIN_TRAJECTORY_SAMPLES} are needed"),
            });
        }
        let attitude_len = match attitude {
            AttitudeSamples::AnglesRad(a) => a.len(),
            AttitudeSamples::Quaternions(q) => q.len(),
            AttitudeSamples::Dcm(a) => a.len(),
        };
        for (field, len) in [("flight.position_m", position_m.len()), ("flight.attitude", attitude_len)] {
            if len != n {
                return Err(SinsError::LengthMismatch { field: field.into(), expected: n, found: len });
            }
        }
        for (row, (t, r)) in t_s.iter().zip(position_m).enumerate() {
            finite(|| format!("flight.t_s[{row}]"), *t)?;
            for (c, v) in r.iter().enumerate() {
                finite(|| format!("flight.position_m[{row}][{c}]"), *v)?;
            }
            if row > 0 && *t <= t_s[row - 1] {
                return Err(SinsError::TimeNotIncreasing { row, t_s: *t, previous_s: t_s[row - 1] });
            }
        }
        let dcm = attitude_dcms(attitude)?;
        for k in 1..n {
            let angle = rotation_log(&(dcm[k - 1].transpose() * dcm[k])).norm();
            if angle > MAX_SAMPLE_ROTATION_RAD {
                return Err(SinsError::OutOfRange {
                    field: format!("flight.attitude[{k}]"),
                    value: angle.to_degrees(),
                    reason: format!(
                        "the rotation from the sample before, deg; at most {} deg between consecutive samples \
                         (sample faster)",
                        MAX_SAMPLE_ROTATION_RAD.to_degrees().round()
                    ),
                });
            }
        }

        // Knot body rates and their derivatives, one set per knot: at r = 0 (the knot itself)
        // omega = r' and omega' = r'' of the rotation vectors relative to the knot.
        let mut rate = vec![Vector3::zeros(); n];
        let mut rate_dot = vec![Vector3::zeros(); n];
        for k in 0..n {
            let j0 = stencil_start(k, n);
            // Local times keep the weights well conditioned far from t = 0.
            let x: [f64; STENCIL] = std::array::from_fn(|j| t_s[j0 + j] - t_s[k]);
            let w = fornberg_weights(&x, 0.0);
            for (j, wj) in w.iter().enumerate() {
                let phi = rotation_log(&(dcm[k].transpose() * dcm[j0 + j]));
                rate[k] += wj[1] * phi;
                rate_dot[k] += wj[2] * phi;
            }
        }
        let pieces = (0..n - 1)
            .map(|k| {
                let h = t_s[k + 1] - t_s[k];
                let rho = rotation_log(&(dcm[k].transpose() * dcm[k + 1]));
                // At the far end omega = J_r(rho) r' and omega' = J_r r'' + (dJ_r/dt) r'.
                let inverse = right_jacobian(&rho).try_inverse().unwrap_or_else(Matrix3::identity);
                let r_dot = inverse * rate[k + 1];
                let r_ddot = inverse * (rate_dot[k + 1] - jacobian_rate_term(&rho, &r_dot));
                let (near, far) = (stencil_start(k, n), stencil_start(k + 1, n));
                Piece {
                    t0_s: t_s[k],
                    inverse_length: 1.0 / h,
                    position: std::array::from_fn(|c| {
                        let p = local_polynomial(t_s, position_m, c, near, k);
                        let q = local_polynomial(t_s, position_m, c, far, k);
                        [p, std::array::from_fn(|m| q[m] - p[m])]
                    }),
                    rotation: std::array::from_fn(|c| {
                        quintic_hermite(h, [0.0, rate[k][c], rate_dot[k][c]], [rho[c], r_dot[c], r_ddot[c]])
                    }),
                    a0: dcm[k],
                }
            })
            .collect();
        let initial_velocity_m_s = Vector3::from_fn(|c, _| local_polynomial(t_s, position_m, c, 0, 0)[1]);
        let mut fit = Self {
            pieces,
            end_s: t_s[n - 1],
            initial_velocity_m_s,
            noise: sample_noise(t_s, position_m, &dcm),
            residual: (0.0, 0.0),
            source: "the inline trajectory (flight.position_m)".into(),
        };
        // An interpolant: zero at every sample but for rounding; measured, not assumed.
        let mut cursor = 0;
        for (k, (t, r)) in t_s.iter().zip(position_m).enumerate() {
            let p = fit.point(&mut cursor, *t);
            fit.residual.0 = fit.residual.0.max((p.r_m - Vector3::from(*r)).norm());
            fit.residual.1 = fit.residual.1.max(rotation_log(&(dcm[k].transpose() * p.a)).norm());
        }
        Ok(fit)
    }

    /// Names what the samples came from in messages (a CSV file's path).
    #[must_use]
    pub fn with_source(mut self, source: impl Into<String>) -> Self {
        self.source = source.into();
        self
    }

    /// What the samples came from: the CSV's path, or the inline arrays.
    #[must_use]
    pub fn source(&self) -> &str {
        &self.source
    }

    /// The scatter of the samples about a smooth curve and what it becomes in the fit's
    /// derivatives ([`SampleNoise`]).
    #[must_use]
    pub fn sample_noise(&self) -> SampleNoise {
        self.noise
    }

    /// The RMS over the samples (all but the last) of the fitted `|R''|` and of the specific
    /// force's magnitude `|R'' - g(R)|` under `gravity`, m/s^2.
    #[must_use]
    pub fn acceleration_rms(&self, gravity: &Gravity) -> (f64, f64) {
        let (mut kinematic, mut specific) = (0.0, 0.0);
        for p in &self.pieces {
            let r = Vector3::from_fn(|c, _| p.position[c][0][0]);
            let accel = Vector3::from_fn(|c, _| 2.0 * p.position[c][0][2]);
            kinematic += accel.norm_squared();
            specific += (accel - gravity.acceleration(&r)).norm_squared();
        }
        let count = self.pieces.len() as f64;
        ((kinematic / count).sqrt(), (specific / count).sqrt())
    }

    /// Replaces the fitted initial velocity `R'(t0)` by a given one (m/s, inertial): a simulation's
    /// own velocity is exact where the fit's is accurate to O(dt^5).
    #[must_use]
    pub fn with_initial_velocity(mut self, velocity_m_s: Vector3<f64>) -> Self {
        self.initial_velocity_m_s = velocity_m_s;
        self
    }

    /// Time of the first sample, s.
    #[must_use]
    pub fn start_s(&self) -> f64 {
        self.pieces[0].t0_s
    }

    /// Time of the last sample, s.
    #[must_use]
    pub fn end_s(&self) -> f64 {
        self.end_s
    }

    /// Number of samples.
    #[must_use]
    pub fn len(&self) -> usize {
        self.pieces.len() + 1
    }

    /// Always false: a trajectory has at least [`MIN_TRAJECTORY_SAMPLES`].
    #[must_use]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The nominal initial state: the first sample's position and attitude and the initial
    /// velocity (fitted, or given by [`Self::with_initial_velocity`]).
    #[must_use]
    pub fn initial_state(&self) -> NavState {
        let p = &self.pieces[0];
        NavState {
            r_m: Vector3::new(p.position[0][0][0], p.position[1][0][0], p.position[2][0][0]),
            v_m_s: self.initial_velocity_m_s,
            a: p.a0,
        }
    }

    /// The fitted state at `t_s`; `cursor` is the piece used last and is moved (forward or back)
    /// to the one holding `t_s`, so a run walks the pieces instead of searching them. Outside the
    /// samples the end pieces are extended (the duration check allows only rounding there).
    #[inline]
    #[must_use]
    pub fn point(&self, cursor: &mut usize, t_s: f64) -> TrajectoryPoint {
        let last = self.pieces.len() - 1;
        let mut i = (*cursor).min(last);
        while i < last && t_s >= self.pieces[i + 1].t0_s {
            i += 1;
        }
        while i > 0 && t_s < self.pieces[i].t0_s {
            i -= 1;
        }
        *cursor = i;
        let piece = &self.pieces[i];
        let tau = t_s - piece.t0_s;
        // R = P + beta D: R' = P' + beta' D + beta D', R'' = P'' + beta'' D + 2 beta' D' + beta D''.
        let beta = blend((tau * piece.inverse_length).clamp(0.0, 1.0), piece.inverse_length);
        let [x, y, z] = piece.position.map(|[p, d]| {
            let (p, d) = (horner(&p, tau), horner(&d, tau));
            [
                p[0] + beta[0] * d[0],
                p[1] + beta[1] * d[0] + beta[0] * d[1],
                p[2] + beta[2] * d[0] + 2.0 * beta[1] * d[1] + beta[0] * d[2],
            ]
        });
        let [rx, ry, rz] = piece.rotation.map(|c| horner(&c, tau));
        let r = Vector3::new(rx[0], ry[0], rz[0]);
        let r_dot = Vector3::new(rx[1], ry[1], rz[1]);
        TrajectoryPoint {
            r_m: Vector3::new(x[0], y[0], z[0]),
            v_m_s: Vector3::new(x[1], y[1], z[1]),
            accel_m_s2: Vector3::new(x[2], y[2], z[2]),
            a: piece.a0 * rotation_exp(&r),
            rate_rad_s: right_jacobian_times(&r, &r_dot),
        }
    }
}

/// A trajectory with the gravity that turns its acceleration into the sensor truth: the flight
/// form [`crate::Flight::Trajectory`].
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryFlight {
    /// The fitted curves, shared so that cloning a problem does not copy them.
    pub trajectory: Arc<Trajectory>,
    /// The gravity of the run (the problem's own; a run refuses any other).
    pub gravity: Gravity,
}

impl TrajectoryFlight {
    /// The sensor truth at `t_s`: `W = A^T (R'' - g(R))`, `omega = vee(A^T A')`.
    #[inline]
    #[must_use]
    pub fn inputs(&self, cursor: &mut usize, t_s: f64) -> BodyInputs {
        let p = self.trajectory.point(cursor, t_s);
        BodyInputs {
            accel_m_s2: p.a.transpose() * (p.accel_m_s2 - self.gravity.acceleration(&p.r_m)),
            rate_rad_s: p.rate_rad_s,
        }
    }
}

/// The implied acceleration noise of the fit, as a fraction of the flight's own acceleration,
/// above which a run warns: past it the derived specific force is no longer the flight's to 1 %,
/// and the error terms proportional to it (scale factors, non-orthogonalities) are off in
/// proportion.
pub const SAMPLE_NOISE_WARNING_RATIO: f64 = 0.01;
/// Implied acceleration noise below which a run never warns, m/s^2 (about 0.1 ug, below the bias
/// and noise of any navigation accelerometer): a flight with next to no acceleration (a straight
/// line without gravity) would otherwise compare the rounding of its samples with nothing.
pub const SAMPLE_NOISE_FLOOR_M_S2: f64 = 1e-6;

/// What a trajectory's samples do to the sensor truth derived from them: their scatter about a
/// smooth curve and the noise it puts into `W` and `omega`, against the flight's acceleration.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryFit {
    /// What the samples came from: the CSV's path, or the inline arrays.
    pub source: String,
    /// Number of samples.
    pub samples: usize,
    /// The estimated scatter and its effect on the fit's derivatives.
    pub noise: SampleNoise,
    /// The largest gap between the fit and its samples, m: the fit interpolates them, so this is
    /// rounding (the scatter is [`SampleNoise::position_m`]).
    pub residual_position_m: f64,
    /// The same in attitude (the rotation angle of `A_sample^T A_fit`), rad.
    pub residual_attitude_rad: f64,
    /// The flight's acceleration: the larger of the RMS over the samples of the fitted `|R''|`
    /// and of the specific force `|W| = |R'' - g(R)|`, m/s^2.
    pub accel_signal_m_s2: f64,
}

impl TrajectoryFlight {
    /// The [`TrajectoryFit`] of this flight, its signal under the flight's gravity.
    #[must_use]
    pub fn fit(&self) -> TrajectoryFit {
        let (kinematic, specific) = self.trajectory.acceleration_rms(&self.gravity);
        TrajectoryFit {
            source: self.trajectory.source().to_owned(),
            samples: self.trajectory.len(),
            noise: self.trajectory.sample_noise(),
            residual_position_m: self.trajectory.residual.0,
            residual_attitude_rad: self.trajectory.residual.1,
            accel_signal_m_s2: kinematic.max(specific),
        }
    }
}

impl TrajectoryFit {
    /// The implied acceleration noise over the flight's acceleration (0 when both are 0).
    #[must_use]
    pub fn accel_noise_ratio(&self) -> f64 {
        if self.noise.accel_m_s2 == 0.0 {
            0.0
        } else {
            self.noise.accel_m_s2 / self.accel_signal_m_s2
        }
    }

    /// The warning of [`SAMPLE_NOISE_WARNING_RATIO`] (above [`SAMPLE_NOISE_FLOOR_M_S2`]), naming
    /// the source and the numbers.
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        let ratio = self.accel_noise_ratio();
        if ratio <= SAMPLE_NOISE_WARNING_RATIO || self.noise.accel_m_s2 <= SAMPLE_NOISE_FLOOR_M_S2 {
            return Vec::new();
        }
        vec![format!(
            "{}: the position samples scatter about a smooth curve by {:.2e} m (sigma, from their sixth differences; \
             a rounding step q gives q/sqrt(12)), which the fit, an interpolant, passes on to the derived specific \
             force as {:.2e} m/s^2 (RMS), {:.1} % of the flight's acceleration ({:.3e} m/s^2 RMS; more than {} %): \
             write the samples at full precision, or smooth them first (docs/guide/launch-and-trajectories.md, \"Trajectories from logs\")",
            self.source,
            self.noise.position_m,
            self.noise.accel_m_s2,
            100.0 * ratio,
            self.accel_signal_m_s2,
            100.0 * SAMPLE_NOISE_WARNING_RATIO
        )]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::vee;

    #[test]
    fn fornberg_weights_differentiate_quintics_exactly() {
        let x = [-0.3, -0.1, 0.0, 0.2, 0.25, 0.6];
        let f = |t: f64| 1.0 - 2.0 * t + 0.5 * t.powi(3) + 3.0 * t.powi(5);
        let w = fornberg_weights(&x, 0.0);
        let d: [f64; 3] = std::array::from_fn(|m| (0..STENCIL).map(|j| w[j][m] * f(x[j])).sum());
        assert!((d[0] - 1.0).abs() < 1e-12 && (d[1] + 2.0).abs() < 1e-11 && d[2].abs() < 1e-9, "{d:?}");
    }

    #[test]
    fn quintic_hermite_meets_its_end_conditions() {
        let h = 0.7;
        let c = quintic_hermite(h, [1.0, -2.0, 0.5], [3.0, 4.0, -6.0]);
        assert_eq!(horner(&c, 0.0), [1.0, -2.0, 0.5]);
        let end = horner(&c, h);
        for (got, want) in end.iter().zip([3.0, 4.0, -6.0]) {
            assert!((got - want).abs() < 1e-12, "{end:?}");
        }
    }

    #[test]
    fn right_jacobian_gives_the_body_rate_of_the_exponential() {
        // omega = vee(A^T A') of A = exp(skew(r(t))), r(t) = r0 + t v, by central differences.
        for r0 in [Vector3::new(0.3, -0.5, 0.8), Vector3::new(1e-4, 2e-4, -3e-5)] {
            let v = Vector3::new(0.2, 0.1, -0.4);
            let a = |t: f64| rotation_exp(&(r0 + t * v));
            let e = 1e-6;
            let numeric = vee(&(a(0.0).transpose() * (a(e) - a(-e)) / (2.0 * e)));
            assert!((numeric - right_jacobian_times(&r0, &v)).norm() < 1e-9);
            // And its rate term: d/dt [J_r(r(t)) v] by central differences.
            let dj = (right_jacobian_times(&(r0 + e * v), &v) - right_jacobian_times(&(r0 - e * v), &v)) / (2.0 * e);
            assert!((dj - jacobian_rate_term(&r0, &v)).norm() < 1e-8, "{dj:?}");
        }
    }
}
