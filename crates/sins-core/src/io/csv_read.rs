//! The CSV files a scenario names, a flight table and a trajectory: `#` and blank lines skipped,
//! every cell a finite number, every error naming the file, the line as an editor shows it and the
//! column.
use crate::error::{short, Result, SinsError};
use crate::flight::FlightTable;
use crate::flight::{AttitudeSamples, Trajectory, MIN_TRAJECTORY_SAMPLES};
use crate::units::{DEG, DEG_PER_S};
use nalgebra::Vector3;
use std::path::Path;

/// The numbers of a CSV file as sins reads its flight and trajectory files: `#` lines and blank
/// lines skipped, cells trimmed, every cell a finite number, the first column (`t_s`) strictly
/// increasing; every error ([`SinsError::Csv`]) names the file, the line as an editor shows it and
/// the column.
struct CsvNumbers {
    shown: String,
    header_line: usize,
    /// The data rows, in order, one value per column.
    rows: Vec<Vec<f64>>,
    /// The file line of each row.
    lines: Vec<usize>,
}

impl CsvNumbers {
    /// Reads `path`; `columns(header)` takes the header (what it returns comes back beside the rows)
    /// or says what is wrong with it.
    fn read<T>(path: &Path, columns: impl FnOnce(&[&str]) -> std::result::Result<T, String>) -> Result<(Self, T)> {
        let mut out = Self { shown: path.display().to_string(), header_line: 1, rows: Vec::new(), lines: Vec::new() };
        let bytes =
            std::fs::read(path).map_err(|e| SinsError::Io { path: out.shown.clone(), reason: e.to_string() })?;
        let newlines = line_ends(&bytes);
        let line_at = |position: Option<&csv::Position>| editor_line(&bytes, &newlines, position);
        let mut reader = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(&bytes[..]);
        let header_record =
            reader.byte_headers().map_err(|e| out.error(line_at(e.position()), "header", e.to_string()))?;
        out.header_line = line_at(header_record.position());
        let header: Vec<String> = header_record.iter().map(|c| String::from_utf8_lossy(c).into_owned()).collect();
        let names: Vec<&str> = header.iter().map(String::as_str).collect();
        let taken = columns(&names).map_err(|reason| out.error(out.header_line, "header", reason))?;
        for record in reader.records() {
            let record = record.map_err(|e| {
                let reason = match e.kind() {
                    // The csv crate's own text names its line count, not the file's line.
                    csv::ErrorKind::UnequalLengths { len, expected_len, .. } => {
                        format!("{len} fields, expected {expected_len}")
                    }
                    csv::ErrorKind::Utf8 { err, .. } => format!("not valid UTF-8 ({err})"),
                    _ => e.to_string(),
                };
                out.error(line_at(e.position()), "-", reason)
            })?;
            let line = line_at(record.position());
            let mut values = Vec::with_capacity(header.len());
            for (cell, column) in record.iter().zip(&header) {
                let value =
                    cell.parse::<f64>().map_err(|_| out.error(line, column, format!("{cell:?} is not a number")))?;
                if !value.is_finite() {
                    return Err(out.error(line, column, format!("{cell:?} is not finite")));
                }
                values.push(value);
            }
            if let Some(previous_s) = out.rows.last().map(|row| row[0]) {
                if values[0] <= previous_s {
                    return Err(out.error(
                        line,
                        "t_s",
                        format!("time {} s does not increase after {} s", short(values[0]), short(previous_s)),
                    ));
                }
            }
            out.rows.push(values);
            out.lines.push(line);
        }
        Ok((out, taken))
    }

    /// A [`SinsError::Csv`] of this file.
    fn error(&self, row: usize, column: &str, reason: String) -> SinsError {
        SinsError::Csv { path: self.shown.clone(), row, column: column.into(), reason }
    }
}

/// The columns of a flight CSV; the rates may be in rad/s or deg/s, named by the header.
const CSV_ACCEL_COLUMNS: [&str; 4] = ["t_s", "ax_m_s2", "ay_m_s2", "az_m_s2"];

/// The line of `bytes` (1 = the first) on which the record at `position` starts. The csv crate's
/// own line count leaves out blank and comment lines, and a record's byte offset is where the
/// reader resumed (before the lines it skipped): skip those, then count the newlines before it
/// (`newlines`: the offsets of every line end of `bytes`, in order, from [`line_ends`]).
fn editor_line(bytes: &[u8], newlines: &[usize], position: Option<&csv::Position>) -> usize {
    position.map_or(1, |p| {
        let mut start = usize::try_from(p.byte()).unwrap_or(usize::MAX).min(bytes.len());
        while start < bytes.len() && matches!(bytes[start], b'\n' | b'\r' | b'#') {
            if bytes[start] == b'#' {
                start += bytes[start..].iter().position(|b| matches!(b, b'\n' | b'\r')).unwrap_or(bytes.len() - start);
            } else {
                start += 1;
            }
        }
        1 + newlines.partition_point(|&n| n < start)
    })
}

/// The offsets of the line ends of `bytes`: each `\n`, and each `\r` not followed by `\n` (old Mac
/// files), as the csv reader and an editor count them.
fn line_ends(bytes: &[u8]) -> Vec<usize> {
    (0..bytes.len()).filter(|&i| bytes[i] == b'\n' || (bytes[i] == b'\r' && bytes.get(i + 1) != Some(&b'\n'))).collect()
}

/// Reads a flight CSV: header `t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s` (or
/// `wx_deg_s,...`); lines starting with `#` and blank lines are skipped. Errors
/// ([`SinsError::Csv`]) name the file, the line as an editor shows it (blank and comment lines
/// counted, 1 = the first) and the column.
pub fn read_flight_csv(path: &Path) -> Result<FlightTable> {
    let (csv, rate_scale) = CsvNumbers::read(path, |names| {
        ["_rad_s", "_deg_s"]
            .into_iter()
            .find(|unit| {
                let rates = ["wx", "wy", "wz"].map(|c| format!("{c}{unit}"));
                names.len() == 7 && names[..4] == CSV_ACCEL_COLUMNS && names[4..].iter().eq(rates.iter())
            })
            .map(|unit| if unit == "_deg_s" { DEG_PER_S } else { 1.0 })
            .ok_or_else(|| {
                format!(
                    "expected t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s (or wx_deg_s,...), found {}",
                    names.join(",")
                )
            })
    })?;
    let (lines, header_line) = (&csv.lines, csv.header_line);
    let err = |row: usize, column: &str, reason: String| csv.error(row, column, reason);
    let t: Vec<f64> = csv.rows.iter().map(|v| v[0]).collect();
    let accel: Vec<[f64; 3]> = csv.rows.iter().map(|v| [v[1], v[2], v[3]]).collect();
    let rate: Vec<[f64; 3]> =
        csv.rows.iter().map(|v| [v[4] * rate_scale, v[5] * rate_scale, v[6] * rate_scale]).collect();
    if t.len() < 2 {
        return Err(err(
            lines.last().copied().unwrap_or(header_line),
            "-",
            format!("{} data row(s) after the header; a flight needs at least 2 samples", t.len()),
        ));
    }
    // The table's own checks speak of 0-based indices: say the file's lines instead.
    FlightTable::new(&t, &accel, &rate).map_err(|e| match e {
        SinsError::SamplesTooClose { index, dt_s } => err(
            lines[index + 1],
            "t_s",
            format!(
                "the samples on lines {} and {} are {} s apart: too close for the change between them (the slope overflows)",
                lines[index],
                lines[index + 1],
                short(dt_s)
            ),
        ),
        SinsError::TimeNotIncreasing { row, t_s, previous_s } => err(
            lines[row],
            "t_s",
            format!("time {} s does not increase after {} s", short(t_s), short(previous_s)),
        ),
        other => other,
    })
}

/// The attitude columns (3 angles or 4 quaternion components) and whether velocities follow, of a
/// trajectory CSV header; `None` if it is not one.
fn trajectory_columns(names: &[&str]) -> Option<(usize, bool)> {
    let (angles, quaternion, velocity) =
        (["psi_deg", "theta_deg", "gamma_deg"], ["q0", "q1", "q2", "q3"], ["vx_m_s", "vy_m_s", "vz_m_s"]);
    let width = match names.get(4) {
        Some(&"psi_deg") => 3,
        Some(&"q0") => 4,
        _ => return None,
    };
    let expected: Vec<&str> = ["t_s", "x_m", "y_m", "z_m"]
        .iter()
        .chain(if width == 4 { &quaternion[..] } else { &angles[..] })
        .copied()
        .collect();
    let with_velocity = names.len() == expected.len() + 3;
    let matches = names.len() >= expected.len()
        && names[..expected.len()] == expected[..]
        && (names.len() == expected.len() || (with_velocity && names[expected.len()..] == velocity[..]));
    matches.then_some((width, with_velocity))
}

/// Fits the rows of a trajectory CSV (`attitude`: angles in degrees, or quaternions when
/// `quaternion`), its errors naming the file's `lines` through `err`.
fn fit_csv_rows(
    t: &[f64],
    r: &[[f64; 3]],
    attitude: &[[f64; 4]],
    quaternion: bool,
    lines: &[usize],
    err: &dyn Fn(usize, &str, String) -> SinsError,
) -> Result<Trajectory> {
    let degrees: Vec<[f64; 3]>;
    let quaternions: Vec<[f64; 4]>;
    let samples = if quaternion {
        quaternions = attitude.to_vec();
        AttitudeSamples::Quaternions(&quaternions)
    } else {
        degrees = attitude.iter().map(|a| [a[0] * DEG, a[1] * DEG, a[2] * DEG]).collect();
        AttitudeSamples::AnglesRad(&degrees)
    };
    let columns = if quaternion { "q0..q3" } else { "psi_deg..gamma_deg" };
    Trajectory::new(t, r, samples).map_err(|e| match e {
        // The trajectory's own checks speak of 0-based samples: say the file's lines instead.
        SinsError::OutOfRange { field, value, .. } if field.starts_with("flight.attitude[") => {
            let row = field["flight.attitude[".len()..field.len() - 1].parse::<usize>().unwrap_or(0);
            err(
                lines[row],
                columns,
                format!(
                    "the attitude turns {} deg from line {}: at most {} deg between consecutive samples (sample faster)",
                    short(value),
                    lines[row.saturating_sub(1)],
                    crate::flight::MAX_SAMPLE_ROTATION_RAD.to_degrees().round()
                ),
            )
        }
        other => other,
    })
}

/// Reads a trajectory CSV (docs/METHOD.md section 9): header `t_s,x_m,y_m,z_m` (inertial position),
/// then `psi_deg,theta_deg,gamma_deg` (eq. (2)) or `q0,q1,q2,q3` (body-to-inertial quaternion, scalar
/// first), then optionally `vx_m_s,vy_m_s,vz_m_s` (the first row's is the initial velocity); `#`
/// lines and blank lines are skipped. Errors ([`SinsError::Csv`]) name the file, the line as an
/// editor shows it and the column, as those of [`read_flight_csv`].
pub fn read_trajectory_csv(path: &Path) -> Result<Trajectory> {
    let (csv, (attitude_width, with_velocity)) = CsvNumbers::read(path, |names| {
        trajectory_columns(names).ok_or_else(|| {
            format!(
                "expected t_s,x_m,y_m,z_m,psi_deg,theta_deg,gamma_deg or t_s,x_m,y_m,z_m,q0,q1,q2,q3, optionally \
                 followed by vx_m_s,vy_m_s,vz_m_s; found {}",
                names.join(",")
            )
        })
    })?;
    let (lines, header_line) = (&csv.lines, csv.header_line);
    let err = |row: usize, column: &str, reason: String| csv.error(row, column, reason);
    if attitude_width == 4 {
        for (values, &line) in csv.rows.iter().zip(lines) {
            let norm = values[4..8].iter().map(|q| q * q).sum::<f64>().sqrt();
            if (norm - 1.0).abs() > crate::flight::QUATERNION_NORM_TOLERANCE {
                return Err(err(
                    line,
                    "q0..q3",
                    format!(
                        "the quaternion has norm {}; a body-to-inertial quaternion has norm 1 (to {:e})",
                        short(norm),
                        crate::flight::QUATERNION_NORM_TOLERANCE
                    ),
                ));
            }
        }
    }
    let v = 4 + attitude_width;
    let initial_velocity_m_s =
        csv.rows.first().filter(|_| with_velocity).map(|row| Vector3::new(row[v], row[v + 1], row[v + 2]));
    let t: Vec<f64> = csv.rows.iter().map(|row| row[0]).collect();
    let r: Vec<[f64; 3]> = csv.rows.iter().map(|row| [row[1], row[2], row[3]]).collect();
    let attitude: Vec<[f64; 4]> =
        csv.rows.iter().map(|row| [row[4], row[5], row[6], row.get(7).copied().unwrap_or(0.0)]).collect();
    if t.len() < MIN_TRAJECTORY_SAMPLES {
        return Err(err(
            lines.last().copied().unwrap_or(header_line),
            "-",
            format!("{} data row(s) after the header; a trajectory needs at least {MIN_TRAJECTORY_SAMPLES}", t.len()),
        ));
    }
    let trajectory = fit_csv_rows(&t, &r, &attitude, attitude_width == 4, lines, &err)?.with_source(csv.shown.clone());
    Ok(match initial_velocity_m_s {
        Some(v) => trajectory.with_initial_velocity(v),
        None => trajectory,
    })
}
