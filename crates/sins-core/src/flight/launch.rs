//! A launch site on the rotating Earth (docs/METHOD.md section 9, eqs. 9.4-9.8): the launch-centred
//! inertial frame set by the site's geodetic coordinates on the WGS84 ellipsoid and the launch
//! azimuth, the Earth's centre and rate in that frame, the state of a vehicle at rest on the pad,
//! and the Earth-fixed frame that the errors are read in (the run's `EarthErrors`).
//!
//! The frame: origin at the site, Y up along the ellipsoid's normal, X horizontal along the
//! azimuth (from north, clockwise), Z = X x Y; frozen at the run's first time, it is inertial.
use crate::error::{finite, Result, SinsError};
use crate::model::BodyInputs;
use crate::model::Gravity;
use crate::model::{EARTH_RATE_RAD_S, WGS84_A_M, WGS84_E2};
use crate::units::DEG;
use nalgebra::{Matrix3, Vector3};

/// Lowest and highest launch-site height accepted, m: a site is on or near the Earth's surface.
pub const SITE_HEIGHT_RANGE_M: (f64, f64) = (-1.0e5, 1.0e6);

/// Geodetic coordinates on the WGS84 ellipsoid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Latitude `B`, rad.
    pub latitude_rad: f64,
    /// Longitude `L`, rad.
    pub longitude_rad: f64,
    /// Height above the ellipsoid `h`, m.
    pub height_m: f64,
}

/// The prime-vertical radius of curvature `N(B) = a / sqrt(1 - e^2 sin^2 B)`, m.
#[must_use]
pub fn prime_vertical_radius_m(latitude_rad: f64) -> f64 {
    let s = latitude_rad.sin();
    WGS84_A_M / (1.0 - WGS84_E2 * s * s).sqrt()
}

/// The meridian radius of curvature `M(B) = a (1 - e^2) / (1 - e^2 sin^2 B)^(3/2)`, m.
#[must_use]
pub fn meridian_radius_m(latitude_rad: f64) -> f64 {
    let s = latitude_rad.sin();
    WGS84_A_M * (1.0 - WGS84_E2) / (1.0 - WGS84_E2 * s * s).powf(1.5)
}

impl Geodetic {
    /// Earth-centred, Earth-fixed (ECEF) position, m (9.4).
    #[must_use]
    pub fn to_ecef(&self) -> Vector3<f64> {
        let (sb, cb) = self.latitude_rad.sin_cos();
        let (sl, cl) = self.longitude_rad.sin_cos();
        let n = prime_vertical_radius_m(self.latitude_rad);
        Vector3::new(
            (n + self.height_m) * cb * cl,
            (n + self.height_m) * cb * sl,
            (n * (1.0 - WGS84_E2) + self.height_m) * sb,
        )
    }

    /// The geodetic coordinates of an ECEF position: the longitude from atan2, the latitude by the
    /// fixed point `B = atan2(z + e^2 N(B) sin B, p)` (`p` the distance from the axis; it gains about
    /// two digits per pass near the surface), the height `p cos B + z sin B - a sqrt(1 - e^2 sin^2 B)`,
    /// which holds at the poles as well as at the equator.
    #[must_use]
    pub fn from_ecef(r_m: &Vector3<f64>) -> Self {
        let p = r_m.x.hypot(r_m.y);
        let longitude_rad = r_m.y.atan2(r_m.x);
        let mut latitude_rad = r_m.z.atan2(p * (1.0 - WGS84_E2));
        for _ in 0..16 {
            let next = (r_m.z + WGS84_E2 * prime_vertical_radius_m(latitude_rad) * latitude_rad.sin()).atan2(p);
            let done = (next - latitude_rad).abs() <= 1e-15;
            latitude_rad = next;
            if done {
                break;
            }
        }
        let (sb, cb) = latitude_rad.sin_cos();
        let height_m = p * cb + r_m.z * sb - WGS84_A_M * (1.0 - WGS84_E2 * sb * sb).sqrt();
        Self { latitude_rad, longitude_rad, height_m }
    }

    /// The local level at this point: north, east and up unit vectors in ECEF axes (9.5).
    #[must_use]
    pub fn north_east_up(&self) -> [Vector3<f64>; 3] {
        let (sb, cb) = self.latitude_rad.sin_cos();
        let (sl, cl) = self.longitude_rad.sin_cos();
        [Vector3::new(-sb * cl, -sb * sl, cb), Vector3::new(-sl, cl, 0.0), Vector3::new(cb * cl, cb * sl, sb)]
    }
}

/// `[launch]`: where and in which direction the vehicle leaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchSite {
    /// The site on the ellipsoid.
    pub site: Geodetic,
    /// Launch azimuth `Az`, from north, clockwise, rad.
    pub azimuth_rad: f64,
}

impl LaunchSite {
    /// A checked site (degrees and metres as in the scenario file): latitude within +-90 deg, every
    /// value finite, the height within [`SITE_HEIGHT_RANGE_M`].
    pub fn from_degrees(latitude_deg: f64, longitude_deg: f64, height_m: f64, azimuth_deg: f64) -> Result<Self> {
        let latitude_deg = finite(|| "launch.latitude_deg".into(), latitude_deg)?;
        if latitude_deg.abs() > 90.0 {
            return Err(SinsError::OutOfRange {
                field: "launch.latitude_deg".into(),
                value: latitude_deg,
                reason: "a geodetic latitude lies within -90 ..= 90 deg".into(),
            });
        }
        let longitude_deg = finite(|| "launch.longitude_deg".into(), longitude_deg)?;
        let azimuth_deg = finite(|| "launch.azimuth_deg".into(), azimuth_deg)?;
        let height_m = finite(|| "launch.height_m".into(), height_m)?;
        let (lowest, highest) = SITE_HEIGHT_RANGE_M;
        if !(lowest..=highest).contains(&height_m) {
            return Err(SinsError::OutOfRange {
                field: "launch.height_m".into(),
                value: height_m,
                reason: format!(
                    "a launch site is near the Earth's surface ({lowest:.0} ..= {highest:.0} m above the ellipsoid)"
                ),
            });
        }
        Ok(Self {
            site: Geodetic { latitude_rad: latitude_deg * DEG, longitude_rad: longitude_deg * DEG, height_m },
            azimuth_rad: azimuth_deg * DEG,
        })
    }

    /// The launch-centred frame of this site.
    #[must_use]
    pub fn frame(&self) -> LaunchFrame {
        let [north, east, up] = self.site.north_east_up();
        let (sa, ca) = self.azimuth_rad.sin_cos();
        let x = ca * north + sa * east;
        let z = x.cross(&up);
        let launch_to_ecef = Matrix3::from_columns(&[x, up, z]);
        let site_ecef_m = self.site.to_ecef();
        LaunchFrame {
            site: *self,
            launch_to_ecef,
            site_ecef_m,
            earth_center_m: -(launch_to_ecef.transpose() * site_ecef_m),
            earth_rate_rad_s: launch_to_ecef.transpose() * Vector3::new(0.0, 0.0, EARTH_RATE_RAD_S),
        }
    }
}

/// The launch-centred inertial frame and the Earth in it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaunchFrame {
    /// The site it was built from.
    pub site: LaunchSite,
    /// Columns: the launch axes X (downrange), Y (up), Z in ECEF axes.
    pub launch_to_ecef: Matrix3<f64>,
    /// The site in ECEF, m.
    pub site_ecef_m: Vector3<f64>,
    /// The Earth's centre `c` in the launch frame, m (9.6).
    pub earth_center_m: Vector3<f64>,
    /// The Earth's rate `omega_E` in the launch frame,
    /// `Omega (cos B cos Az, sin B, -cos B sin Az)`, rad/s (9.6).
    pub earth_rate_rad_s: Vector3<f64>,
}

impl LaunchFrame {
    /// The Earth's spin axis in the launch frame (J2's polar axis).
    #[must_use]
    pub fn polar_axis(&self) -> Vector3<f64> {
        self.earth_rate_rad_s / EARTH_RATE_RAD_S
    }

    /// The inertial velocity of a point at `r_m` that moves with the Earth: `omega_E x (r - c)`,
    /// m/s (what `[initial] velocity_m_s`, relative to the Earth, is added to).
    #[must_use]
    pub fn earth_velocity_m_s(&self, r_m: &Vector3<f64>) -> Vector3<f64> {
        self.earth_rate_rad_s.cross(&(r_m - self.earth_center_m))
    }

    /// The sensor truth of a vehicle at rest on the pad at `r_m` with attitude `a` (9.7):
    /// `omega = A^T omega_E`, `W = A^T (omega_E x (omega_E x (r - c)) - g(r))`. Both stay constant
    /// while the vehicle turns with the Earth: the rotation about `omega_E` through `c` leaves
    /// `omega_E`, the centripetal term and gravity (point mass, or J2 about the same axis)
    /// unchanged in body axes.
    #[must_use]
    pub fn pad_inputs(&self, r_m: &Vector3<f64>, a: &Matrix3<f64>, gravity: &Gravity) -> BodyInputs {
        let w = &self.earth_rate_rad_s;
        let centripetal = w.cross(&w.cross(&(r_m - self.earth_center_m)));
        BodyInputs {
            accel_m_s2: a.transpose() * (centripetal - gravity.acceleration(r_m)),
            rate_rad_s: a.transpose() * w,
        }
    }

    /// `C(t)`: from the launch (inertial) axes to the Earth-fixed launch axes `t_s` after the frame
    /// was frozen, the rotation by `-|omega_E| t` about `omega_E` (9.8).
    #[must_use]
    pub fn to_earth_fixed(&self, t_s: f64) -> Matrix3<f64> {
        crate::model::rotation_exp(&(-t_s * self.earth_rate_rad_s))
    }
}
