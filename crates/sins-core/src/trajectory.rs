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
use crate::attitude::{rotation_exp, rotation_log};
use crate::error::{finite, Result, SinsError};
use crate::flight::BodyInputs;
use crate::gravity::Gravity;
use crate::navigation::NavState;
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
                Ok(crate::attitude::dcm_from_angles(&Vector3::from(*a)))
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
        Ok(Self { pieces, end_s: t_s[n - 1], initial_velocity_m_s })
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::vee;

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
