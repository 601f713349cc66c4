//! Sensitivities of the error model (8) to its 39 linear parameters, integrated once along the
//! nominal flight by the same RK4 on the same grid as [`Problem::run_linear`].
//!
//! # Why this is exact
//! Along a fixed nominal `(A(t), W(t), omega(t), R(t))`, eq. (8)
//! ```text
//! d(dV)/dt = A dW + dA W + G(rho) dR,    dW     = b_a + M_a W
//! d(dR)/dt = dV
//! d(dA)/dt = A dOmega + dA Omega,        dOmega = skew(b_g + M_g omega)
//! ```
//! is linear in its state `(dV, dR, dA)` and in its driving terms, which are linear in
//! `b_a`, the entries of `M_a`, `b_g`, the entries of `M_g`, and the initial errors `dR0`, `dV0`,
//! `dA0`. A classic RK4 step of a linear system with the same coefficients is itself a linear map,
//! so the sensitivity matrix `S(t) = d(dV, dR, dA)/dp` integrated by the same RK4 gives every
//! linear-model run as `S(t) p` to rounding (not merely to truncation error): the tests compare it
//! with [`Problem::run_linear`] to 1e-9 relative and find ~1e-13.
//!
//! # Layout of the integration (no heap allocation per step)
//! The 18 columns of `b_a`, `M_a`, `dR0`, `dV0` never move the attitude (`dA = 0` identically in
//! exact and in floating-point arithmetic), so only their `dV`, `dR` are integrated (a 6x18 block);
//! the 21 columns of `b_g`, `M_g`, `dA0` carry all 15 rows (a 6x21 block and the 21 `dA` stacked
//! into one 63x3 matrix, so that `dA Omega` and `dA W` are one product each). The nominal
//! [`NavState`] is integrated alongside, so that the gravity gradient is the one `run_linear` uses.
use crate::error::{finite, short, Result, SinsError};
use crate::model::angles_from_dcm;
use crate::model::BodyInputs;
use crate::model::ErrorState;
use crate::model::Gravity;
use crate::model::OdeState;
use crate::model::{angle_errors, small_rotation, AttitudeExtraction};
use crate::model::{derivative_with_gravity, NavState};
use crate::run::{
    component_rows, components_of, error_state_from, state_index, ArticleParameters, Components, LinearParameters,
    ParameterMap, ARTICLE_PARAMETERS, COMPONENT_COUNT, LINEAR_PARAMETERS, STATE_ROWS,
};
use crate::run::{integrate, Problem};
use crate::run::{ErrorHistory, Sample};
use nalgebra::{Matrix3, SMatrix, Vector3};

/// The sensitivity matrix `S = d(dV, dR, dA)/dp` at one time.
pub type SensitivityMatrix = SMatrix<f64, STATE_ROWS, LINEAR_PARAMETERS>;

/// `x += h k`, element by element.
#[inline]
fn axpy(x: &mut [f64], h: f64, k: &[f64]) {
    for (x, k) in x.iter_mut().zip(k) {
        *x += h * k;
    }
}

/// The integrated state: the nominal and the sensitivity columns, all fixed-size.
#[derive(Debug, Clone, Copy)]
struct Columns {
    nominal: NavState,
    /// `dV` (rows 0..3) and `dR` (rows 3..6) of the 18 columns that never move the attitude:
    /// `b_a` (0..3), `M_a` (3..12), `dR0` (12..15), `dV0` (15..18).
    translational: SMatrix<f64, 6, 18>,
    /// `dV`, `dR` of the 21 columns `b_g` (0..3), `M_g` (3..12), `dA0` (12..21).
    rotational: SMatrix<f64, 6, 21>,
    /// `dA` of those 21 columns, stacked: rows `3k..3k+3` are `dA` of column k.
    rotational_da: SMatrix<f64, 63, 3>,
}

impl OdeState for Columns {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        let mut out = *self;
        out.nominal = self.nominal.add_scaled(&k.nominal, h);
        axpy(out.translational.as_mut_slice(), h, k.translational.as_slice());
        axpy(out.rotational.as_mut_slice(), h, k.rotational.as_slice());
        axpy(out.rotational_da.as_mut_slice(), h, k.rotational_da.as_slice());
        out
    }
}

impl Columns {
    fn initial(nominal: NavState) -> Self {
        let mut translational = SMatrix::<f64, 6, 18>::zeros();
        for i in 0..3 {
            translational[(3 + i, 12 + i)] = 1.0; // dR0
            translational[(i, 15 + i)] = 1.0; // dV0
        }
        let mut rotational_da = SMatrix::<f64, 63, 3>::zeros();
        for m in 0..9 {
            rotational_da[(3 * (12 + m) + m / 3, m % 3)] = 1.0; // dA0, row-major entry m
        }
        Self { nominal, translational, rotational: SMatrix::zeros(), rotational_da }
    }

    fn is_finite(&self) -> bool {
        self.nominal.is_finite()
            && (self.translational.sum() + self.rotational.sum() + self.rotational_da.sum()).is_finite()
    }

    /// Eq. (8) for every column, with the nominal (7) alongside. Written as plain loops over the
    /// column-major storage, which the compiler vectorises.
    #[inline]
    #[allow(clippy::many_single_char_names)]
    fn derivative(&self, inputs: &BodyInputs, gravity: &Gravity) -> Self {
        let (g, gradient) = gravity.acceleration_and_gradient(&self.nominal.r_m);
        let nominal = derivative_with_gravity(&self.nominal, inputs, &g);
        let (a, w, omega) = (&self.nominal.a, &inputs.accel_m_s2, &inputs.rate_rad_s);

        // Columns without attitude error: d(dV)/dt = A dW + G dR, d(dR)/dt = dV.
        let mut translational = SMatrix::<f64, 6, 18>::zeros();
        for k in 0..18 {
            let x = self.translational.fixed_view::<6, 1>(0, k);
            let dr = Vector3::new(x[3], x[4], x[5]);
            let g_dr = gradient * dr;
            let out = translational.as_mut_slice();
            out[6 * k..6 * k + 3].copy_from_slice(g_dr.as_slice());
            out[6 * k + 3..6 * k + 6].copy_from_slice(&self.translational.as_slice()[6 * k..6 * k + 3]);
        }
        for i in 0..3 {
            let a_i = a.column(i);
            // b_a,i: dW = e_i; M_a[i][j]: dW = e_i W_j.
            for r in 0..3 {
                translational[(r, i)] += a_i[r];
                for j in 0..3 {
                    translational[(r, 3 + 3 * i + j)] += a_i[r] * w[j];
                }
            }
        }

        // Columns with attitude error: d(dA)/dt = A dOmega + dA Omega, d(dV)/dt = dA W + G dR.
        // The 21 `dA` are stacked in `D` (63x3, column-major): column j of `D skew(omega)` is
        // `D (omega x e_j)`, and `D W` stacks the 21 `dA W`.
        let d = self.rotational_da.as_slice();
        let (d0, rest) = d.split_at(63);
        let (d1, d2) = rest.split_at(63);
        let mut rotational_da = SMatrix::<f64, 63, 3>::zeros();
        let mut da_w = [0.0; 63];
        {
            let out = rotational_da.as_mut_slice();
            let (o0, rest) = out.split_at_mut(63);
            let (o1, o2) = rest.split_at_mut(63);
            for i in 0..63 {
                let (x0, x1, x2) = (d0[i], d1[i], d2[i]);
                o0[i] = x1 * omega.z - x2 * omega.y;
                o1[i] = x2 * omega.x - x0 * omega.z;
                o2[i] = x0 * omega.y - x1 * omega.x;
                da_w[i] = x0 * w.x + x1 * w.y + x2 * w.z;
            }
        }
        let (a0, a1, a2) = (a.column(0).into_owned(), a.column(1).into_owned(), a.column(2).into_owned());
        let zero = Vector3::zeros();
        // A skew(e_i), column j = A (e_i x e_j).
        let a_skew = [
            Matrix3::from_columns(&[zero, a2, -a1]),
            Matrix3::from_columns(&[-a2, zero, a0]),
            Matrix3::from_columns(&[a1, -a0, zero]),
        ];
        for (i, f) in a_skew.iter().enumerate() {
            // b_g,i: dOmega = skew(e_i); M_g[i][j]: dOmega = skew(e_i) omega_j.
            for c in 0..3 {
                for r in 0..3 {
                    let v = f[(r, c)];
                    rotational_da[(3 * i + r, c)] += v;
                    for j in 0..3 {
                        rotational_da[(3 * (3 + 3 * i + j) + r, c)] += v * omega[j];
                    }
                }
            }
        }
        let mut rotational = SMatrix::<f64, 6, 21>::zeros();
        for k in 0..21 {
            let x = &self.rotational.as_slice()[6 * k..6 * k + 6];
            let g_dr = gradient * Vector3::new(x[3], x[4], x[5]);
            let out = &mut rotational.as_mut_slice()[6 * k..6 * k + 6];
            for r in 0..3 {
                out[r] = g_dr[r] + da_w[3 * k + r];
                out[3 + r] = x[r];
            }
        }
        Self { nominal, translational, rotational, rotational_da }
    }

    /// `S` in the documented row and column order.
    fn matrix(&self) -> SensitivityMatrix {
        const TRANSLATIONAL: [usize; 18] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 24, 25, 26, 27, 28, 29];
        const ROTATIONAL: [usize; 21] =
            [12, 13, 14, 15, 16, 17, 18, 19, 20, 21, 22, 23, 30, 31, 32, 33, 34, 35, 36, 37, 38];
        let mut s = SensitivityMatrix::zeros();
        for (k, &col) in TRANSLATIONAL.iter().enumerate() {
            s.fixed_view_mut::<6, 1>(0, col).copy_from(&self.translational.column(k));
        }
        for (k, &col) in ROTATIONAL.iter().enumerate() {
            s.fixed_view_mut::<6, 1>(0, col).copy_from(&self.rotational.column(k));
            for r in 0..3 {
                for c in 0..3 {
                    s[(state_index::DA + 3 * r + c, col)] = self.rotational_da[(3 * k + r, c)];
                }
            }
        }
        s
    }
}

/// At most this many bytes of sensitivity matrices are kept (one 15x39 matrix per output row).
pub const MAX_SENSITIVITY_BYTES: usize = 1 << 31;

/// The sensitivities of a problem at every output time, with the nominal there.
#[derive(Debug, Clone)]
pub struct Sensitivity {
    /// Output times, s (those of [`Problem::run_linear`]).
    pub t_s: Vec<f64>,
    /// The nominal state at each output time.
    pub nominal: Vec<NavState>,
    /// The nominal body inputs at each output time.
    pub inputs: Vec<BodyInputs>,
    /// `S(t)` at each output time.
    pub matrices: Vec<SensitivityMatrix>,
    /// How angle errors (9) are taken from `A + dA`.
    pub attitude_extraction: AttitudeExtraction,
    /// The map from article parameters to `p` for this nominal.
    pub map: ParameterMap,
}

impl Sensitivity {
    /// Integrates `S(t)` along the problem's nominal: one RK4 pass with the grid, gravity and
    /// flight of [`Problem::run_linear`]; the problem's own error values play no part.
    pub fn compute(problem: &Problem) -> Result<Self> {
        let grid = problem.validate()?;
        let rows = grid.output_rows();
        let bytes = rows.saturating_mul(std::mem::size_of::<SensitivityMatrix>());
        if bytes > MAX_SENSITIVITY_BYTES {
            return Err(SinsError::CountOutOfRange {
                field: "output_every".into(),
                value: problem.output_every,
                reason: format!(
                    "{rows} output rows of 15x39 sensitivities need {bytes} bytes (at most {MAX_SENSITIVITY_BYTES}); raise output_every"
                ),
            });
        }
        let gravity = problem.gravity;
        let mut out = Self {
            t_s: Vec::with_capacity(rows),
            nominal: Vec::with_capacity(rows),
            inputs: Vec::with_capacity(rows),
            matrices: Vec::with_capacity(rows),
            attitude_extraction: problem.attitude_extraction,
            map: ParameterMap::new(problem),
        };
        integrate(
            &grid,
            &problem.flight,
            Columns::initial(problem.initial_state()),
            |inputs| *inputs,
            |x, inputs| x.derivative(inputs, &gravity),
            Columns::is_finite,
            problem.cancel.as_deref(),
            |t_s, x, inputs, output| {
                gravity.check_distance("the nominal position", t_s, &x.nominal.r_m)?;
                if output {
                    out.t_s.push(t_s);
                    out.nominal.push(x.nominal);
                    out.inputs.push(*inputs);
                    out.matrices.push(x.matrix());
                }
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// [`Self::compute`] at every RK4 step, whatever the problem's `output_every`: for maxima over
    /// the whole flight (requirements `at = "max"`), which thinned output rows would understate.
    pub fn compute_every_step(problem: &Problem) -> Result<Self> {
        if problem.output_every == 1 {
            return Self::compute(problem);
        }
        let mut dense = problem.clone();
        dense.output_every = 1;
        Self::compute(&dense).map_err(|e| every_step_error(e, problem.step_s, "the sensitivities"))
    }

    /// Number of output times.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when there are no output times (never, for a computed one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The index of the last output time.
    #[must_use]
    pub fn last(&self) -> usize {
        self.len().saturating_sub(1)
    }

    /// The output row nearest to `at_s` (`None`: the last); an error for a time outside the run.
    pub fn row_at(&self, at_s: Option<f64>) -> Result<usize> {
        if self.is_empty() {
            return Err(SinsError::Invalid { field: "sensitivity".into(), reason: "has no output rows".into() });
        }
        let Some(at_s) = at_s else { return Ok(self.last()) };
        let at_s = finite(|| "at_s".into(), at_s)?;
        let (first, last) = (self.t_s[0], self.t_s[self.last()]);
        let tolerance = 1e-9 * (last - first).abs().max(1.0);
        if at_s < first - tolerance || at_s > last + tolerance {
            return Err(SinsError::OutOfRange {
                field: "at_s".into(),
                value: at_s,
                reason: format!("outside the run, {} s to {} s", short(first), short(last)),
            });
        }
        let i = self.t_s.partition_point(|&t| t < at_s);
        Ok(match i {
            0 => 0,
            i if i >= self.len() => self.last(),
            i if (self.t_s[i] - at_s) < (at_s - self.t_s[i - 1]) => i,
            i => i - 1,
        })
    }

    /// `(dV, dR, dA) = S p` at output row `row`.
    #[must_use]
    pub fn error_state(&self, row: usize, p: &LinearParameters) -> ErrorState {
        error_state_from(&(self.matrices[row] * p))
    }

    /// The 12 components of `S p` at output row `row`, the angles by eq. (9) of `A + dA`.
    #[must_use]
    pub fn components(&self, row: usize, p: &LinearParameters) -> Components {
        components_of(&self.nominal[row].a, &self.error_state(row, p), self.attitude_extraction)
    }

    /// The whole linear-model history of `p`: what [`Problem::run_linear`] returns for the same
    /// errors, from `S p` (angles by (9), `phi`, and the nominal). Its maxima are over these rows
    /// (every step for [`Self::compute_every_step`]); it carries no warnings.
    #[must_use]
    pub fn history(&self, p: &LinearParameters) -> ErrorHistory {
        let mut h = ErrorHistory::with_capacity(self.len());
        for row in 0..self.len() {
            let e = self.error_state(row, p);
            let n = &self.nominal[row];
            let sample = Sample {
                t_s: self.t_s[row],
                dr_m: e.dr_m,
                dv_m_s: e.dv_m_s,
                dangles_rad: angle_errors(&n.a, &e.da, self.attitude_extraction),
                phi_rad: small_rotation(&n.a, &e.da),
                r_m: n.r_m,
                v_m_s: n.v_m_s,
                angles_rad: angles_from_dcm(&n.a),
                accel_m_s2: self.inputs[row].accel_m_s2,
                rate_rad_s: self.inputs[row].rate_rad_s,
            };
            h.observe(&sample);
            h.push(&sample);
        }
        h
    }

    /// The history of the article's parameters `x`, mapped exactly.
    #[must_use]
    pub fn history_of(&self, x: &ArticleParameters) -> ErrorHistory {
        self.history(&self.map.exact(x))
    }

    /// The first-order map from article parameters to the 12 components at `row`, linearised at
    /// `x` (`component_rows * S * jacobian`), per SI unit of each parameter.
    #[must_use]
    pub fn component_jacobian(
        &self,
        row: usize,
        x: &ArticleParameters,
    ) -> SMatrix<f64, COMPONENT_COUNT, ARTICLE_PARAMETERS> {
        let da = self.error_state(row, &self.map.exact(x)).da;
        component_rows(&self.nominal[row].a, &da, self.attitude_extraction) * self.matrices[row] * self.map.jacobian(x)
    }
}

/// The error of a computation at every RK4 step that is too large (a count of `output_every`,
/// raised for the dense copy): raising `output_every` cannot help there, so it names `step_s` and
/// says what does.
pub(crate) fn every_step_error(e: SinsError, step_s: f64, what: &str) -> SinsError {
    match e {
        SinsError::CountOutOfRange { field, reason, .. } if field == "output_every" => SinsError::OutOfRange {
            field: "step_s".into(),
            value: step_s,
            reason: format!(
                "a maximum over every step needs {what} at every step: {}; lengthen step_s or shorten \
                 duration_s (output_every does not thin them), or ask for the end or a time instead of the maximum",
                reason.trim_end_matches("; raise output_every")
            ),
        },
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::dcm_from_angles;
    use crate::run::AttitudeParametrization;

    #[test]
    fn jacobian_matches_central_differences_of_the_exact_map() {
        let map = ParameterMap {
            a0: dcm_from_angles(&Vector3::new(0.3, 1.1, -0.5)),
            angles0_rad: Vector3::new(0.3, 1.1, -0.5),
        };
        for attitude in [AttitudeParametrization::Angles, AttitudeParametrization::Rotation] {
            let mut x = ArticleParameters { values: [0.0; ARTICLE_PARAMETERS], attitude };
            for (j, v) in x.values.iter_mut().enumerate() {
                #[allow(clippy::cast_precision_loss)]
                let s = ((j * 7919) % 13) as f64 / 13.0 - 0.4;
                *v = 0.05 * s;
            }
            let jac = map.jacobian(&x);
            for j in 0..ARTICLE_PARAMETERS {
                let h = 1e-6;
                let (mut up, mut down) = (x, x);
                up.values[j] += h;
                down.values[j] -= h;
                let column = (map.exact(&up) - map.exact(&down)) / (2.0 * h);
                assert!(
                    (column - jac.column(j)).norm() < 1e-8,
                    "{attitude:?} column {j}: {column} vs {}",
                    jac.column(j)
                );
            }
        }
    }

    #[test]
    fn component_rows_match_differences_of_eq9() {
        let a = dcm_from_angles(&Vector3::new(0.4, -0.7, 1.2));
        let da_ref = 0.01 * Matrix3::new(0.1, -0.3, 0.2, 0.5, 0.1, -0.2, -0.1, 0.4, 0.3);
        let rows = component_rows(&a, &da_ref, AttitudeExtraction::Article);
        for m in 0..9 {
            let h = 1e-7;
            let mut e = Matrix3::zeros();
            e[(m / 3, m % 3)] = h;
            let up = angle_errors(&a, &(da_ref + e), AttitudeExtraction::Article);
            let down = angle_errors(&a, &(da_ref - e), AttitudeExtraction::Article);
            for k in 0..3 {
                let fd = (up[k] - down[k]) / (2.0 * h);
                assert!(
                    (fd - rows[(6 + k, 6 + m)]).abs() < 1e-6,
                    "angle {k}, entry {m}: {fd} vs {}",
                    rows[(6 + k, 6 + m)]
                );
            }
        }
    }
}
