//! The covariance of the errors that the noise processes of [`crate::model`] cause, propagated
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
//! included ([`crate::run`]'s loop), so it converges at fourth order in the step, for any
//! correlation time (below).
//!
//! # The biases over a step
//! A bias state is not integrated by RK4 (which is unstable for a correlation time below
//! `h / 2.8` and wrong long before): over each step it enters as its exact projection on the
//! step's straight lines, `b(t) = m0 + m1 l(t)` ([`crate::model`]), the same numbers the Monte
//! Carlo draws. At a step's start the cross-covariance of `x` with the bias, `P_xb`, and its
//! variance give those of `(m0, m1, b1)` exactly (`alpha P_xb`, `alpha alpha^T P_bb + q h C`);
//! RK4 then integrates the non-stiff `P_xx`, `P_x,m0`, `P_x,m1`, `P_x,b1` over the step, and its
//! end is the next step's start (`P_xb = P_x,b1`, `P_bb = var b1`).
//!
//! # The structure used
//! The biases are independent of each other, so of the bias-bias block only the diagonal is
//! nonzero, and each bias couples to `x` through one cross-covariance column (three inside a
//! step); a white source adds `q c c^T` to one 3x3 block, `c` the column of `A` of its axis. The
//! state is thus `P_xx` (9x9), the 9x12 cross blocks and 12 variances, fixed-size, on the stack.
//!
//! # Mapping to the components
//! `dA = skew(phi) A` gives the `dA` rows; the components then follow by
//! [`crate::run::component_rows`] (the angle errors (9) linearised at the mean, as for the
//! random constants): `Sigma_c = C P C^T` with `C = R T`, `T` the map from `(phi, dV, dR)` to
//! `(dV, dR, dA)`.
use crate::analysis::{Covariance, Propagation, Uncertainty};
use crate::analysis::{Inputs, STATISTICS_NEED_ONE};
use crate::error::{Result, SinsError};
use crate::model::skew;
use crate::model::BiasStep;
use crate::model::Gravity;
use crate::model::{derivative_with_gravity, NavState};
use crate::model::{rk4_step, OdeState};
use crate::model::{NoiseModel, SourceModel, Triad, BIAS_STATES, NOISE_SOURCES};
use crate::run::every_step_error;
use crate::run::{
    component_rows, state_index, ArticleParameters, Components, Sensitivity, COMPONENTS, COMPONENT_COUNT,
    MAX_SENSITIVITY_BYTES, STATE_ROWS,
};
use crate::run::{integrate_with, Problem};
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

/// One bias state's coupling: the block row it drives (`PHI` or `DV`), its body axis, `1/T` and
/// the PSD of its driving noise.
#[derive(Debug, Clone, Copy)]
struct BiasDrive {
    state: usize,
    row: usize,
    axis: usize,
    decay_per_s: f64,
    psd: f64,
}

/// What the propagation needs of each source, once.
#[derive(Debug, Clone)]
struct Drive {
    /// White-noise PSD per axis, gyro and accelerometer.
    white_gyro: Vector3<f64>,
    white_accel: Vector3<f64>,
    /// The active bias states.
    biases: Vec<BiasDrive>,
}

impl Drive {
    fn new(model: &NoiseModel) -> Self {
        let mut d = Drive { white_gyro: Vector3::zeros(), white_accel: Vector3::zeros(), biases: Vec::new() };
        for s in model.sources() {
            let row = if s.triad == Triad::Gyro { noise_index::PHI } else { noise_index::DV };
            match s.bias_state {
                None if s.triad == Triad::Gyro => d.white_gyro[s.axis] = s.psd,
                None => d.white_accel[s.axis] = s.psd,
                Some(state) if s.is_active() => {
                    d.biases.push(BiasDrive { state, row, axis: s.axis, decay_per_s: s.decay_per_s, psd: s.psd });
                }
                Some(_) => {}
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

/// The covariance at a grid time: `P_xx`, the cross-covariance of `x` with each bias, the biases'
/// variances.
#[derive(Debug, Clone, Copy)]
struct CovarianceState {
    p: NoiseStateCovariance,
    cross: SMatrix<f64, NOISE_STATE, BIAS_STATES>,
    bias: SVector<f64, BIAS_STATES>,
}

impl CovarianceState {
    fn is_finite(&self) -> bool {
        (self.p.sum() + self.cross.sum() + self.bias.sum()).is_finite()
    }
}

/// Cross-covariance columns of `x`, one per bias state.
type Cross = SMatrix<f64, NOISE_STATE, BIAS_STATES>;

/// The covariance inside a step (what RK4 integrates): `P_xx` and the cross-covariances of `x`
/// with each bias's `m0`, `m1` and end value `b1` ([`crate::model`]).
#[derive(Debug, Clone, Copy)]
struct StepCovariance {
    p: NoiseStateCovariance,
    m0: Cross,
    m1: Cross,
    end: Cross,
}

impl OdeState for StepCovariance {
    #[inline]
    fn add_scaled(&self, k: &Self, h: f64) -> Self {
        Self { p: self.p + h * k.p, m0: self.m0 + h * k.m0, m1: self.m1 + h * k.m1, end: self.end + h * k.end }
    }
}

/// A step's constants: the covariance of `(m0, m1, b1)` of each bias state.
type StepMoments = [[[f64; 3]; 3]; BIAS_STATES];

impl CovarianceState {
    /// The step's start: the cross-covariances with `(m0, m1, b1)` from `P_xb`, and their
    /// covariance from the bias's variance (exact, [`BiasStep`]).
    fn begin(&self, drive: &Drive, steps: &[BiasStep]) -> (StepCovariance, StepMoments) {
        let mut out = StepCovariance { p: self.p, m0: Cross::zeros(), m1: Cross::zeros(), end: Cross::zeros() };
        let mut moments = [[[0.0; 3]; 3]; BIAS_STATES];
        for (b, step) in drive.biases.iter().zip(steps) {
            let (c, v, a) = (self.cross.column(b.state), self.bias[b.state], step.alpha);
            out.m0.set_column(b.state, &(a[0] * c));
            out.m1.set_column(b.state, &(a[1] * c));
            out.end.set_column(b.state, &(a[2] * c));
            moments[b.state] =
                std::array::from_fn(|i| std::array::from_fn(|j| a[i] * a[j] * v + step.covariance[i][j]));
        }
        (out, moments)
    }

    /// The step's end: the bias's end value is the next step's bias.
    fn end(step: &StepCovariance, drive: &Drive, moments: &StepMoments) -> Self {
        let mut out = Self { p: step.p, cross: Cross::zeros(), bias: SVector::zeros() };
        for b in &drive.biases {
            out.cross.set_column(b.state, &step.end.column(b.state));
            out.bias[b.state] = moments[b.state][2][2];
        }
        out
    }
}

impl StepCovariance {
    /// `F y` for one column `y` of the error state: `dV' = -skew(A W) phi + G dR`, `dR' = dV`.
    #[inline]
    fn f_column(y: &SVector<f64, NOISE_STATE>, s: &Matrix3<f64>, g: &Matrix3<f64>) -> SVector<f64, NOISE_STATE> {
        let mut out = SVector::<f64, NOISE_STATE>::zeros();
        let dv = -s * y.fixed_rows::<3>(noise_index::PHI) + g * y.fixed_rows::<3>(noise_index::DR);
        out.fixed_rows_mut::<3>(noise_index::DV).copy_from(&dv);
        out.fixed_rows_mut::<3>(noise_index::DR).copy_from(&y.fixed_rows::<3>(noise_index::DV));
        out
    }

    /// The derivative at a stage where the step's line is at `l` (-1 at the start, 0 in the middle,
    /// 1 at the end), for the nominal attitude `a`, `s = skew(A W)` and the gravity gradient `g`:
    /// with `beta = m0 + l m1` the bias in the step, `P_xx' = F P + P F^T + E Cov(beta, x) + ..`,
    /// `P_x,y' = F P_x,y + E Cov(beta, y)` for `y` = `m0`, `m1`, `b1`.
    #[inline]
    fn derivative(
        &self,
        (a, s, g, l): (&Matrix3<f64>, &Matrix3<f64>, &Matrix3<f64>, f64),
        drive: &Drive,
        moments: &StepMoments,
    ) -> Self {
        let p = &self.p;
        // X = F_xx P_xx + F_xb P_bx; then P_xx' = X + X^T + W.
        let mut x = NoiseStateCovariance::zeros();
        let dv_rows = -s * p.fixed_rows::<3>(noise_index::PHI) + g * p.fixed_rows::<3>(noise_index::DR);
        x.fixed_rows_mut::<3>(noise_index::DV).copy_from(&dv_rows);
        x.fixed_rows_mut::<3>(noise_index::DR).copy_from(&p.fixed_rows::<3>(noise_index::DV));
        let mut out =
            Self { p: NoiseStateCovariance::zeros(), m0: Cross::zeros(), m1: Cross::zeros(), end: Cross::zeros() };
        for bias in &drive.biases {
            let (b, row) = (bias.state, bias.row);
            let c = a.column(bias.axis);
            let m = &moments[b];
            // Cov(x, beta) = P_x,m0 + l P_x,m1: the bias enters its block row through A e_axis.
            let xb = self.m0.column(b) + l * self.m1.column(b);
            for i in 0..3 {
                for j in 0..NOISE_STATE {
                    x[(row + i, j)] += c[i] * xb[j];
                }
            }
            for (target, source, k) in
                [(&mut out.m0, &self.m0, 0), (&mut out.m1, &self.m1, 1), (&mut out.end, &self.end, 2)]
            {
                let mut column = Self::f_column(&source.column(b).into_owned(), s, g);
                let beta_y = m[0][k] + l * m[1][k];
                for i in 0..3 {
                    column[row + i] += c[i] * beta_y;
                }
                target.set_column(b, &column);
            }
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
        out.p = dp;
        out
    }
}

/// The bias steps of one step length, recomputed only when the length changes (split steps).
struct StepCache {
    h_s: f64,
    steps: Vec<BiasStep>,
}

impl StepCache {
    fn get(&mut self, h_s: f64, drive: &Drive) -> &[BiasStep] {
        if h_s != self.h_s {
            self.h_s = h_s;
            self.steps = drive.biases.iter().map(|b| BiasStep::new(h_s, b.decay_per_s, b.psd)).collect();
        }
        &self.steps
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
            return Err(SinsError::CountOutOfRange {
                field: "output_every".into(),
                value: problem.output_every,
                reason: format!(
                    "{rows} output rows of noise covariances need {bytes} bytes (at most {MAX_SENSITIVITY_BYTES}); raise output_every"
                ),
            });
        }
        let drive = Drive::new(noise);
        let gravity: Gravity = problem.gravity;
        let mut out =
            Self { t_s: Vec::with_capacity(rows), nominal_a: Vec::with_capacity(rows), p: Vec::with_capacity(rows) };
        let mut cache = StepCache { h_s: f64::NAN, steps: Vec::new() };
        integrate_with(
            &grid,
            &problem.flight,
            (problem.initial_state(), Drive::initial(noise)),
            |(n, c): &mut (NavState, CovarianceState), step| {
                let (inside, moments) = c.begin(&drive, cache.get(step.h_s, &drive));
                // The step's line is at -1, 0 and 1 at its start, middle and end.
                let [i0, i1, i2] = &step.inputs;
                let stages = [(i0, -1.0), (i1, 0.0), (i2, 1.0)];
                let (next_n, next_c) = rk4_step(&(*n, inside), step.h_s, &stages, |(n, c), &(inputs, l)| {
                    let (g, gradient) = gravity.acceleration_and_gradient(&n.r_m);
                    let s = skew(&(n.a * inputs.accel_m_s2));
                    (derivative_with_gravity(n, inputs, &g), c.derivative((&n.a, &s, &gradient, l), &drive, &moments))
                });
                *n = next_n;
                *c = CovarianceState::end(&next_c, &drive, &moments);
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
        Self::compute(&dense, noise).map_err(|e| every_step_error(e, problem.step_s, "the noise covariance"))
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

    /// The covariance of the 12 components at `row` (its diagonal is [`Self::component_variance`]).
    #[must_use]
    pub fn component_covariance(
        &self,
        row: usize,
        rows: &SMatrix<f64, COMPONENT_COUNT, STATE_ROWS>,
    ) -> crate::analysis::ComponentCovariance {
        let c = noise_component_map(&self.nominal_a[row], rows);
        c * self.p[row] * c.transpose()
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
/// (`S Sigma S^T`, [`crate::analysis::covariance`]) and the noise part.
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
            covariance: Vec::with_capacity(rows_count),
        },
        constants_variance: Vec::with_capacity(rows_count),
        noise_variance: Vec::with_capacity(rows_count),
    };
    for row in 0..rows_count {
        let (m, c) = propagation.at(sensitivity, row);
        let constants: Components = std::array::from_fn(|k| c.row(k).norm_squared());
        let da = sensitivity.error_state(row, &mean_p).da;
        let map = component_rows(&sensitivity.nominal[row].a, &da, sensitivity.attitude_extraction);
        let noise_full = noise.component_covariance(row, &map);
        let noise_part: Components = std::array::from_fn(|k| noise_full[(k, k)]);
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
        out.covariance.covariance.push(c * c.transpose() + noise_full);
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

/// The sources of [`crate::model::NOISE_SOURCE_NAMES`] that contribute.
#[must_use]
pub fn active_sources(noise: &NoiseModel) -> Vec<(usize, SourceModel)> {
    (0..NOISE_SOURCES).map(|j| (j, noise.source(j))).filter(|(_, s)| s.is_active()).collect()
}

/// [`total_covariance`] of `inputs` (their uncertainty is required) at the problem's output rows,
/// or at every RK4 step when `every_step`.
pub fn total_covariance_of(inputs: &Inputs, every_step: bool) -> Result<TotalCovariance> {
    let uncertainty = inputs.required_uncertainty(STATISTICS_NEED_ONE)?;
    let (problem, noise) = (&inputs.problem, &inputs.noise);
    if every_step {
        return total_covariance_every_step(problem, uncertainty, noise);
    }
    let mean = uncertainty.mean_for(problem)?;
    let sensitivity = Sensitivity::compute(problem)?;
    total_covariance(&sensitivity, &mean, uncertainty, &NoiseCovariance::compute(problem, noise)?)
}
