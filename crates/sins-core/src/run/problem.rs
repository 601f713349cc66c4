//! A validated run: the nominal flight and initial state, the step, the initial and sensor errors,
//! and the fixed-step loop that integrates the error model (8) along the nominal (docs/METHOD.md
//! sections 2-5).
use crate::error::{all_finite, finite, Result, SinsError};
use crate::flight::Flight;
use crate::flight::LaunchFrame;
use crate::flight::{Trajectory, TrajectoryFlight};
use crate::model::BodyInputs;
use crate::model::Gravity;
use crate::model::NavState;
use crate::model::TriadErrors;
use crate::model::{angle_errors_with, small_rotation, AttitudeExtraction, PitchSingularityWatch};
use crate::model::{angles_from_dcm, check_rotation, dcm_from_angles, rotation_exp, singularity_distance};
use crate::model::{joint_rk4_step, ErrorState, SensorErrors};
use crate::model::{rk4_step, OdeState};
use crate::run::EarthErrors;
use crate::run::{Closure, ClosureWatch};
use crate::run::{ErrorHistory, Sample};
use crate::units::DEG;
use nalgebra::{Matrix3, Vector3};
use std::sync::atomic::{AtomicBool, Ordering};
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
    /// ([`ErrorHistory::earth`]). Its Earth centre must be the gravity's.
    pub launch: Option<LaunchFrame>,
    /// Set from another thread to stop a long run: it then returns [`SinsError::Cancelled`] within
    /// [`CANCEL_CHECK_STEPS`] steps.
    pub cancel: Option<Arc<AtomicBool>>,
}

/// Largest `|A^T A - I|` of the integrated attitude accepted at an output time. A sound step keeps
/// it near 1e-12; past this the rotation itself is wrong, not merely inaccurate.
pub const ATTITUDE_DRIFT_LIMIT: f64 = 1e-3;

/// [`SinsError::StepTooLarge`] when the integrated `a` has drifted from a rotation.
pub(crate) fn check_attitude(t_s: f64, a: &Matrix3<f64>) -> Result<()> {
    let orthogonality_error = crate::model::orthogonality_error(a);
    // Written so that a NaN drift is refused too.
    if orthogonality_error <= ATTITUDE_DRIFT_LIMIT {
        Ok(())
    } else {
        Err(SinsError::StepTooLarge { t_s, orthogonality_error })
    }
}

/// How often a run looks at [`Problem::cancel`], in steps (a relaxed atomic load each time).
pub const CANCEL_CHECK_STEPS: usize = 1024;

/// The time grid of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// First time, s.
    pub start_s: f64,
    /// Step, s.
    pub step_s: f64,
    /// Number of steps; the last one may be shorter, to end exactly at the duration.
    pub steps: usize,
    /// Length of the last step, s.
    pub last_step_s: f64,
    /// Output decimation.
    pub output_every: usize,
}

impl Grid {
    /// The time at the start of step `k`, `t0 + k h` (computed, never accumulated), s.
    #[must_use]
    #[inline]
    pub fn time_s(&self, k: usize) -> f64 {
        #[allow(clippy::cast_precision_loss)]
        let k = k as f64;
        self.start_s + k * self.step_s
    }

    /// Number of output rows: the start, every n-th step, and the last.
    #[must_use]
    pub fn output_rows(&self) -> usize {
        1 + self.steps / self.output_every + usize::from(self.steps % self.output_every != 0)
    }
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

    /// Checks every input and returns the time grid.
    pub fn validate(&self) -> Result<Grid> {
        let step_s = finite(|| "step_s".into(), self.step_s)?;
        let duration_s = finite(|| "duration_s".into(), self.duration_s)?;
        if step_s <= 0.0 {
            return Err(SinsError::OutOfRange { field: "step_s".into(), value: step_s, reason: "must be > 0".into() });
        }
        if duration_s <= 0.0 {
            return Err(SinsError::OutOfRange {
                field: "duration_s".into(),
                value: duration_s,
                reason: "must be > 0".into(),
            });
        }
        if step_s > duration_s * (1.0 + 1e-12) {
            return Err(SinsError::StepLongerThanFlight { step_s, duration_s });
        }
        if self.output_every == 0 {
            return Err(SinsError::CountOutOfRange {
                field: "output_every".into(),
                value: 0,
                reason: "must be >= 1".into(),
            });
        }
        let (start_s, end_s) = (self.flight.start_s(), self.flight.end_s());
        let available_s = end_s - start_s;
        if duration_s > available_s + 1e-9 * available_s.max(1.0) {
            return Err(SinsError::DurationBeyondFlight { duration_s, available_s });
        }
        let ratio = duration_s / step_s;
        if ratio > MAX_STEPS {
            return Err(SinsError::OutOfRange {
                field: "step_s".into(),
                value: step_s,
                reason: format!(
                    "gives {ratio:.3e} steps over duration_s = {} s (at most {MAX_STEPS:.0e})",
                    crate::error::short(duration_s)
                ),
            });
        }
        // A duration that is a whole number of steps to rounding takes exactly that many; otherwise
        // a shorter last step ends the run at the duration.
        #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
        let steps = if (ratio - ratio.round()).abs() <= 1e-9 * ratio { ratio.round() } else { ratio.ceil() } as usize;
        #[allow(clippy::cast_precision_loss)]
        let last_step_s = duration_s - (steps - 1) as f64 * step_s;
        let grid = Grid { start_s, step_s, steps: steps.max(1), last_step_s, output_every: self.output_every };
        if grid.output_rows() > MAX_OUTPUT_ROWS {
            return Err(SinsError::CountOutOfRange {
                field: "output_every".into(),
                value: self.output_every,
                reason: format!(
                    "{} output rows would exceed the limit of {MAX_OUTPUT_ROWS}; raise output_every",
                    grid.output_rows()
                ),
            });
        }

        self.gravity.validate()?;
        if let Some(launch) = &self.launch {
            // Gravity pulls toward the site's Earth centre, or the frame is not the site's.
            if launch.earth_center_m != self.gravity.earth_center_m {
                return Err(SinsError::Invalid {
                    field: "gravity.earth_center_m".into(),
                    reason: "differs from the launch site's Earth centre (set by [launch]: give no earth_center_m)"
                        .into(),
                });
            }
        }
        if let Flight::Trajectory(t) = &self.flight {
            // The sensor truth W = A^T (R'' - g(R)) holds only under the gravity it was derived with.
            if t.gravity != self.gravity {
                return Err(SinsError::Invalid {
                    field: "gravity".into(),
                    reason: "differs from the gravity the trajectory's sensor truth was derived with".into(),
                });
            }
        }
        all_finite("initial.position_m", self.position_m.as_slice())?;
        all_finite("initial.velocity_m_s", self.velocity_m_s.as_slice())?;
        match &self.attitude {
            InitialAttitude::Angles(a) => all_finite("initial.attitude_deg", a.as_slice())?,
            InitialAttitude::Dcm(a) => check_rotation("initial.dcm", a)?,
        }
        let start_s = self.flight.start_s();
        self.gravity.check_distance("initial.position_m", start_s, &self.position_m)?;
        let e = &self.initial_errors;
        all_finite("initial_errors.position_m", e.position_m.as_slice())?;
        all_finite("initial_errors.velocity_m_s", e.velocity_m_s.as_slice())?;
        match &e.attitude {
            AttitudeError::Angles(d) => all_finite("initial_errors.attitude_deg", d.as_slice())?,
            AttitudeError::Rotation(p) => {
                all_finite("initial_errors.rotation_rad", p.as_slice())?;
                // Above ~1.3e154 rad the norm overflows and exp(skew(phi0)) is NaN.
                finite(|| "|initial_errors.rotation_rad|".into(), p.norm())?;
            }
        }
        self.gravity.check_distance(
            "initial position plus initial_errors.position_m",
            start_s,
            &(self.position_m + e.position_m),
        )?;
        self.accelerometer.validate("accelerometer")?;
        self.gyro.validate("gyro")?;
        Ok(grid)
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

    /// Integrates the error model (8) along the nominal flight: the linear error. Its maxima and
    /// warnings come from every RK4 step.
    pub fn run_linear(&self) -> Result<ErrorHistory> {
        let mut history = ErrorHistory::with_capacity(self.validate()?.output_rows());
        let mut pitch = PitchSingularityWatch::default();
        let mut linearity = LinearityWatch::new(self);
        let mut closure = ClosureWatch::new(&self.flight);
        self.integrate_linear(|sample, a, output| {
            pitch.observe(sample.t_s, a);
            linearity.observe(sample);
            closure.observe(sample.t_s, &sample.r_m, a);
            history.observe(sample);
            if output {
                history.push(sample);
            }
        })?;
        history.warnings = pitch.warnings();
        history.warnings.extend(linearity.warnings());
        history.closure = closure.finish();
        history.warnings.extend(history.closure.iter().flat_map(Closure::warnings));
        history.trajectory_fit = self.trajectory_fit();
        history.warnings.extend(history.trajectory_fit.iter().flat_map(crate::flight::TrajectoryFit::warnings));
        history.earth = self.earth_errors(&history);
        Ok(history)
    }

    /// The errors of `history` in the Earth-fixed frame, for a run from a launch site.
    pub(crate) fn earth_errors(&self, history: &ErrorHistory) -> Option<EarthErrors> {
        self.launch.as_ref().map(|frame| EarthErrors::new(history, frame))
    }

    /// The final error state of (8) only, without building a history (for batches). It checks what
    /// [`Self::run_linear`] checks, at the same times, so both succeed or fail together.
    pub fn final_linear_state(&self) -> Result<(NavState, ErrorState)> {
        self.integrate_linear(|_, _, _| {})
    }

    /// The linear run, handing each checked sample of every step, with the nominal attitude and
    /// whether it is an output sample, to `keep`.
    fn integrate_linear(&self, mut keep: impl FnMut(&Sample, &Matrix3<f64>, bool)) -> Result<(NavState, ErrorState)> {
        let grid = self.validate()?;
        let sensors = self.sensor_errors();
        let gravity = self.gravity;
        let extraction = self.attitude_extraction;
        integrate_with(
            &grid,
            &self.flight,
            (self.initial_state(), self.initial_error_state()),
            |x, step| joint_rk4_step(x, step.h_s, &step.inputs, &sensors, &gravity),
            |(n, e)| n.is_finite() && e.is_finite(),
            self.cancel.as_deref(),
            |t_s, (n, e), inputs, output| {
                check_attitude(t_s, &n.a)?;
                gravity.check_distance("the nominal position", t_s, &n.r_m)?;
                // The nominal's angles once: the angle errors (9) need them too.
                let angles_rad = angles_from_dcm(&n.a);
                let sample = Sample {
                    t_s,
                    dr_m: e.dr_m,
                    dv_m_s: e.dv_m_s,
                    dangles_rad: angle_errors_with(&n.a, &angles_rad, &e.da, extraction),
                    phi_rad: small_rotation(&n.a, &e.da),
                    r_m: n.r_m,
                    v_m_s: n.v_m_s,
                    angles_rad,
                    accel_m_s2: inputs.accel_m_s2,
                    rate_rad_s: inputs.rate_rad_s,
                };
                sample.check_finite()?;
                keep(&sample, &n.a, output);
                Ok(())
            },
        )
    }
}

/// The linear model (8) drops products of errors (`dA dW`, `dA dOmega`, the second-order gravity
/// terms). Relative to the terms it keeps they are of the size of `|phi|` (rad), of the sensor
/// error matrices `M` (scale and non-orthogonality) and of `|dR| / |R - c|`: past this size a
/// linear run warns, and the exact error (`method = "nonlinear"`) is the one to trust.
pub const LINEARITY_LIMIT: f64 = 0.05;

/// What the linearity warnings advise.
const ADVICE: &str = "the linear model (8) drops terms of that relative size; compare with method = \"nonlinear\"";

/// Watches a linear run for errors beyond [`LINEARITY_LIMIT`].
struct LinearityWatch {
    sensor_warnings: Vec<String>,
    center_m: Option<Vector3<f64>>,
    phi: (f64, f64),
    relative_dr: (f64, f64),
}

impl LinearityWatch {
    fn new(problem: &Problem) -> Self {
        let mut sensor_warnings = Vec::new();
        for (name, triad) in [("accelerometer", &problem.accelerometer), ("gyro", &problem.gyro)] {
            let size = triad.matrix().amax();
            if size > LINEARITY_LIMIT {
                sensor_warnings.push(format!(
                    "the {name}'s scale and non-orthogonality errors reach {size:.3e} (more than {LINEARITY_LIMIT}): {ADVICE}"
                ));
            }
        }
        let center_m = (problem.gravity.mu_m3_s2 > 0.0).then_some(problem.gravity.earth_center_m);
        Self { sensor_warnings, center_m, phi: (0.0, 0.0), relative_dr: (0.0, 0.0) }
    }

    #[inline]
    fn observe(&mut self, s: &Sample) {
        let phi = s.phi_rad.norm();
        if phi > self.phi.0 {
            self.phi = (phi, s.t_s);
        }
        if let Some(c) = self.center_m {
            let relative = s.dr_m.norm() / (s.r_m - c).norm();
            if relative > self.relative_dr.0 {
                self.relative_dr = (relative, s.t_s);
            }
        }
    }

    fn warnings(self) -> Vec<String> {
        let mut out = self.sensor_warnings;
        if self.phi.0 > LINEARITY_LIMIT {
            out.push(format!(
                "the attitude error |phi| reaches {:.4} deg at t = {} s (more than {LINEARITY_LIMIT} rad = {:.2} deg): {ADVICE}",
                self.phi.0 / DEG,
                crate::error::short(self.phi.1),
                LINEARITY_LIMIT / DEG
            ));
        }
        if self.relative_dr.0 > LINEARITY_LIMIT {
            out.push(format!(
                "the position error reaches {:.3} of the distance to the Earth's centre at t = {} s (more than \
                 {LINEARITY_LIMIT}): {ADVICE}",
                self.relative_dr.0,
                crate::error::short(self.relative_dr.1)
            ));
        }
        out
    }
}

/// One RK4 step of a run's schedule: from `from_s` over `h_s` to `end_s`, with the inputs at its
/// start, middle and end, and whether `end_s` is an output time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Step {
    /// Length, s (exactly the one the step is taken with).
    pub h_s: f64,
    /// Its end, s.
    pub end_s: f64,
    /// The flight's inputs at `from`, `from + h/2`, `from + h`.
    pub inputs: [BodyInputs; 3],
    /// True when `end_s` is an output time.
    pub output: bool,
}

/// The steps of a run in order: the grid's steps, each split at a discontinuity of the inputs (a
/// segment boundary) inside it, since RK4 across a jump is only first order; a split point is not
/// an output time. `each` may refuse a step (with the time). `cancel`, when set, stops the run
/// within [`CANCEL_CHECK_STEPS`] steps. Every run, single or batch, takes exactly these steps.
pub(crate) fn for_each_step(
    grid: &Grid,
    flight: &Flight,
    cancel: Option<&AtomicBool>,
    mut each: impl FnMut(&Step) -> Result<()>,
) -> Result<()> {
    let (mut cursor, mut boundary_cursor) = (0, 0);
    for k in 0..grid.steps {
        if k % CANCEL_CHECK_STEPS == 0 && cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
            return Err(SinsError::Cancelled { t_s: grid.time_s(k) });
        }
        let t_s = grid.time_s(k);
        let mut h = if k + 1 == grid.steps { grid.last_step_s } else { grid.step_s };
        let end_s = t_s + h;
        let mut from_s = t_s;
        while let Some(boundary_s) = flight.discontinuity_within(&mut boundary_cursor, from_s, end_s) {
            let h_s = boundary_s - from_s;
            let inputs = flight.step_inputs(&mut cursor, from_s, h_s);
            each(&Step { h_s, end_s: boundary_s, inputs, output: false })?;
            from_s = boundary_s;
            // Only a split step's remainder is recomputed: `(t + h) - t` need not equal `h`.
            h = end_s - from_s;
        }
        let inputs = flight.step_inputs(&mut cursor, from_s, h);
        each(&Step { h_s: h, end_s, inputs, output: (k + 1) % grid.output_every == 0 || k + 1 == grid.steps })?;
    }
    Ok(())
}

/// The fixed-step loop shared by every run: RK4 over the steps of [`for_each_step`], a finiteness
/// check after each (an error naming the time, never NaN in the output), and `record` after every
/// step with the inputs there and whether the time is an output time (it may refuse a sample, with
/// the time): maxima and checks see every step, whatever `output_every` keeps, split points
/// included. `prepare` turns the flight's inputs at each of a step's three times into what `f`
/// needs (the sensor errors, say), once per time and in time order.
#[allow(clippy::too_many_arguments)]
pub(crate) fn integrate<S: OdeState, I>(
    grid: &Grid,
    flight: &Flight,
    x0: S,
    prepare: impl Fn(&BodyInputs) -> I,
    f: impl Fn(&S, &I) -> S,
    is_finite: impl Fn(&S) -> bool,
    cancel: Option<&AtomicBool>,
    record: impl FnMut(f64, &S, &BodyInputs, bool) -> Result<()>,
) -> Result<S> {
    let rk4 = |x: &mut S, step: &Step| {
        let [i0, i1, i2] = &step.inputs;
        *x = rk4_step(x, step.h_s, &[prepare(i0), prepare(i1), prepare(i2)], &f);
    };
    integrate_with(grid, flight, x0, rk4, is_finite, cancel, record)
}

/// [`integrate`] with the step itself given: `step(x, step)` advances `x` over one step of the
/// schedule (the linear run's fused RK4 step, [`crate::model::joint_rk4_step`]).
pub(crate) fn integrate_with<S>(
    grid: &Grid,
    flight: &Flight,
    x0: S,
    mut advance: impl FnMut(&mut S, &Step),
    is_finite: impl Fn(&S) -> bool,
    cancel: Option<&AtomicBool>,
    mut record: impl FnMut(f64, &S, &BodyInputs, bool) -> Result<()>,
) -> Result<S> {
    let mut x = x0;
    record(grid.start_s, &x, &flight.sample(grid.start_s), true)?;
    for_each_step(grid, flight, cancel, |step| {
        advance(&mut x, step);
        if !is_finite(&x) {
            return Err(SinsError::Diverged { t_s: step.end_s });
        }
        record(step.end_s, &x, &step.inputs[2], step.output)
    })?;
    Ok(x)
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
