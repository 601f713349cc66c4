//! The linear run: the error model (8) integrated along the nominal by the fused RK4 step, the
//! history of every output time, its maxima and warnings over every step (the linearity of the
//! errors, the pitch singularity of (9), a trajectory's closure), the Earth-fixed errors with a site
//! and the errors in the local level of a geodetic flight.
use crate::error::Result;
use crate::flight::{Flight, TrajectoryFit};
use crate::model::angles_from_dcm;
use crate::model::NavState;

use crate::model::{angle_errors_with, small_rotation, PitchSingularityWatch};
use crate::model::{joint_rk4_step, ErrorState};
use crate::run::{check_attitude, integrate_with, Problem};
use crate::run::{Closure, ClosureWatch};
use crate::run::{EarthErrors, NedErrors};
use crate::run::{ErrorHistory, Sample};
use crate::units::DEG;
use nalgebra::{Matrix3, Vector3};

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

impl Problem {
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
        self.finish_history(&mut history, closure.finish());
        Ok(history)
    }

    /// What every run adds to its history once the steps are done: a trajectory's closure and the
    /// fit of its samples, with their warnings, the errors in the Earth-fixed frame for a run
    /// from a launch site, and in the local level for a geodetic flight over it.
    pub(crate) fn finish_history(&self, history: &mut ErrorHistory, closure: Option<Closure>) {
        history.closure = closure;
        history.warnings.extend(history.closure.iter().flat_map(Closure::warnings));
        history.trajectory_fit = self.trajectory_fit();
        history.warnings.extend(history.trajectory_fit.iter().flat_map(TrajectoryFit::warnings));
        let h = &*history;
        let earth = self.launch.as_ref().map(|frame| EarthErrors::new(&h.t_s, &h.r_m, &h.dr_m, &h.dv_m_s, frame));
        let rows = (0..h.len()).map(|i| (h.nominal_state(i), h.error_components(i)));
        let ned =
            self.launch.as_ref().filter(|_| self.geodetic_flight).map(|frame| NedErrors::new(&h.t_s, rows, frame));
        history.earth = earth;
        history.warnings.extend(ned.iter().flat_map(NedErrors::warnings));
        history.ned = ned;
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

impl Problem {
    /// The closure of the nominal alone, for what integrates many runs along one nominal (batches,
    /// statistics, budgets): the navigation equations driven by the derived inputs on the run's
    /// grid, compared with the trajectory at every step. `None`, without integrating, for a flight
    /// that is not a trajectory.
    pub fn nominal_closure(&self) -> Result<Option<Closure>> {
        if !matches!(self.flight, Flight::Trajectory(_)) {
            return Ok(None);
        }
        let grid = self.validate()?;
        let gravity = self.gravity;
        let mut watch = ClosureWatch::new(&self.flight);
        crate::run::integrate(
            &grid,
            &self.flight,
            self.initial_state(),
            |inputs| *inputs,
            |x, inputs| crate::model::derivative(x, inputs, &gravity),
            crate::model::NavState::is_finite,
            self.cancel.as_deref(),
            |t_s, x, _, _| {
                crate::run::check_attitude(t_s, &x.a)?;
                gravity.check_distance("the nominal position", t_s, &x.r_m)?;
                watch.observe(t_s, &x.r_m, &x.a);
                Ok(())
            },
        )?;
        Ok(watch.finish())
    }
}
