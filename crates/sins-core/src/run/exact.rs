//! The exact (nonlinear) error (docs/METHOD.md section 6): the navigation equations integrated twice by
//! the same RK4, once with the true inputs and initial state, once with the measured inputs
//! `W + dW`, `omega + d omega` and the erroneous initial state; their difference is the error that
//! the linear model (8) approximates to first order.
use crate::error::Result;
use crate::model::BodyInputs;
use crate::model::{angle_differences, PitchSingularityWatch};
use crate::model::{angles_from_dcm, rotation_log};
use crate::model::{derivative, NavState};
use crate::run::ClosureWatch;
use crate::run::{check_attitude, integrate, Problem};
use crate::run::{ErrorHistory, Sample};

impl Problem {
    /// The SINS's own initial state: `(R0 + dR0, V0 + dV0, A0')`.
    #[must_use]
    pub fn erroneous_initial_state(&self) -> NavState {
        let e = &self.initial_errors;
        NavState {
            r_m: self.position_m + e.position_m,
            v_m_s: self.velocity_m_s + e.velocity_m_s,
            a: self.erroneous_initial_dcm(),
        }
    }

    /// The exact error: computed minus true solutions of the navigation equations. `dangles` are
    /// differences of the two solutions' angles, `phi` the rotation vector of `A' A^T`.
    pub fn run_nonlinear(&self) -> Result<ErrorHistory> {
        let sensors = self.sensor_errors();
        self.run_exact(|inputs| BodyInputs {
            accel_m_s2: inputs.accel_m_s2 + sensors.accelerometer.error(&inputs.accel_m_s2),
            rate_rad_s: inputs.rate_rad_s + sensors.gyro.error(&inputs.rate_rad_s),
        })
    }

    /// The exact error with the SINS's navigation driven by `measured(true inputs)`, called once
    /// per RK4 time in order (start, middle, end of each step): the sensor errors, and the noise of
    /// [`Problem::run_nonlinear_with_noise`].
    pub(crate) fn run_exact(&self, measured: impl Fn(&BodyInputs) -> BodyInputs) -> Result<ErrorHistory> {
        let grid = self.validate()?;
        let gravity = self.gravity;
        let mut history = ErrorHistory::with_capacity(grid.output_rows());
        let mut pitch = PitchSingularityWatch::default();
        let mut closure = ClosureWatch::new(&self.flight);
        integrate(
            &grid,
            &self.flight,
            (self.initial_state(), self.erroneous_initial_state()),
            |inputs| (*inputs, measured(inputs)),
            |(truth, sins), (inputs, measured)| {
                (derivative(truth, inputs, &gravity), derivative(sins, measured, &gravity))
            },
            |(truth, sins)| truth.is_finite() && sins.is_finite(),
            self.cancel.as_deref(),
            |t_s, (truth, sins), inputs, output| {
                check_attitude(t_s, &truth.a)?;
                check_attitude(t_s, &sins.a)?;
                gravity.check_distance("the nominal position", t_s, &truth.r_m)?;
                gravity.check_distance("the SINS's computed position", t_s, &sins.r_m)?;
                pitch.observe(t_s, &truth.a);
                closure.observe(t_s, &truth.r_m, &truth.a);
                let angles = angles_from_dcm(&truth.a);
                let sample = Sample {
                    t_s,
                    dr_m: sins.r_m - truth.r_m,
                    dv_m_s: sins.v_m_s - truth.v_m_s,
                    dangles_rad: angle_differences(&angles_from_dcm(&sins.a), &angles),
                    phi_rad: rotation_log(&(sins.a * truth.a.transpose())),
                    r_m: truth.r_m,
                    v_m_s: truth.v_m_s,
                    angles_rad: angles,
                    accel_m_s2: inputs.accel_m_s2,
                    rate_rad_s: inputs.rate_rad_s,
                };
                history.take(&sample, output)
            },
        )?;
        history.warnings = pitch.warnings();
        self.finish_history(&mut history, closure.finish());
        Ok(history)
    }
}
