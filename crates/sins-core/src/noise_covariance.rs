//! The covariance of the errors that the noise processes of [`crate::noise`] cause, propagated
//! along the run's nominal (docs/METHOD.md section 8).
//!
//! # The form
//! Errors caused by noise start at zero, so their attitude error is exactly of the form
//! `dA = skew(phi) A`, and (8) becomes, with `d_omega`, `dW` the noise on the body-axis sensors,
//! ```text
//! phi' = A d_omega                      (the frame is inertial: no cross term)
//! dV'  = A dW - skew(A W) phi + G dR
//! dR'  = dV
//! ```
//! The state is `x = (phi, dV, dR)` extended by the twelve bias states (a Gauss-Markov bias and a
//! random walk per axis and triad), `x' = F x + B n`, and its covariance obeys the Lyapunov
//! equation `P' = F P + P F^T + B Q B^T`. It is integrated by the classic RK4 jointly with the
//! nominal (so `A`, `W`, `G` are those of [`Problem::run_linear`]) on the run's grid, split steps
//! included ([`crate::problem`]'s loop), so it converges at fourth order in the step.
//!
//! # The structure used
//! The biases are independent of each other, so of the bias-bias block only the diagonal is
//! nonzero (`s^2` for a Gauss-Markov bias, `K^2 t` for a random walk, both integrated exactly by
//! RK4), and each bias couples to `x` through one cross-covariance column; a white source adds
//! `q c c^T` to one 3x3 block, `c` the column of `A` of its axis. The state is thus
//! `P_xx` (9x9), the 9x12 cross block and 12 variances, fixed-size, on the stack.
//!
//! # Mapping to the components
//! `dA = skew(phi) A` gives the `dA` rows; the components then follow by
//! [`crate::sensitivity::component_rows`] (the angle errors (9) linearised at the mean, as for the
//! random constants): `Sigma_c = C P C^T` with `C = R T`, `T` the map from `(phi, dV, dR)` to
//! `(dV, dR, dA)`.
use crate::attitude::skew;
use crate::error::{Result, SinsError};
use crate::flight::BodyInputs;
use crate::gravity::Gravity;
use crate::navigation::{derivative_with_gravity, NavState};
use crate::noise::{NoiseModel, SourceModel, Triad, BIAS_STATES, NOISE_SOURCES};
use crate::problem::{integrate, Problem};
use crate::rk4::OdeState;
use crate::sensitivity::{
    component_rows, state_index, ArticleParameters, Components, Sensitivity, COMPONENTS, COMPONENT_COUNT,
    MAX_SENSITIVITY_BYTES, STATE_ROWS,
};
use crate::statistics::{Covariance, Propagation, Uncertainty};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Number of rows of the noise-driven error state `(phi, dV, dR)`.
pub const NOISE_STATE: usize = 9;

/// The covariance of `(phi, dV, dR)` (rad, m/s, m) at one time.
pub type NoiseStateCovariance = SMatrix<f64, NOISE_STATE, NOISE_STATE>;

/// Offsets of the blocks of `(phi, dV, dR)`.
pub mod noise_index {
    /// `phi`, rad, inertial axes.
    pub const PHI: usize = 0;
    /// `dV`, m/s.
    pub const DV: usize = 3;
    /// `dR`, m.
    pub const DR: usize = 6;
}

/// What the propagation needs of each source, once.
#[derive(Debug, Clone, Copy)]
struct Drive {
    /// White-noise PSD per axis, gyro and accelerometer.
    white_gyro: Vector3<f64>,
    white_accel: Vector3<f64>,
    /// Per bias state: `(active, block row (PHI or DV), axis, 1/T, driving PSD)`.
    biases: [(bool, usize, usize, f64, f64); BIAS_STATES],
}

impl Drive {
    fn new(model: &NoiseModel) -> Self {
        let mut d = Drive {
            white_gyro: Vector3::zeros(),
            white_accel: Vector3::zeros(),
            biases: [(false, 0, 0, 0.0, 0.0); BIAS_STATES],
        };
        for s in model.sources() {
            let row = if s.triad == Triad::Gyro { noise_index::PHI } else { noise_index::DV };
            match s.bias_state {
                None if s.triad == Triad::Gyro => d.white_gyro[s.axis] = s.psd,
                None => d.white_accel[s.axis] = s.psd,
                Some(b) => d.biases[b] = (s.is_active(), row, s.axis, s.decay_per_s, s.psd),
            }
        }
        d
    }

    fn initial(model: &NoiseModel) -> CovarianceState {
        let mut bias = SVector::<f64, BIAS_STATES>::zeros();
        for s in model.sources().iter().filter(|s| s.is_active()) {
            if let Some(b) = s.bias_state {
                bias[b] = s.initial_variance;
            }
        }
        CovarianceState { p: NoiseStateCovariance::zeros(), cross: SMatrix::zeros(), bias }
    }
}

/// The integrated covariance: `P_xx`, the cross-covariance of `x` with each bias, the biases'
/// variances.
#[derive(Debug, Clone, Copy)]
struct CovarianceState {
    p: NoiseStateCovariance,
    cross: SMatrix<f64, NOISE_STATE, BIAS_STATES>,
    bias: SVector<f64, BIAS_STATES>,
}

impl OdeState for CovarianceState {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self { p: self.p + h * k.p, cross: self.cross + h * k.cross, bias: self.bias + h * k.bias }
    }
}

impl CovarianceState {
    fn is_finite(&self) -> bool {
        (self.p.sum() + self.cross.sum() + self.bias.sum()).is_finite()
    }

    /// `P' = F P + P F^T + B Q B^T` for the nominal attitude `a`, `skew(A W)` and the gravity
    /// gradient `g`, written block by block: `F` has only the rows
    /// `dV' = -skew(A W) phi + G dR (+ A e_i b)`, `dR' = dV`, `phi' = (A e_i b)`, `b' = -b/T`.
    #[inline]
    fn derivative(&self, a: &Matrix3<f64>, s: &Matrix3<f64>, g: &Matrix3<f64>, drive: &Drive) -> Self {
        let p = &self.p;
        // X = F_xx P_xx + F_xb P_bx; then P_xx' = X + X^T + W.
        let mut x = NoiseStateCovariance::zeros();
        let dv_rows = -s * p.fixed_rows::<3>(noise_index::PHI) + g * p.fixed_rows::<3>(noise_index::DR);
        x.fixed_rows_mut::<3>(noise_index::DV).copy_from(&dv_rows);
        x.fixed_rows_mut::<3>(noise_index::DR).copy_from(&p.fixed_rows::<3>(noise_index::DV));
        let mut cross = SMatrix::<f64, NOISE_STATE, BIAS_STATES>::zeros();
        let mut bias = SVector::<f64, BIAS_STATES>::zeros();
        for (b, &(active, row, axis, decay, psd)) in drive.biases.iter().enumerate() {
            if !active {
                continue;
            }
            let c = a.column(axis);
            let xb = self.cross.column(b);
            // F_xb P_bx: the bias enters its block row through A e_axis.
            for i in 0..3 {
                for j in 0..NOISE_STATE {
                    x[(row + i, j)] += c[i] * xb[j];
                }
            }
            // P_xb' = F_xx P_xb + F_xb P_bb + P_xb F_bb.
            let phi = xb.fixed_rows::<3>(noise_index::PHI);
            let dr = xb.fixed_rows::<3>(noise_index::DR);
            let mut out = cross.column_mut(b);
            out.fixed_rows_mut::<3>(noise_index::DV).copy_from(&(-s * phi + g * dr));
            out.fixed_rows_mut::<3>(noise_index::DR).copy_from(&xb.fixed_rows::<3>(noise_index::DV));
            for i in 0..3 {
                out[row + i] += c[i] * self.bias[b];
            }
            out -= decay * xb;
            bias[b] = psd - 2.0 * decay * self.bias[b];
        }
        let mut dp = x + x.transpose();
        // B Q B^T of the white sources: A diag(q) A^T on the phi and dV blocks.
        for (row, q) in [(noise_index::PHI, &drive.white_gyro), (noise_index::DV, &drive.white_accel)] {
            if *q != Vector3::zeros() {
                let w = a * Matrix3::from_diagonal(q) * a.transpose();
                let mut block = dp.fixed_view_mut::<3, 3>(row, row);
                block += w;
            }
        }
        Self { p: dp, cross, bias }
    }
}

/// The noise covariance of `(phi, dV, dR)` at the output times of a run (or at every step).
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseCovariance {
    /// Times, s (those of [`Sensitivity::compute`] for the same problem).
    pub t_s: Vec<f64>,
    /// The nominal attitude there (for the map to `dA`).
    pub nominal_a: Vec<Matrix3<f64>>,
    /// The covariance of `(phi, dV, dR)` there, rad, m/s, m ([`noise_index`]).
    pub p: Vec<NoiseStateCovariance>,
}

impl NoiseCovariance {
    /// Propagates the covariance of the noise along the problem's nominal, recorded at its output
    /// times (every step is integrated; see the module doc). The problem's own error values play
    /// no part.
    pub fn compute(problem: &Problem, noise: &NoiseModel) -> Result<Self> {
        noise.validate()?;
        let grid = problem.validate()?;
        let rows = grid.output_rows();
        let bytes = rows.saturating_mul(std::mem::size_of::<NoiseStateCovariance>() + 72);
        if bytes > MAX_SENSITIVITY_BYTES {
            return Err(SinsError::OutOfRange {
                field: "output_every".into(),
                value: problem.output_every as f64,
                reason: format!(
                    "{rows} output rows of noise covariances need {bytes} bytes (at most {MAX_SENSITIVITY_BYTES}); raise output_every"
                ),
            });
        }
        let drive = Drive::new(noise);
        let gravity: Gravity = problem.gravity;
        let mut out =
            Self { t_s: Vec::with_capacity(rows), nominal_a: Vec::with_capacity(rows), p: Vec::with_capacity(rows) };
        integrate(
            &grid,
            &problem.flight,
            (problem.initial_state(), Drive::initial(noise)),
            |inputs| *inputs,
            |(n, c): &(NavState, CovarianceState), inputs: &BodyInputs| {
                let (g, gradient) = gravity.acceleration_and_gradient(&n.r_m);
                let s = skew(&(n.a * inputs.accel_m_s2));
                (derivative_with_gravity(n, inputs, &g), c.derivative(&n.a, &s, &gradient, &drive))
            },
            |(n, c)| n.is_finite() && c.is_finite(),
            problem.cancel.as_deref(),
            |t_s, (n, c), _, output| {
                gravity.check_distance("the nominal position", t_s, &n.r_m)?;
                if output {
                    out.t_s.push(t_s);
                    out.nominal_a.push(n.a);
                    out.p.push(c.p);
                }
                Ok(())
            },
        )?;
        Ok(out)
    }

    /// [`Self::compute`] at every RK4 step whatever `output_every` (the times of
    /// [`Sensitivity::compute_every_step`]): for maxima over the flight.
    pub fn compute_every_step(problem: &Problem, noise: &NoiseModel) -> Result<Self> {
        let mut dense = problem.clone();
        dense.output_every = 1;
        Self::compute(&dense, noise).map_err(|e| match e {
            SinsError::OutOfRange { field, reason, .. } if field == "output_every" => SinsError::OutOfRange {
                field: "step_s".into(),
                value: problem.step_s,
                reason: format!("the noise covariance at every step: {reason}"),
            },
            other => other,
        })
    }

    /// Number of recorded times.
    #[must_use]
    pub fn len(&self) -> usize {
        self.t_s.len()
    }

    /// True when nothing is recorded (never, for a computed one).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.t_s.is_empty()
    }

    /// The variance of each of the 12 components at `row`, through the component map `rows` of
    /// [`component_rows`] (linearised where the caller chooses: the mean of the constants).
    #[must_use]
    pub fn component_variance(&self, row: usize, rows: &SMatrix<f64, COMPONENT_COUNT, STATE_ROWS>) -> Components {
        let c = noise_component_map(&self.nominal_a[row], rows);
        let cp = c * self.p[row];
        std::array::from_fn(|k| cp.row(k).dot(&c.row(k)))
    }
}

/// `C = R T`: from `(phi, dV, dR)` to the 12 components, `T` taking `phi` to `dA = skew(phi) A`.
#[must_use]
pub fn noise_component_map(
    a: &Matrix3<f64>,
    rows: &SMatrix<f64, COMPONENT_COUNT, STATE_ROWS>,
) -> SMatrix<f64, COMPONENT_COUNT, NOISE_STATE> {
    let mut t = SMatrix::<f64, STATE_ROWS, NOISE_STATE>::zeros();
    for i in 0..3 {
        t[(state_index::DV + i, noise_index::DV + i)] = 1.0;
        t[(state_index::DR + i, noise_index::DR + i)] = 1.0;
    }
    for k in 0..3 {
        let da = skew(&Vector3::ith(k, 1.0)) * a;
        for r in 0..3 {
            for col in 0..3 {
                t[(state_index::DA + 3 * r + col, noise_index::PHI + k)] = da[(r, col)];
            }
        }
    }
    rows * t
}

/// The variance of every component at every row, split into the random constants' part
/// (`S Sigma S^T`, [`crate::statistics::covariance`]) and the noise part.
#[derive(Debug, Clone, PartialEq)]
pub struct TotalCovariance {
    /// The covariance with the total sigma: `sqrt(constants + noise)` (m, m/s, rad).
    pub covariance: Covariance,
    /// The constants' variance at each row.
    pub constants_variance: Vec<Components>,
    /// The noise's variance at each row.
    pub noise_variance: Vec<Components>,
}

/// The sigma of every component at every row of `sensitivity`: the random constants' covariance
/// plus the noise's (independent sources add), the angle errors (9) linearised at the mean for
/// both. `noise` must be recorded at the same times (the same problem and `output_every`; both
/// `compute_every_step` for every step).
pub fn total_covariance(
    sensitivity: &Sensitivity,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    noise: &NoiseCovariance,
) -> Result<TotalCovariance> {
    if noise.t_s != sensitivity.t_s {
        return Err(SinsError::Invalid {
            field: "noise covariance".into(),
            reason: format!(
                "recorded at {} times, the sensitivities at {}: compute both for the same problem",
                noise.len(),
                sensitivity.len()
            ),
        });
    }
    let propagation = Propagation::new(sensitivity, mean, uncertainty);
    let mean_p = sensitivity.map.exact(mean);
    let rows_count = sensitivity.len();
    let mut out = TotalCovariance {
        covariance: Covariance {
            t_s: sensitivity.t_s.clone(),
            mean: Vec::with_capacity(rows_count),
            sigma: Vec::with_capacity(rows_count),
        },
        constants_variance: Vec::with_capacity(rows_count),
        noise_variance: Vec::with_capacity(rows_count),
    };
    for row in 0..rows_count {
        let (m, c) = propagation.at(sensitivity, row);
        let constants: Components = std::array::from_fn(|k| c.row(k).norm_squared());
        let da = sensitivity.error_state(row, &mean_p).da;
        let map = component_rows(&sensitivity.nominal[row].a, &da, sensitivity.attitude_extraction);
        let noise_part = noise.component_variance(row, &map);
        let sigma: Components = std::array::from_fn(|k| (constants[k] + noise_part[k]).sqrt());
        if let Some(k) = (0..COMPONENT_COUNT).find(|&k| !sigma[k].is_finite()) {
            return Err(SinsError::Invalid {
                field: "uncertainty".into(),
                reason: format!(
                    "the covariance of {} at t = {:?} s is not finite (constants {:?}, noise {:?})",
                    COMPONENTS[k], sensitivity.t_s[row], constants[k], noise_part[k]
                ),
            });
        }
        out.covariance.mean.push(m);
        out.covariance.sigma.push(sigma);
        out.constants_variance.push(constants);
        out.noise_variance.push(noise_part);
    }
    Ok(out)
}

/// [`total_covariance`] at every RK4 step of `problem` (for maxima, and the requirements'
/// `at = "max"`): the sensitivities and the noise covariance both at every step.
pub fn total_covariance_every_step(
    problem: &Problem,
    uncertainty: &Uncertainty,
    noise: &NoiseModel,
) -> Result<TotalCovariance> {
    let mean = uncertainty.mean_for(problem)?;
    let sensitivity = Sensitivity::compute_every_step(problem)?;
    let covariance = NoiseCovariance::compute_every_step(problem, noise)?;
    total_covariance(&sensitivity, &mean, uncertainty, &covariance)
}

/// The sources of [`crate::noise::NOISE_SOURCE_NAMES`] that contribute.
#[must_use]
pub fn active_sources(noise: &NoiseModel) -> Vec<(usize, SourceModel)> {
    (0..NOISE_SOURCES).map(|j| (j, noise.source(j))).filter(|(_, s)| s.is_active()).collect()
}

/// [`total_covariance`] of a scenario with its `[uncertainty]` section (an error without one), at
/// its output rows, or at every RK4 step when `every_step`.
pub fn scenario_total_covariance(scenario: &crate::Scenario, every_step: bool) -> Result<TotalCovariance> {
    let uncertainty = scenario.uncertainty_si()?.ok_or_else(|| SinsError::Invalid {
        field: "uncertainty".into(),
        reason: "the scenario has no [uncertainty] section; statistics need one".into(),
    })?;
    let (problem, noise) = (scenario.to_problem()?, scenario.noise_si()?);
    if every_step {
        return total_covariance_every_step(&problem, &uncertainty, &noise);
    }
    let mean = uncertainty.mean_for(&problem)?;
    let sensitivity = Sensitivity::compute(&problem)?;
    total_covariance(&sensitivity, &mean, &uncertainty, &NoiseCovariance::compute(&problem, &noise)?)
}
