//! The scenario file: everything a run needs, with units in every key (TOML or JSON).
//!
//! Defaults: `output_every = 1`; `[gravity]` is the article's launch-centred frame
//! (`mu_m3_s2 = 3.986e14`, `earth_center_m = [0, -6371000, 0]`, `model = "point_mass"`; `"j2"` adds
//! the oblateness term about `polar_axis`, which it requires); no `[launch]` (with one, the site
//! sets the frame, the Earth's centre and J2's axis, and the initial velocity is relative to the
//! Earth); `[initial]` position and velocity zero; omitted error sections mean zero errors;
//! `attitude_extraction = "article"`.
//! Unknown keys are errors, so a misspelt key never silently becomes a default.
use crate::error::{all_finite, in_user_words, short, Result, SinsError};
use crate::flight::{AttitudeSamples, Trajectory, TrajectoryFlight, MIN_TRAJECTORY_SAMPLES};
use crate::flight::{Flight, FlightTable, Segment, Segments};
use crate::flight::{LaunchFrame, LaunchSite};
use crate::model::AttitudeExtraction;
use crate::model::BodyInputs;
use crate::model::TriadErrors;
use crate::model::{Gravity, GravityModel, J2Term, EARTH_RADIUS_M, MU_EARTH_M3_S2};
use crate::run::{AttitudeError, InitialAttitude, InitialErrors, Problem};
use crate::units::{DEG, DEG_PER_S};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A whole scenario, as written in the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Simulated time from the flight's first sample, s.
    pub duration_s: f64,
    /// RK4 step, s.
    pub step_s: f64,
    /// Keep every n-th step (default 1).
    #[serde(default = "one")]
    pub output_every: usize,
    /// `"article"` (eq. (9) on A + dA) or `"projected"` (on the nearest rotation).
    #[serde(default)]
    pub attitude_extraction: AttitudeExtraction,
    /// Gravity: point mass, or point mass plus J2.
    #[serde(default)]
    pub gravity: GravitySpec,
    /// `[launch]`: a site on the rotating Earth that sets the frame, the Earth's centre and rate
    /// (docs/METHOD.md section 9); absent: the frame of `[gravity]`, not rotating.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub launch: Option<LaunchSpec>,
    /// The nominal (true) initial state; absent beside a trajectory, which gives it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial: Option<InitialSpec>,
    /// The nominal body-frame sensor truth.
    pub flight: FlightSpec,
    /// Initial errors of the SINS solution.
    #[serde(default)]
    pub initial_errors: InitialErrorsSpec,
    /// Accelerometer triad errors.
    #[serde(default)]
    pub accelerometer: AccelerometerSpec,
    /// Gyro triad errors.
    #[serde(default)]
    pub gyro: GyroSpec,
    /// `[uncertainty]`: the spread of the errors for statistics and 3-sigma requirements (see
    /// [`crate::analysis`] for what the numbers mean); absent by default.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub uncertainty: Option<UncertaintySpec>,
    /// Folder that a relative `flight.csv` path is taken from (the scenario file's folder).
    #[serde(skip)]
    pub base_dir: Option<PathBuf>,
}

fn one() -> usize {
    1
}

/// `[gravity]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravitySpec {
    /// Gravitational parameter, m^3/s^2; 0 switches gravity off.
    #[serde(default = "default_mu")]
    pub mu_m3_s2: f64,
    /// Position of the Earth's centre in the inertial frame, m (default `[0, -6371000, 0]`; with
    /// `[launch]` the site sets it and this key is refused).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub earth_center_m: Option<[f64; 3]>,
    /// `"point_mass"` (default) or `"j2"`; written out only when not the default, so that a
    /// point-mass scenario reads back as it was written.
    #[serde(default, skip_serializing_if = "GravityModelName::is_point_mass")]
    pub model: GravityModelName,
    /// The Earth's spin axis, a unit vector in the inertial frame; required for `"j2"`, refused
    /// otherwise (it would have no effect).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub polar_axis: Option<[f64; 3]>,
}

/// `[gravity] model`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GravityModelName {
    /// `-mu rho / |rho|^3`.
    #[default]
    PointMass,
    /// The point mass plus the Earth's J2 (docs/METHOD.md section 9).
    J2,
}

impl GravityModelName {
    #[allow(clippy::trivially_copy_pass_by_ref)] // serde's skip_serializing_if passes a reference
    fn is_point_mass(&self) -> bool {
        *self == Self::PointMass
    }
}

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
        // With a site, J2's axis is the Earth's spin axis there.
        let polar_axis = match launch {
            Some(l) => (self.model == GravityModelName::J2).then(|| l.polar_axis().into()),
            None => self.polar_axis,
        };
        let model = match (self.model, polar_axis) {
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

fn default_mu() -> f64 {
    MU_EARTH_M3_S2
}
fn default_center() -> [f64; 3] {
    [0.0, -EARTH_RADIUS_M, 0.0]
}

impl Default for GravitySpec {
    fn default() -> Self {
        Self { mu_m3_s2: default_mu(), earth_center_m: None, model: GravityModelName::PointMass, polar_axis: None }
    }
}

/// `[launch]`: a launch site on the WGS84 ellipsoid and the launch azimuth (docs/METHOD.md
/// section 9). The frame is then the site's launch-centred one (X downrange, Y up), frozen at the
/// run's first time; `[initial] velocity_m_s` is relative to the Earth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaunchSpec {
    /// Geodetic latitude, degrees (-90 ..= 90).
    pub latitude_deg: f64,
    /// Longitude, degrees (east positive).
    pub longitude_deg: f64,
    /// Height above the ellipsoid, m (default 0).
    #[serde(default)]
    pub height_m: f64,
    /// Launch azimuth from north, clockwise, degrees: the direction of X.
    pub azimuth_deg: f64,
}

impl LaunchSpec {
    /// The site's launch frame, its values checked.
    pub fn to_frame(&self) -> Result<LaunchFrame> {
        Ok(LaunchSite::from_degrees(self.latitude_deg, self.longitude_deg, self.height_m, self.azimuth_deg)?.frame())
    }
}

/// `[initial]`: the nominal initial state. Give `attitude_deg` or `dcm`, not both (neither: zero
/// angles).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// Position, m (inertial).
    #[serde(default)]
    pub position_m: [f64; 3],
    /// Velocity, m/s: inertial, or relative to the Earth with `[launch]`.
    #[serde(default)]
    pub velocity_m_s: [f64; 3],
    /// Yaw, pitch, roll of eq. (2), degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude_deg: Option<[f64; 3]>,
    /// Body-to-inertial DCM, by rows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dcm: Option<[[f64; 3]; 3]>,
}

/// `[flight]`: exactly one of a CSV file, segments, or inline arrays of the sensor truth; or a
/// trajectory, as a CSV file or inline arrays (`t_s`, `position_m`, `attitude_deg` or
/// `quaternion`).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlightSpec {
    /// CSV with columns `t_s,ax_m_s2,ay_m_s2,az_m_s2,wx_rad_s,wy_rad_s,wz_rad_s` (or `w*_deg_s`);
    /// relative to the scenario file.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub csv: Option<PathBuf>,
    /// Piecewise-constant segments, in order, from t = 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub segment: Option<Vec<SegmentSpec>>,
    /// Inline samples: times, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub t_s: Option<Vec<f64>>,
    /// Inline samples: body apparent acceleration, m/s^2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub accel_m_s2: Option<Vec<[f64; 3]>>,
    /// Inline samples: body angular rate, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_rad_s: Option<Vec<[f64; 3]>>,
    /// Inline samples: body angular rate, deg/s (instead of `rate_rad_s`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_deg_s: Option<Vec<[f64; 3]>>,
    /// A trajectory CSV (docs/METHOD.md section 9), relative to the scenario file: columns
    /// `t_s,x_m,y_m,z_m` (inertial position), then `psi_deg,theta_deg,gamma_deg` (eq. (2)) or
    /// `q0,q1,q2,q3` (body-to-inertial quaternion, scalar first), then optionally
    /// `vx_m_s,vy_m_s,vz_m_s` (used for the initial velocity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_csv: Option<PathBuf>,
    /// Inline trajectory: inertial position at `t_s`, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position_m: Option<Vec<[f64; 3]>>,
    /// Inline trajectory: attitude `[psi, theta, gamma]` of eq. (2), degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude_deg: Option<Vec<[f64; 3]>>,
    /// Inline trajectory: body-to-inertial unit quaternion, scalar first (instead of `attitude_deg`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub quaternion: Option<Vec<[f64; 4]>>,
    /// Inline trajectory: the initial velocity, m/s (inertial; default: the fitted `R'(t0)`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_m_s: Option<[f64; 3]>,
}

/// `[[flight.segment]]`: constant inputs for a duration. Give `rate_deg_s` or `rate_rad_s`; or
/// `hold = true` and neither, for the vehicle at rest on the pad (with `[launch]`, before it moves).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    /// Length, s.
    pub duration_s: f64,
    /// At rest on the launch pad, turning with the Earth: the sensor truth is the pad's
    /// (docs/METHOD.md section 9), not given.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub hold: bool,
    /// Body apparent acceleration, m/s^2 (default zero).
    #[serde(default)]
    pub accel_m_s2: [f64; 3],
    /// Body angular rate, deg/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_deg_s: Option<[f64; 3]>,
    /// Body angular rate, rad/s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_rad_s: Option<[f64; 3]>,
}

/// `[initial_errors]`. Give `attitude_deg` or `rotation_rad`, not both.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialErrorsSpec {
    /// `dR0`, m.
    #[serde(default)]
    pub position_m: [f64; 3],
    /// `dV0`, m/s.
    #[serde(default)]
    pub velocity_m_s: [f64; 3],
    /// `dpsi0, dtheta0, dgamma0`, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attitude_deg: Option<[f64; 3]>,
    /// `phi0`, a rotation vector in inertial axes, rad.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rotation_rad: Option<[f64; 3]>,
}

/// `[accelerometer]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccelerometerSpec {
    /// Bias (the article's dead zone), m/s^2.
    #[serde(default)]
    pub bias_m_s2: [f64; 3],
    /// Scale-factor errors (0.01 = 1 %).
    #[serde(default)]
    pub scale: [f64; 3],
    /// phi1..phi6, arc-minutes.
    #[serde(default)]
    pub nonorthogonality_arcmin: [f64; 6],
}

/// `[gyro]`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroSpec {
    /// Bias (the article's dead zone), deg/h.
    #[serde(default)]
    pub bias_deg_h: [f64; 3],
    /// Scale-factor errors (0.01 = 1 %).
    #[serde(default)]
    pub scale: [f64; 3],
    /// phi1..phi6, arc-minutes.
    #[serde(default)]
    pub nonorthogonality_arcmin: [f64; 6],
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

    /// Converts to SI, loads the flight, and checks everything a run checks.
    pub fn to_problem(&self) -> Result<Problem> {
        let launch = self.launch.as_ref().map(LaunchSpec::to_frame).transpose()?;
        let gravity = self.gravity.to_gravity(launch.as_ref())?;
        let initial = self.initial.clone().unwrap_or_default();
        let attitude = match (initial.attitude_deg, initial.dcm) {
            (Some(_), Some(_)) => return Err(both("initial", "attitude_deg", "dcm")),
            (Some(a), None) => InitialAttitude::Angles(Vector3::from(a) * DEG),
            (None, Some(rows)) => InitialAttitude::Dcm(Matrix3::from_fn(|i, j| rows[i][j])),
            (None, None) => InitialAttitude::Angles(Vector3::zeros()),
        };
        let position_m = Vector3::from(initial.position_m);
        let pad = match &launch {
            Some(frame) if self.flight.has_hold() => Some(pad_inputs(frame, &gravity, &initial, &attitude)?),
            _ => None,
        };
        let mut p = Problem::new(
            self.flight.to_flight_with_pad(self.base_dir.as_deref(), pad.as_ref())?,
            self.duration_s,
            self.step_s,
        );
        p.output_every = self.output_every;
        p.attitude_extraction = self.attitude_extraction;
        p.gravity = gravity;
        p.position_m = position_m;
        // With a launch site the given velocity is relative to the Earth, which carries the pad.
        p.velocity_m_s = Vector3::from(initial.velocity_m_s)
            + launch.as_ref().map_or_else(Vector3::zeros, |frame| frame.earth_velocity_m_s(&position_m));
        p.attitude = attitude;
        p.launch = launch;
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

fn both(section: &str, a: &str, b: &str) -> SinsError {
    SinsError::Invalid {
        field: format!("{section}.{a}"),
        reason: format!("give {section}.{a} or {section}.{b}, not both"),
    }
}

impl FlightSpec {
    /// Builds the flight: from the CSV (relative paths from `base_dir`), the segments, or the arrays.
    /// A trajectory's sensor truth is derived here with [`Gravity::default`]; [`Scenario::to_problem`]
    /// puts the scenario's own gravity in its place.
    pub fn to_flight(&self, base_dir: Option<&Path>) -> Result<Flight> {
        self.to_flight_with_pad(base_dir, None)
    }

    /// Whether a segment holds on the pad.
    fn has_hold(&self) -> bool {
        self.segment.iter().flatten().any(|s| s.hold)
    }

    /// [`FlightSpec::to_flight`], with `pad` the sensor truth of the `hold = true` segments (the
    /// launch site's, `None` without one).
    fn to_flight_with_pad(&self, base_dir: Option<&Path>, pad: Option<&BodyInputs>) -> Result<Flight> {
        if let Some(flight) = self.trajectory_flight(base_dir) {
            return flight;
        }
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
    /// The trajectory flight when `[flight]` holds one (`None` otherwise).
    fn trajectory_flight(&self, base_dir: Option<&Path>) -> Option<Result<Flight>> {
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
        Some(self.to_trajectory(base_dir, arrays).map(|trajectory| {
            Flight::Trajectory(TrajectoryFlight { trajectory: Arc::new(trajectory), gravity: Gravity::default() })
        }))
    }

    /// The trajectory of `trajectory_csv` or of the inline arrays (`arrays`), alone in `[flight]`.
    fn to_trajectory(&self, base_dir: Option<&Path>, arrays: bool) -> Result<Trajectory> {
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
            return read_trajectory_csv(&path);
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
        match self.velocity_m_s {
            Some(v) => {
                all_finite("flight.velocity_m_s", &v)?;
                Ok(trajectory.with_initial_velocity(v.into()))
            }
            None => Ok(trajectory),
        }
    }
}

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

/// The distribution of every uncertain parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Distribution {
    /// Normal; the values are 1-sigma.
    Normal,
    /// Uniform on `[mean - w, mean + w]`; the values are the half-widths `w`.
    Uniform,
}

/// `[uncertainty]`: the spread of each error parameter, in the units and keys of the error
/// sections (see the module doc of [`crate::analysis`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySpec {
    /// `"normal"` (values are 1-sigma) or `"uniform"` (values are half-widths).
    pub distribution: Distribution,
    /// `[uncertainty.accelerometer]`: `bias_m_s2`, `scale`, `nonorthogonality_arcmin`, and the
    /// noise processes of [`crate::model`].
    #[serde(default)]
    pub accelerometer: UncertaintyAccelerometerSpec,
    /// `[uncertainty.gyro]`: `bias_deg_h`, `scale`, `nonorthogonality_arcmin`, and the noise
    /// processes of [`crate::model`].
    #[serde(default)]
    pub gyro: UncertaintyGyroSpec,
    /// `[uncertainty.initial_errors]`: `position_m`, `velocity_m_s`, `attitude_deg` or
    /// `rotation_rad`.
    #[serde(default)]
    pub initial_errors: InitialErrorsSpec,
}

/// `[uncertainty.accelerometer]`: the spreads of the random constants (the keys of
/// `[accelerometer]`) and the noise processes (docs/METHOD.md section 8), per axis, default zero.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyAccelerometerSpec {
    /// Bias spread, m/s^2.
    #[serde(default)]
    pub bias_m_s2: [f64; 3],
    /// Scale-factor spread (0.01 = 1 %).
    #[serde(default)]
    pub scale: [f64; 3],
    /// phi1..phi6 spread, arc-minutes.
    #[serde(default)]
    pub nonorthogonality_arcmin: [f64; 6],
    /// Velocity random walk (white noise on the specific force), m/s/sqrt(h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_random_walk_m_s_rt_h: Option<[f64; 3]>,
    /// The same in ug/sqrt(Hz) (two-sided); give one spelling only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity_random_walk_ug_rt_hz: Option<[f64; 3]>,
    /// Bias instability: the sigma of a first-order Gauss-Markov bias, m/s^2.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_instability_m_s2: Option<[f64; 3]>,
    /// The same in ug; give one spelling only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_instability_ug: Option<[f64; 3]>,
    /// Correlation time of the Gauss-Markov bias, s (required where its sigma is nonzero; 0 allowed
    /// where it is zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_correlation_s: Option<[f64; 3]>,
    /// Acceleration random walk, m/s^2/sqrt(h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration_random_walk_m_s2_rt_h: Option<[f64; 3]>,
}

/// `[uncertainty.gyro]`: the spreads of the random constants (the keys of `[gyro]`) and the noise
/// processes (docs/METHOD.md section 8), per axis, default zero.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UncertaintyGyroSpec {
    /// Bias spread, deg/h.
    #[serde(default)]
    pub bias_deg_h: [f64; 3],
    /// Scale-factor spread (0.01 = 1 %).
    #[serde(default)]
    pub scale: [f64; 3],
    /// phi1..phi6 spread, arc-minutes.
    #[serde(default)]
    pub nonorthogonality_arcmin: [f64; 6],
    /// Angle random walk (white noise on the rate), deg/sqrt(h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_random_walk_deg_rt_h: Option<[f64; 3]>,
    /// The same as a rate noise density in deg/h/sqrt(Hz) (two-sided; 1 deg/h/sqrt(Hz) =
    /// 1/60 deg/sqrt(h)); give one spelling only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_random_walk_deg_h_rt_hz: Option<[f64; 3]>,
    /// The same in deg/s/sqrt(Hz), as MEMS datasheets give it (two-sided; 1 deg/s/sqrt(Hz) =
    /// 60 deg/sqrt(h)); give one spelling only.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_random_walk_deg_s_rt_hz: Option<[f64; 3]>,
    /// Bias instability: the sigma of a first-order Gauss-Markov bias, deg/h.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_instability_deg_h: Option<[f64; 3]>,
    /// Correlation time of the Gauss-Markov bias, s (required where its sigma is nonzero; 0 allowed
    /// where it is zero).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bias_correlation_s: Option<[f64; 3]>,
    /// Rate random walk, deg/h/sqrt(h).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_random_walk_deg_h_rt_h: Option<[f64; 3]>,
}
