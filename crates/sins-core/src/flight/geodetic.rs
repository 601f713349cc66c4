//! A flight given as a geodetic (aircraft) trajectory (docs/METHOD.md section 9, "Geodetic
//! trajectories"): WGS84 latitude, longitude and ellipsoidal height, the aircraft's roll, pitch
//! and heading (ZYX Euler angles from local north-east-down to body forward-right-down), and
//! optionally the velocity relative to the Earth in north-east-down, at sample times; turned into
//! the inertial trajectory of a launch frame ([`Trajectory`]), from which everything downstream
//! runs unchanged.
//!
//! The conversion, for a sample at time `t` (the frame frozen at the first sample's time `t0`,
//! `C(t)` = [`LaunchFrame::to_earth_fixed`]`(t - t0)`, `M` its `launch_to_ecef`, `p_site` its
//! site in ECEF, `c` the Earth's centre and `omega_E` its rate in launch axes):
//!
//! - position: `r_e = M^T (p(B, L, h) - p_site)` (Earth-fixed launch axes), `R = C(t)^T (r_e - c) + c`;
//! - attitude: `A = C(t)^T M^T C_ne(B, L) C_bn(roll, pitch, heading) F`, with `C_ne = [n e -u]`
//!   (NED to ECEF), `C_bn = R_z(heading) R_y(pitch) R_x(roll)` (FRD to NED) and `F` the map from
//!   sins' body axes (X forward, Y up, Z right) to FRD: `(x, y, z)_frd = (X, Z, -Y)`;
//! - velocity: `V = C(t)^T M^T C_ne v_ned + omega_E x (R - c)`.
use crate::error::{Result, SinsError};
use crate::flight::{AttitudeSamples, LaunchFrame, LaunchSite, Trajectory, SITE_HEIGHT_RANGE_M};
use crate::flight::{Geodetic, MIN_TRAJECTORY_SAMPLES};
use crate::units::DEG;
use nalgebra::{Matrix3, Vector3};

/// Largest change of heading between consecutive samples, deg, that is not a wrap through 360:
/// the attitude may turn at most 30 deg between samples anyway (the trajectory's own limit,
/// [`crate::flight::MAX_SAMPLE_ROTATION_RAD`]); a larger jump of the heading alone is a bad column
/// or a bad sample (radians read as degrees, a column out of place, a glitch in a log). Headings in
/// [0, 360) and in [-180, 180) are both read: the step is taken through the shorter way round.
pub const MAX_HEADING_STEP_DEG: f64 = 30.0;

/// Farthest a `[launch]` site may be from a geodetic trajectory's first sample, m: the site is
/// where the flight starts (an airfield); 1000 km off is a sign error in a latitude or longitude.
pub const MAX_SITE_DISTANCE_M: f64 = 1.0e6;

/// One column of a geodetic trajectory, for the messages of [`GeodeticFault`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GeodeticColumn {
    /// `t_s` (`time`).
    Time,
    /// `lat_deg` (`lat`).
    Latitude,
    /// `lon_deg` (`lon`).
    Longitude,
    /// `alt_m` (`alt`).
    Altitude,
    /// `roll_deg` (`roll`).
    Roll,
    /// `pitch_deg` (`pitch`).
    Pitch,
    /// `heading_deg` (`heading`).
    Heading,
    /// `vn_m_s` (`VN`).
    VelocityNorth,
    /// `ve_m_s` (`VE`).
    VelocityEast,
    /// `vd_m_s` (`VD`).
    VelocityDown,
}

impl GeodeticColumn {
    /// Every column, in the order of the sins CSV header (time, position, attitude, velocity).
    pub const ALL: [Self; 10] = [
        Self::Time,
        Self::Latitude,
        Self::Longitude,
        Self::Altitude,
        Self::Roll,
        Self::Pitch,
        Self::Heading,
        Self::VelocityNorth,
        Self::VelocityEast,
        Self::VelocityDown,
    ];

    /// The column's sins name (`lat_deg`), also its key in `[flight]`.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Time => "t_s",
            Self::Latitude => "lat_deg",
            Self::Longitude => "lon_deg",
            Self::Altitude => "alt_m",
            Self::Roll => "roll_deg",
            Self::Pitch => "pitch_deg",
            Self::Heading => "heading_deg",
            Self::VelocityNorth => "vn_m_s",
            Self::VelocityEast => "ve_m_s",
            Self::VelocityDown => "vd_m_s",
        }
    }

    /// The name pyins gives it (`lat`; the same units: degrees, m, m/s).
    #[must_use]
    pub fn pyins_name(self) -> &'static str {
        match self {
            Self::Time => "time",
            Self::Latitude => "lat",
            Self::Longitude => "lon",
            Self::Altitude => "alt",
            Self::Roll => "roll",
            Self::Pitch => "pitch",
            Self::Heading => "heading",
            Self::VelocityNorth => "VN",
            Self::VelocityEast => "VE",
            Self::VelocityDown => "VD",
        }
    }
}

/// A bad value of a geodetic trajectory: the 0-based sample, the column and what is wrong. The CSV
/// reader turns it into the file's line and column ([`GeodeticFault::reason`]), the scenario into
/// an error naming `flight.lat_deg[k]` ([`GeodeticFault::to_error`]).
#[derive(Debug, Clone, PartialEq)]
pub struct GeodeticFault {
    /// 0-based sample.
    pub sample: usize,
    /// Which column.
    pub column: GeodeticColumn,
    /// What is wrong.
    pub kind: GeodeticFaultKind,
}

/// What is wrong in a [`GeodeticFault`].
#[derive(Debug, Clone, PartialEq)]
pub enum GeodeticFaultKind {
    /// The column has `found` values where the times have `expected`.
    Length { found: usize, expected: usize },
    /// Fewer samples than [`MIN_TRAJECTORY_SAMPLES`].
    TooFewSamples(usize),
    /// A NaN or an infinity.
    NonFinite(f64),
    /// A value out of its range, in the column's units, and why.
    Value { value: f64, reason: String },
}

impl GeodeticFault {
    /// What is wrong, for a message that names the sample and column itself (a CSV line).
    #[must_use]
    pub fn reason(&self) -> String {
        match &self.kind {
            GeodeticFaultKind::Length { found, expected } => {
                format!("{found} value(s) where the times have {expected}: one per sample")
            }
            GeodeticFaultKind::TooFewSamples(n) => {
                format!("{n} sample(s); a trajectory needs at least {MIN_TRAJECTORY_SAMPLES}")
            }
            GeodeticFaultKind::NonFinite(v) => format!("{} is not finite", crate::error::short(*v)),
            GeodeticFaultKind::Value { reason, .. } => reason.clone(),
        }
    }

    /// The error of an inline trajectory, naming `flight.<column>[<sample>]` (the array itself for
    /// a length).
    #[must_use]
    pub fn to_error(&self) -> SinsError {
        let name = self.column.name();
        let field = format!("flight.{name}[{}]", self.sample);
        match &self.kind {
            GeodeticFaultKind::Length { found, expected } => {
                SinsError::LengthMismatch { field: format!("flight.{name}"), expected: *expected, found: *found }
            }
            GeodeticFaultKind::TooFewSamples(_) => {
                SinsError::Invalid { field: format!("flight.{name}"), reason: self.reason() }
            }
            GeodeticFaultKind::NonFinite(value) => SinsError::NonFinite { field, value: *value },
            GeodeticFaultKind::Value { value, reason } => {
                SinsError::OutOfRange { field, value: *value, reason: reason.clone() }
            }
        }
    }
}

/// The columns of a geodetic trajectory in the user's units: degrees, m, m/s.
#[derive(Debug, Clone, Copy)]
pub struct GeodeticColumns<'a> {
    /// Times, s, strictly increasing.
    pub t_s: &'a [f64],
    /// Geodetic latitude on WGS84, deg.
    pub lat_deg: &'a [f64],
    /// Longitude, deg, east positive.
    pub lon_deg: &'a [f64],
    /// Height above the WGS84 ellipsoid, m.
    pub alt_m: &'a [f64],
    /// Roll, deg (about the body's forward axis, last of the ZYX rotations).
    pub roll_deg: &'a [f64],
    /// Pitch, deg (nose up positive).
    pub pitch_deg: &'a [f64],
    /// Heading, deg, clockwise from true north.
    pub heading_deg: &'a [f64],
    /// The velocity relative to the Earth in north-east-down, m/s, when given (the first sample's
    /// is the run's initial velocity, as for an inertial trajectory).
    pub velocity_ned_m_s: Option<[&'a [f64]; 3]>,
}

/// A checked geodetic trajectory, SI (rad, m, m/s).
#[derive(Debug, Clone, PartialEq)]
pub struct GeodeticTrajectory {
    /// Times, s.
    pub t_s: Vec<f64>,
    /// Positions on the ellipsoid.
    pub position: Vec<Geodetic>,
    /// `[roll, pitch, heading]`, rad (ZYX from NED to FRD).
    pub euler_rad: Vec<[f64; 3]>,
    /// Velocity relative to the Earth, north-east-down, m/s, when given.
    pub velocity_ned_m_s: Option<Vec<Vector3<f64>>>,
}

/// A geodetic trajectory in a launch frame's inertial axes: what [`Trajectory::new`] fits.
#[derive(Debug, Clone, PartialEq)]
pub struct InertialSamples {
    /// Times, s.
    pub t_s: Vec<f64>,
    /// Inertial positions, m.
    pub position_m: Vec<[f64; 3]>,
    /// Body (sins axes) to inertial.
    pub attitude: Vec<Matrix3<f64>>,
    /// Inertial velocities, m/s, when the velocities relative to the Earth were given.
    pub velocity_m_s: Option<Vec<Vector3<f64>>>,
}

/// `F`: sins' body axes (X forward, Y up, Z right) to forward-right-down,
/// `(x, y, z)_frd = (X, Z, -Y)`.
#[must_use]
pub fn sins_body_to_frd() -> Matrix3<f64> {
    Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0)
}

/// A body vector in sins' axes (X forward, Y up, Z right) in forward-right-down axes.
#[must_use]
pub fn frd_from_sins_body(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.z, -v.y)
}

/// `C_ne`: local north-east-down at `position` to ECEF (columns north, east, down).
#[must_use]
pub fn ned_to_ecef(position: &Geodetic) -> Matrix3<f64> {
    let [north, east, up] = position.north_east_up();
    Matrix3::from_columns(&[north, east, -up])
}

/// `C_bn = R_z(heading) R_y(pitch) R_x(roll)`: forward-right-down body axes to north-east-down,
/// from `[roll, pitch, heading]` in rad.
#[must_use]
pub fn frd_to_ned(euler_rad: &[f64; 3]) -> Matrix3<f64> {
    let (sr, cr) = euler_rad[0].sin_cos();
    let (sp, cp) = euler_rad[1].sin_cos();
    let (sh, ch) = euler_rad[2].sin_cos();
    Matrix3::new(
        cp * ch,
        sr * sp * ch - cr * sh,
        cr * sp * ch + sr * sh,
        cp * sh,
        sr * sp * sh + cr * ch,
        cr * sp * sh - sr * ch,
        -sp,
        sr * cp,
        cr * cp,
    )
}

/// `[roll, pitch, heading]`, rad, of a forward-right-down to north-east-down matrix (the inverse
/// of [`frd_to_ned`]): `roll = atan2(c32, c33)`, `pitch = -asin(c31)`, `heading = atan2(c21, c11)`
/// in `[0, 2 pi)`.
#[must_use]
pub fn euler_from_frd_to_ned(c: &Matrix3<f64>) -> [f64; 3] {
    let heading = c[(1, 0)].atan2(c[(0, 0)]);
    [
        c[(2, 1)].atan2(c[(2, 2)]),
        -c[(2, 0)].clamp(-1.0, 1.0).asin(),
        if heading < 0.0 { heading + std::f64::consts::TAU } else { heading },
    ]
}

/// The difference `b - a` of two headings in degrees, wrapped into `[-180, 180)`.
fn heading_step_deg(a: f64, b: f64) -> f64 {
    (b - a + 180.0).rem_euclid(360.0) - 180.0
}

/// The range and order checks of sample `k` (its values finite): time increasing, latitude,
/// height, the heading's step from the sample before.
fn check_sample(c: &GeodeticColumns<'_>, k: usize) -> std::result::Result<(), GeodeticFault> {
    let fault = |column: GeodeticColumn, value: f64, reason: String| GeodeticFault {
        sample: k,
        column,
        kind: GeodeticFaultKind::Value { value, reason },
    };
    let (lowest, highest) = SITE_HEIGHT_RANGE_M;
    let (t, lat, alt, heading) = (c.t_s[k], c.lat_deg[k], c.alt_m[k], c.heading_deg[k]);
    if k > 0 && t <= c.t_s[k - 1] {
        return Err(fault(
            GeodeticColumn::Time,
            t,
            format!(
                "time {} s does not increase after {} s",
                crate::error::short(t),
                crate::error::short(c.t_s[k - 1])
            ),
        ));
    }
    if lat.abs() > 90.0 {
        return Err(fault(
            GeodeticColumn::Latitude,
            lat,
            format!("latitude {} deg: a geodetic latitude lies within -90 ..= 90 deg", crate::error::short(lat)),
        ));
    }
    if !(lowest..=highest).contains(&alt) {
        return Err(fault(
            GeodeticColumn::Altitude,
            alt,
            format!(
                "height {} m: an aircraft flies between {lowest:.0} and {highest:.0} m above the ellipsoid",
                crate::error::short(alt)
            ),
        ));
    }
    if k > 0 {
        let step = heading_step_deg(c.heading_deg[k - 1], heading);
        if step.abs() > MAX_HEADING_STEP_DEG {
            return Err(fault(
                GeodeticColumn::Heading,
                heading,
                format!(
                    "heading {} deg after {} deg: a turn of {} deg between samples (more than {MAX_HEADING_STEP_DEG:.0} \
                     deg, and not a wrap through 360; headings in degrees, sampled faster)",
                    crate::error::short(heading),
                    crate::error::short(c.heading_deg[k - 1]),
                    crate::error::short(step.abs())
                ),
            ));
        }
    }
    Ok(())
}

impl GeodeticTrajectory {
    /// Checks the columns (equal lengths, at least [`MIN_TRAJECTORY_SAMPLES`], every value finite,
    /// time strictly increasing, latitude within +-90 deg, height within [`SITE_HEIGHT_RANGE_M`],
    /// no heading step above [`MAX_HEADING_STEP_DEG`] that is not a wrap through 360) and converts
    /// them to SI. The first fault found, sample by sample, is returned.
    pub fn from_columns(columns: &GeodeticColumns<'_>) -> std::result::Result<Self, GeodeticFault> {
        let c = columns;
        let n = c.t_s.len();
        let mut all: Vec<(GeodeticColumn, &[f64])> = vec![
            (GeodeticColumn::Time, c.t_s),
            (GeodeticColumn::Latitude, c.lat_deg),
            (GeodeticColumn::Longitude, c.lon_deg),
            (GeodeticColumn::Altitude, c.alt_m),
            (GeodeticColumn::Roll, c.roll_deg),
            (GeodeticColumn::Pitch, c.pitch_deg),
            (GeodeticColumn::Heading, c.heading_deg),
        ];
        if let Some([vn, ve, vd]) = c.velocity_ned_m_s {
            all.extend([
                (GeodeticColumn::VelocityNorth, vn),
                (GeodeticColumn::VelocityEast, ve),
                (GeodeticColumn::VelocityDown, vd),
            ]);
        }
        for (column, values) in &all {
            if values.len() != n {
                let kind = GeodeticFaultKind::Length { found: values.len(), expected: n };
                return Err(GeodeticFault { sample: values.len().min(n), column: *column, kind });
            }
        }
        if n < MIN_TRAJECTORY_SAMPLES {
            let kind = GeodeticFaultKind::TooFewSamples(n);
            return Err(GeodeticFault { sample: n.saturating_sub(1), column: GeodeticColumn::Time, kind });
        }
        for k in 0..n {
            for (column, values) in &all {
                if !values[k].is_finite() {
                    return Err(GeodeticFault {
                        sample: k,
                        column: *column,
                        kind: GeodeticFaultKind::NonFinite(values[k]),
                    });
                }
            }
            check_sample(c, k)?;
        }
        Ok(Self {
            t_s: c.t_s.to_vec(),
            position: (0..n)
                .map(|k| Geodetic {
                    latitude_rad: c.lat_deg[k] * DEG,
                    longitude_rad: c.lon_deg[k] * DEG,
                    height_m: c.alt_m[k],
                })
                .collect(),
            euler_rad: (0..n).map(|k| [c.roll_deg[k] * DEG, c.pitch_deg[k] * DEG, c.heading_deg[k] * DEG]).collect(),
            velocity_ned_m_s: c
                .velocity_ned_m_s
                .map(|[vn, ve, vd]| (0..n).map(|k| Vector3::new(vn[k], ve[k], vd[k])).collect()),
        })
    }

    /// The site of the frame when the scenario has no `[launch]`: the first sample's position,
    /// its heading as the azimuth (X along the aircraft's initial heading, level).
    #[must_use]
    pub fn first_sample_site(&self) -> LaunchSite {
        LaunchSite { site: self.position[0], azimuth_rad: self.euler_rad[0][2] }
    }

    /// The distance of the first sample from `frame`'s site, m (straight, in ECEF).
    #[must_use]
    pub fn site_distance_m(&self, frame: &LaunchFrame) -> f64 {
        (self.position[0].to_ecef() - frame.site_ecef_m).norm()
    }

    /// The samples in `frame`'s inertial axes (the module doc's equations), the Earth's rotation
    /// counted from the first sample's time.
    #[must_use]
    pub fn to_inertial(&self, frame: &LaunchFrame) -> InertialSamples {
        let t0 = self.t_s[0];
        let m_t = frame.launch_to_ecef.transpose();
        let c = frame.earth_center_m;
        let f = sins_body_to_frd();
        let mut out = InertialSamples {
            t_s: self.t_s.clone(),
            position_m: Vec::with_capacity(self.t_s.len()),
            attitude: Vec::with_capacity(self.t_s.len()),
            velocity_m_s: self.velocity_ned_m_s.as_ref().map(|v| Vec::with_capacity(v.len())),
        };
        for (k, &t) in self.t_s.iter().enumerate() {
            let to_inertial = frame.to_earth_fixed(t - t0).transpose();
            let position = &self.position[k];
            let r_e = m_t * (position.to_ecef() - frame.site_ecef_m);
            let r = to_inertial * (r_e - c) + c;
            let ned_to_launch = m_t * ned_to_ecef(position);
            out.position_m.push(r.into());
            out.attitude.push(to_inertial * ned_to_launch * frd_to_ned(&self.euler_rad[k]) * f);
            if let (Some(given), Some(velocity)) = (&self.velocity_ned_m_s, &mut out.velocity_m_s) {
                velocity.push(to_inertial * (ned_to_launch * given[k]) + frame.earth_velocity_m_s(&r));
            }
        }
        out
    }

    /// The inertial trajectory in `frame` ([`Self::to_inertial`], fitted), its initial velocity
    /// the first sample's when the velocities were given.
    pub fn to_trajectory(&self, frame: &LaunchFrame) -> Result<Trajectory> {
        let samples = self.to_inertial(frame);
        let trajectory = Trajectory::new(&samples.t_s, &samples.position_m, AttitudeSamples::Dcm(&samples.attitude))?;
        Ok(match samples.velocity_m_s.as_ref().and_then(|v| v.first()) {
            Some(v) => trajectory.with_initial_velocity(*v),
            None => trajectory,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_body_map_is_a_rotation_that_sends_up_to_minus_down() {
        let f = sins_body_to_frd();
        assert_eq!(f.determinant(), 1.0);
        assert_eq!(f * f.transpose(), Matrix3::identity());
        let v = Vector3::new(1.0, 2.0, 3.0);
        assert_eq!(f * v, frd_from_sins_body(&v));
        assert_eq!(frd_from_sins_body(&Vector3::y()), -Vector3::z());
    }

    #[test]
    fn euler_angles_read_back() {
        for euler in [[0.1, -0.2, 0.3], [-2.5, 1.2, 6.0], [3.0, -1.4, 0.0]] {
            let back = euler_from_frd_to_ned(&frd_to_ned(&euler));
            for (a, b) in euler.iter().zip(back) {
                assert!((a - b).abs() < 1e-13, "{euler:?} {back:?}");
            }
        }
    }

    #[test]
    fn heading_steps_wrap_through_360() {
        assert_eq!(heading_step_deg(359.0, 1.0), 2.0);
        assert_eq!(heading_step_deg(1.0, 359.0), -2.0);
        assert_eq!(heading_step_deg(-179.0, 179.0), -2.0);
        assert_eq!(heading_step_deg(10.0, 50.0), 40.0);
    }
}
