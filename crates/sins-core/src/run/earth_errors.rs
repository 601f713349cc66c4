//! The errors read on the ground (docs/METHOD.md section 9, eqs. 9.8-9.9): the inertial `dR`,
//! `dV` of a run turned into the Earth-fixed launch frame, and into north, east and up at the
//! vehicle's geodetic position, for a run from a [`crate::flight`] site.
use crate::flight::{meridian_radius_m, prime_vertical_radius_m, Geodetic, LaunchFrame};
use crate::run::time_row;
use nalgebra::{SMatrix, Vector3};

/// The header of `errors_earth.csv`, SI units. A public contract, as [`crate::CSV_HEADER`].
pub const EARTH_CSV_HEADER: [&str; 10] = ["t", "dx", "dy", "dz", "dvx", "dvy", "dvz", "dnorth", "deast", "dup"];

/// The errors of a history in the Earth-fixed frame, at its output times.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct EarthErrors {
    /// Time, s (the history's).
    pub t_s: Vec<f64>,
    /// `dr_e = C(t) dR` in the Earth-fixed launch axes (X downrange, Y up, Z crossrange), m.
    pub dr_m: Vec<Vector3<f64>>,
    /// `dv_e = C(t) (dV - omega_E x dR)`, the error of the velocity relative to the Earth, m/s.
    pub dv_m_s: Vec<Vector3<f64>>,
    /// `dr_e` resolved in north, east, up at the nominal vehicle's geodetic position, m.
    pub dneu_m: Vec<Vector3<f64>>,
    /// The nominal vehicle's geodetic position.
    pub position: Vec<Geodetic>,
}

/// The final errors on the ground, for `summary.json`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthFinal {
    /// Earth-fixed launch-frame errors at the end: along X, m.
    pub downrange_m: f64,
    /// Along Z, m.
    pub crossrange_m: f64,
    /// Along Y (the site's up), m.
    pub up_m: f64,
    /// North, east and up at the vehicle, m.
    pub north_m: f64,
    /// See `north_m`.
    pub east_m: f64,
    /// See `north_m`; also the height error.
    pub local_up_m: f64,
    /// `dnorth / (M + h)`, rad.
    pub latitude_error_rad: f64,
    /// `deast / ((N + h) cos B)`, rad; `None` within 1e-9 rad of a pole, where longitude is
    /// undefined.
    pub longitude_error_rad: Option<f64>,
    /// `dup`, m.
    pub height_error_m: f64,
    /// The nominal vehicle at the end.
    pub position: Geodetic,
}

/// The number of Earth-fixed error columns, those of [`EARTH_CSV_HEADER`] after `t`.
pub const EARTH_COLUMNS: usize = 9;

/// The Earth-fixed errors at one time as a linear map of the inertial `(dR, dV)` (eq. 9.8-9.9):
/// rows `dx, dy, dz` = `C`, `dvx, dvy, dvz` = `C (. - skew(omega_E))`, `dnorth, deast, dup` =
/// the local level's axes (ECEF) times `launch_to_ecef C`. The errors of a run are this map of its
/// `dR`, `dV`, so a covariance of `(dR, dV)` maps to theirs as `E P E^T`, exactly.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EarthMap {
    /// The map from `(dR, dV)` (m, m/s, inertial axes) to the nine columns.
    pub matrix: SMatrix<f64, EARTH_COLUMNS, 6>,
    /// The nominal vehicle's geodetic position (where north, east and up are taken).
    pub position: Geodetic,
}

impl EarthMap {
    /// The map `elapsed_s` after the frame was frozen, for a vehicle at `r_m` (inertial).
    #[must_use]
    pub fn new(frame: &LaunchFrame, elapsed_s: f64, r_m: &Vector3<f64>) -> Self {
        let c = frame.to_earth_fixed(elapsed_s);
        // The vehicle in ECEF: its Earth-fixed launch-frame position from the site.
        let r_e = c * (r_m - frame.earth_center_m) + frame.earth_center_m;
        let position = Geodetic::from_ecef(&(frame.site_ecef_m + frame.launch_to_ecef * r_e));
        let to_local = frame.launch_to_ecef * c;
        let mut matrix = SMatrix::<f64, EARTH_COLUMNS, 6>::zeros();
        matrix.fixed_view_mut::<3, 3>(0, 0).copy_from(&c);
        matrix.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-c * crate::model::skew(&frame.earth_rate_rad_s)));
        matrix.fixed_view_mut::<3, 3>(3, 3).copy_from(&c);
        for (k, axis) in position.north_east_up().iter().enumerate() {
            matrix.fixed_view_mut::<1, 3>(6 + k, 0).copy_from(&(axis.transpose() * to_local));
        }
        Self { matrix, position }
    }

    /// The nine columns for the errors `dr_m`, `dv_m_s`.
    #[must_use]
    pub fn apply(&self, dr_m: &Vector3<f64>, dv_m_s: &Vector3<f64>) -> SMatrix<f64, EARTH_COLUMNS, 1> {
        self.matrix.fixed_columns::<3>(0) * dr_m + self.matrix.fixed_columns::<3>(3) * dv_m_s
    }
}

impl EarthErrors {
    /// The errors `dr_m`, `dv_m_s` (inertial axes) of a vehicle at `r_m` at the times `t_s` in the
    /// Earth-fixed frame of `frame`, frozen at the first time.
    #[must_use]
    pub fn new(
        t_s: &[f64],
        r_m: &[Vector3<f64>],
        dr_m: &[Vector3<f64>],
        dv_m_s: &[Vector3<f64>],
        frame: &LaunchFrame,
    ) -> Self {
        let t0 = t_s.first().copied().unwrap_or(0.0);
        let n = t_s.len();
        let mut out = Self {
            t_s: t_s.to_vec(),
            dr_m: Vec::with_capacity(n),
            dv_m_s: Vec::with_capacity(n),
            dneu_m: Vec::with_capacity(n),
            position: Vec::with_capacity(n),
        };
        for i in 0..n {
            let map = EarthMap::new(frame, t_s[i] - t0, &r_m[i]);
            let e = map.apply(&dr_m[i], &dv_m_s[i]);
            out.dr_m.push(e.fixed_rows::<3>(0).into());
            out.dv_m_s.push(e.fixed_rows::<3>(3).into());
            out.dneu_m.push(e.fixed_rows::<3>(6).into());
            out.position.push(map.position);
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

    /// Row `i` in the order of [`EARTH_CSV_HEADER`].
    #[must_use]
    pub fn row(&self, i: usize) -> [f64; 10] {
        time_row(self.t_s[i], &[&self.dr_m, &self.dv_m_s, &self.dneu_m], i)
    }

    /// The errors at the last output time, with the latitude and longitude errors to first order
    /// (`dnorth` over the meridian radius, `deast` over the parallel's), `None` without rows.
    #[must_use]
    pub fn final_errors(&self) -> Option<EarthFinal> {
        let (dr, dneu, position) = (self.dr_m.last()?, self.dneu_m.last()?, *self.position.last()?);
        let b = position.latitude_rad;
        let parallel_m = (prime_vertical_radius_m(b) + position.height_m) * b.cos();
        Some(EarthFinal {
            downrange_m: dr.x,
            crossrange_m: dr.z,
            up_m: dr.y,
            north_m: dneu.x,
            east_m: dneu.y,
            local_up_m: dneu.z,
            latitude_error_rad: dneu.x / (meridian_radius_m(b) + position.height_m),
            longitude_error_rad: (b.cos() > 1e-9).then(|| dneu.y / parallel_m),
            height_error_m: dneu.z,
            position,
        })
    }
}
