//! The sensor truth a run uses, on its step grid: what ideal accelerometers and gyros would output.
//! For a trajectory flight (docs/METHOD.md section 9) this is the derived `W`, `omega`, which other
//! tools can then read; written as a flight CSV, sins reads it back as a tabulated flight.
use crate::error::{Result, SinsError};
use crate::problem::Problem;
use nalgebra::Vector3;
use std::io::Write;
use std::path::Path;

/// The header of `imu.csv`: the flight CSV format of [`crate::scenario::read_flight_csv`].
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

impl SensorTruth {
    /// Writes `imu.csv` ([`IMU_CSV_HEADER`]), every number in its shortest exact form.
    pub fn to_csv_file(&self, path: &Path) -> Result<()> {
        let io = |e: std::io::Error| SinsError::Io { path: path.display().to_string(), reason: e.to_string() };
        let mut out = std::io::BufWriter::new(std::fs::File::create(path).map_err(io)?);
        writeln!(out, "{}", IMU_CSV_HEADER.join(",")).map_err(io)?;
        for ((t, a), w) in self.t_s.iter().zip(&self.accel_m_s2).zip(&self.rate_rad_s) {
            writeln!(out, "{t:?},{:?},{:?},{:?},{:?},{:?},{:?}", a.x, a.y, a.z, w.x, w.y, w.z).map_err(io)?;
        }
        out.flush().map_err(io)
    }
}
