//! Sensitivities of the error model (8) to its 39 linear parameters, integrated once along the
//! nominal flight by the same RK4 on the same grid as [`Problem::run_linear`].
//!
//! # Why this is exact
//! Along a fixed nominal `(A(t), W(t), omega(t), R(t))`, eq. (8)
//! ```text
//! d(dV)/dt = A dW + dA W + G(rho) dR,    dW     = b_a + M_a W
//! d(dR)/dt = dV
//! d(dA)/dt = A dOmega + dA Omega,        dOmega = skew(b_g + M_g omega)
//! ```
//! is linear in its state `(dV, dR, dA)` and in its driving terms, which are linear in
//! `b_a`, the entries of `M_a`, `b_g`, the entries of `M_g`, and the initial errors `dR0`, `dV0`,
//! `dA0`. A classic RK4 step of a linear system with the same coefficients is itself a linear map,
//! so the sensitivity matrix `S(t) = d(dV, dR, dA)/dp` integrated by the same RK4 gives every
//! linear-model run as `S(t) p` to rounding (not merely to truncation error): the tests compare it
//! with [`Problem::run_linear`] to 1e-9 relative and find ~1e-13.
//!
//! # The 39 linear parameters `p` (SI), [`LinearParameters`]
//! | index | parameter | unit |
//! |---|---|---|
//! | 0..3 | `b_a`, accelerometer bias | m/s^2 |
//! | 3..12 | `M_a` entries, row-major: `3 + 3 i + j` is `M_a[i][j]` | 1 |
//! | 12..15 | `b_g`, gyro bias | rad/s |
//! | 15..24 | `M_g` entries, row-major | 1 |
//! | 24..27 | `dR0` | m |
//! | 27..30 | `dV0` | m/s |
//! | 30..39 | `dA0` entries, row-major | 1 |
//!
//! The initial attitude error enters as all nine entries of `dA0`, not as three rotation
//! components: the article's `dA0 = A(angles + d) - A(angles)` (and `exp(skew(phi0)) A0 - A0`) is
//! not of the form `skew(phi) A0` beyond first order, and with nine entries every initial attitude
//! error is represented exactly. The rows of `S` are the state `(dV, dR, dA)`: 0..3 `dV` (m/s),
//! 3..6 `dR` (m), 6..15 the entries of `dA`, row-major ([`STATE_ROWS`]).
//!
//! # The article's 33 parameters, [`ArticleParameters`]
//! The article writes the sensor errors as bias, scale-factor errors `k` and non-orthogonality
//! `phi1..phi6`, with `M = (I + K)(I + N) - I = K + N + K N` (docs/METHOD.md section 3): `M` is
//! nonlinear in `(k, phi)` through the products `(1 + k_i) phi`. [`ParameterMap::exact`] maps
//! article parameters to `p` exactly, per sample (so a budget or Monte Carlo sample is exactly the
//! run of the linear model with those errors); first order is used only where a linear map is
//! needed: [`ParameterMap::jacobian`] (for the covariance of the statistics and the
//! influence coefficients of the budget, in `analysis`), and [`component_rows`], the first-order map from
//! `dA` to the angle errors (9).
//!
//! # Layout of the integration (no heap allocation per step)
//! The 18 columns of `b_a`, `M_a`, `dR0`, `dV0` never move the attitude (`dA = 0` identically in
//! exact and in floating-point arithmetic), so only their `dV`, `dR` are integrated (a 6x18 block);
//! the 21 columns of `b_g`, `M_g`, `dA0` carry all 15 rows (a 6x21 block and the 21 `dA` stacked
//! into one 63x3 matrix, so that `dA Omega` and `dA W` are one product each). The nominal
//! [`NavState`] is integrated alongside, so that the gravity gradient is the one `run_linear` uses.
use crate::error::{finite, short, Result, SinsError};
use crate::model::BodyInputs;
use crate::model::ErrorState;
use crate::model::Gravity;
use crate::model::OdeState;
use crate::model::TriadErrors;
use crate::model::{angle_errors, small_rotation, AttitudeExtraction};
use crate::model::{angles_from_dcm, dcm_from_angles, nearest_rotation, rotation_exp, skew, vee};
use crate::model::{derivative_with_gravity, NavState};
use crate::run::{integrate, AttitudeError, Problem};
use crate::run::{ErrorHistory, Sample};
use crate::units::{ARCMIN, DEG, DEG_PER_H, PPM};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};

/// Number of linear parameters `p` of (8).
pub const LINEAR_PARAMETERS: usize = 39;
/// Number of the article's parameters: 24 sensor parameters and 9 initial errors.
pub const ARTICLE_PARAMETERS: usize = 33;
/// Rows of the state of (8): `dV` (3), `dR` (3), `dA` (9, row-major).
pub const STATE_ROWS: usize = 15;
/// Number of reported error components, [`COMPONENTS`].
pub const COMPONENT_COUNT: usize = 12;

/// The sensitivity matrix `S = d(dV, dR, dA)/dp` at one time.
pub type SensitivityMatrix = SMatrix<f64, STATE_ROWS, LINEAR_PARAMETERS>;
/// The 39 linear parameters `p`, in the order of the module table (SI).
pub type LinearParameters = SVector<f64, LINEAR_PARAMETERS>;
/// The Jacobian `dp/dx` of the map from the article's parameters `x` to `p`.
pub type ParameterJacobian = SMatrix<f64, LINEAR_PARAMETERS, ARTICLE_PARAMETERS>;
/// One value per error component, in the order of [`COMPONENTS`]: m, m/s, rad.
pub type Components = [f64; COMPONENT_COUNT];

/// Offsets into [`LinearParameters`].
pub mod linear_index {
    /// Accelerometer bias `b_a` (3).
    pub const ACCEL_BIAS: usize = 0;
    /// Accelerometer matrix `M_a`, row-major (9).
    pub const ACCEL_MATRIX: usize = 3;
    /// Gyro bias `b_g` (3).
    pub const GYRO_BIAS: usize = 12;
    /// Gyro matrix `M_g`, row-major (9).
    pub const GYRO_MATRIX: usize = 15;
    /// Initial position error `dR0` (3).
    pub const POSITION: usize = 24;
    /// Initial velocity error `dV0` (3).
    pub const VELOCITY: usize = 27;
    /// Initial DCM error `dA0`, row-major (9).
    pub const ATTITUDE: usize = 30;
}

/// Offsets into the rows of a [`SensitivityMatrix`].
pub mod state_index {
    /// `dV`, m/s.
    pub const DV: usize = 0;
    /// `dR`, m.
    pub const DR: usize = 3;
    /// `dA`, row-major.
    pub const DA: usize = 6;
}

/// The error components every result reports, named as the columns of [`crate::CSV_HEADER`]:
/// position error (m), velocity error (m/s), the angle errors of eq. (9) (rad) and the small
/// rotation `phi` (rad, inertial axes).
pub const COMPONENTS: [&str; COMPONENT_COUNT] =
    ["dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z"];

/// The unit of each of [`COMPONENTS`]: m, m/s, rad.
pub const COMPONENT_UNITS: [&str; COMPONENT_COUNT] =
    ["m", "m", "m", "m/s", "m/s", "m/s", "rad", "rad", "rad", "rad", "rad", "rad"];

/// The names of the 39 linear parameters `p`, in the order of the module table: `m11` .. `m33`
/// are the entries of `M` (row, column), `initial.dcm.a11` .. `a33` those of `dA0`.
pub const LINEAR_PARAMETER_NAMES: [&str; LINEAR_PARAMETERS] = [
    "accelerometer.bias.x",
    "accelerometer.bias.y",
    "accelerometer.bias.z",
    "accelerometer.m11",
    "accelerometer.m12",
    "accelerometer.m13",
    "accelerometer.m21",
    "accelerometer.m22",
    "accelerometer.m23",
    "accelerometer.m31",
    "accelerometer.m32",
    "accelerometer.m33",
    "gyro.bias.x",
    "gyro.bias.y",
    "gyro.bias.z",
    "gyro.m11",
    "gyro.m12",
    "gyro.m13",
    "gyro.m21",
    "gyro.m22",
    "gyro.m23",
    "gyro.m31",
    "gyro.m32",
    "gyro.m33",
    "initial.position.x",
    "initial.position.y",
    "initial.position.z",
    "initial.velocity.x",
    "initial.velocity.y",
    "initial.velocity.z",
    "initial.dcm.a11",
    "initial.dcm.a12",
    "initial.dcm.a13",
    "initial.dcm.a21",
    "initial.dcm.a22",
    "initial.dcm.a23",
    "initial.dcm.a31",
    "initial.dcm.a32",
    "initial.dcm.a33",
];

/// The names of the 15 rows of a [`SensitivityMatrix`]: `dV` (m/s), `dR` (m), the entries of `dA`
/// row-major.
pub const STATE_NAMES: [&str; STATE_ROWS] =
    ["dvx", "dvy", "dvz", "dx", "dy", "dz", "da11", "da12", "da13", "da21", "da22", "da23", "da31", "da32", "da33"];

/// How the initial attitude error is given among the article's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AttitudeParametrization {
    /// Angle errors `[dpsi, dtheta, dgamma]`, rad: `dA0 = A(angles + d) - A(angles)` (the article).
    #[default]
    Angles,
    /// A rotation vector `phi0`, rad, inertial axes: `dA0 = exp(skew(phi0)) A0 - A0`.
    Rotation,
}

/// The names of the 33 sources, in the order of [`ArticleParameters::values`].
#[must_use]
pub fn source_names(attitude: AttitudeParametrization) -> [&'static str; ARTICLE_PARAMETERS] {
    let mut names = [""; ARTICLE_PARAMETERS];
    names[..30].copy_from_slice(&SOURCE_NAMES_30);
    names[30..].copy_from_slice(match attitude {
        AttitudeParametrization::Angles => {
            &["initial.attitude.psi", "initial.attitude.theta", "initial.attitude.gamma"]
        }
        AttitudeParametrization::Rotation => {
            &["initial.attitude.phi_x", "initial.attitude.phi_y", "initial.attitude.phi_z"]
        }
    });
    names
}

const SOURCE_NAMES_30: [&str; 30] = [
    "accelerometer.bias.x",
    "accelerometer.bias.y",
    "accelerometer.bias.z",
    "accelerometer.scale.x",
    "accelerometer.scale.y",
    "accelerometer.scale.z",
    "accelerometer.nonorthogonality.phi1",
    "accelerometer.nonorthogonality.phi2",
    "accelerometer.nonorthogonality.phi3",
    "accelerometer.nonorthogonality.phi4",
    "accelerometer.nonorthogonality.phi5",
    "accelerometer.nonorthogonality.phi6",
    "gyro.bias.x",
    "gyro.bias.y",
    "gyro.bias.z",
    "gyro.scale.x",
    "gyro.scale.y",
    "gyro.scale.z",
    "gyro.nonorthogonality.phi1",
    "gyro.nonorthogonality.phi2",
    "gyro.nonorthogonality.phi3",
    "gyro.nonorthogonality.phi4",
    "gyro.nonorthogonality.phi5",
    "gyro.nonorthogonality.phi6",
    "initial.position.x",
    "initial.position.y",
    "initial.position.z",
    "initial.velocity.x",
    "initial.velocity.y",
    "initial.velocity.z",
];

/// The nine groups of sources: name and index range in [`ArticleParameters::values`].
pub const GROUPS: [(&str, std::ops::Range<usize>); 9] = [
    ("accelerometer.bias", 0..3),
    ("accelerometer.scale", 3..6),
    ("accelerometer.nonorthogonality", 6..12),
    ("gyro.bias", 12..15),
    ("gyro.scale", 15..18),
    ("gyro.nonorthogonality", 18..24),
    ("initial.position", 24..27),
    ("initial.velocity", 27..30),
    ("initial.attitude", 30..33),
];

/// Number of [`GROUPS`].
pub const GROUP_COUNT: usize = 9;

/// The group (index into [`GROUPS`]) of article parameter `j`.
#[must_use]
pub fn group_of(j: usize) -> usize {
    GROUPS.iter().position(|(_, r)| r.contains(&j)).unwrap_or(GROUP_COUNT - 1)
}

/// The engineering unit of each article parameter and its value in SI: m/s^2, ppm, arcmin (the
/// accelerometer), deg/h, ppm, arcmin (the gyro), m, m/s, deg (initial errors; a rotation vector
/// in deg too).
#[must_use]
pub fn engineering_units() -> [(&'static str, f64); ARTICLE_PARAMETERS] {
    let mut units = [("", 0.0); ARTICLE_PARAMETERS];
    for (j, u) in units.iter_mut().enumerate() {
        *u = match j {
            0..3 => ("m/s^2", 1.0),
            3..6 | 15..18 => ("ppm", PPM),
            6..12 | 18..24 => ("arcmin", ARCMIN),
            12..15 => ("deg/h", DEG_PER_H),
            24..27 => ("m", 1.0),
            27..30 => ("m/s", 1.0),
            _ => ("deg", DEG),
        };
    }
    units
}

/// The article's parameters of one run, SI: per triad `[b (3), k (3), phi1..phi6 (6)]`
/// (accelerometer bias m/s^2, gyro bias rad/s, phi in rad; the order of
/// [`Problem::sensor_parameters`]), then `dR0` (m), `dV0` (m/s) and the initial attitude error
/// (rad, angles or a rotation vector as `attitude` says).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArticleParameters {
    /// The 33 values, SI.
    pub values: [f64; ARTICLE_PARAMETERS],
    /// How `values[30..33]` are to be read.
    pub attitude: AttitudeParametrization,
}

impl ArticleParameters {
    /// The parameters of a problem as it stands.
    #[must_use]
    pub fn from_problem(problem: &Problem) -> Self {
        let mut values = [0.0; ARTICLE_PARAMETERS];
        values[..24].copy_from_slice(&problem.sensor_parameters());
        values[24..27].copy_from_slice(problem.initial_errors.position_m.as_slice());
        values[27..30].copy_from_slice(problem.initial_errors.velocity_m_s.as_slice());
        let (attitude, d) = match problem.initial_errors.attitude {
            AttitudeError::Angles(d) => (AttitudeParametrization::Angles, d),
            AttitudeError::Rotation(r) => (AttitudeParametrization::Rotation, r),
        };
        values[30..].copy_from_slice(d.as_slice());
        Self { values, attitude }
    }

    /// `problem` with these sensor and initial errors (errors for non-finite values).
    pub fn apply(&self, problem: &Problem) -> Result<Problem> {
        let mut sensors = [0.0; 24];
        sensors.copy_from_slice(&self.values[..24]);
        let mut p = problem.with_sensor_parameters(&sensors)?;
        let v = &self.values;
        crate::error::all_finite("initial_errors", &v[24..])?;
        p.initial_errors.position_m = Vector3::new(v[24], v[25], v[26]);
        p.initial_errors.velocity_m_s = Vector3::new(v[27], v[28], v[29]);
        let d = Vector3::new(v[30], v[31], v[32]);
        p.initial_errors.attitude = match self.attitude {
            AttitudeParametrization::Angles => AttitudeError::Angles(d),
            AttitudeParametrization::Rotation => AttitudeError::Rotation(d),
        };
        Ok(p)
    }

    /// Only the parameters whose index `keep` accepts; the others zero.
    #[must_use]
    pub fn only(&self, keep: impl Fn(usize) -> bool) -> Self {
        let mut out = *self;
        for (j, v) in out.values.iter_mut().enumerate() {
            if !keep(j) {
                *v = 0.0;
            }
        }
        out
    }
}

/// The map from the article's parameters to the linear parameters `p`, for one nominal initial
/// attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParameterMap {
    /// The nominal `A0`.
    pub a0: Matrix3<f64>,
    /// Its angles `[psi, theta, gamma]`, rad ([`Problem::initial_angles`]: as given), from which an
    /// angle error is taken as `A(angles + d) - A(angles)`, as [`Problem::erroneous_initial_dcm`]
    /// does.
    pub angles0_rad: Vector3<f64>,
}

impl ParameterMap {
    /// The map for a problem's nominal initial attitude.
    #[must_use]
    pub fn new(problem: &Problem) -> Self {
        Self { a0: problem.initial_dcm(), angles0_rad: problem.initial_angles() }
    }

    /// `p` from the article's parameters, exactly: `M = (I + K)(I + N) - I` of both triads and the
    /// article's `dA0 = A(angles + d) - A(angles)` (or `exp(skew(phi0)) A0 - A0`).
    #[must_use]
    pub fn exact(&self, x: &ArticleParameters) -> LinearParameters {
        let v = &x.values;
        let mut p = LinearParameters::zeros();
        for (triad, bias, matrix) in [
            (&v[..12], linear_index::ACCEL_BIAS, linear_index::ACCEL_MATRIX),
            (&v[12..24], linear_index::GYRO_BIAS, linear_index::GYRO_MATRIX),
        ] {
            let t = triad_from(triad);
            p.fixed_rows_mut::<3>(bias).copy_from(&t.bias);
            set_row_major(&mut p, matrix, &t.matrix());
        }
        p.fixed_rows_mut::<6>(linear_index::POSITION).copy_from_slice(&v[24..30]);
        let d = Vector3::new(v[30], v[31], v[32]);
        if d != Vector3::zeros() {
            set_row_major(&mut p, linear_index::ATTITUDE, &self.initial_dcm_error(x.attitude, &d));
        }
        p
    }

    /// `dA0` of an initial attitude error `d` (rad).
    #[must_use]
    pub fn initial_dcm_error(&self, attitude: AttitudeParametrization, d: &Vector3<f64>) -> Matrix3<f64> {
        match attitude {
            AttitudeParametrization::Angles => {
                dcm_from_angles(&(self.angles0_rad + d)) - dcm_from_angles(&self.angles0_rad)
            }
            AttitudeParametrization::Rotation => (rotation_exp(d) - Matrix3::identity()) * self.a0,
        }
    }

    /// The Jacobian `dp/dx` at `x` (first order): `dM_ij/dk_i = delta_ij + N_ij`,
    /// `dM_ij/dphi = (1 + k_i) dN_ij/dphi`, identity for biases and `dR0`, `dV0`; for angle errors
    /// `dA/dpsi = skew(e_y) A`, `dA/dtheta = skew(R_Y(psi) e_z) A`, `dA/dgamma = A skew(e_x)` at
    /// `angles + d`; for a rotation vector `d exp(skew(phi)) = skew(J_l(phi) dphi) exp(skew(phi))`
    /// with the left Jacobian `J_l` of SO(3).
    #[must_use]
    #[allow(clippy::many_single_char_names)]
    pub fn jacobian(&self, x: &ArticleParameters) -> ParameterJacobian {
        let v = &x.values;
        let mut j = ParameterJacobian::zeros();
        for (t0, bias, matrix) in [
            (0, linear_index::ACCEL_BIAS, linear_index::ACCEL_MATRIX),
            (12, linear_index::GYRO_BIAS, linear_index::GYRO_MATRIX),
        ] {
            let t = triad_from(&v[t0..t0 + 12]);
            let n = t.nonorthogonality_matrix();
            for i in 0..3 {
                j[(bias + i, t0 + i)] = 1.0;
                // dM_ij / dk_i = row i of (I + N).
                for c in 0..3 {
                    j[(matrix + 3 * i + c, t0 + 3 + i)] = f64::from(u8::from(i == c)) + n[(i, c)];
                }
            }
            // dM / dphi_m = (I + K) dN / dphi_m; N = [[0, p1, -p2], [-p3, 0, p4], [p5, -p6, 0]].
            for (m, (r, c, sign)) in [(0, 1, 1.0), (0, 2, -1.0), (1, 0, -1.0), (1, 2, 1.0), (2, 0, 1.0), (2, 1, -1.0)]
                .into_iter()
                .enumerate()
            {
                j[(matrix + 3 * r + c, t0 + 6 + m)] = sign * (1.0 + t.scale[r]);
            }
        }
        for i in 0..6 {
            j[(linear_index::POSITION + i, 24 + i)] = 1.0;
        }
        let d = Vector3::new(v[30], v[31], v[32]);
        for (m, dd) in self.initial_dcm_derivatives(x.attitude, &d).iter().enumerate() {
            for r in 0..3 {
                for c in 0..3 {
                    j[(linear_index::ATTITUDE + 3 * r + c, 30 + m)] = dd[(r, c)];
                }
            }
        }
        j
    }

    /// `d dA0 / d d_m` for the three components of the initial attitude error at `d`.
    fn initial_dcm_derivatives(&self, attitude: AttitudeParametrization, d: &Vector3<f64>) -> [Matrix3<f64>; 3] {
        match attitude {
            AttitudeParametrization::Angles => {
                let angles = self.angles0_rad + d;
                let a = dcm_from_angles(&angles);
                let r_y = dcm_from_angles(&Vector3::new(angles[0], 0.0, 0.0));
                [skew(&Vector3::y()) * a, skew(&(r_y * Vector3::z())) * a, a * skew(&Vector3::x())]
            }
            AttitudeParametrization::Rotation => {
                let r = rotation_exp(d) * self.a0;
                let jl = left_jacobian(d);
                [0, 1, 2].map(|m| skew(&jl.column(m).into_owned()) * r)
            }
        }
    }
}

/// The left Jacobian of SO(3): `J_l(phi) = I + (1 - cos t)/t^2 skew(phi) + (t - sin t)/t^3 skew(phi)^2`.
fn left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let t = phi.norm();
    let k = skew(phi);
    if t < 1e-6 {
        return Matrix3::identity() + 0.5 * k + (k * k) / 6.0;
    }
    Matrix3::identity() + (1.0 - t.cos()) / (t * t) * k + (t - t.sin()) / (t * t * t) * (k * k)
}

/// `x += h k`, element by element.
#[inline]
fn axpy(x: &mut [f64], h: f64, k: &[f64]) {
    for (x, k) in x.iter_mut().zip(k) {
        *x += h * k;
    }
}

fn triad_from(v: &[f64]) -> TriadErrors {
    let mut phi = [0.0; 6];
    phi.copy_from_slice(&v[6..12]);
    TriadErrors {
        bias: Vector3::new(v[0], v[1], v[2]),
        scale: Vector3::new(v[3], v[4], v[5]),
        nonorthogonality_rad: phi,
    }
}

fn set_row_major(p: &mut LinearParameters, offset: usize, m: &Matrix3<f64>) {
    for r in 0..3 {
        for c in 0..3 {
            p[offset + 3 * r + c] = m[(r, c)];
        }
    }
}

/// `p` of a problem as it stands: `(b, M)` of both triads as the run uses them, `dR0`, `dV0` and
/// `dA0` from [`Problem::initial_error_state`]; `S p` is then [`Problem::run_linear`] to rounding.
#[must_use]
pub fn linear_parameters(problem: &Problem) -> LinearParameters {
    let mut p = LinearParameters::zeros();
    let sensors = problem.sensor_errors();
    p.fixed_rows_mut::<3>(linear_index::ACCEL_BIAS).copy_from(&sensors.accelerometer.bias);
    set_row_major(&mut p, linear_index::ACCEL_MATRIX, &sensors.accelerometer.matrix);
    p.fixed_rows_mut::<3>(linear_index::GYRO_BIAS).copy_from(&sensors.gyro.bias);
    set_row_major(&mut p, linear_index::GYRO_MATRIX, &sensors.gyro.matrix);
    let e = problem.initial_error_state();
    p.fixed_rows_mut::<3>(linear_index::POSITION).copy_from(&e.dr_m);
    p.fixed_rows_mut::<3>(linear_index::VELOCITY).copy_from(&e.dv_m_s);
    set_row_major(&mut p, linear_index::ATTITUDE, &e.da);
    p
}

/// The state `(dV, dR, dA)` of a 15-vector in the row order of [`SensitivityMatrix`].
#[must_use]
pub fn error_state_from(x: &SVector<f64, STATE_ROWS>) -> ErrorState {
    ErrorState {
        dv_m_s: Vector3::new(x[0], x[1], x[2]),
        dr_m: Vector3::new(x[3], x[4], x[5]),
        da: Matrix3::new(x[6], x[7], x[8], x[9], x[10], x[11], x[12], x[13], x[14]),
    }
}

/// The reported components of an error state along nominal attitude `a`: `dR`, `dV`, the angle
/// errors of eq. (9) of `A + dA` (as `extraction` says) and `phi` with `skew(phi)` the
/// antisymmetric part of `dA A^T`.
#[must_use]
pub fn components_of(a: &Matrix3<f64>, e: &ErrorState, extraction: AttitudeExtraction) -> Components {
    let angles = angle_errors(a, &e.da, extraction);
    let phi = small_rotation(a, &e.da);
    [
        e.dr_m.x, e.dr_m.y, e.dr_m.z, e.dv_m_s.x, e.dv_m_s.y, e.dv_m_s.z, angles.x, angles.y, angles.z, phi.x, phi.y,
        phi.z,
    ]
}

/// The first-order map from the state `(dV, dR, dA)` (15 rows) to the 12 [`COMPONENTS`] about a
/// reference error `da_ref` (the angle errors (9) are nonlinear in `dA`; `dR`, `dV` and `phi` are
/// linear). For [`AttitudeExtraction::Article`] the angles are linearised at `A + da_ref`; for
/// [`AttitudeExtraction::Projected`] at the rotation `P` nearest to it, with a perturbation
/// `delta` taken to `skew(vee(delta P^T)) P` (exact to first order where `A + da_ref` is a
/// rotation).
#[must_use]
pub fn component_rows(
    a: &Matrix3<f64>,
    da_ref: &Matrix3<f64>,
    extraction: AttitudeExtraction,
) -> SMatrix<f64, COMPONENT_COUNT, STATE_ROWS> {
    let mut rows = SMatrix::<f64, COMPONENT_COUNT, STATE_ROWS>::zeros();
    for i in 0..3 {
        rows[(i, state_index::DR + i)] = 1.0;
        rows[(3 + i, state_index::DV + i)] = 1.0;
    }
    let b = a + da_ref;
    let projected = match extraction {
        AttitudeExtraction::Article => None,
        AttitudeExtraction::Projected => Some(nearest_rotation(&b)),
    };
    let at = projected.unwrap_or(b);
    let angle_jacobian = angle_jacobian(&at);
    for r in 0..3 {
        for c in 0..3 {
            let mut e = Matrix3::zeros();
            e[(r, c)] = 1.0;
            let phi = small_rotation(a, &e);
            let delta = match projected {
                None => e,
                Some(p) => skew(&vee(&(e * p.transpose()))) * p,
            };
            let col = state_index::DA + 3 * r + c;
            for k in 0..3 {
                rows[(9 + k, col)] = phi[k];
                let mut d_angle = 0.0;
                for (m, weight) in angle_jacobian[k].iter().enumerate() {
                    d_angle += weight * delta[(m / 3, m % 3)];
                }
                rows[(6 + k, col)] = d_angle;
            }
        }
    }
    rows
}

/// `d[psi, theta, gamma]/dB` of eq. (2) inverted, at `B` (row-major, 9 entries per angle):
/// `psi = atan2(-b31, b11)`, `theta = asin(b21)`, `gamma = atan2(-b23, b22)`.
fn angle_jacobian(b: &Matrix3<f64>) -> [[f64; 9]; 3] {
    let mut jac = [[0.0; 9]; 3];
    let r_psi = b[(0, 0)].powi(2) + b[(2, 0)].powi(2);
    if r_psi > 0.0 {
        jac[0][0] = b[(2, 0)] / r_psi;
        jac[0][6] = -b[(0, 0)] / r_psi;
    }
    let c = 1.0 - b[(1, 0)].powi(2);
    if c > 0.0 {
        jac[1][3] = 1.0 / c.sqrt();
    }
    let r_gamma = b[(1, 1)].powi(2) + b[(1, 2)].powi(2);
    if r_gamma > 0.0 {
        jac[2][4] = b[(1, 2)] / r_gamma;
        jac[2][5] = -b[(1, 1)] / r_gamma;
    }
    jac
}

/// The integrated state: the nominal and the sensitivity columns, all fixed-size.
#[derive(Debug, Clone, Copy)]
struct Columns {
    nominal: NavState,
    /// `dV` (rows 0..3) and `dR` (rows 3..6) of the 18 columns that never move the attitude:
    /// `b_a` (0..3), `M_a` (3..12), `dR0` (12..15), `dV0` (15..18).
    translational: SMatrix<f64, 6, 18>,
    /// `dV`, `dR` of the 21 columns `b_g` (0..3), `M_g` (3..12), `dA0` (12..21).
    rotational: SMatrix<f64, 6, 21>,
    /// `dA` of those 21 columns, stacked: rows `3k..3k+3` are `dA` of column k.
    rotational_da: SMatrix<f64, 63, 3>,
}

impl OdeState for Columns {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        let mut out = *self;
        out.nominal = self.nominal.add_scaled(&k.nominal, h);
        axpy(out.translational.as_mut_slice(), h, k.translational.as_slice());
        axpy(out.rotational.as_mut_slice(), h, k.rotational.as_slice());
        axpy(out.rotational_da.as_mut_slice(), h, k.rotational_da.as_slice());
        out
    }
}

impl Columns {
    fn initial(nominal: NavState) -> Self {
        let mut translational = SMatrix::<f64, 6, 18>::zeros();
        for i in 0..3 {
            translational[(3 + i, 12 + i)] = 1.0; // dR0
            translational[(i, 15 + i)] = 1.0; // dV0
        }
        let mut rotational_da = SMatrix::<f64, 63, 3>::zeros();
        for m in 0..9 {
            rotational_da[(3 * (12 + m) + m / 3, m % 3)] = 1.0; // dA0, row-major entry m
        }
        Self { nominal, translational, rotational: SMatrix::zeros(), rotational_da }
    }

    fn is_finite(&self) -> bool {
        self.nominal.is_finite()
            && (self.translational.sum() + self.rotational.sum() + self.rotational_da.sum()).is_finite()
    }

    /// Eq. (8) for every column, with the nominal (7) alongside. Written as plain loops over the
    /// column-major storage, which the compiler vectorises.
    #[inline]
    #[allow(clippy::many_single_char_names)]
    fn derivative(&self, inputs: &BodyInputs, gravity: &Gravity) -> Self {
        let (g, gradient) = gravity.acceleration_and_gradient(&self.nominal.r_m);
        let nominal = derivative_with_gravity(&self.nominal, inputs, &g);
        let (a, w, omega) = (&self.nominal.a, &inputs.accel_m_s2, &inputs.rate_rad_s);

        // Columns without attitude error: d(dV)/dt = A dW + G dR, d(dR)/dt = dV.
        let mut translational = SMatrix::<f64, 6, 18>::zeros();
        for k in 0..18 {
            let x = self.translational.fixed_view::<6, 1>(0, k);
            let dr = Vector3::new(x[3], x[4], x[5]);
            let g_dr = gradient * dr;
            let out = translational.as_mut_slice();
            out[6 * k..6 * k + 3].copy_from_slice(g_dr.as_slice());
            out[6 * k + 3..6 * k + 6].copy_from_slice(&self.translational.as_slice()[6 * k..6 * k + 3]);
        }
        for i in 0..3 {
            let a_i = a.column(i);
            // b_a,i: dW = e_i; M_a[i][j]: dW = e_i W_j.
            for r in 0..3 {
                translational[(r, i)] += a_i[r];
                for j in 0..3 {
                    translational[(r, 3 + 3 * i + j)] += a_i[r] * w[j];
                }
            }
        }

        // Columns with attitude error: d(dA)/dt = A dOmega + dA Omega, d(dV)/dt = dA W + G dR.
        // The 21 `dA` are stacked in `D` (63x3, column-major): column j of `D skew(omega)` is
        // `D (omega x e_j)`, and `D W` stacks the 21 `dA W`.
        let d = self.rotational_da.as_slice();
        let (d0, rest) = d.split_at(63);
        let (d1, d2) = rest.split_at(63);
        let mut rotational_da = SMatrix::<f64, 63, 3>::zeros();
        let mut da_w = [0.0; 63];
        {
            let out = rotational_da.as_mut_slice();
            let (o0, rest) = out.split_at_mut(63);
            let (o1, o2) = rest.split_at_mut(63);
            for i in 0..63 {
                let (x0, x1, x2) = (d0[i], d1[i], d2[i]);
                o0[i] = x1 * omega.z - x2 * omega.y;
                o1[i] = x2 * omega.x - x0 * omega.z;
                o2[i] = x0 * omega.y - x1 * omega.x;
                da_w[i] = x0 * w.x + x1 * w.y + x2 * w.z;
            }
        }
        let (a0, a1, a2) = (a.column(0).into_owned(), a.column(1).into_owned(), a.column(2).into_owned());
        let zero = Vector3::zeros();
        // A skew(e_i), column j = A (e_i x e_j).
        let a_skew = [
            Matrix3::from_columns(&[zero, a2, -a1]),
            Matrix3::from_columns(&[-a2, zero, a0]),
            Matrix3::from_columns(&[a1, -a0, zero]),
        ];
        for (i, f) in a_skew.iter().enumerate() {
            // b_g,i: dOmega = skew(e_i); M_g[i][j]: dOmega = skew(e_i) omega_j.
            for c in 0..3 {
                for r in 0..3 {
                    let v = f[(r, c)];
                    rotational_da[(3 * i + r, c)] += v;
                    for j in 0..3 {
                        rotational_da[(3 * (3 + 3 * i + j) + r, c)] += v * omega[j];
                    }
                }
            }
        }
        let mut rotational = SMatrix::<f64, 6, 21>::zeros();
        for k in 0..21 {
            let x = &self.rotational.as_slice()[6 * k..6 * k + 6];
            let g_dr = gradient * Vector3::new(x[3], x[4], x[5]);
            let out = &mut rotational.as_mut_slice()[6 * k..6 * k + 6];
            for r in 0..3 {
                out[r] = g_dr[r] + da_w[3 * k + r];
                out[3 + r] = x[r];
            }
        }
        Self { nominal, translational, rotational, rotational_da }
    }

    /// `S` in the documented row and column order.
    fn matrix(&self) -> SensitivityMatrix {
        const TRANSLATIONAL: [usize; 18] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 24, 25, 26, 27, 28, 29];
        const ROTATIONAL: [usize; 21] =
            [12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 30, 31, 32, 33, 34, 35, 36, 37, 38];
        let mut s = SensitivityMatrix::zeros();
        for (k, &col) in TRANSLATIONAL.iter().enumerate() {
            s.fixed_view_mut::<6, 1>(0, col).copy_from(&self.translational.column(k));
        }
        for (k, &col) in ROTATIONAL.iter().enumerate() {
            s.fixed_view_mut::<6, 1>(0, col).copy_from(&self.rotational.column(k));
            for r in 0..3 {
                for c in 0..3 {
                    s[(state_index::DA + 3 * r + c, col)] = self.rotational_da[(3 * k + r, c)];
                }
            }
        }
        s
    }
}

/// At most this many bytes of sensitivity matrices are kept (one 15x39 matrix per output row).
pub const MAX_SENSITIVITY_BYTES: usize = 1 << 31;

/// The sensitivities of a problem at every output time, with the nominal there.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    /// Output times, s (those of [`Problem::run_linear`]).
    pub t_s: Vec<f64>,
    /// The nominal state at each output time.
    pub nominal: Vec<NavState>,
    /// The nominal body inputs at each output time.
    pub inputs: Vec<BodyInputs>,
    /// `S(t)` at each output time.
    pub matrices: Vec<SensitivityMatrix>,
    /// How angle errors (9) are taken from `A + dA`.
    pub attitude_extraction: AttitudeExtraction,
    /// The map from article parameters to `p` for this nominal.
    pub map: ParameterMap,
}

impl Sensitivity {
    /// Integrates `S(t)` along the problem's nominal: one RK4 pass with the grid, gravity and
    /// flight of [`Problem::run_linear`]; the problem's own error values play no part.
    pub fn compute(problem: &Problem) -> Result<Self> {
        let grid = problem.validate()?;
        let rows = grid.output_rows();
        let bytes = rows.saturating_mul(std::mem::size_of::<SensitivityMatrix>());
        if bytes > MAX_SENSITIVITY_BYTES {
            return Err(SinsError::CountOutOfRange {
                field: "output_every".into(),
                value: problem.output_every,
                reason: format!(
                    "{rows} output rows of 15x39 sensitivities need {bytes} bytes (at most {MAX_SENSITIVITY_BYTES}); raise output_every"
                ),
            });
        }
        let gravity = problem.gravity;
        let mut out = Self {
            t_s: Vec::with_capacity(rows),
            nominal: Vec::with_capacity(rows),
            inputs: Vec::with_capacity(rows),
            matrices: Vec::with_capacity(rows),
            attitude_extraction: problem.attitude_extraction,
            map: ParameterMap::new(problem),
        };
        integrate(
            &grid,
            &problem.flight,
            Columns::initial(problem.initial_state()),
            |inputs| *inputs,
            |x, inputs| x.derivative(inputs, &gravity),
            Columns::is_finite,
            problem.cancel.as_deref(),
            |t_s, x, inputs, output| {
                gravity.check_distance("the nominal position", t_s, &x.nominal.r_m)?;
                if output {
                    out.t_s.push(t_s);
                    out.nominal.push(x.nominal);
                    out.inputs.push(*inputs);
                    out.matrices.push(x.matrix());
                }
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// [`Self::compute`] at every RK4 step, whatever the problem's `output_every`: for maxima over
    /// the whole flight (requirements `at = "max"`), which thinned output rows would understate.
    pub fn compute_every_step(problem: &Problem) -> Result<Self> {
        if problem.output_every == 1 {
            return Self::compute(problem);
        }
        let mut dense = problem.clone();
        dense.output_every = 1;
        Self::compute(&dense).map_err(|e| match e {
            SinsError::OutOfRange { field, value, reason } if field == "output_every" => SinsError::OutOfRange {
                field: "output_every".into(),
                value,
                reason: format!("a maximum over every step needs the sensitivities at every step: {reason}"),
            },
            other => other,
        })
    }

    /// Number of output times.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no output times (never, for a computed one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The index of the last output time.
    #[must_use]
    pub fn last(&self) -> usize {
        self.len().saturating_sub(1)
    }

    /// The output row nearest to `at_s` (`None`: the last); an error for a time outside the run.
    pub fn row_at(&self, at_s: Option<f64>) -> Result<usize> {
        if self.is_empty() {
            return Err(SinsError::Invalid { field: "sensitivity".into(), reason: "has no output rows".into() });
        }
        let Some(at_s) = at_s else { return Ok(self.last()) };
        let at_s = finite(|| "at_s".into(), at_s)?;
        let (first, last) = (self.t_s[0], self.t_s[self.last()]);
        let tolerance = 1e-9 * (last - first).abs().max(1.0);
        if at_s < first - tolerance || at_s > last + tolerance {
            return Err(SinsError::OutOfRange {
                field: "at_s".into(),
                value: at_s,
                reason: format!("outside the run, {} s to {} s", short(first), short(last)),
            });
        }
        let i = self.t_s.partition_point(|&t| t < at_s);
        Ok(match i {
            0 => 0,
            i if i >= self.len() => self.last(),
            i if (self.t_s[i] - at_s) < (at_s - self.t_s[i - 1]) => i,
            i => i - 1,
        })
    }

    /// `(dV, dR, dA) = S p` at output row `row`.
    #[must_use]
    pub fn error_state(&self, row: usize, p: &LinearParameters) -> ErrorState {
        error_state_from(&(self.matrices[row] * p))
    }

    /// The 12 components of `S p` at output row `row`, the angles by eq. (9) of `A + dA`.
    #[must_use]
    pub fn components(&self, row: usize, p: &LinearParameters) -> Components {
        components_of(&self.nominal[row].a, &self.error_state(row, p), self.attitude_extraction)
    }

    /// The whole linear-model history of `p`: what [`Problem::run_linear`] returns for the same
    /// errors, from `S p` (angles by (9), `phi`, and the nominal). Its maxima are over these rows
    /// (every step for [`Self::compute_every_step`]); it carries no warnings.
    #[must_use]
    pub fn history(&self, p: &LinearParameters) -> ErrorHistory {
        let mut h = ErrorHistory::with_capacity(self.len());
        for row in 0..self.len() {
            let e = self.error_state(row, p);
            let n = &self.nominal[row];
            let sample = Sample {
                t_s: self.t_s[row],
                dr_m: e.dr_m,
                dv_m_s: e.dv_m_s,
                dangles_rad: angle_errors(&n.a, &e.da, self.attitude_extraction),
                phi_rad: small_rotation(&n.a, &e.da),
                r_m: n.r_m,
                v_m_s: n.v_m_s,
                angles_rad: angles_from_dcm(&n.a),
                accel_m_s2: self.inputs[row].accel_m_s2,
                rate_rad_s: self.inputs[row].rate_rad_s,
            };
            h.observe(&sample);
            h.push(&sample);
        }
        h
    }

    /// The history of the article's parameters `x`, mapped exactly.
    #[must_use]
    pub fn history_of(&self, x: &ArticleParameters) -> ErrorHistory {
        self.history(&self.map.exact(x))
    }

    /// The first-order map from article parameters to the 12 components at `row`, linearised at
    /// `x` (`component_rows * S * jacobian`), per SI unit of each parameter.
    #[must_use]
    pub fn component_jacobian(
        &self,
        row: usize,
        x: &ArticleParameters,
    ) -> SMatrix<f64, COMPONENT_COUNT, ARTICLE_PARAMETERS> {
        let da = self.error_state(row, &self.map.exact(x)).da;
        component_rows(&self.nominal[row].a, &da, self.attitude_extraction) * self.matrices[row] * self.map.jacobian(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_central_differences_of_the_exact_map() {
        let map = ParameterMap {
            a0: dcm_from_angles(&Vector3::new(0.3, 1.1, -0.5)),
            angles0_rad: Vector3::new(0.3, 1.1, -0.5),
        };
        for attitude in [AttitudeParametrization::Angles, AttitudeParametrization::Rotation] {
            let mut x = ArticleParameters { values: [0.0; ARTICLE_PARAMETERS], attitude };
            for (j, v) in x.values.iter_mut().enumerate() {
                #[allow(clippy::cast_precision_loss)]
                let s = ((j * 7919) % 13) as f64 / 13.0 - 0.4;
                *v = 0.05 * s;
            }
            let jac = map.jacobian(&x);
            for j in 0..ARTICLE_PARAMETERS {
                let h = 1e-6;
                let (mut up, mut down) = (x, x);
                up.values[j] += h;
                down.values[j] -= h;
                let column = (map.exact(&up) - map.exact(&down)) / (2.0 * h);
                assert!(
                    (column - jac.column(j)).norm() < 1e-8,
                    "{attitude:?} column {j}: {column} vs {}",
                    jac.column(j)
                );
            }
        }
    }

    #[test]
    fn component_rows_match_differences_of_eq9() {
        let a = dcm_from_angles(&Vector3::new(0.4, -0.7, 1.2));
        let da_ref = 0.01 * Matrix3::new(0.1, -0.3, 0.2, 0.5, 0.1, -0.2, -0.1, 0.4, 0.3);
        let rows = component_rows(&a, &da_ref, AttitudeExtraction::Article);
        for m in 0..9 {
            let h = 1e-7;
            let mut e = Matrix3::zeros();
            e[(m / 3, m % 3)] = h;
            let up = angle_errors(&a, &(da_ref + e), AttitudeExtraction::Article);
            let down = angle_errors(&a, &(da_ref - e), AttitudeExtraction::Article);
            for k in 0..3 {
                let fd = (up[k] - down[k]) / (2.0 * h);
                assert!(
                    (fd - rows[(6 + k, 6 + m)]).abs() < 1e-6,
                    "angle {k}, entry {m}: {fd} vs {}",
                    rows[(6 + k, 6 + m)]
                );
            }
        }
    }
}
