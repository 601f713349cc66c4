//! The scenario file: everything a run needs, with units in every key (TOML or JSON).
//!
//! Defaults: `output_every = 1`; `[gravity]` is the article's launch-centred frame
//! (`mu_m3_s2 = 3.986e14`, `earth_center_m = [0, -6371000, 0]`, `model = "point_mass"`; `"j2"` adds
//! the oblateness term about `polar_axis`, which it requires); no `[launch]` (with one, the site
//! sets the frame, the Earth's centre and J2's axis, and the initial velocity is relative to the
//! Earth); `[initial]` position and velocity zero; omitted error sections mean zero errors;
//! `attitude_extraction = "article"`.
//! Unknown keys are errors, so a misspelt key never silently becomes a default.
use crate::analysis::Distribution;
use crate::model::AttitudeExtraction;
use crate::model::{EARTH_RADIUS_M, MU_EARTH_M3_S2};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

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
    /// `[[aiding]]`: fixes that correct the SINS through a Kalman filter, for the statistics
    /// (docs/METHOD.md section 10); none by default.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub aiding: Vec<crate::io::AidingSpec>,
    /// `[filter]`: the aided filter's states (with `[[aiding]]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub filter: Option<crate::io::FilterSpec>,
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
    /// `"point_mass"` or `"j2"`; absent: `"j2"` with a `[launch]` site (the point mass pulls
    /// toward the Earth's centre, off the ellipsoid's normal that the site calls up), else
    /// `"point_mass"`. Written out only when given, so a scenario reads back as it was written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model: Option<GravityModelName>,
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

fn default_mu() -> f64 {
    MU_EARTH_M3_S2
}
pub(crate) fn default_center() -> [f64; 3] {
    [0.0, -EARTH_RADIUS_M, 0.0]
}

impl Default for GravitySpec {
    fn default() -> Self {
        Self { mu_m3_s2: default_mu(), earth_center_m: None, model: None, polar_axis: None }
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
/// `quaternion`); or a geodetic trajectory, as a CSV file or inline arrays (`t_s`, `lat_deg`,
/// `lon_deg`, `alt_m`, `roll_deg`, `pitch_deg`, `heading_deg`, optionally `vn_m_s`, `ve_m_s`,
/// `vd_m_s`; or pyins's names).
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
    /// Inline samples: times, s (pyins's name, `time`, is read too).
    #[serde(default, alias = "time", skip_serializing_if = "Option::is_none")]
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
    /// `vx_m_s,vy_m_s,vz_m_s` (used for the initial velocity); or a geodetic trajectory, recognised
    /// by its header: `t_s,lat_deg,lon_deg,alt_m,roll_deg,pitch_deg,heading_deg`, optionally
    /// `vn_m_s,ve_m_s,vd_m_s` (or pyins's `time,lat,lon,alt,VN,VE,VD,roll,pitch,heading`).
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
    /// Inline geodetic trajectory (docs/METHOD.md section 9) at `t_s`: WGS84 geodetic latitude,
    /// deg (pyins: `lat`).
    #[serde(default, alias = "lat", skip_serializing_if = "Option::is_none")]
    pub lat_deg: Option<Vec<f64>>,
    /// Inline geodetic trajectory: longitude, deg, east positive (pyins: `lon`).
    #[serde(default, alias = "lon", skip_serializing_if = "Option::is_none")]
    pub lon_deg: Option<Vec<f64>>,
    /// Inline geodetic trajectory: height above the WGS84 ellipsoid, m (pyins: `alt`).
    #[serde(default, alias = "alt", skip_serializing_if = "Option::is_none")]
    pub alt_m: Option<Vec<f64>>,
    /// Inline geodetic trajectory: roll, deg (ZYX from north-east-down to forward-right-down; pyins:
    /// `roll`).
    #[serde(default, alias = "roll", skip_serializing_if = "Option::is_none")]
    pub roll_deg: Option<Vec<f64>>,
    /// Inline geodetic trajectory: pitch, deg (pyins: `pitch`).
    #[serde(default, alias = "pitch", skip_serializing_if = "Option::is_none")]
    pub pitch_deg: Option<Vec<f64>>,
    /// Inline geodetic trajectory: heading, deg, clockwise from true north (pyins: `heading`).
    #[serde(default, alias = "heading", skip_serializing_if = "Option::is_none")]
    pub heading_deg: Option<Vec<f64>>,
    /// Inline geodetic trajectory, optional: velocity relative to the Earth, north, m/s (pyins:
    /// `VN`); the first sample's is the initial velocity.
    #[serde(default, alias = "VN", skip_serializing_if = "Option::is_none")]
    pub vn_m_s: Option<Vec<f64>>,
    /// Inline geodetic trajectory, optional: east velocity, m/s (pyins: `VE`).
    #[serde(default, alias = "VE", skip_serializing_if = "Option::is_none")]
    pub ve_m_s: Option<Vec<f64>>,
    /// Inline geodetic trajectory, optional: down velocity, m/s (pyins: `VD`).
    #[serde(default, alias = "VD", skip_serializing_if = "Option::is_none")]
    pub vd_m_s: Option<Vec<f64>>,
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
