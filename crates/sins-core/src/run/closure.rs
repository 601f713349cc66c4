//! Closure of a trajectory flight (docs/METHOD.md section 9): the navigation equations (7), driven
//! by the sensor truth derived from the trajectory and started from its initial state, must give
//! the trajectory back. A run integrates that nominal anyway (eq. (8) needs it), so the check costs
//! one evaluation of the fitted curves per step: the gap between the integrated nominal and the
//! fit, at every step, in position and in attitude.
//!
//! The gap is the RK4 error of the nominal on the run's grid plus, if the user gave a velocity,
//! its disagreement with the positions; it falls as `step^4`. Past [`CLOSURE_POSITION_LIMIT_M`] or
//! [`CLOSURE_ATTITUDE_LIMIT_RAD`] the run warns: the errors of eq. (8) are then computed along a
//! nominal that is not the user's flight.
use crate::error::short;
use crate::flight::Flight;
use crate::flight::Trajectory;
use crate::model::rotation_log;
use crate::units::DEG;
use nalgebra::{Matrix3, Vector3};
use std::sync::Arc;

/// Position gap above which a trajectory run warns, m: a hundredth of the smallest position errors
/// worth computing (the article's reach hundreds of metres).
pub const CLOSURE_POSITION_LIMIT_M: f64 = 0.1;
/// Attitude gap above which a trajectory run warns, rad (about 2 arcsec, a thirtieth of the
/// article's 1 arcmin non-orthogonality).
pub const CLOSURE_ATTITUDE_LIMIT_RAD: f64 = 1e-5;

/// The largest gaps between the integrated nominal and the trajectory over a run (every step).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Closure {
    /// Largest `|R_nav - R_trajectory|`, m.
    pub max_position_gap_m: f64,
    /// Its time, s.
    pub position_gap_t_s: f64,
    /// Largest rotation angle of `A_trajectory^T A_nav`, rad.
    pub max_attitude_gap_rad: f64,
    /// Its time, s.
    pub attitude_gap_t_s: f64,
}

impl Closure {
    /// The warnings of [`CLOSURE_POSITION_LIMIT_M`] and [`CLOSURE_ATTITUDE_LIMIT_RAD`].
    #[must_use]
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        if self.max_position_gap_m > CLOSURE_POSITION_LIMIT_M {
            out.push(format!(
                "the nominal integrated from the trajectory's derived inputs leaves it by {:.3e} m at t = {} s \
                 (more than {CLOSURE_POSITION_LIMIT_M} m): shorten step_s, sample the trajectory faster, or check \
                 its velocity columns",
                self.max_position_gap_m,
                short(self.position_gap_t_s)
            ));
        }
        if self.max_attitude_gap_rad > CLOSURE_ATTITUDE_LIMIT_RAD {
            out.push(format!(
                "the nominal integrated from the trajectory's derived inputs turns away from it by {:.3e} deg at \
                 t = {} s (more than {:.1e} deg): shorten step_s or sample the trajectory faster",
                self.max_attitude_gap_rad / DEG,
                short(self.attitude_gap_t_s),
                CLOSURE_ATTITUDE_LIMIT_RAD / DEG
            ));
        }
        out
    }
}

/// Follows a run's nominal along a trajectory flight; does nothing for other flights.
pub(crate) struct ClosureWatch {
    trajectory: Option<Arc<Trajectory>>,
    cursor: usize,
    closure: Closure,
}

impl ClosureWatch {
    pub(crate) fn new(flight: &Flight) -> Self {
        let trajectory = match flight {
            Flight::Trajectory(t) => Some(Arc::clone(&t.trajectory)),
            _ => None,
        };
        Self { trajectory, cursor: 0, closure: Closure::default() }
    }

    /// Compares the nominal `(r_m, a)` at `t_s` with the trajectory.
    #[inline]
    pub(crate) fn observe(&mut self, t_s: f64, r_m: &Vector3<f64>, a: &Matrix3<f64>) {
        if let Some(trajectory) = &self.trajectory {
            let p = trajectory.point(&mut self.cursor, t_s);
            let position_gap_m = (r_m - p.r_m).norm();
            if position_gap_m > self.closure.max_position_gap_m {
                self.closure.max_position_gap_m = position_gap_m;
                self.closure.position_gap_t_s = t_s;
            }
            let attitude_gap_rad = rotation_log(&(p.a.transpose() * a)).norm();
            if attitude_gap_rad > self.closure.max_attitude_gap_rad {
                self.closure.max_attitude_gap_rad = attitude_gap_rad;
                self.closure.attitude_gap_t_s = t_s;
            }
        }
    }

    /// The closure of a trajectory run (`None` for other flights).
    pub(crate) fn finish(self) -> Option<Closure> {
        self.trajectory.map(|_| self.closure)
    }
}
