//! The parameter spaces of the error model (8), their names, groups and units.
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
use crate::error::Result;
use crate::model::TriadErrors;
use crate::model::{dcm_from_angles, rotation_exp, skew};
use crate::run::{AttitudeError, Problem};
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

/// Offsets into the rows of a sensitivity matrix (the state `(dV, dR, dA)`).
pub mod state_index {
    /// `dV`, m/s.
    pub const DV: usize = 0;
    /// `dR`, m.
    pub const DR: usize = 3;
    /// `dA`, row-major.
    pub const DA: usize = 6;
}

/// The names of the 15 rows of a [`SensitivityMatrix`](crate::run::SensitivityMatrix): `dV` (m/s), `dR` (m), the entries of `dA`
/// row-major.
pub const STATE_NAMES: [&str; STATE_ROWS] =
    ["dvx", "dvy", "dvz", "dx", "dy", "dz", "da11", "da12", "da13", "da21", "da22", "da23", "da31", "da32", "da33"];
