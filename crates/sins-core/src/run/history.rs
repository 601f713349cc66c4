//! Time series of a run: the errors and the nominal flight at the output times.
use crate::error::{Result, SinsError};
use crate::model::{dcm_from_angles, NavState};
use crate::run::time_row;
use nalgebra::Vector3;

/// The CSV header, SI units and radians. A public contract: users' scripts read these columns.
pub const CSV_HEADER: [&str; 22] = [
    "t", "dx", "dy", "dz", "dvx", "dvy", "dvz", "dpsi", "dtheta", "dgamma", "phi_x", "phi_y", "phi_z", "x", "y", "z",
    "vx", "vy", "vz", "psi", "theta", "gamma",
];

/// Errors "computed minus true" and the nominal state at each output time. Vectors are in the
/// inertial frame; angle triples are `[psi, theta, gamma]` (yaw, pitch, roll).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ErrorHistory {
    /// Time, s, from the flight's first sample time.
    pub t_s: Vec<f64>,
    /// Position error `dR`, m.
    pub dr_m: Vec<Vector3<f64>>,
    /// Velocity error `dV`, m/s.
    pub dv_m_s: Vec<Vector3<f64>>,
    /// Angle errors `[dpsi, dtheta, dgamma]` of eq. (9), rad.
    pub dangles_rad: Vec<Vector3<f64>>,
    /// Small rotation `phi` (inertial axes), rad; singularity-free.
    pub phi_rad: Vec<Vector3<f64>>,
    /// Nominal position `R`, m.
    pub r_m: Vec<Vector3<f64>>,
    /// Nominal velocity `V`, m/s.
    pub v_m_s: Vec<Vector3<f64>>,
    /// Nominal angles `[psi, theta, gamma]`, rad.
    pub angles_rad: Vec<Vector3<f64>>,
    /// Nominal body-frame apparent acceleration `W`, m/s^2 (the article's Fig. 3).
    pub accel_m_s2: Vec<Vector3<f64>>,
    /// Nominal body-frame angular rate `omega`, rad/s (the article's Fig. 4).
    pub rate_rad_s: Vec<Vector3<f64>>,
    /// The largest `|value|` of each error column `dx .. phi_z` ([`ERROR_COLUMNS`]) over every RK4
    /// step of the run, not only the output rows that `output_every` keeps (m, m/s, rad).
    pub max_abs: [f64; ERROR_COLUMNS],
    /// The time of each maximum (its first occurrence), s.
    pub max_abs_t_s: [f64; ERROR_COLUMNS],
    /// What the run found that the numbers alone do not say: passes near pitch +-90 deg, errors
    /// beyond the linear model's validity, a trajectory the nominal does not close on.
    pub warnings: Vec<String>,
    /// For a trajectory flight, how closely the integrated nominal reproduces the trajectory
    /// (docs/METHOD.md section 9); `None` for other flights.
    pub closure: Option<crate::run::Closure>,
    /// For a trajectory flight, the scatter of its samples and the noise it puts into the derived
    /// sensor truth (docs/METHOD.md section 9); `None` for other flights.
    pub trajectory_fit: Option<crate::flight::TrajectoryFit>,
    /// For a run from a launch site, the errors in the Earth-fixed frame at the output times
    /// (docs/METHOD.md section 9); `None` otherwise.
    pub earth: Option<crate::run::EarthErrors>,
    /// For a geodetic (aircraft) flight over a launch site, the errors in the local level: north,
    /// east, down, the velocity relative to the Earth, roll, pitch and heading (docs/METHOD.md
    /// section 9); `None` otherwise.
    pub ned: Option<crate::run::NedErrors>,
}

/// The error columns of a history, `dx .. phi_z` (columns 1..=12 of [`CSV_HEADER`]).
pub const ERROR_COLUMNS: usize = 12;

/// One output sample, as pushed by the integrator.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Sample {
    pub t_s: f64,
    pub dr_m: Vector3<f64>,
    pub dv_m_s: Vector3<f64>,
    pub dangles_rad: Vector3<f64>,
    pub phi_rad: Vector3<f64>,
    pub r_m: Vector3<f64>,
    pub v_m_s: Vector3<f64>,
    pub angles_rad: Vector3<f64>,
    pub accel_m_s2: Vector3<f64>,
    pub rate_rad_s: Vector3<f64>,
}

impl Sample {
    /// [`SinsError::Diverged`] at the sample's time unless every number is finite (a state can stay
    /// finite while a quantity derived from it, `dA A^T` say, overflows).
    pub(crate) fn check_finite(&self) -> Result<()> {
        let sum = self.dr_m.sum()
            + self.dv_m_s.sum()
            + self.dangles_rad.sum()
            + self.phi_rad.sum()
            + self.r_m.sum()
            + self.v_m_s.sum()
            + self.angles_rad.sum();
        if sum.is_finite() {
            Ok(())
        } else {
            Err(SinsError::Diverged { t_s: self.t_s })
        }
    }
}

impl ErrorHistory {
    pub(crate) fn with_capacity(n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            t_s: Vec::with_capacity(n),
            dr_m: v(),
            dv_m_s: v(),
            dangles_rad: v(),
            phi_rad: v(),
            r_m: v(),
            v_m_s: v(),
            angles_rad: v(),
            accel_m_s2: v(),
            rate_rad_s: v(),
            // Below any |value|, so the first sample observed sets every maximum.
            max_abs: [-1.0; ERROR_COLUMNS],
            max_abs_t_s: [f64::NAN; ERROR_COLUMNS],
            warnings: Vec::new(),
            closure: None,
            trajectory_fit: None,
            earth: None,
            ned: None,
        }
    }

    /// Takes a sample of any step into the maxima (only output samples are pushed as rows).
    #[inline]
    pub(crate) fn observe(&mut self, s: &Sample) {
        for (k, v) in s.dr_m.iter().chain(&s.dv_m_s).chain(&s.dangles_rad).chain(&s.phi_rad).enumerate() {
            if v.abs() > self.max_abs[k] {
                self.max_abs[k] = v.abs();
                self.max_abs_t_s[k] = s.t_s;
            }
        }
    }

    /// Checks a sample of any step ([`Sample::check_finite`]), takes it into the maxima, and
    /// appends it as a row when it is an output sample.
    pub(crate) fn take(&mut self, s: &Sample, output: bool) -> Result<()> {
        s.check_finite()?;
        self.observe(s);
        if output {
            self.push(s);
        }
        Ok(())
    }

    /// Appends a row (its maxima are the caller's: see [`Self::observe`]).
    pub(crate) fn push(&mut self, s: &Sample) {
        self.t_s.push(s.t_s);
        self.dr_m.push(s.dr_m);
        self.dv_m_s.push(s.dv_m_s);
        self.dangles_rad.push(s.dangles_rad);
        self.phi_rad.push(s.phi_rad);
        self.r_m.push(s.r_m);
        self.v_m_s.push(s.v_m_s);
        self.angles_rad.push(s.angles_rad);
        self.accel_m_s2.push(s.accel_m_s2);
        self.rate_rad_s.push(s.rate_rad_s);
    }

    /// Number of output times.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no output times.
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The nominal state at output row `i`: `R`, `V` and the attitude rebuilt from the angles by
    /// eq. (2) (exact to rounding away from pitch +-90 deg, where it is `1e-16 / cos(pitch)`).
    #[must_use]
    pub fn nominal_state(&self, i: usize) -> NavState {
        NavState { r_m: self.r_m[i], v_m_s: self.v_m_s[i], a: dcm_from_angles(&self.angles_rad[i]) }
    }

    /// The 12 error components of output row `i`, `dx .. phi_z` ([`ERROR_COLUMNS`]), SI.
    #[must_use]
    pub fn error_components(&self, i: usize) -> [f64; ERROR_COLUMNS] {
        let mut out = [0.0; ERROR_COLUMNS];
        out.copy_from_slice(&self.row(i)[1..=ERROR_COLUMNS]);
        out
    }

    /// Row `i` in the order of [`CSV_HEADER`].
    #[must_use]
    pub fn row(&self, i: usize) -> [f64; 22] {
        time_row(
            self.t_s[i],
            &[&self.dr_m, &self.dv_m_s, &self.dangles_rad, &self.phi_rad, &self.r_m, &self.v_m_s, &self.angles_rad],
            i,
        )
    }
}
