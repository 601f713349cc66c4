//! What a fix measures, linearised: `z = H x + v`, `v ~ N(0, R)` (docs/METHOD.md section 10),
//! in inertial axes, for the aiding sensor at the lever arm `l` (body axes) from the IMU:
//! - position: `d(R + A l) = dR - skew(A l) phi`;
//! - velocity relative to the Earth of the point `R + A l` moving at `V + A (omega x l)`:
//!   `dV - skew(omega_E) dR + (skew(omega_E) skew(A l) - skew(A (omega x l))) phi`; zero velocity alike;
//! - altitude: `u^T (dR - skew(A l) phi)`, `u` the ellipsoid's normal at the vehicle (the radial
//!   unit without a site);
//! - attitude (a star tracker's small rotation in body axes): `A^T phi`.
//!
//! A sigma given in north/east/up (a position or velocity with a site) is turned into inertial
//! axes at the vehicle: `R = M diag(sigma^2) M^T`, `M`'s columns the local north, east, up.
use crate::analysis::{Aiding, AidingKind};
use crate::flight::LaunchFrame;
use crate::model::skew;
use crate::run::EarthMap;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// Where a fix is taken: the nominal there and the Earth.
pub(crate) struct FixPoint<'a> {
    /// The nominal attitude (body to inertial).
    pub a: &'a Matrix3<f64>,
    /// The nominal position, m.
    pub r_m: &'a Vector3<f64>,
    /// The body rate, rad/s.
    pub rate_rad_s: &'a Vector3<f64>,
    /// Since the frame was frozen, s.
    pub elapsed_s: f64,
    /// The site, if any.
    pub frame: Option<&'a LaunchFrame>,
    /// The Earth's centre (the radial direction without a site), m.
    pub earth_center_m: &'a Vector3<f64>,
}

/// One fix's `H` (rows x states), its axes `M` (columns: the directions of the sigma's rows) and
/// sigmas, so that `R = M diag(sigma^2) M^T`.
#[derive(Debug, Clone)]
pub(crate) struct Measurement {
    pub h: DMatrix<f64>,
    pub axes: DMatrix<f64>,
    pub sigma: Vec<f64>,
}

impl Measurement {
    /// `R`.
    pub(crate) fn r(&self) -> DMatrix<f64> {
        let m = self.axes.nrows();
        let mut r = DMatrix::zeros(m, m);
        for (k, s) in self.sigma.iter().enumerate() {
            let c = self.axes.column(k);
            r.ger(s * s, &c, &c, 1.0);
        }
        r
    }
}

/// The local north, east, up at the vehicle in inertial axes (columns).
fn local_axes(frame: &LaunchFrame, elapsed_s: f64, r_m: &Vector3<f64>) -> Matrix3<f64> {
    let map = EarthMap::new(frame, elapsed_s, r_m);
    let mut m = Matrix3::zeros();
    for k in 0..3 {
        m.set_column(k, &map.matrix.fixed_view::<1, 3>(6 + k, 0).transpose());
    }
    m
}

/// The fix of `aiding` at `at` with lever arm `lever_arm_m`, over `d` states.
pub(crate) fn measurement(aiding: &Aiding, lever_arm_m: &Vector3<f64>, at: &FixPoint<'_>, d: usize) -> Measurement {
    let (phi, dv, dr) = (0, 3, 6);
    let arm = at.a * lever_arm_m;
    let rows = aiding.kind.dimension();
    let mut h = DMatrix::zeros(rows, d);
    let mut set = |col: usize, block: &Matrix3<f64>| h.view_mut((0, col), (3, 3)).copy_from(block);
    let local = at.frame.map(|f| local_axes(f, at.elapsed_s, at.r_m));
    let mut axes = Matrix3::identity();
    match aiding.kind {
        AidingKind::Position => {
            set(dr, &Matrix3::identity());
            set(phi, &-skew(&arm));
            axes = local.unwrap_or(axes);
        }
        AidingKind::Velocity | AidingKind::ZeroVelocity => {
            let earth = at.frame.map_or_else(Vector3::zeros, |f| f.earth_rate_rad_s);
            set(dv, &Matrix3::identity());
            set(dr, &-skew(&earth));
            set(phi, &(skew(&earth) * skew(&arm) - skew(&(at.a * at.rate_rad_s.cross(lever_arm_m)))));
            axes = local.unwrap_or(axes);
        }
        AidingKind::Attitude => set(phi, &at.a.transpose()),
        AidingKind::Altitude => {
            let up = local.map_or_else(|| (at.r_m - at.earth_center_m).normalize(), |m| m.column(2).into_owned());
            let on_phi = -(up.transpose() * skew(&arm));
            for k in 0..3 {
                h[(0, dr + k)] = up[k];
                h[(0, phi + k)] = on_phi[k];
            }
            return Measurement { h, axes: DMatrix::identity(1, 1), sigma: aiding.sigma_si.clone() };
        }
    }
    Measurement { h, axes: DMatrix::from_iterator(3, 3, axes.iter().copied()), sigma: aiding.sigma_si.clone() }
}
