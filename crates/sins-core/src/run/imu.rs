//! The sensor truth a run uses, on its step grid: what ideal accelerometers and gyros would output.
//! For a trajectory flight (docs/METHOD.md section 9) this is the derived `W`, `omega`, which other
//! tools can then read; written as a flight CSV, sins reads it back as a tabulated flight. The
//! same truth as increments over each step (`imu_increments.csv`), as integrating sensors output.
use crate::error::Result;
use crate::flight::frd_from_sins_body;
use crate::run::{for_each_step, Problem};
use nalgebra::Vector3;

/// The header of `imu.csv`: the flight CSV format a scenario reads (`io::read_flight_csv`).
pub const IMU_CSV_HEADER: [&str; 7] = ["t_s", "ax_m_s2", "ay_m_s2", "az_m_s2", "wx_rad_s", "wy_rad_s", "wz_rad_s"];

/// The body-frame sensor truth at the grid times `t0 + k h` and at the end of the run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensorTruth {
    /// Time, s.
    pub t_s: Vec<f64>,
    /// Apparent acceleration `W`, m/s^2 (body axes).
    pub accel_m_s2: Vec<Vector3<f64>>,
    /// Absolute angular rate `omega`, rad/s (body axes).
    pub rate_rad_s: Vec<Vector3<f64>>,
}

impl SensorTruth {
    /// The same truth in forward-right-down body axes (`sins imu --body frd`): each vector of sins'
    /// body axes (X forward, Y up, Z right) as `(x, y, z)_frd = (X, Z, -Y)`
    /// ([`frd_from_sins_body`]), for a navigation algorithm of the aircraft convention.
    #[must_use]
    pub fn in_frd(&self) -> Self {
        Self {
            t_s: self.t_s.clone(),
            accel_m_s2: self.accel_m_s2.iter().map(frd_from_sins_body).collect(),
            rate_rad_s: self.rate_rad_s.iter().map(frd_from_sins_body).collect(),
        }
    }
}

impl Problem {
    /// The sensor truth of the flight at every step time of the run (no decimation by
    /// `output_every`), walked with one cursor. At a segment boundary the later segment's inputs.
    pub fn sensor_truth(&self) -> Result<SensorTruth> {
        let grid = self.validate()?;
        let mut truth = SensorTruth {
            t_s: Vec::with_capacity(grid.steps + 1),
            accel_m_s2: Vec::with_capacity(grid.steps + 1),
            rate_rad_s: Vec::with_capacity(grid.steps + 1),
        };
        let mut cursor = 0;
        for k in 0..=grid.steps {
            // The last time is the run's end, which a shorter last step reaches.
            let t_s = if k == grid.steps { grid.time_s(k - 1) + grid.last_step_s } else { grid.time_s(k) };
            let [inputs, _, _] = self.flight.step_inputs(&mut cursor, t_s, 0.0);
            truth.t_s.push(t_s);
            truth.accel_m_s2.push(inputs.accel_m_s2);
            truth.rate_rad_s.push(inputs.rate_rad_s);
        }
        Ok(truth)
    }
}

/// The header of `imu_increments.csv`.
pub const IMU_INCREMENTS_CSV_HEADER: [&str; 7] =
    ["t_s", "dvx_m_s", "dvy_m_s", "dvz_m_s", "dthx_rad", "dthy_rad", "dthz_rad"];

/// The sensor truth integrated over each RK4 step of the run: the velocity increment
/// `int W dt` and the angle increment `int omega dt` in body axes, what an integrating IMU outputs
/// before any coning or sculling correction (those belong to the navigation algorithm).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SensorIncrements {
    /// The end of each step, s (the time an IMU stamps its increment with).
    pub t_s: Vec<f64>,
    /// `int W dt` over the step, m/s.
    pub dv_m_s: Vec<Vector3<f64>>,
    /// `int omega dt` over the step, rad.
    pub dtheta_rad: Vec<Vector3<f64>>,
}

impl SensorIncrements {
    /// The same increments in forward-right-down body axes, as [`SensorTruth::in_frd`].
    #[must_use]
    pub fn in_frd(&self) -> Self {
        Self {
            t_s: self.t_s.clone(),
            dv_m_s: self.dv_m_s.iter().map(frd_from_sins_body).collect(),
            dtheta_rad: self.dtheta_rad.iter().map(frd_from_sins_body).collect(),
        }
    }
}

impl Problem {
    /// The increments over every step of the run's schedule (split at segment boundaries as the
    /// run's steps are, so that no step straddles a jump of the inputs), by Simpson's rule on the
    /// step's three RK4 times: exact for inputs cubic in time over the step.
    pub fn sensor_increments(&self) -> Result<SensorIncrements> {
        let grid = self.validate()?;
        let mut out = SensorIncrements::default();
        for_each_step(&grid, &self.flight, self.cancel.as_deref(), |step| {
            let [start, middle, end] = &step.inputs;
            let simpson = |f: fn(&crate::model::BodyInputs) -> Vector3<f64>| {
                (f(start) + 4.0 * f(middle) + f(end)) * (step.h_s / 6.0)
            };
            out.t_s.push(step.end_s);
            out.dv_m_s.push(simpson(|i| i.accel_m_s2));
            out.dtheta_rad.push(simpson(|i| i.rate_rad_s));
            Ok(())
        })?;
        Ok(out)
    }
}
