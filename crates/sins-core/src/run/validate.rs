//! The checks of a run before it starts: the time grid (step, duration, output rows), the frame
//! (gravity, the launch site, a trajectory's gravity), the initial state and errors, the sensor
//! errors. Every error names the field.
use crate::error::{all_finite, finite, Result, SinsError};
use crate::flight::Flight;
use crate::model::check_rotation;
use crate::run::{AttitudeError, InitialAttitude, Problem, MAX_OUTPUT_ROWS, MAX_STEPS};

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
    /// Checks every input and returns the time grid.
    pub fn validate(&self) -> Result<Grid> {
        let grid = self.grid()?;
        self.check_frame()?;
        self.check_initial()?;
        Ok(grid)
    }

    /// The time grid: `step_s` and `duration_s` positive and finite, the flight long enough, the
    /// numbers of steps and output rows within their limits.
    fn grid(&self) -> Result<Grid> {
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
        Ok(grid)
    }

    /// The frame: gravity valid, and the one the launch site and a trajectory's sensor truth assume.
    fn check_frame(&self) -> Result<()> {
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
        Ok(())
    }

    /// The initial state and errors finite and off the Earth's centre, the sensor errors within
    /// their bounds.
    fn check_initial(&self) -> Result<()> {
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
        Ok(())
    }
}
