//! The CSV files a scenario names, a flight table and a trajectory: `#` and blank lines skipped,
//! every cell a finite number, every error naming the file, the line as an editor shows it and the
//! column.
use crate::error::{short, Result, SinsError};
use crate::flight::FlightTable;
use crate::flight::{AttitudeSamples, Trajectory, MIN_TRAJECTORY_SAMPLES};
use crate::flight::{GeodeticColumn, GeodeticColumns, GeodeticTrajectory, LaunchFrame};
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
    /// or says which column is wrong (`header` for the whole) and why.
    fn read<T>(
        path: &Path,
        columns: impl FnOnce(&[&str]) -> std::result::Result<T, (String, String)>,
    ) -> Result<(Self, T)> {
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
        let taken = columns(&names).map_err(|(column, reason)| out.error(out.header_line, &column, reason))?;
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
                        &header[0],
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
                let reason = format!(
                    "expected t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s (or wx_deg_s,...), found {}",
                    names.join(",")
                );
                ("header".to_owned(), reason)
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

/// The columns of an inertial trajectory CSV header: they name a position in a frame, not on the
/// Earth, and may not stand beside the geodetic ones.
const INERTIAL_ONLY_COLUMNS: [&str; 13] =
    ["x_m", "y_m", "z_m", "psi_deg", "theta_deg", "gamma_deg", "q0", "q1", "q2", "q3", "vx_m_s", "vy_m_s", "vz_m_s"];

/// The geodetic column a header name stands for: its sins name (`lat_deg`) or pyins's (`lat`).
fn geodetic_column(name: &str) -> Option<GeodeticColumn> {
    GeodeticColumn::ALL.into_iter().find(|c| c.name() == name || c.pyins_name() == name)
}

/// Where each geodetic column is in a header, by [`GeodeticColumn::ALL`]'s order (the velocities
/// `None` when not given), and the names the header gives them.
type GeodeticHeader = ([Option<usize>; 10], Vec<String>);

/// The [`GeodeticHeader`] of a header; `Ok(None)` if it is not a geodetic one (it names no
/// latitude, longitude, height or Euler angle), `Err` with the column at fault (`header` for the
/// whole) and why if it mixes the two kinds or is otherwise wrong.
fn geodetic_header(names: &[&str]) -> std::result::Result<Option<GeodeticHeader>, (String, String)> {
    let geodetic: Vec<&str> =
        names.iter().copied().filter(|n| geodetic_column(n).is_some_and(|c| c != GeodeticColumn::Time)).collect();
    if geodetic.is_empty() {
        return Ok(None);
    }
    if let Some(inertial) = names.iter().find(|n| INERTIAL_ONLY_COLUMNS.contains(n)) {
        return Err((
            (*inertial).to_owned(),
            format!(
                "the header mixes the inertial trajectory's columns ({inertial}) with the geodetic ones ({}): a \
                 trajectory is either t_s,x_m,y_m,z_m,... (a frame's inertial axes) or \
                 t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg[,vn_m_s,ve_m_s,vd_m_s] (on the Earth)",
                geodetic[0]
            ),
        ));
    }
    let mut at: [Option<usize>; 10] = [None; 10];
    for (i, name) in names.iter().enumerate() {
        let Some(column) = geodetic_column(name) else {
            return Err((
                (*name).to_owned(),
                format!(
                    "not a column of a geodetic trajectory, which has {} (or pyins's {})",
                    GeodeticColumn::ALL.map(GeodeticColumn::name).join(","),
                    GeodeticColumn::ALL.map(GeodeticColumn::pyins_name).join(",")
                ),
            ));
        };
        let slot = GeodeticColumn::ALL.iter().position(|c| *c == column).unwrap_or(0);
        if let Some(first) = at[slot] {
            return Err((
                (*name).to_owned(),
                format!(
                    "the {} column again (column {} is {}): give each once",
                    column.name(),
                    first + 1,
                    names[first]
                ),
            ));
        }
        at[slot] = Some(i);
    }
    if at[0] != Some(0) {
        return Err((
            names[0].to_owned(),
            "a geodetic trajectory's first column is its time, t_s (or pyins's time)".to_owned(),
        ));
    }
    for (slot, column) in GeodeticColumn::ALL.iter().enumerate().take(7) {
        if at[slot].is_none() {
            return Err((
                "header".to_owned(),
                format!(
                    "a geodetic trajectory needs t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg (or pyins's \
                     time,lat,lon,alt,roll,pitch,heading); {} is missing",
                    column.name()
                ),
            ));
        }
    }
    let velocities = at[7..].iter().filter(|a| a.is_some()).count();
    if velocities != 0 && velocities != 3 {
        return Err((
            "header".to_owned(),
            "the velocity relative to the Earth needs all of vn_m_s,ve_m_s,vd_m_s (or VN,VE,VD), or none".to_owned(),
        ));
    }
    Ok(Some((at, names.iter().map(|n| (*n).to_owned()).collect())))
}

/// What a trajectory CSV holds, by its header: an inertial trajectory, fitted; or a geodetic one,
/// checked, which becomes a trajectory once its frame is known ([`GeodeticFile::to_trajectory`]).
#[derive(Debug, Clone)]
pub enum TrajectoryFile {
    /// `t_s,x_m,y_m,z_m,...`: positions and attitudes in the scenario's inertial frame.
    Inertial(Trajectory),
    /// `t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg[,vn_m_s,ve_m_s,vd_m_s]`.
    Geodetic(GeodeticFile),
}

/// A geodetic trajectory read from a CSV, with what its messages need: the file and each
/// sample's line.
#[derive(Debug, Clone)]
pub struct GeodeticFile {
    /// The samples, checked.
    pub trajectory: GeodeticTrajectory,
    shown: String,
    lines: Vec<usize>,
    /// The header's names of roll, pitch and heading, for a message on the attitude.
    attitude_columns: String,
}

impl GeodeticFile {
    /// The file as shown in messages.
    #[must_use]
    pub fn source(&self) -> &str {
        &self.shown
    }

    /// The inertial trajectory in `frame` ([`GeodeticTrajectory::to_trajectory`]), its errors
    /// naming the file's line and columns.
    pub fn to_trajectory(&self, frame: &LaunchFrame) -> Result<Trajectory> {
        let csv = |row: usize, column: &str, reason: String| SinsError::Csv {
            path: self.shown.clone(),
            row,
            column: column.into(),
            reason,
        };
        let trajectory = self.trajectory.to_trajectory(frame).map_err(|e| match e {
            SinsError::OutOfRange { field, value, .. } if field.starts_with("flight.attitude[") => {
                let row = field["flight.attitude[".len()..field.len() - 1].parse::<usize>().unwrap_or(0);
                csv(
                    self.lines[row],
                    &self.attitude_columns,
                    format!(
                        "the attitude turns {} deg from line {}: at most {} deg between consecutive samples (sample faster)",
                        short(value),
                        self.lines[row.saturating_sub(1)],
                        crate::flight::MAX_SAMPLE_ROTATION_RAD.to_degrees().round()
                    ),
                )
            }
            other => other,
        })?;
        Ok(trajectory.with_source(self.shown.clone()))
    }
}

/// Reads a trajectory CSV (docs/METHOD.md section 9), inertial or geodetic by its header. An
/// inertial one: `t_s,x_m,y_m,z_m` (inertial position), then `psi_deg,theta_deg,gamma_deg` (eq. (2))
/// or `q0,q1,q2,q3` (body-to-inertial quaternion, scalar first), then optionally
/// `vx_m_s,vy_m_s,vz_m_s` (the first row's is the initial velocity). A geodetic one: `t_s` (or
/// `time`) first, then in any order `lat_deg,lon_deg,alt_m` (WGS84, ellipsoidal height),
/// `roll_deg,pitch_deg,heading_deg` (ZYX from north-east-down to forward-right-down), optionally
/// `vn_m_s,ve_m_s,vd_m_s` (relative to the Earth), or pyins's names of the same
/// (`lat,lon,alt,VN,VE,VD,roll,pitch,heading`). `#` lines and blank lines are skipped. Errors
/// ([`SinsError::Csv`]) name the file, the line as an editor shows it and the column, as those of
/// [`read_flight_csv`].
pub fn read_trajectory_file(path: &Path) -> Result<TrajectoryFile> {
    let (csv, header) = CsvNumbers::read(path, |names| {
        if let Some(geodetic) = geodetic_header(names)? {
            return Ok(Err(geodetic));
        }
        trajectory_columns(names).map(Ok).ok_or_else(|| {
            let reason = format!(
                "expected t_s,x_m,y_m,z_m,psi_deg,theta_deg,gamma_deg or t_s,x_m,y_m,z_m,q0,q1,q2,q3, optionally \
                 followed by vx_m_s,vy_m_s,vz_m_s; or a geodetic trajectory, \
                 t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg, optionally followed by vn_m_s,ve_m_s,vd_m_s \
                 (or pyins's time,lat,lon,alt,VN,VE,VD,roll,pitch,heading); found {}",
                names.join(",")
            );
            ("header".to_owned(), reason)
        })
    })?;
    let (lines, header_line) = (&csv.lines, csv.header_line);
    let err = |row: usize, column: &str, reason: String| csv.error(row, column, reason);
    if csv.rows.len() < MIN_TRAJECTORY_SAMPLES {
        return Err(err(
            lines.last().copied().unwrap_or(header_line),
            "-",
            format!(
                "{} data row(s) after the header; a trajectory needs at least {MIN_TRAJECTORY_SAMPLES}",
                csv.rows.len()
            ),
        ));
    }
    match header {
        Ok((attitude_width, with_velocity)) => {
            Ok(TrajectoryFile::Inertial(inertial_trajectory(&csv, attitude_width, with_velocity)?))
        }
        Err((at, names)) => {
            let column = |slot: usize| -> Vec<f64> {
                at[slot].map_or_else(Vec::new, |i| csv.rows.iter().map(|row| row[i]).collect())
            };
            let values: Vec<Vec<f64>> = (0..10).map(column).collect();
            let columns = GeodeticColumns {
                t_s: &values[0],
                lat_deg: &values[1],
                lon_deg: &values[2],
                alt_m: &values[3],
                roll_deg: &values[4],
                pitch_deg: &values[5],
                heading_deg: &values[6],
                velocity_ned_m_s: at[7].is_some().then(|| [&values[7][..], &values[8][..], &values[9][..]]),
            };
            let name_of = |c: GeodeticColumn| {
                let slot = GeodeticColumn::ALL.iter().position(|x| *x == c).unwrap_or(0);
                at[slot].map_or_else(|| c.name().to_owned(), |i| names[i].clone())
            };
            let trajectory = GeodeticTrajectory::from_columns(&columns)
                .map_err(|fault| err(lines[fault.sample], &name_of(fault.column), fault.reason()))?;
            let attitude_columns =
                [GeodeticColumn::Roll, GeodeticColumn::Pitch, GeodeticColumn::Heading].map(name_of).join(",");
            Ok(TrajectoryFile::Geodetic(GeodeticFile {
                trajectory,
                shown: csv.shown.clone(),
                lines: lines.clone(),
                attitude_columns,
            }))
        }
    }
}

/// The inertial trajectory of a CSV's rows (`attitude_width` 3: angles, 4: a quaternion).
fn inertial_trajectory(csv: &CsvNumbers, attitude_width: usize, with_velocity: bool) -> Result<Trajectory> {
    let lines = &csv.lines;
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
    let trajectory = fit_csv_rows(&t, &r, &attitude, attitude_width == 4, lines, &err)?.with_source(csv.shown.clone());
    Ok(match initial_velocity_m_s {
        Some(v) => trajectory.with_initial_velocity(v),
        None => trajectory,
    })
}

/// Reads an inertial trajectory CSV ([`read_trajectory_file`]); a geodetic one is refused, since
/// it becomes a trajectory only in a frame ([`GeodeticFile::to_trajectory`]).
pub fn read_trajectory_csv(path: &Path) -> Result<Trajectory> {
    match read_trajectory_file(path)? {
        TrajectoryFile::Inertial(trajectory) => Ok(trajectory),
        TrajectoryFile::Geodetic(file) => Err(SinsError::Invalid {
            field: file.shown.clone(),
            reason: "a geodetic trajectory becomes an inertial one only in a launch frame: read it with \
                     read_trajectory_file and GeodeticFile::to_trajectory"
                .into(),
        }),
    }
}
