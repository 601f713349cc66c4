//! A validated run: the nominal flight and initial state, the step, the initial and sensor errors,
//! and the fixed-step loop that integrates the error model (8) along the nominal (docs/METHOD.md
//! sections 2-5).
use crate::error::Result;
use crate::flight::Flight;
use crate::flight::LaunchFrame;
use crate::flight::{Trajectory, TrajectoryFit, TrajectoryFlight};
use crate::model::AttitudeExtraction;
use crate::model::Gravity;
use crate::model::NavState;

use crate::model::TriadErrors;
use crate::model::{angles_from_dcm, dcm_from_angles, rotation_exp, singularity_distance};
use crate::model::{ErrorState, SensorErrors};
use crate::units::DEG;
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

/// Most output rows a run may produce (about 1.8 GB of results); a longer run must decimate.
pub const MAX_OUTPUT_ROWS: usize = 10_000_000;

/// Most RK4 steps a run may take.
pub const MAX_STEPS: f64 = 1e11;

/// The nominal initial attitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum InitialAttitude {
    /// `[psi, theta, gamma]`, rad, through eq. (2).
    Angles(Vector3<f64>),
    /// The body-to-inertial DCM itself.
    Dcm(Matrix3<f64>),
}

/// The initial attitude error.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum AttitudeError {
    /// Angle errors `[dpsi, dtheta, dgamma]`, rad: `dA0 = A(angles + d) - A(angles)` (the article).
    Angles(Vector3<f64>),
    /// A rotation vector `phi0`, rad, inertial axes: `A0' = exp(skew(phi0)) A0`.
    Rotation(Vector3<f64>),
}

/// Initial errors of the SINS solution, inertial frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InitialErrors {
    /// `dR(t0)`, m.
    pub position_m: Vector3<f64>,
    /// `dV(t0)`, m/s.
    pub velocity_m_s: Vector3<f64>,
    /// The attitude error at t0.
    pub attitude: AttitudeError,
}

impl Default for InitialErrors {
    fn default() -> Self {
        Self {
            position_m: Vector3::zeros(),
            velocity_m_s: Vector3::zeros(),
            attitude: AttitudeError::Angles(Vector3::zeros()),
        }
    }
}

/// Everything one run needs, in SI. Build it with [`Problem::new`] and set the public fields, or
/// from a [`crate::Scenario`]; every run validates it first.
#[derive(Debug, Clone)]
pub struct Problem {
    /// The nominal body-frame inputs.
    pub flight: Flight,
    /// Simulated time from the flight's first sample, s.
    pub duration_s: f64,
    /// RK4 step, s.
    pub step_s: f64,
    /// Keep every n-th step (the first and the last time are always kept).
    pub output_every: usize,
    /// Gravity model.
    pub gravity: Gravity,
    /// Nominal initial position, m (inertial).
    pub position_m: Vector3<f64>,
    /// Nominal initial velocity, m/s (inertial).
    pub velocity_m_s: Vector3<f64>,
    /// Nominal initial attitude.
    pub attitude: InitialAttitude,
    /// Initial errors.
    pub initial_errors: InitialErrors,
    /// Accelerometer triad errors (bias in m/s^2).
    pub accelerometer: TriadErrors,
    /// Gyro triad errors (bias in rad/s).
    pub gyro: TriadErrors,
    /// How angle errors are taken from `A + dA`.
    pub attitude_extraction: AttitudeExtraction,
    /// The launch site, when the frame is a site's on the rotating Earth (docs/METHOD.md
    /// section 9): the runs then also give the errors in the Earth-fixed frame
    /// ([`ErrorHistory::earth`](crate::run::ErrorHistory::earth)). Its Earth centre must be the gravity's.
    pub launch: Option<LaunchFrame>,
    /// True when the flight was given as a geodetic (aircraft) trajectory, over `launch`'s site:
    /// the runs then also give the errors in the local level, north-east-down with roll, pitch and
    /// heading (docs/METHOD.md section 9).
    pub geodetic_flight: bool,
    /// Set from another thread to stop a long run: it then returns [`SinsError::Cancelled`](crate::SinsError::Cancelled) within
    /// [`CANCEL_CHECK_STEPS`](crate::run::CANCEL_CHECK_STEPS) steps.
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Problem {
    /// A run of `flight` over `duration_s` with step `step_s`: gravity of the article's
    /// launch-centred frame, the nominal state at rest at the origin with zero angles, no errors.
    #[must_use]
    pub fn new(flight: Flight, duration_s: f64, step_s: f64) -> Self {
        Self {
            flight,
            duration_s,
            step_s,
            output_every: 1,
            gravity: Gravity::default(),
            position_m: Vector3::zeros(),
            velocity_m_s: Vector3::zeros(),
            attitude: InitialAttitude::Angles(Vector3::zeros()),
            initial_errors: InitialErrors::default(),
            accelerometer: TriadErrors::ZERO,
            gyro: TriadErrors::ZERO,
            attitude_extraction: AttitudeExtraction::Article,
            launch: None,
            geodetic_flight: false,
            cancel: None,
        }
    }

    /// A run along a trajectory (docs/METHOD.md section 9): the sensor truth derived with `gravity`,
    /// which is also the run's, and the nominal initial state the trajectory's at its first time.
    #[must_use]
    pub fn from_trajectory(trajectory: Arc<Trajectory>, gravity: Gravity, duration_s: f64, step_s: f64) -> Self {
        let x0 = trajectory.initial_state();
        let mut p = Self::new(Flight::Trajectory(TrajectoryFlight { trajectory, gravity }), duration_s, step_s);
        p.gravity = gravity;
        p.position_m = x0.r_m;
        p.velocity_m_s = x0.v_m_s;
        p.attitude = InitialAttitude::Dcm(x0.a);
        p
    }

    /// Warnings that do not stop a run: a start within 1 deg of theta = +-90 deg, where dpsi and
    /// dgamma of (9) are ill-defined (phi is not).
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if singularity_distance(&self.initial_dcm()) < (1.0 * DEG).sin() {
            out.push(
                "the flight starts within 1 deg of pitch = +-90 deg: dpsi and dgamma of eq. (9) are ill-defined \
                 there (amplified by 1/cos(pitch)); use phi, the small rotation, instead"
                    .to_owned(),
            );
        }
        out
    }

    /// The nominal `A(t0)`.
    #[must_use]
    pub fn initial_dcm(&self) -> Matrix3<f64> {
        match &self.attitude {
            InitialAttitude::Angles(a) => dcm_from_angles(a),
            InitialAttitude::Dcm(a) => *a,
        }
    }

    /// The nominal initial angles `[psi, theta, gamma]` that an angle error applies to: those the
    /// user gave, or, for a given DCM, eq. (2) inverted (pitch within +-90 deg). Past pitch 90 deg
    /// the two differ (`(0, 100, 0)` and `(180, 80, 180)` are one attitude) and so does the sign
    /// of a pitch error: the error is the user's, on the user's angles.
    #[must_use]
    pub fn initial_angles(&self) -> Vector3<f64> {
        match &self.attitude {
            InitialAttitude::Angles(a) => *a,
            InitialAttitude::Dcm(a) => angles_from_dcm(a),
        }
    }

    /// The nominal initial state `(R0, V0, A0)`.
    #[must_use]
    pub fn initial_state(&self) -> NavState {
        NavState { r_m: self.position_m, v_m_s: self.velocity_m_s, a: self.initial_dcm() }
    }

    /// `A0' = A0 + dA0`, the SINS's erroneous initial attitude.
    #[must_use]
    pub fn erroneous_initial_dcm(&self) -> Matrix3<f64> {
        let a0 = self.initial_dcm();
        match &self.initial_errors.attitude {
            AttitudeError::Angles(d) => {
                // dA0 = A(angles + d) - A(angles) with both through eq. (2), as the article does;
                // adding it to the given A0 keeps A0' within rounding of A(angles + d).
                let angles = self.initial_angles();
                a0 + (dcm_from_angles(&(angles + d)) - dcm_from_angles(&angles))
            }
            AttitudeError::Rotation(phi) => rotation_exp(phi) * a0,
        }
    }

    /// The initial error state `(dV0, dR0, dA0)`.
    #[must_use]
    pub fn initial_error_state(&self) -> ErrorState {
        ErrorState {
            dv_m_s: self.initial_errors.velocity_m_s,
            dr_m: self.initial_errors.position_m,
            da: self.erroneous_initial_dcm() - self.initial_dcm(),
        }
    }

    /// The sensor errors as the affine maps the inner loop uses.
    #[must_use]
    pub fn sensor_errors(&self) -> SensorErrors {
        SensorErrors { accelerometer: self.accelerometer.affine(), gyro: self.gyro.affine() }
    }
}

/// Number of sensor parameters in a batch row: per triad bias (3), scale (3), phi1..phi6 (6);
/// accelerometer first (bias in m/s^2), then gyro (bias in rad/s). All SI.
pub const SENSOR_PARAMETERS: usize = 24;

impl Problem {
    /// The sensor errors as one row of [`SENSOR_PARAMETERS`] SI numbers.
    #[must_use]
    pub fn sensor_parameters(&self) -> [f64; SENSOR_PARAMETERS] {
        let mut row = [0.0; SENSOR_PARAMETERS];
        row[..12].copy_from_slice(&self.accelerometer.to_array());
        row[12..].copy_from_slice(&self.gyro.to_array());
        row
    }

    /// This problem with the sensor errors of one batch row (see [`SENSOR_PARAMETERS`]).
    pub fn with_sensor_parameters(&self, row: &[f64; SENSOR_PARAMETERS]) -> Result<Self> {
        let (mut accelerometer, mut gyro) = ([0.0; 12], [0.0; 12]);
        accelerometer.copy_from_slice(&row[..12]);
        gyro.copy_from_slice(&row[12..]);
        let mut p = self.clone();
        p.accelerometer = TriadErrors::from_array("accelerometer", &accelerometer)?;
        p.gyro = TriadErrors::from_array("gyro", &gyro)?;
        Ok(p)
    }
}

impl Problem {
    /// For a trajectory flight, what its samples do to the derived sensor truth (their scatter
    /// about a smooth curve and the noise it puts into `W` and `omega`,
    /// [`crate::flight::TrajectoryFit`]); `None` for other flights.
    #[must_use]
    pub fn trajectory_fit(&self) -> Option<TrajectoryFit> {
        match &self.flight {
            Flight::Trajectory(t) => Some(t.fit()),
            _ => None,
        }
    }
}
