//! Building a run from a scenario: the flight (a table, segments, a pad hold, a trajectory), the
//! initial state, gravity and the launch site, checked, into a [`Problem`].
use crate::analysis::{Aided, FilterModel, Inputs};
use crate::error::{all_finite, in_user_words, Result, SinsError};
use crate::flight::{AttitudeSamples, Trajectory, TrajectoryFlight};
use crate::flight::{Flight, FlightTable, Segment, Segments};
use crate::flight::{GeodeticColumns, GeodeticTrajectory, MAX_SITE_DISTANCE_M};
use crate::flight::{LaunchFrame, LaunchSite};
use crate::io::{
    default_center, read_flight_csv, read_trajectory_file, FlightSpec, GeodeticFile, GravityModelName, GravitySpec,
    InitialSpec, LaunchSpec, Scenario, SegmentSpec, TrajectoryFile,
};
use crate::model::BodyInputs;
use crate::model::TriadErrors;
use crate::model::{Gravity, GravityModel, J2Term};
use crate::run::{AttitudeError, InitialAttitude, InitialErrors, Problem};
use crate::units::{DEG, DEG_PER_S};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};
use std::sync::Arc;

impl GravitySpec {
    /// The gravity the section describes, in the frame of `launch` when there is one (which sets
    /// the Earth's centre and spin axis).
    pub fn to_gravity(&self, launch: Option<&LaunchFrame>) -> Result<Gravity> {
        if launch.is_some() {
            for (key, given) in
                [("earth_center_m", self.earth_center_m.is_some()), ("polar_axis", self.polar_axis.is_some())]
            {
                if given {
                    return Err(SinsError::Invalid {
                        field: format!("gravity.{key}"),
                        reason: "[launch] sets the Earth's centre and spin axis from the site: give no \
                                 gravity.earth_center_m or gravity.polar_axis beside it"
                            .into(),
                    });
                }
            }
        }
        // With a site the default is J2 (its axis the Earth's spin axis there): the point mass
        // leans 0.19 deg off the site's up at 45 deg and leaks horizontal errors into the height.
        let name =
            self.model.unwrap_or(if launch.is_some() { GravityModelName::J2 } else { GravityModelName::PointMass });
        let polar_axis = match launch {
            Some(l) => (name == GravityModelName::J2).then(|| l.polar_axis().into()),
            None => self.polar_axis,
        };
        let model = match (name, polar_axis) {
            (GravityModelName::PointMass, None) => GravityModel::PointMass,
            (GravityModelName::PointMass, Some(_)) => {
                return Err(SinsError::Invalid {
                    field: "gravity.polar_axis".into(),
                    reason: "only the \"j2\" model has a polar axis (set gravity.model = \"j2\" or remove it)".into(),
                })
            }
            (GravityModelName::J2, Some(axis)) => GravityModel::J2(J2Term::earth(axis.into())),
            (GravityModelName::J2, None) => {
                return Err(SinsError::Invalid {
                    field: "gravity.polar_axis".into(),
                    reason: "the \"j2\" model needs the Earth's spin axis, a unit vector [x, y, z] in the inertial \
                             frame (or a [launch] site, which implies it)"
                        .into(),
                })
            }
        };
        let earth_center_m = match launch {
            Some(l) => l.earth_center_m,
            None => self.earth_center_m.unwrap_or_else(default_center).into(),
        };
        Ok(Gravity { mu_m3_s2: self.mu_m3_s2, earth_center_m, model })
    }
}

impl LaunchSpec {
    /// The site's launch frame, its values checked.
    pub fn to_frame(&self) -> Result<LaunchFrame> {
        Ok(LaunchSite::from_degrees(self.latitude_deg, self.longitude_deg, self.height_m, self.azimuth_deg)?.frame())
    }
}

impl Scenario {
    /// Parses TOML; errors name the key and the line.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        toml::from_str(text).map_err(|e| SinsError::Parse { message: in_user_words(&e.to_string()) })
    }

    /// Parses JSON; errors name the key, line and column.
    pub fn from_json_str(text: &str) -> Result<Self> {
        serde_json::from_str(text).map_err(|e| SinsError::Parse { message: in_user_words(&e.to_string()) })
    }

    /// Reads a TOML (or, by the `.json` extension, JSON) file; a relative CSV path in it is taken
    /// from the file's folder.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .map_err(|e| SinsError::Io { path: path.display().to_string(), reason: e.to_string() })?;
        let mut scenario = if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("json")) {
            Self::from_json_str(&text)
        } else {
            Self::from_toml_str(&text)
        }
        .map_err(|e| match e {
            SinsError::Parse { message } => SinsError::Parse { message: format!("{}: {message}", path.display()) },
            other => other,
        })?;
        scenario.base_dir = path.parent().map(Path::to_path_buf);
        Ok(scenario)
    }

    /// The scenario as TOML. A relative `flight.csv` taken from `base_dir` is written resolved
    /// (absolute), so that the text reads back from anywhere.
    pub fn to_toml_string(&self) -> Result<String> {
        toml::to_string(&self.with_resolved_csv()).map_err(|e| SinsError::Parse { message: e.to_string() })
    }

    /// The scenario as JSON; a relative `flight.csv` is written resolved, as by
    /// [`Scenario::to_toml_string`].
    pub fn to_json_string(&self) -> Result<String> {
        serde_json::to_string_pretty(&self.with_resolved_csv()).map_err(|e| SinsError::Parse { message: e.to_string() })
    }

    /// A copy whose relative CSV paths (`flight.csv`, `flight.trajectory_csv`), when there is a
    /// `base_dir`, are joined to it and made absolute.
    fn with_resolved_csv(&self) -> std::borrow::Cow<'_, Self> {
        let relative = |p: &Option<PathBuf>| p.as_ref().is_some_and(|p| p.is_relative());
        let Some(dir) = &self.base_dir else { return std::borrow::Cow::Borrowed(self) };
        if !relative(&self.flight.csv) && !relative(&self.flight.trajectory_csv) {
            return std::borrow::Cow::Borrowed(self);
        }
        let mut copy = self.clone();
        for csv in [&mut copy.flight.csv, &mut copy.flight.trajectory_csv].into_iter().flatten() {
            if csv.is_relative() {
                let joined = dir.join(&*csv);
                *csv = std::path::absolute(&joined).unwrap_or(joined);
            }
        }
        std::borrow::Cow::Owned(copy)
    }

    /// Everything an analysis reads: the `[uncertainty]` section's spreads and noise in SI, then the
    /// problem ([`Self::to_problem`]).
    pub fn inputs(&self) -> Result<Inputs> {
        let uncertainty = self.uncertainty_si()?;
        let noise = self.noise_si()?;
        Ok(Inputs { problem: self.to_problem()?, uncertainty, noise, aiding: self.aiding_si()? })
    }

    /// Converts to SI, loads the flight, and checks everything a run checks. A geodetic trajectory
    /// sets the launch frame (the `[launch]` site's, else its first sample's, docs/METHOD.md
    /// section 9) and is turned into that frame's inertial trajectory.
    pub fn to_problem(&self) -> Result<Problem> {
        let site = self.launch.as_ref().map(LaunchSpec::to_frame).transpose()?;
        // Without a site, a geodetic trajectory brings its own: the gravity waits for the flight.
        let early_gravity = if site.is_some() || !self.flight.may_be_geodetic() {
            Some(self.gravity.to_gravity(site.as_ref())?)
        } else {
            None
        };
        let initial = self.initial.clone().unwrap_or_default();
        let attitude = match (initial.attitude_deg, initial.dcm) {
            (Some(_), Some(_)) => return Err(both("initial", "attitude_deg", "dcm")),
            (Some(a), None) => InitialAttitude::Angles(Vector3::from(a) * DEG),
            (None, Some(rows)) => InitialAttitude::Dcm(Matrix3::from_fn(|i, j| rows[i][j])),
            (None, None) => InitialAttitude::Angles(Vector3::zeros()),
        };
        let position_m = Vector3::from(initial.position_m);
        let pad = match (&site, &early_gravity) {
            (Some(frame), Some(gravity)) if self.flight.has_hold() => {
                Some(pad_inputs(frame, gravity, &initial, &attitude)?)
            }
            _ => None,
        };
        let (flight, launch, geodetic_flight) = match self.flight.load(self.base_dir.as_deref(), pad.as_ref())? {
            LoadedFlight::Built(flight) => (flight, site, false),
            LoadedFlight::Geodetic(geodetic) => {
                let frame = match site {
                    Some(frame) => {
                        check_site_distance(geodetic.samples(), &frame)?;
                        frame
                    }
                    None => geodetic.samples().first_sample_site().frame(),
                };
                (geodetic.to_flight(&frame)?, Some(frame), true)
            }
        };
        let gravity = match early_gravity {
            Some(gravity) => gravity,
            None => self.gravity.to_gravity(launch.as_ref())?,
        };
        let mut p = Problem::new(flight, self.duration_s, self.step_s);
        p.output_every = self.output_every;
        p.attitude_extraction = self.attitude_extraction;
        p.gravity = gravity;
        p.position_m = position_m;
        // With a launch site the given velocity is relative to the Earth, which carries the pad.
        p.velocity_m_s = Vector3::from(initial.velocity_m_s)
            + launch.as_ref().map_or_else(Vector3::zeros, |frame| frame.earth_velocity_m_s(&position_m));
        p.attitude = attitude;
        p.launch = launch;
        p.geodetic_flight = geodetic_flight;
        let e = &self.initial_errors;
        p.initial_errors = InitialErrors {
            position_m: e.position_m.into(),
            velocity_m_s: e.velocity_m_s.into(),
            attitude: match (e.attitude_deg, e.rotation_rad) {
                (Some(_), Some(_)) => return Err(both("initial_errors", "attitude_deg", "rotation_rad")),
                (Some(d), None) => AttitudeError::Angles(Vector3::from(d) * DEG),
                (None, Some(phi)) => AttitudeError::Rotation(phi.into()),
                (None, None) => AttitudeError::Angles(Vector3::zeros()),
            },
        };
        let a = &self.accelerometer;
        let g = &self.gyro;
        // Checked here too so that a bad number is named by its key in the file.
        for (key, values) in [
            ("accelerometer.bias_m_s2", &a.bias_m_s2[..]),
            ("accelerometer.scale", &a.scale),
            ("accelerometer.nonorthogonality_arcmin", &a.nonorthogonality_arcmin),
            ("gyro.bias_deg_h", &g.bias_deg_h),
            ("gyro.scale", &g.scale),
            ("gyro.nonorthogonality_arcmin", &g.nonorthogonality_arcmin),
        ] {
            all_finite(key, values)?;
        }
        p.accelerometer = TriadErrors::accelerometer(a.bias_m_s2, a.scale, a.nonorthogonality_arcmin);
        p.gyro = TriadErrors::gyro(g.bias_deg_h, g.scale, g.nonorthogonality_arcmin);
        if let Flight::Trajectory(t) = &mut p.flight {
            // The trajectory gives the initial state; a second one could only contradict it.
            if self.initial.is_some() {
                return Err(SinsError::Invalid {
                    field: "initial".into(),
                    reason: "a trajectory flight gives the initial state itself (its first sample): remove [initial]"
                        .into(),
                });
            }
            // The sensor truth is derived with the scenario's own gravity.
            t.gravity = p.gravity;
            let x0 = t.trajectory.initial_state();
            p.position_m = x0.r_m;
            p.velocity_m_s = x0.v_m_s;
            p.attitude = InitialAttitude::Dcm(x0.a);
        }
        p.validate()?;
        Ok(p)
    }
}

/// The sensor truth of a `hold = true` segment: the vehicle at rest on the pad in its initial
/// position and attitude ([`LaunchFrame::pad_inputs`]), which must be finite and at rest.
fn pad_inputs(
    frame: &LaunchFrame,
    gravity: &Gravity,
    initial: &InitialSpec,
    attitude: &InitialAttitude,
) -> Result<BodyInputs> {
    all_finite("initial.position_m", &initial.position_m)?;
    all_finite("initial.velocity_m_s", &initial.velocity_m_s)?;
    if initial.velocity_m_s != [0.0; 3] {
        return Err(SinsError::Invalid {
            field: "initial.velocity_m_s".into(),
            reason: "a flight that starts with hold = true starts at rest on the pad: its velocity relative to the \
                     Earth is 0"
                .into(),
        });
    }
    let a = match attitude {
        InitialAttitude::Angles(angles) => {
            all_finite("initial.attitude_deg", angles.as_slice())?;
            crate::model::dcm_from_angles(angles)
        }
        InitialAttitude::Dcm(a) => {
            crate::model::check_rotation("initial.dcm", a)?;
            *a
        }
    };
    let r = Vector3::from(initial.position_m);
    gravity.check_distance("initial.position_m", 0.0, &r)?;
    Ok(frame.pad_inputs(&r, &a, gravity))
}

/// A `[launch]` site beside a geodetic trajectory is where the flight starts: its first sample
/// within [`MAX_SITE_DISTANCE_M`] of it.
fn check_site_distance(samples: &GeodeticTrajectory, frame: &LaunchFrame) -> Result<()> {
    let distance_m = samples.site_distance_m(frame);
    if distance_m > MAX_SITE_DISTANCE_M {
        let first = &samples.position[0];
        return Err(SinsError::Invalid {
            field: "launch".into(),
            reason: format!(
                "the geodetic trajectory's first sample ({:.6} deg, {:.6} deg, {:.1} m) is {:.0} km from the [launch] \
                 site: a site beside a geodetic trajectory is where the flight starts, within {:.0} km (check the \
                 signs of the latitudes and longitudes, or remove [launch]: the first sample is then the site)",
                first.latitude_rad.to_degrees(),
                first.longitude_rad.to_degrees(),
                first.height_m,
                distance_m / 1000.0,
                MAX_SITE_DISTANCE_M / 1000.0
            ),
        });
    }
    Ok(())
}

/// A `[flight]` as loaded: built, or a geodetic trajectory that becomes one only in its frame.
enum LoadedFlight {
    Built(Flight),
    Geodetic(GeodeticFlight),
}

/// A geodetic trajectory from a CSV (its messages name lines) or inline arrays.
enum GeodeticFlight {
    File(Box<GeodeticFile>),
    Inline(GeodeticTrajectory),
}

impl GeodeticFlight {
    fn samples(&self) -> &GeodeticTrajectory {
        match self {
            Self::File(file) => &file.trajectory,
            Self::Inline(samples) => samples,
        }
    }

    /// The trajectory flight in `frame`; its sensor truth is derived with [`Gravity::default`]
    /// until [`Scenario::to_problem`] puts the scenario's own gravity in its place.
    fn to_flight(&self, frame: &LaunchFrame) -> Result<Flight> {
        let trajectory = match self {
            Self::File(file) => file.to_trajectory(frame)?,
            Self::Inline(samples) => samples
                .to_trajectory(frame)
                .map_err(|e| match e {
                    // The trajectory names its attitude samples; the user wrote three arrays.
                    SinsError::OutOfRange { field, value, reason } if field.starts_with("flight.attitude[") => {
                        SinsError::OutOfRange {
                            field: field.replacen("flight.attitude", "flight.roll_deg/pitch_deg/heading_deg", 1),
                            value,
                            reason,
                        }
                    }
                    other => other,
                })?
                .with_source("the inline geodetic trajectory (flight.lat_deg, ...)"),
        };
        Ok(Flight::Trajectory(TrajectoryFlight { trajectory: Arc::new(trajectory), gravity: Gravity::default() }))
    }
}

fn both(section: &str, a: &str, b: &str) -> SinsError {
    SinsError::Invalid {
        field: format!("{section}.{a}"),
        reason: format!("give {section}.{a} or {section}.{b}, not both"),
    }
}

impl FlightSpec {
    /// Builds the flight: from the CSV (relative paths from `base_dir`), the segments, or the arrays.
    /// A trajectory's sensor truth is derived here with [`Gravity::default`]; [`Scenario::to_problem`]
    /// puts the scenario's own gravity in its place. A geodetic trajectory is put in the launch frame
    /// of its first sample ([`GeodeticTrajectory::first_sample_site`]; `to_problem` uses the
    /// scenario's `[launch]` site instead when it has one).
    pub fn to_flight(&self, base_dir: Option<&Path>) -> Result<Flight> {
        match self.load(base_dir, None)? {
            LoadedFlight::Built(flight) => Ok(flight),
            LoadedFlight::Geodetic(geodetic) => geodetic.to_flight(&geodetic.samples().first_sample_site().frame()),
        }
    }

    /// Whether `[flight]` may hold a geodetic trajectory: a trajectory CSV (its header says) or
    /// geodetic arrays.
    fn may_be_geodetic(&self) -> bool {
        self.trajectory_csv.is_some() || self.has_geodetic_arrays()
    }

    /// Whether any inline geodetic array is given.
    fn has_geodetic_arrays(&self) -> bool {
        [
            &self.lat_deg,
            &self.lon_deg,
            &self.alt_m,
            &self.roll_deg,
            &self.pitch_deg,
            &self.heading_deg,
            &self.vn_m_s,
            &self.ve_m_s,
            &self.vd_m_s,
        ]
        .iter()
        .any(|a| a.is_some())
    }

    /// The inline geodetic trajectory, alone in `[flight]` beside its `t_s`, checked.
    fn geodetic_arrays(&self) -> Result<GeodeticTrajectory> {
        let others = self.csv.is_some()
            || self.segment.is_some()
            || self.accel_m_s2.is_some()
            || self.rate_rad_s.is_some()
            || self.rate_deg_s.is_some()
            || self.trajectory_csv.is_some()
            || self.position_m.is_some()
            || self.attitude_deg.is_some()
            || self.quaternion.is_some()
            || self.velocity_m_s.is_some();
        if others {
            return Err(SinsError::Invalid {
                field: "flight".into(),
                reason: "a geodetic trajectory (t_s + lat_deg, lon_deg, alt_m, roll_deg, pitch_deg, heading_deg, \
                         optionally vn_m_s, ve_m_s, vd_m_s) is the whole flight: give no csv, trajectory_csv, segment, \
                         sensor-truth or inertial trajectory arrays (position_m, attitude_deg, quaternion, \
                         velocity_m_s) beside it"
                    .into(),
            });
        }
        let required = |name: &str, a: &Option<Vec<f64>>| -> Result<Vec<f64>> {
            a.clone().ok_or_else(|| SinsError::Invalid {
                field: format!("flight.{name}"),
                reason: "an inline geodetic trajectory needs t_s, lat_deg, lon_deg, alt_m, roll_deg, pitch_deg and \
                         heading_deg (optionally vn_m_s, ve_m_s, vd_m_s)"
                    .into(),
            })
        };
        let (t, lat, lon, alt) = (
            required("t_s", &self.t_s)?,
            required("lat_deg", &self.lat_deg)?,
            required("lon_deg", &self.lon_deg)?,
            required("alt_m", &self.alt_m)?,
        );
        let (roll, pitch, heading) = (
            required("roll_deg", &self.roll_deg)?,
            required("pitch_deg", &self.pitch_deg)?,
            required("heading_deg", &self.heading_deg)?,
        );
        let velocity = match (&self.vn_m_s, &self.ve_m_s, &self.vd_m_s) {
            (Some(n), Some(e), Some(d)) => Some([&n[..], &e[..], &d[..]]),
            (None, None, None) => None,
            _ => {
                let missing = [("vn_m_s", &self.vn_m_s), ("ve_m_s", &self.ve_m_s), ("vd_m_s", &self.vd_m_s)]
                    .into_iter()
                    .find(|(_, a)| a.is_none())
                    .map_or("vn_m_s", |(name, _)| name);
                return Err(SinsError::Invalid {
                    field: format!("flight.{missing}"),
                    reason: "the velocity relative to the Earth needs all of vn_m_s, ve_m_s, vd_m_s, or none".into(),
                });
            }
        };
        GeodeticTrajectory::from_columns(&GeodeticColumns {
            t_s: &t,
            lat_deg: &lat,
            lon_deg: &lon,
            alt_m: &alt,
            roll_deg: &roll,
            pitch_deg: &pitch,
            heading_deg: &heading,
            velocity_ned_m_s: velocity,
        })
        .map_err(|fault| fault.to_error())
    }

    /// Whether a segment holds on the pad.
    fn has_hold(&self) -> bool {
        self.segment.iter().flatten().any(|s| s.hold)
    }

    /// The flight of [`FlightSpec::to_flight`], with `pad` the sensor truth of the `hold = true`
    /// segments (the launch site's, `None` without one), or the geodetic trajectory still to be
    /// put in its frame.
    fn load(&self, base_dir: Option<&Path>, pad: Option<&BodyInputs>) -> Result<LoadedFlight> {
        if self.has_geodetic_arrays() {
            return Ok(LoadedFlight::Geodetic(GeodeticFlight::Inline(self.geodetic_arrays()?)));
        }
        if let Some(flight) = self.trajectory_flight(base_dir) {
            return flight;
        }
        self.to_flight_with_pad(base_dir, pad).map(LoadedFlight::Built)
    }

    /// The flight of a table, segments or the sensor-truth arrays, with `pad` as for [`Self::load`].
    fn to_flight_with_pad(&self, base_dir: Option<&Path>, pad: Option<&BodyInputs>) -> Result<Flight> {
        let arrays =
            self.t_s.is_some() || self.accel_m_s2.is_some() || self.rate_rad_s.is_some() || self.rate_deg_s.is_some();
        match (&self.csv, &self.segment, arrays) {
            (Some(csv), None, false) => {
                let path = match base_dir {
                    Some(dir) if csv.is_relative() => dir.join(csv),
                    _ => csv.clone(),
                };
                let table = read_flight_csv(&path).map_err(|e| match e {
                    // A relative path: say it as written and where it was looked for.
                    SinsError::Io { path: shown, reason } if csv.is_relative() => {
                        let resolved = if path.is_relative() {
                            std::env::current_dir().map_or_else(|_| path.clone(), |d| d.join(&path))
                        } else {
                            path.clone()
                        };
                        let from = match base_dir {
                            Some(_) => "the scenario file's folder",
                            None => "the current directory",
                        };
                        SinsError::Io {
                            path: shown,
                            reason: format!(
                                "{reason} (flight.csv = {:?} in the scenario, relative to {from}: {})",
                                csv.display().to_string(),
                                resolved.display()
                            ),
                        }
                    }
                    other => other,
                })?;
                Ok(Flight::Table(table))
            }
            (None, Some(segments), false) => {
                let mut moved = false;
                let pieces = segments
                    .iter()
                    .enumerate()
                    .map(|(i, s)| {
                        let name = format!("flight.segment[{i}]");
                        let inputs = if s.hold {
                            hold_inputs(&name, s, moved, pad)?
                        } else {
                            moved = true;
                            let rate_rad_s = match (s.rate_deg_s, s.rate_rad_s) {
                                (Some(_), Some(_)) => return Err(both(&name, "rate_deg_s", "rate_rad_s")),
                                (Some(d), None) => Vector3::from(d) * DEG_PER_S,
                                (None, Some(r)) => r.into(),
                                (None, None) => Vector3::zeros(),
                            };
                            BodyInputs { accel_m_s2: s.accel_m_s2.into(), rate_rad_s }
                        };
                        Ok(Segment { duration_s: s.duration_s, inputs })
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(Flight::Segments(Segments::new(&pieces)?))
            }
            (None, None, true) => {
                let missing = |name: &str| SinsError::Invalid {
                    field: format!("flight.{name}"),
                    reason: "inline flight arrays need t_s, accel_m_s2 and one of rate_rad_s, rate_deg_s".into(),
                };
                let t = self.t_s.as_ref().ok_or_else(|| missing("t_s"))?;
                let a = self.accel_m_s2.as_ref().ok_or_else(|| missing("accel_m_s2"))?;
                match (&self.rate_rad_s, &self.rate_deg_s) {
                    (Some(_), Some(_)) => Err(both("flight", "rate_deg_s", "rate_rad_s")),
                    (None, None) => Err(missing("rate_rad_s")),
                    (Some(w), None) => Ok(Flight::Table(FlightTable::new(t, a, w)?)),
                    (None, Some(d)) => {
                        let w: Vec<[f64; 3]> = d.iter().map(|r| r.map(|v| v * DEG_PER_S)).collect();
                        // The table names its rad/s array; the user wrote the deg/s one.
                        let named = |field: String| field.replacen("flight.rate_rad_s", "flight.rate_deg_s", 1);
                        Ok(Flight::Table(FlightTable::new(t, a, &w).map_err(|e| match e {
                            SinsError::LengthMismatch { field, expected, found } => {
                                SinsError::LengthMismatch { field: named(field), expected, found }
                            }
                            SinsError::NonFinite { field, value } => {
                                SinsError::NonFinite { field: named(field), value }
                            }
                            other => other,
                        })?))
                    }
                }
            }
            _ => Err(SinsError::Invalid {
                field: "flight".into(),
                reason:
                    "give exactly one of: csv, segment, or the arrays t_s + accel_m_s2 + rate_rad_s (or rate_deg_s)"
                        .into(),
            }),
        }
    }
}

/// The inputs of a `hold = true` segment: the pad's, for a hold before the vehicle first moves
/// (`moved`), with no inputs of its own.
fn hold_inputs(name: &str, s: &SegmentSpec, moved: bool, pad: Option<&BodyInputs>) -> Result<BodyInputs> {
    let invalid = |reason: &str| SinsError::Invalid { field: format!("{name}.hold"), reason: reason.into() };
    let Some(pad) = pad else {
        return Err(invalid("holding on the pad needs a [launch] site (the Earth's rate and the pad's gravity)"));
    };
    if moved {
        return Err(invalid("the vehicle is on the pad only before it moves: hold segments come first"));
    }
    if s.accel_m_s2 != [0.0; 3] || s.rate_deg_s.is_some() || s.rate_rad_s.is_some() {
        return Err(invalid(
            "a hold segment's sensor truth is the pad's (the Earth's rotation and gravity): give no accel_m_s2 or rate",
        ));
    }
    Ok(*pad)
}

impl FlightSpec {
    /// The trajectory flight when `[flight]` holds one (`None` otherwise): inertial, or geodetic
    /// (by the CSV's header).
    fn trajectory_flight(&self, base_dir: Option<&Path>) -> Option<Result<LoadedFlight>> {
        let arrays = self.position_m.is_some() || self.attitude_deg.is_some() || self.quaternion.is_some();
        if self.trajectory_csv.is_none() && !arrays {
            return self.velocity_m_s.is_some().then(|| {
                Err(SinsError::Invalid {
                    field: "flight.velocity_m_s".into(),
                    reason: "an initial velocity belongs to a trajectory (position_m with attitude_deg or quaternion)"
                        .into(),
                })
            });
        }
        Some(self.to_trajectory(base_dir, arrays).map(|file| match file {
            TrajectoryFile::Inertial(trajectory) => LoadedFlight::Built(Flight::Trajectory(TrajectoryFlight {
                trajectory: Arc::new(trajectory),
                gravity: Gravity::default(),
            })),
            TrajectoryFile::Geodetic(file) => LoadedFlight::Geodetic(GeodeticFlight::File(Box::new(file))),
        }))
    }

    /// The trajectory of `trajectory_csv` or of the inline arrays (`arrays`), alone in `[flight]`.
    fn to_trajectory(&self, base_dir: Option<&Path>, arrays: bool) -> Result<TrajectoryFile> {
        let sensor_truth = self.csv.is_some()
            || self.segment.is_some()
            || self.accel_m_s2.is_some()
            || self.rate_rad_s.is_some()
            || self.rate_deg_s.is_some();
        if sensor_truth || (arrays && self.trajectory_csv.is_some()) {
            return Err(SinsError::Invalid {
                field: "flight".into(),
                reason: "a trajectory (trajectory_csv, or t_s + position_m + attitude_deg or quaternion) is the whole \
                         flight: give no csv, segment, accel_m_s2 or rate arrays beside it, and not both forms"
                    .into(),
            });
        }
        if let Some(csv) = &self.trajectory_csv {
            if self.t_s.is_some() || self.velocity_m_s.is_some() {
                return Err(SinsError::Invalid {
                    field: "flight.trajectory_csv".into(),
                    reason: "the CSV holds the times and velocities: give no t_s or velocity_m_s beside it".into(),
                });
            }
            let path = match base_dir {
                Some(dir) if csv.is_relative() => dir.join(csv),
                _ => csv.clone(),
            };
            return read_trajectory_file(&path);
        }
        let missing = |name: &str| SinsError::Invalid {
            field: format!("flight.{name}"),
            reason: "an inline trajectory needs t_s, position_m and one of attitude_deg, quaternion".into(),
        };
        let t = self.t_s.as_ref().ok_or_else(|| missing("t_s"))?;
        let r = self.position_m.as_ref().ok_or_else(|| missing("position_m"))?;
        let radians: Vec<[f64; 3]>;
        let attitude = match (&self.attitude_deg, &self.quaternion) {
            (Some(_), Some(_)) => return Err(both("flight", "attitude_deg", "quaternion")),
            (None, None) => return Err(missing("attitude_deg")),
            (Some(d), None) => {
                radians = d.iter().map(|a| a.map(|v| v * DEG)).collect();
                AttitudeSamples::AnglesRad(&radians)
            }
            (None, Some(q)) => AttitudeSamples::Quaternions(q),
        };
        let trajectory = Trajectory::new(t, r, attitude)?;
        Ok(TrajectoryFile::Inertial(match self.velocity_m_s {
            Some(v) => {
                all_finite("flight.velocity_m_s", &v)?;
                trajectory.with_initial_velocity(v.into())
            }
            None => trajectory,
        }))
    }
}

impl Scenario {
    /// `[[aiding]]` and `[filter]` in SI (`None` without aiding); `[filter]` alone is refused.
    pub fn aiding_si(&self) -> Result<Option<Aided>> {
        if self.aiding.is_empty() {
            if self.filter.is_some() {
                return Err(SinsError::Invalid {
                    field: "filter".into(),
                    reason: "a [filter] needs fixes to filter: add an [[aiding]] section".into(),
                });
            }
            return Ok(None);
        }
        let aidings = self.aiding.iter().enumerate().map(|(i, a)| a.to_aiding(i)).collect::<Result<Vec<_>>>()?;
        let filter = self.filter.as_ref().map_or_else(FilterModel::default, |f| FilterModel {
            estimate: f.estimate.clone(),
            consider: f.consider.clone(),
            model_lever_arm: f.model_lever_arm,
        });
        // The hold segments: segments run from t = 0 one after the other.
        let mut holds_s = Vec::new();
        let mut t = 0.0;
        for s in self.flight.segment.iter().flatten() {
            if s.hold {
                holds_s.push([t, t + s.duration_s]);
            }
            t += s.duration_s;
        }
        Ok(Some(Aided { aidings, filter, holds_s }))
    }
}
