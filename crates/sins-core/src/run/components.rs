//! The 12 error components every result reports (`dR`, `dV`, the angle errors (9), `phi`) from the
//! error state `(dV, dR, dA)`, exactly ([`components_of`]) and to first order ([`component_rows`]).
use crate::model::ErrorState;
use crate::model::{angle_errors, small_rotation, AttitudeExtraction};
use crate::model::{nearest_rotation, skew, vee};
use crate::run::{state_index, Components, COMPONENT_COUNT, STATE_ROWS};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// The state `(dV, dR, dA)` of a 15-vector in the row order of [`SensitivityMatrix`](crate::run::SensitivityMatrix).
#[must_use]
pub fn error_state_from(x: &SVector<f64, STATE_ROWS>) -> ErrorState {
    ErrorState {
        dv_m_s: Vector3::new(x[0], x[1], x[2]),
        dr_m: Vector3::new(x[3], x[4], x[5]),
        da: Matrix3::new(x[6], x[7], x[8], x[9], x[10], x[11], x[12], x[13], x[14]),
    }
}

/// The reported components of an error state along nominal attitude `a`: `dR`, `dV`, the angle
/// errors of eq. (9) of `A + dA` (as `extraction` says) and `phi` with `skew(phi)` the
/// antisymmetric part of `dA A^T`.
#[must_use]
pub fn components_of(a: &Matrix3<f64>, e: &ErrorState, extraction: AttitudeExtraction) -> Components {
    let angles = angle_errors(a, &e.da, extraction);
    let phi = small_rotation(a, &e.da);
    [
        e.dr_m.x, e.dr_m.y, e.dr_m.z, e.dv_m_s.x, e.dv_m_s.y, e.dv_m_s.z, angles.x, angles.y, angles.z, phi.x, phi.y,
        phi.z,
    ]
}

/// The first-order map from the state `(dV, dR, dA)` (15 rows) to the 12 [`COMPONENTS`](crate::run::COMPONENTS) about a
/// reference error `da_ref` (the angle errors (9) are nonlinear in `dA`; `dR`, `dV` and `phi` are
/// linear). For [`AttitudeExtraction::Article`] the angles are linearised at `A + da_ref`; for
/// [`AttitudeExtraction::Projected`] at the rotation `P` nearest to it, with a perturbation
/// `delta` taken to `skew(vee(delta P^T)) P` (exact to first order where `A + da_ref` is a
/// rotation).
#[must_use]
pub fn component_rows(
    a: &Matrix3<f64>,
    da_ref: &Matrix3<f64>,
    extraction: AttitudeExtraction,
) -> SMatrix<f64, COMPONENT_COUNT, STATE_ROWS> {
    let mut rows = SMatrix::<f64, COMPONENT_COUNT, STATE_ROWS>::zeros();
    for i in 0..3 {
        rows[(i, state_index::DR + i)] = 1.0;
        rows[(3 + i, state_index::DV + i)] = 1.0;
    }
    let b = a + da_ref;
    let projected = match extraction {
        AttitudeExtraction::Article => None,
        AttitudeExtraction::Projected => Some(nearest_rotation(&b)),
    };
    let at = projected.unwrap_or(b);
    let angle_jacobian = angle_jacobian(&at);
    for r in 0..3 {
        for c in 0..3 {
            let mut e = Matrix3::zeros();
            e[(r, c)] = 1.0;
            let phi = small_rotation(a, &e);
            let delta = match projected {
                None => e,
                Some(p) => skew(&vee(&(e * p.transpose()))) * p,
            };
            let col = state_index::DA + 3 * r + c;
            for k in 0..3 {
                rows[(9 + k, col)] = phi[k];
                let mut d_angle = 0.0;
                for (m, weight) in angle_jacobian[k].iter().enumerate() {
                    d_angle += weight * delta[(m / 3, m % 3)];
                }
                rows[(6 + k, col)] = d_angle;
            }
        }
    }
    rows
}

/// `d[psi, theta, gamma]/dB` of eq. (2) inverted, at `B` (row-major, 9 entries per angle):
/// `psi = atan2(-b31, b11)`, `theta = asin(b21)`, `gamma = atan2(-b23, b22)`.
fn angle_jacobian(b: &Matrix3<f64>) -> [[f64; 9]; 3] {
    let mut jac = [[0.0; 9]; 3];
    let r_psi = b[(0, 0)].powi(2) + b[(2, 0)].powi(2);
    if r_psi > 0.0 {
        jac[0][0] = b[(2, 0)] / r_psi;
        jac[0][6] = -b[(0, 0)] / r_psi;
    }
    let c = 1.0 - b[(1, 0)].powi(2);
    if c > 0.0 {
        jac[1][3] = 1.0 / c.sqrt();
    }
    let r_gamma = b[(1, 1)].powi(2) + b[(1, 2)].powi(2);
    if r_gamma > 0.0 {
        jac[2][4] = b[(1, 2)] / r_gamma;
        jac[2][5] = -b[(1, 1)] / r_gamma;
    }
    jac
}
