//! Time series of a run: the errors and the nominal flight at the output times.
use crate::error::{Result, SinsError};
use nalgebra::Vector3;
use std::io::Write;
use std::path::Path;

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

    /// Row `i` in the order of [`CSV_HEADER`].
    #[must_use]
    pub fn row(&self, i: usize) -> [f64; 22] {
        time_row(
            self.t_s[i],
            &[&self.dr_m, &self.dv_m_s, &self.dangles_rad, &self.phi_rad, &self.r_m, &self.v_m_s, &self.angles_rad],
            i,
        )
    }

    /// Writes the CSV (header [`CSV_HEADER`], one row per output time) to any writer.
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        write_rows(out, &CSV_HEADER, self.len(), |i| self.row(i))
    }

    /// Writes the CSV to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

/// A row of a time-series CSV: the time, then the vector at `i` of each series in turn (`N` is
/// `1 + 3 * series.len()`).
pub(crate) fn time_row<const N: usize>(t_s: f64, series: &[&Vec<Vector3<f64>>], i: usize) -> [f64; N] {
    let mut row = [0.0; N];
    row[0] = t_s;
    for (k, s) in series.iter().enumerate() {
        row[1 + 3 * k..4 + 3 * k].copy_from_slice(s[i].as_slice());
    }
    row
}

/// Writes `header` and rows `0..rows` of `row` as CSV, every number in `{:?}`, the shortest text
/// that reads back to the same f64.
pub(crate) fn write_rows<W: Write, const N: usize>(
    out: W,
    header: &[&str],
    rows: usize,
    row: impl Fn(usize) -> [f64; N],
) -> std::result::Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(header)?;
    for i in 0..rows {
        w.write_record(row(i).iter().map(|v| format!("{v:?}")))?;
    }
    w.flush()?;
    Ok(())
}

/// Writes `path` atomically: `write` fills a temporary file in the same folder, which is synced
/// and renamed over `path` only when complete. A failure (a full disk, say) leaves any earlier
/// `path` intact and no temporary file behind; failures name the path.
pub(crate) fn write_csv_file(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<std::fs::File>) -> std::result::Result<(), csv::Error>,
) -> Result<()> {
    let io = |e: &dyn std::fmt::Display| SinsError::Io { path: path.display().to_string(), reason: e.to_string() };
    let name = path.file_name().ok_or_else(|| io(&"is not a file name"))?;
    let mut temporary_name = std::ffi::OsString::from(".");
    temporary_name.push(name);
    temporary_name.push(format!(".{}.tmp", std::process::id()));
    let temporary = path.with_file_name(temporary_name);
    let result = (|| {
        let mut out = std::io::BufWriter::new(std::fs::File::create(&temporary).map_err(|e| io(&e))?);
        write(&mut out).map_err(|e| io(&e))?;
        let file = out.into_inner().map_err(|e| io(&e.error()))?;
        file.sync_all().map_err(|e| io(&e))?;
        std::fs::rename(&temporary, path).map_err(|e| io(&e))
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temporary);
    }
    result
}
