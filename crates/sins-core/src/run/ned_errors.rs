//! The errors an aircraft navigator reads (docs/METHOD.md section 9, "Errors in the local level
//! (aircraft)", eqs. 9.11-9.15): for a geodetic flight over a [`crate::flight`] site, the inertial
//! `dR`, `dV` and `phi` of a run turned into north, east, down at the vehicle, the error of the
//! velocity relative to the Earth in the north-east-down axes of the indicated position, and the
//! roll, pitch and heading errors against the indicated local level.
//!
//! Each error is what the SINS indicates minus the truth, each in its own local level. The local
//! level of the indicated position is the true one turned by the small rotation
//! `dtheta = (dE/(R_E+h), -dN/(R_N+h), -dE tan B/(R_E+h))` (north, east, down axes; 9.12), which the
//! position error alone causes. So the velocity error loses `dtheta x v_n` (9.13) and the attitude
//! error relative to the indicated level is `psi = Q phi - dtheta` (9.14), read as first-order roll,
//! pitch and heading errors (9.15). [`ned_map`] is the whole map, first order, from the 12 reported
//! components; the rows of [`NedErrors`] are that map times each row's components, so a history and
//! its statistics (`ned_map P ned_map^T`) agree exactly.
//!
//! Roll and heading errors are undefined at pitch +-90 deg (the Euler set's singularity, where
//! they are amplified by `1/cos(pitch)`): within [`NED_PITCH_LIMIT_RAD`] of it their rows of the
//! map are NaN, and so are their values, with a warning. At a pole the local level turns without
//! bound with an east error (`tan B`): within `1e-9` rad of one the north and east velocity errors
//! and the heading error are NaN, with a warning.
use crate::error::short;
use crate::flight::{meridian_radius_m, ned_to_ecef, prime_vertical_radius_m, sins_body_to_frd, Geodetic, LaunchFrame};
use crate::model::{skew, wrap_pi, NavState, PITCH_WARNING_RAD};
use crate::run::COMPONENT_COUNT;
use crate::units::DEG;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use std::f64::consts::PI;

/// The header of `errors_ned.csv`: metres, m/s and degrees, as the names say. A public contract,
/// as [`crate::CSV_HEADER`].
pub const NED_CSV_HEADER: [&str; 10] =
    ["t", "dnorth_m", "deast_m", "ddown_m", "dvn_m_s", "dve_m_s", "dvd_m_s", "droll_deg", "dpitch_deg", "dheading_deg"];

/// The errors in the local level, in the order of [`NED_CSV_HEADER`] after `t`: `dN, dE, dD` (m),
/// `dvN, dvE, dvD` (m/s), `droll, dpitch, dheading` (rad; degrees in the CSV).
pub const NED_ERROR_COUNT: usize = 9;

/// How close to pitch = +-90 deg (in the local level) the roll and heading errors are given: within
/// 1 deg of it they are NaN (amplified beyond `57 |psi|` there, and undefined at it).
pub const NED_PITCH_LIMIT_RAD: f64 = PITCH_WARNING_RAD;

/// Within this of a pole (`cos B` below it) the north and east velocity errors and the heading
/// error are NaN: the local level turns by `tan B` per unit of east error. The same bound as the
/// longitude error of [`crate::run::EarthFinal`].
pub const NED_POLE_LIMIT: f64 = 1e-9;

/// Roll, pitch, heading (rad) of a body-to-NED matrix `c` (forward-right-down body axes), the
/// ZYX set: `C = R_z(heading) R_y(pitch) R_x(roll)`, heading clockwise from north, pitch nose up,
/// roll right wing down. `roll = atan2(c32, c33)`, `pitch = -asin(c31)` (clamped),
/// `heading = atan2(c21, c11)`.
#[must_use]
pub fn roll_pitch_heading(c: &Matrix3<f64>) -> Vector3<f64> {
    Vector3::new(c[(2, 1)].atan2(c[(2, 2)]), (-c[(2, 0)]).clamp(-1.0, 1.0).asin(), c[(1, 0)].atan2(c[(0, 0)]))
}

/// The nominal vehicle in its local level at one time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalLevel {
    /// Its geodetic position.
    pub position: Geodetic,
    /// `Q = C_e^n M C(t)`: from the launch (inertial) axes to north, east, down at the vehicle.
    pub inertial_to_ned: Matrix3<f64>,
    /// The velocity relative to the Earth in north, east, down, m/s.
    pub velocity_ned_m_s: Vector3<f64>,
    /// The body (forward-right-down) to NED matrix.
    pub body_to_ned: Matrix3<f64>,
    /// Roll, pitch, heading, rad ([`roll_pitch_heading`] of `body_to_ned`).
    pub roll_pitch_heading_rad: Vector3<f64>,
}

impl LocalLevel {
    /// The vehicle `nominal` (launch-frame `R`, inertial `V`, body-to-inertial `A`) `elapsed_s`
    /// after `frame` was frozen.
    #[must_use]
    pub fn new(frame: &LaunchFrame, elapsed_s: f64, nominal: &NavState) -> Self {
        let c = frame.to_earth_fixed(elapsed_s);
        let rho = nominal.r_m - frame.earth_center_m;
        // As in EarthErrors: the Earth-fixed launch-frame position from the site, in ECEF.
        let r_e = c * rho + frame.earth_center_m;
        let position = Geodetic::from_ecef(&(frame.site_ecef_m + frame.launch_to_ecef * r_e));
        let ecef_to_ned = ned_to_ecef(&position).transpose();
        let inertial_to_ned = ecef_to_ned * frame.launch_to_ecef * c;
        let velocity_ned_m_s = inertial_to_ned * (nominal.v_m_s - frame.earth_rate_rad_s.cross(&rho));
        let body_to_ned = inertial_to_ned * nominal.a * sins_body_to_frd().transpose();
        Self {
            position,
            inertial_to_ned,
            velocity_ned_m_s,
            body_to_ned,
            roll_pitch_heading_rad: roll_pitch_heading(&body_to_ned),
        }
    }

    /// `K` with `dtheta = K (dN, dE, dD)`: the small rotation (NED axes) of the local level at a
    /// position moved by `(dN, dE, dD)` (9.12): about north `dE/(R_E+h)`, about east `-dN/(R_N+h)`,
    /// about down `-dE tan B/(R_E+h)`.
    #[must_use]
    pub fn level_rotation(&self) -> Matrix3<f64> {
        let (b, h) = (self.position.latitude_rad, self.position.height_m);
        let (r_n, r_e) = (meridian_radius_m(b) + h, prime_vertical_radius_m(b) + h);
        Matrix3::new(0.0, 1.0 / r_e, 0.0, -1.0 / r_n, 0.0, 0.0, 0.0, -b.tan() / r_e, 0.0)
    }

    /// True where the local-level pitch is within [`NED_PITCH_LIMIT_RAD`] of +-90 deg.
    #[must_use]
    pub fn near_vertical(&self) -> bool {
        self.roll_pitch_heading_rad.y.cos() < NED_PITCH_LIMIT_RAD.sin()
    }

    /// True within [`NED_POLE_LIMIT`] of a pole.
    #[must_use]
    pub fn near_pole(&self) -> bool {
        self.position.latitude_rad.cos() < NED_POLE_LIMIT
    }
}

/// Columns of the 12 components ([`crate::run::COMPONENTS`]): `dR`, `dV`, the angles (9), `phi`.
const DR: usize = 0;
const DV: usize = 3;
const PHI: usize = 9;

/// The first-order map from the 12 reported components (`dx .. dgamma, phi_x .. phi_z`, SI) of
/// `nominal` (launch-frame `R`, inertial `V`, body-to-inertial `A`), `elapsed_s` after `frame` was
/// frozen, to the nine errors in the local level (`dN, dE, dD` m, `dvN, dvE, dvD` m/s,
/// `droll, dpitch, dheading` rad; docs/METHOD.md eqs. 9.11-9.15). The angle errors (9) do not enter
/// (their columns are zero): `phi` carries the attitude error. With `Q` =
/// [`LocalLevel::inertial_to_ned`], `K` = [`LocalLevel::level_rotation`] and `v_n` the velocity
/// relative to the Earth in NED:
///
/// ```text
/// dr_n = Q dR                                          (9.11)
/// dv_n = Q (dV - omega_E x dR) + v_n x (K dr_n)        (9.13)
/// psi  = Q phi - K dr_n                                (9.14)
/// d(roll, pitch, heading) = E^-1 psi                   (9.15)
/// ```
///
/// Within [`NED_PITCH_LIMIT_RAD`] of pitch +-90 deg the roll and heading rows are NaN, within
/// [`NED_POLE_LIMIT`] of a pole the north and east velocity rows and the heading row.
#[must_use]
pub fn ned_map(
    frame: &LaunchFrame,
    elapsed_s: f64,
    nominal: &NavState,
) -> SMatrix<f64, NED_ERROR_COUNT, COMPONENT_COUNT> {
    map_at(&LocalLevel::new(frame, elapsed_s, nominal), &frame.earth_rate_rad_s)
}

/// [`ned_map`] at a vehicle's local level, with the Earth's rate in the launch frame.
fn map_at(level: &LocalLevel, earth_rate_rad_s: &Vector3<f64>) -> SMatrix<f64, NED_ERROR_COUNT, COMPONENT_COUNT> {
    let q = level.inertial_to_ned;
    let kq = level.level_rotation() * q;
    let (roll_pitch_heading, v_n) = (level.roll_pitch_heading_rad, level.velocity_ned_m_s);
    let (sp, cp) = roll_pitch_heading.y.sin_cos();
    let (sh, ch) = roll_pitch_heading.z.sin_cos();
    // d(roll, pitch, heading) = E^-1 psi, with psi = E d(roll, pitch, heading) and the columns of
    // E the roll axis R_z R_y x, the pitch axis R_z y and the heading axis z (NED).
    let e_inv = Matrix3::new(ch / cp, sh / cp, 0.0, -sh, ch, 0.0, sp / cp * ch, sp / cp * sh, 1.0);
    let mut map = SMatrix::<f64, NED_ERROR_COUNT, COMPONENT_COUNT>::zeros();
    map.fixed_view_mut::<3, 3>(0, DR).copy_from(&q);
    map.fixed_view_mut::<3, 3>(3, DR).copy_from(&(-q * skew(earth_rate_rad_s) + skew(&v_n) * kq));
    map.fixed_view_mut::<3, 3>(3, DV).copy_from(&q);
    map.fixed_view_mut::<3, 3>(6, DR).copy_from(&(-e_inv * kq));
    map.fixed_view_mut::<3, 3>(6, PHI).copy_from(&(e_inv * q));
    if level.near_vertical() {
        map.row_mut(6).fill(f64::NAN);
        map.row_mut(8).fill(f64::NAN);
    }
    if level.near_pole() {
        for row in [3, 4, 8] {
            map.row_mut(row).fill(f64::NAN);
        }
    }
    map
}

/// The errors of a history in the local level, at its output times (docs/METHOD.md section 9).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct NedErrors {
    /// Time, s (the history's).
    pub t_s: Vec<f64>,
    /// Position error north, east, down at the vehicle, m (9.11).
    pub dr_ned_m: Vec<Vector3<f64>>,
    /// Error of the velocity relative to the Earth, each in the NED of its own position (the
    /// indicated one in the NED of the indicated position), m/s (9.13).
    pub dv_ned_m_s: Vec<Vector3<f64>>,
    /// Roll, pitch, heading errors against the local level of each position, rad (9.15); the
    /// heading error wrapped to (-pi, pi]. NaN where [`ned_map`] says.
    pub d_euler_rad: Vec<Vector3<f64>>,
    /// The nominal vehicle's geodetic position.
    pub position: Vec<Geodetic>,
    /// The nominal vehicle's roll, pitch, heading, rad.
    pub euler_rad: Vec<Vector3<f64>>,
}

impl NedErrors {
    /// The errors in the local level of a flight from `frame`, frozen at the first time, at the
    /// times `t_s`: per time, the nominal (launch-frame `R`, inertial `V`, body-to-inertial `A`)
    /// and the 12 reported components ([`crate::run::COMPONENTS`], SI) of a history; each row is
    /// [`ned_map`] times its components.
    #[must_use]
    pub fn new(
        t_s: &[f64],
        rows: impl IntoIterator<Item = (NavState, [f64; COMPONENT_COUNT])>,
        frame: &LaunchFrame,
    ) -> Self {
        let t0 = t_s.first().copied().unwrap_or(0.0);
        let n = t_s.len();
        let mut out = Self {
            t_s: t_s.to_vec(),
            dr_ned_m: Vec::with_capacity(n),
            dv_ned_m_s: Vec::with_capacity(n),
            d_euler_rad: Vec::with_capacity(n),
            position: Vec::with_capacity(n),
            euler_rad: Vec::with_capacity(n),
        };
        for (&t, (nominal, components)) in t_s.iter().zip(rows) {
            let elapsed_s = t - t0;
            let level = LocalLevel::new(frame, elapsed_s, &nominal);
            let x = map_at(&level, &frame.earth_rate_rad_s) * SVector::<f64, COMPONENT_COUNT>::from(components);
            out.dr_ned_m.push(Vector3::new(x[0], x[1], x[2]));
            out.dv_ned_m_s.push(Vector3::new(x[3], x[4], x[5]));
            // Wrapped only outside (-pi, pi], where wrap_pi's shift would cost rounding for nothing.
            let heading = if x[8] > -PI && x[8] <= PI { x[8] } else { wrap_pi(x[8]) };
            out.d_euler_rad.push(Vector3::new(x[6], x[7], heading));
            out.position.push(level.position);
            out.euler_rad.push(level.roll_pitch_heading_rad);
        }
        out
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

    /// Row `i` in the order and units of [`NED_CSV_HEADER`] (the angles in degrees).
    #[must_use]
    pub fn row(&self, i: usize) -> [f64; 10] {
        let (dr, dv, de) = (&self.dr_ned_m[i], &self.dv_ned_m_s[i], &self.d_euler_rad[i]);
        [self.t_s[i], dr.x, dr.y, dr.z, dv.x, dv.y, dv.z, de.x / DEG, de.y / DEG, de.z / DEG]
    }

    /// One warning per span of output times where some errors are NaN: the local-level pitch within
    /// [`NED_PITCH_LIMIT_RAD`] of +-90 deg (roll and heading), a pole (north and east velocity,
    /// heading).
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        let vertical = spans(&self.t_s, |i| self.euler_rad[i].y.cos() < NED_PITCH_LIMIT_RAD.sin());
        let pole = spans(&self.t_s, |i| self.position[i].latitude_rad.cos() < NED_POLE_LIMIT);
        let when = |(from_s, to_s): (f64, f64)| {
            if from_s == to_s {
                format!("at t = {} s", short(from_s))
            } else {
                format!("from t = {} s to {} s", short(from_s), short(to_s))
            }
        };
        let mut out: Vec<String> = vertical
            .into_iter()
            .map(|s| {
                format!(
                    "the pitch in the local level is within 1 deg of +-90 deg {}: droll and dheading of errors_ned are \
                     NaN there (the roll-pitch-heading set is singular)",
                    when(s)
                )
            })
            .collect();
        out.extend(pole.into_iter().map(|s| {
            format!(
                "the vehicle is at a pole {}: dvn, dve and dheading of errors_ned are NaN there (north and east are \
                 undefined)",
                when(s)
            )
        }));
        out
    }
}

/// The spans `(from, to)` of consecutive times where `flagged(i)` holds.
fn spans(t_s: &[f64], flagged: impl Fn(usize) -> bool) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut open: Option<f64> = None;
    for (i, &t) in t_s.iter().enumerate() {
        match (flagged(i), open) {
            (true, None) => open = Some(t),
            (false, Some(from)) => {
                out.push((from, t_s[i - 1]));
                open = None;
            }
            _ => {}
        }
    }
    out.extend(open.map(|from| (from, *t_s.last().unwrap_or(&from))));
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::flight::LaunchSite;

    #[test]
    fn ned_header_is_the_documented_one() {
        assert_eq!(NED_CSV_HEADER.len(), NED_ERROR_COUNT + 1);
        assert_eq!(NED_CSV_HEADER[0], "t");
        assert_eq!(NED_CSV_HEADER[7..], ["droll_deg", "dpitch_deg", "dheading_deg"]);
    }

    #[test]
    fn ned_body_axes_map_to_forward_right_down() {
        let t = sins_body_to_frd();
        assert_eq!(t.determinant(), 1.0);
        // Forward stays forward, sins' up (Y) is FRD's -z, sins' right (Z) is FRD's y.
        assert_eq!(t * Vector3::x(), Vector3::x());
        assert_eq!(t * Vector3::y(), -Vector3::z());
        assert_eq!(t * Vector3::z(), Vector3::y());
    }

    #[test]
    fn ned_level_rotation_of_a_north_and_an_east_error() {
        let frame = LaunchSite::from_degrees(45.0, 0.0, 0.0, 0.0).unwrap().frame();
        let nominal = NavState { r_m: Vector3::zeros(), v_m_s: Vector3::zeros(), a: Matrix3::identity() };
        let k = LocalLevel::new(&frame, 0.0, &nominal).level_rotation();
        let b = 45.0 * DEG;
        let (r_n, r_e) = (meridian_radius_m(b), prime_vertical_radius_m(b));
        let north = k * Vector3::new(1.0, 0.0, 0.0);
        let east = k * Vector3::new(0.0, 1.0, 0.0);
        assert!((north - Vector3::new(0.0, -1.0 / r_n, 0.0)).amax() < 1e-12 / r_n);
        assert!((east - Vector3::new(1.0 / r_e, 0.0, -b.tan() / r_e)).amax() < 1e-12 / r_e);
        assert_eq!(k * Vector3::new(0.0, 0.0, 1.0), Vector3::zeros());
    }

    #[test]
    fn ned_spans_of_flagged_rows() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let flagged = [false, true, true, false, true, true];
        assert_eq!(spans(&t, |i| flagged[i]), vec![(1.0, 2.0), (4.0, 5.0)]);
        assert_eq!(spans(&t, |_| false), vec![]);
        assert_eq!(spans(&t, |i| i == 3), vec![(3.0, 3.0)]);
    }

    #[test]
    fn ned_at_a_pole_the_velocity_and_heading_errors_are_refused() {
        let frame = LaunchSite::from_degrees(90.0, 0.0, 0.0, 0.0).unwrap().frame();
        let nominal = NavState { r_m: Vector3::zeros(), v_m_s: Vector3::zeros(), a: Matrix3::identity() };
        let map = ned_map(&frame, 0.0, &nominal);
        for row in 0..NED_ERROR_COUNT {
            let finite = map.row(row).iter().all(|v| v.is_finite());
            assert_eq!(finite, ![3, 4, 8].contains(&row), "row {row}");
        }
        let ned = NedErrors::new(&[0.0], [(nominal, [0.0; COMPONENT_COUNT])], &frame);
        assert!(ned.warnings()[0].contains("at a pole at t = 0.0 s"), "{:?}", ned.warnings());
    }
}
