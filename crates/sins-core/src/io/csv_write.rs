//! The CSV files written: every number in its shortest exact form (`{:?}`, which reads back to the
//! same f64), every file written atomically (a temporary file renamed over the target).
use crate::analysis::{
    Budget, EarthRow, EarthStatistics, InfluenceTable, Statistics, VarianceBudget, BUDGET_CSV_COMPONENTS,
};
use crate::error::{Result, SinsError};
use crate::run::{
    time_row, Components, EarthErrors, ErrorHistory, NedErrors, SensorIncrements, SensorTruth, COMPONENTS,
    COMPONENT_COUNT, CSV_HEADER, EARTH_CSV_HEADER, IMU_CSV_HEADER, IMU_INCREMENTS_CSV_HEADER, NED_CSV_HEADER,
};
use nalgebra::Vector3;
use std::io::Write;
use std::path::Path;

/// The components written to the statistics CSV: all 12, `dx .. dgamma, phi_x .. phi_z`.
const CSV_COMPONENTS: usize = COMPONENT_COUNT;

impl Statistics {
    /// Writes the statistics CSV: `t`, `sigma_dx .. sigma_phi_z` (covariance), `mean_dx ..
    /// mean_phi_z` (the linear model at the mean), then with a Monte Carlo `mc_mean_*`,
    /// `mc_sigma_*`, with a nonlinear one `nl_mean_*`, `nl_sigma_*` (m, m/s, rad; each block
    /// `dx .. dgamma` then `phi_x .. phi_z`).
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let names = &COMPONENTS[..CSV_COMPONENTS];
        let mut header = vec!["t".to_owned()];
        let mut blocks: Vec<(&str, &[Components])> =
            vec![("sigma", &self.covariance.sigma), ("mean", &self.covariance.mean)];
        for (prefix, mc) in [("mc", &self.monte_carlo), ("nl", &self.nonlinear)] {
            if let Some(mc) = mc.as_ref().filter(|m| m.rows.len() == self.covariance.t_s.len()) {
                blocks.push((if prefix == "mc" { "mc_mean" } else { "nl_mean" }, &mc.mean));
                blocks.push((if prefix == "mc" { "mc_sigma" } else { "nl_sigma" }, &mc.sigma));
            }
        }
        for (prefix, _) in &blocks {
            header.extend(names.iter().map(|n| format!("{prefix}_{n}")));
        }
        let mut w = csv::Writer::from_writer(out);
        w.write_record(&header)?;
        for (i, t) in self.covariance.t_s.iter().enumerate() {
            let mut record = vec![format!("{t:?}")];
            for (_, values) in &blocks {
                record.extend(values[i][..CSV_COMPONENTS].iter().map(|v| format!("{v:?}")));
            }
            w.write_record(&record)?;
        }
        w.flush()?;
        Ok(())
    }

    /// Writes [`Statistics::write_csv`] to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

impl EarthStatistics {
    /// Writes `stats_earth.csv`: `t`, `sigma_dx .. sigma_dup` (the nine of [`EARTH_CSV_HEADER`]),
    /// `cep50_m`, `drms_m`, `mean_*` (the linear model at the mean), then with a Monte Carlo
    /// `mc_mean_*`, `mc_sigma_*`, with a nonlinear one `nl_mean_*`, `nl_sigma_*` (m, m/s).
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let names = &EARTH_CSV_HEADER[1..];
        let mut header: Vec<String> = vec!["t".to_owned()];
        header.extend(names.iter().map(|n| format!("sigma_{n}")));
        header.extend(["cep50_m".to_owned(), "drms_m".to_owned()]);
        let mut later: Vec<(&str, &[EarthRow])> = vec![("mean", &self.mean)];
        for (mean, sigma, moments) in
            [("mc_mean", "mc_sigma", &self.monte_carlo), ("nl_mean", "nl_sigma", &self.nonlinear)]
        {
            if let Some(m) = moments {
                later.push((mean, &m.mean));
                later.push((sigma, &m.sigma));
            }
        }
        for (prefix, _) in &later {
            header.extend(names.iter().map(|n| format!("{prefix}_{n}")));
        }
        let mut w = csv::Writer::from_writer(out);
        w.write_record(&header)?;
        for (i, t) in self.t_s.iter().enumerate() {
            let mut record = vec![format!("{t:?}")];
            record.extend(self.sigma[i].iter().map(|v| format!("{v:?}")));
            record.extend([format!("{:?}", self.cep50_m[i]), format!("{:?}", self.drms_m[i])]);
            for (_, values) in &later {
                record.extend(values[i].iter().map(|v| format!("{v:?}")));
            }
            w.write_record(&record)?;
        }
        w.flush()?;
        Ok(())
    }

    /// Writes [`EarthStatistics::write_csv`] to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

impl ErrorHistory {
    /// Writes the CSV (header [`CSV_HEADER`], one row per output time) to any writer.
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        write_rows(out, &CSV_HEADER, self.len(), |i| self.row(i))
    }

    /// Writes the CSV to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

impl EarthErrors {
    /// Writes `errors_earth.csv` ([`EARTH_CSV_HEADER`]), every number in its shortest exact form.
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        write_rows(out, &EARTH_CSV_HEADER, self.len(), |i| self.row(i))
    }

    /// Writes the CSV to a file, atomically (as [`ErrorHistory::to_csv_file`]).
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

impl NedErrors {
    /// Writes `errors_ned.csv` ([`NED_CSV_HEADER`]: m, m/s, and degrees for the three angles),
    /// every number in its shortest exact form (NaN where [`crate::run::ned_map`] refuses).
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        write_rows(out, &NED_CSV_HEADER, self.len(), |i| self.row(i))
    }

    /// Writes the CSV to a file, atomically (as [`ErrorHistory::to_csv_file`]).
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

impl SensorIncrements {
    /// Writes `imu_increments.csv` ([`IMU_INCREMENTS_CSV_HEADER`]), every number in its shortest
    /// exact form.
    pub fn to_csv_file(&self, path: &Path) -> Result<()> {
        write_imu_rows(path, &IMU_INCREMENTS_CSV_HEADER, &self.t_s, &self.dv_m_s, &self.dtheta_rad)
    }
}

impl SensorTruth {
    /// Writes `imu.csv` ([`IMU_CSV_HEADER`]), every number in its shortest exact form.
    pub fn to_csv_file(&self, path: &Path) -> Result<()> {
        write_imu_rows(path, &IMU_CSV_HEADER, &self.t_s, &self.accel_m_s2, &self.rate_rad_s)
    }
}

impl Budget {
    /// Writes the budget CSV: header `source,dx,dy,dz,dvx,dvy,dvz,dpsi,dtheta,dgamma,phi_x,phi_y,phi_z`,
    /// one row per source in the order of [`Budget::sources`], then `sum` and `total` (m, m/s, rad).
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let rows = self
            .sources
            .iter()
            .copied()
            .zip(self.contributions.iter())
            .chain([("sum", &self.sum), ("total", &self.total)]);
        write_table(out, &[], rows.map(|(name, c)| (name, Vec::new(), &c[..BUDGET_CSV_COMPONENTS])))
    }

    /// Writes the group CSV: `group,dx,..,phi_z`, one row per group, then `total`.
    pub fn write_groups_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let rows = self.groups.iter().map(|(n, c)| (*n, c)).chain([("total", &self.total)]);
        let mut w = csv::Writer::from_writer(out);
        w.write_record(std::iter::once("group").chain(COMPONENTS))?;
        for (name, c) in rows {
            w.write_record(std::iter::once(name.to_owned()).chain(c.iter().map(|v| format!("{v:?}"))))?;
        }
        w.flush()?;
        Ok(())
    }

    /// Writes [`Budget::write_csv`] to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }

    /// Writes [`Budget::write_groups_csv`] to a file.
    pub fn to_groups_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_groups_csv(f))
    }
}

/// Writes `source` and the nine Earth-fixed columns ([`EARTH_CSV_HEADER`] after `t`), one row per
/// named row.
fn write_earth_table<'a, W: Write>(
    out: W,
    rows: impl Iterator<Item = (&'a str, &'a EarthRow)>,
) -> std::result::Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(std::iter::once("source").chain(EARTH_CSV_HEADER[1..].iter().copied()))?;
    for (name, values) in rows {
        w.write_record(std::iter::once(name.to_owned()).chain(values.iter().map(|v| format!("{v:?}"))))?;
    }
    w.flush()?;
    Ok(())
}

impl Budget {
    /// Writes `budget_earth.csv` (with a site; `Ok(false)` and nothing written without):
    /// `source,dx,..,dup`, each source's contribution on the ground, then `sum` and `total` (m,
    /// m/s).
    pub fn to_earth_csv_file(&self, path: impl AsRef<Path>) -> Result<bool> {
        let Some(earth) = &self.earth else { return Ok(false) };
        let rows = self
            .sources
            .iter()
            .copied()
            .zip(earth.contributions.iter())
            .chain([("sum", &earth.sum), ("total", &earth.total)]);
        write_csv_file(path.as_ref(), |f| write_earth_table(f, rows))?;
        Ok(true)
    }
}

impl VarianceBudget {
    /// Writes `variance_budget_earth.csv` (with a site; `Ok(false)` and nothing written without):
    /// `source,dx,..,dup` (variances, m^2, (m/s)^2), one row per source, then `total`.
    pub fn to_earth_csv_file(&self, path: impl AsRef<Path>) -> Result<bool> {
        let Some(earth) = &self.earth else { return Ok(false) };
        let rows = self.sources.iter().map(String::as_str).zip(earth.variance.iter()).chain([("total", &earth.total)]);
        write_csv_file(path.as_ref(), |f| write_earth_table(f, rows))?;
        Ok(true)
    }
}

impl InfluenceTable {
    /// Writes `source,unit,dx,..,phi_z`, one row per source (m, m/s, rad per unit).
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(["source", "unit"].into_iter().chain(COMPONENTS))?;
        for ((name, unit), c) in self.sources.iter().zip(&self.units).zip(&self.coefficients) {
            w.write_record(
                [(*name).to_owned(), (*unit).to_owned()].into_iter().chain(c.iter().map(|v| format!("{v:?}"))),
            )?;
        }
        w.flush()?;
        Ok(())
    }

    /// Writes [`InfluenceTable::write_csv`] to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}

impl VarianceBudget {
    /// Writes `source,dx,..,phi_z` (variances: m^2, (m/s)^2, rad^2), one row per source, then
    /// `total`.
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let mut w = csv::Writer::from_writer(out);
        w.write_record(std::iter::once("source").chain(COMPONENTS))?;
        for (name, v) in
            self.sources.iter().zip(&self.variance).chain(std::iter::once((&"total".to_owned(), &self.total)))
        {
            w.write_record(std::iter::once(name.clone()).chain(v.iter().map(|x| format!("{x:?}"))))?;
        }
        w.flush()?;
        Ok(())
    }

    /// Writes [`Self::write_csv`] to a file, atomically.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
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

/// Writes `header` and rows `t, a.x, a.y, a.z, w.x, w.y, w.z`, atomically.
fn write_imu_rows(
    path: &Path,
    header: &[&str],
    t_s: &[f64],
    a: &Vec<Vector3<f64>>,
    w: &Vec<Vector3<f64>>,
) -> Result<()> {
    write_csv_file(path, |f| write_rows(f, header, t_s.len(), |i| time_row::<7>(t_s[i], &[a, w], i)))
}

fn write_table<'a, W: Write>(
    out: W,
    extra_header: &[&str],
    rows: impl Iterator<Item = (&'a str, Vec<String>, &'a [f64])>,
) -> std::result::Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(
        std::iter::once("source")
            .chain(extra_header.iter().copied())
            .chain(COMPONENTS[..BUDGET_CSV_COMPONENTS].iter().copied()),
    )?;
    for (name, extra, values) in rows {
        // `{:?}` is the shortest text that reads back to the same f64.
        w.write_record(std::iter::once(name.to_owned()).chain(extra).chain(values.iter().map(|v| format!("{v:?}"))))?;
    }
    w.flush()?;
    Ok(())
}
