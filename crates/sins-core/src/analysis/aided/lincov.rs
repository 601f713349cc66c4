//! The aided covariance (docs/METHOD.md section 10): the true covariance of the navigation error
//! of a SINS corrected by fixes, the filter's own, and (for the budget) each source's part, by one
//! sweep over the run's steps.
//!
//! Between fixes `P+ = Phi P Phi^T + Q` with the step's discrete model ([`Discrete`]). At a fix
//! the gain comes from the filter's covariance, `K = P_f H_f^T (H_f P_f H_f^T + R)^-1`, zero in
//! the rows of the states it does not correct; the corrections are fed back (a closed-loop
//! error-state filter, so the error after the fix is `(I - K H) e - K v` whatever the filter's
//! model), and both covariances take the Joseph form, `P+ = (I - K H) P (I - K H)^T + K R K^T`
//! with the true `H` and `P_f+` with the filter's `H_f`. The filter's covariance propagates with
//! its own model: the rows and columns of the states it does not carry are zero, and so is their
//! process noise. Rows at a fix time hold the covariance after the fix.
use super::discrete::{propagate, propagate_vectors, Discrete, Nav9, NoiseBlocks, StepModels};
use super::fixes::{measurement, FixPoint, Measurement};
use crate::analysis::{Aided, FixTime, Inputs, StateLayout, Uncertainty, NAV_STATES, STATISTICS_NEED_ONE};
use crate::error::{short, Result, SinsError};
use crate::model::{NoiseModel, Process, Triad, NOISE_SOURCES};
use crate::run::{for_each_step, ArticleParameters, ParameterJacobian, Problem, ARTICLE_PARAMETERS};
use nalgebra::{DMatrix, DVector, Matrix3, SVector, Vector3};

/// The most memory the Monte Carlo's record of the step models may take, bytes (else each unit
/// recomputes them).
pub const MAX_STEP_MODEL_BYTES: usize = 1 << 30;

/// The navigation error `(phi, dV, dR)` as a vector.
pub type NavVector = SVector<f64, NAV_STATES>;

/// One applied fix, kept for the filter's Monte Carlo: its step, the gain and the true `H`.
#[derive(Debug, Clone)]
pub(crate) struct Gain {
    /// The grid step it ends (1-based).
    pub step: usize,
    pub k: DMatrix<f64>,
    pub h: DMatrix<f64>,
    pub axes: DMatrix<f64>,
    pub sigma: Vec<f64>,
}

/// What a sweep keeps besides the covariances at the output rows.
#[derive(Debug, Clone, Default)]
pub(crate) struct Keep {
    /// The gains (for the Monte Carlo).
    pub gains: bool,
    /// The filter's full covariance at the output rows (for the NEES).
    pub filter_full: bool,
    /// Each source's part at these output rows (for the variance budget and the requirements),
    /// in increasing order; none when empty.
    pub parts_at: Vec<usize>,
}

impl Keep {
    fn parts(&self) -> bool {
        !self.parts_at.is_empty()
    }
}

/// The aided covariance at the output rows of a problem.
#[derive(Debug, Clone)]
pub struct AidedCovariance {
    /// Output times, s (those of [`crate::run::Sensitivity::compute`]).
    pub t_s: Vec<f64>,
    /// The true covariance of `(phi, dV, dR)` (rad, m/s, m).
    pub truth: Vec<Nav9>,
    /// The filter's own covariance of `(phi, dV, dR)` (zero in the blocks it does not carry).
    pub filter: Vec<Nav9>,
    /// The mean of the error less the free mean, `(phi, dV, dR)`: what the fixes take from the
    /// present values' error (first order).
    pub mean_shift: Vec<NavVector>,
    /// The free mean of `(phi, dV, dR)`, the same recursion without fixes (to first order the free
    /// run's error at the present values).
    pub free_nav: Vec<NavVector>,
    /// The fixes applied, s.
    pub fix_times_s: Vec<f64>,
    /// The states.
    pub layout: StateLayout,
    pub(crate) gains: Vec<Gain>,
    /// Every step's discrete model, for the Monte Carlo (with the gains, when it fits in memory).
    pub(crate) steps: Option<StepModels>,
    /// The filter's covariance over its states (`layout.modelled`, in order) at each output row,
    /// when asked.
    pub(crate) filter_full: Vec<DMatrix<f64>>,
    /// Per row of `Keep::parts_at`, per source (the order of [`AidedCovariance::source_names`]),
    /// its part of the truth's `(phi, dV, dR)` covariance.
    pub parts: Vec<Vec<Nav9>>,
    /// The sources' names of `parts`.
    pub source_names: Vec<String>,
}

/// The pieces every sweep over an aided problem needs: states, Jacobian, fixes.
pub(crate) struct Setup<'a> {
    pub problem: &'a Problem,
    pub uncertainty: &'a Uncertainty,
    pub noise: &'a NoiseModel,
    pub aided: &'a Aided,
    pub mean: ArticleParameters,
    pub layout: StateLayout,
    pub jacobian: ParameterJacobian,
    pub present: crate::run::LinearParameters,
    pub fixes: Vec<FixTime>,
    pub grid: crate::run::Grid,
    pub white_psd: [f64; 6],
    /// The initial state of each source with a spread (one column per article parameter, its
    /// 1-sigma response; zero for one without a spread).
    pub initial_columns: DMatrix<f64>,
    /// The initial mean of `(phi, dV, dR)` (the present initial errors).
    pub initial_mean: NavVector,
}

/// `vee` of the antisymmetric part of `m`.
fn vee_antisymmetric(m: &Matrix3<f64>) -> Vector3<f64> {
    0.5 * Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)])
}

/// `(phi, dV, dR)` of the linear parameters' initial part (`dR0`, `dV0`, `dA0`) for the nominal `a0`.
fn initial_nav(j: &[f64], a0: &Matrix3<f64>) -> NavVector {
    let da0 = Matrix3::from_row_slice(&j[30..39]);
    let phi = vee_antisymmetric(&(da0 * a0.transpose()));
    NavVector::from_iterator(phi.iter().chain(&j[27..30]).chain(&j[24..27]).copied())
}

impl<'a> Setup<'a> {
    pub(crate) fn new(inputs: &'a Inputs) -> Result<Option<Self>> {
        let Some(aided) = inputs.aiding.as_ref().filter(|a| !a.aidings.is_empty()) else { return Ok(None) };
        let uncertainty = inputs.required_uncertainty(STATISTICS_NEED_ONE)?;
        let (problem, noise) = (&inputs.problem, &inputs.noise);
        let grid = problem.validate()?;
        let layout = StateLayout::new(uncertainty, noise, aided)?;
        let fixes = aided.fix_times(&grid)?;
        let mean: ArticleParameters = uncertainty.mean_for(problem)?;
        let map = crate::run::ParameterMap::new(problem);
        let jacobian = map.jacobian(&mean);
        let present = map.exact(&mean);
        let mut white_psd = [0.0; 6];
        for s in noise.sources().iter().filter(|s| s.process == Process::White) {
            white_psd[s.axis + if s.triad == Triad::Gyro { 0 } else { 3 }] = s.psd;
        }
        let d = layout.dim();
        let sd = uncertainty.standard_deviation();
        let a0 = map.a0;
        let mut initial_columns = DMatrix::zeros(d, ARTICLE_PARAMETERS);
        for j in 0..ARTICLE_PARAMETERS {
            if sd[j] == 0.0 {
                continue;
            }
            if let Some(k) = layout.constants.iter().position(|&c| c == j) {
                initial_columns[(NAV_STATES + k, j)] = sd[j];
            } else if j >= 24 {
                let nav = initial_nav(jacobian.column(j).as_slice(), &a0) * sd[j];
                initial_columns.view_mut((0, j), (NAV_STATES, 1)).copy_from(&nav);
            }
        }
        let initial_mean = initial_nav(present.as_slice(), &a0);
        Ok(Some(Self {
            problem,
            uncertainty,
            noise,
            aided,
            mean,
            layout,
            jacobian,
            present,
            fixes,
            grid,
            white_psd,
            initial_columns,
            initial_mean,
        }))
    }

    pub(crate) fn discrete(&self, per_axis: bool) -> Discrete {
        Discrete::new(
            &self.layout,
            &self.jacobian,
            &self.present,
            self.white_psd,
            self.problem.gravity,
            self.problem.initial_state(),
            per_axis,
        )
    }

    /// The true and the filter's `H` of fix `fix` at the discrete model's nominal.
    pub(crate) fn measurements(
        &self,
        fix: &FixTime,
        disc: &Discrete,
        rate_rad_s: &Vector3<f64>,
    ) -> (Measurement, Measurement) {
        let aiding = &self.aided.aidings[fix.aiding];
        let center = self.problem.gravity.earth_center_m;
        let point = FixPoint {
            a: &disc.nominal.a,
            r_m: &disc.nominal.r_m,
            rate_rad_s,
            elapsed_s: fix.t_s - self.grid.start_s,
            frame: self.problem.launch.as_ref(),
            earth_center_m: &center,
        };
        let truth = measurement(aiding, &aiding.lever_arm_m, &point, disc.d);
        // The filter's own H differs only where it ignores the lever arm.
        let filter = if self.aided.filter.model_lever_arm {
            truth.clone()
        } else {
            measurement(aiding, &Vector3::zeros(), &point, disc.d)
        };
        (truth, filter)
    }

    /// The initial true covariance.
    fn initial_truth(&self) -> DMatrix<f64> {
        let mut p = &self.initial_columns * self.initial_columns.transpose();
        for b in &self.layout.biases {
            p[(b.state, b.state)] += b.model.initial_variance;
        }
        p
    }

    /// The names of the budget's sources: the 33 constants, the 18 noise processes, then each
    /// aiding's rows (`aiding[0].position.x` ..).
    pub(crate) fn source_names(&self) -> Vec<String> {
        let mut names: Vec<String> =
            crate::run::source_names(self.mean.attitude).iter().map(|s| (*s).to_owned()).collect();
        names.extend(crate::model::NOISE_SOURCE_NAMES.iter().map(|s| (*s).to_owned()));
        for (i, a) in self.aided.aidings.iter().enumerate() {
            if a.kind.dimension() == 1 {
                names.push(format!("aiding[{i}].{}", a.kind.name()));
            } else {
                names.extend(["x", "y", "z"].map(|axis| format!("aiding[{i}].{}.{axis}", a.kind.name())));
            }
        }
        names
    }
}

/// The Joseph update `P <- A P A^T + K R K^T`, symmetrised.
fn joseph(p: &mut DMatrix<f64>, a: &DMatrix<f64>, krk: &DMatrix<f64>) {
    let mut next = a * &*p * a.transpose() + krk;
    let t = next.transpose();
    next += t;
    next *= 0.5;
    *p = next;
}

/// Refuses a covariance that has lost its symmetry or positivity beyond rounding.
fn check_covariance(p: &DMatrix<f64>, what: &str, t_s: f64) -> Result<()> {
    let n = p.nrows();
    let scale = (0..n).map(|i| p[(i, i)].abs()).fold(0.0_f64, f64::max);
    let negative = (0..n).map(|i| p[(i, i)]).fold(0.0_f64, f64::min);
    let mut asymmetry = 0.0_f64;
    for j in 0..n {
        for i in 0..j {
            asymmetry = asymmetry.max((p[(i, j)] - p[(j, i)]).abs());
        }
    }
    if !(scale.is_finite() && asymmetry <= 1e-9 * scale && negative >= -1e-9 * scale) {
        return Err(SinsError::Invalid {
            field: what.into(),
            reason: format!(
                "at t = {} s the covariance lost its symmetry or positivity beyond rounding (asymmetry {}, smallest \
                 diagonal {}, largest {}): the fixes are too tight for the states' spreads, or the spreads overflow",
                short(t_s),
                short(asymmetry),
                short(negative),
                short(scale)
            ),
        });
    }
    Ok(())
}

fn nav_block(p: &DMatrix<f64>) -> Nav9 {
    Nav9::from_fn(|i, j| p[(i, j)])
}

/// The aided covariance of `setup` at its problem's output rows; `keep` says what else to keep.
#[allow(clippy::too_many_lines)]
pub(crate) fn aided_covariance(setup: &Setup<'_>, keep: &Keep) -> Result<AidedCovariance> {
    let (problem, layout) = (setup.problem, &setup.layout);
    let d = layout.dim();
    let grid = &setup.grid;
    let mut disc = setup.discrete(keep.parts());
    let modelled = &layout.modelled;
    let mut p = setup.initial_truth();
    // The filter's covariance over its own states only (the navigation ones first).
    let fs: Vec<usize> = (0..d).filter(|&s| modelled[s]).collect();
    let (m, nav_f) = (fs.len(), fs.iter().filter(|&&s| s < NAV_STATES).count());
    let mut p_f = p.select_rows(&fs).select_columns(&fs);
    let mut diagonal_f = DVector::from_element(m - nav_f, 1.0);
    let mut mean = DVector::zeros(d);
    mean.rows_mut(0, NAV_STATES).copy_from(&setup.initial_mean);
    let mut free_mean = setup.initial_mean;

    // The budget's parts: each constant's column, each noise source's and each fix row's covariance.
    let mut columns = if keep.parts() { setup.initial_columns.clone() } else { DMatrix::zeros(d, 0) };
    let noise_sources: Vec<usize> =
        (0..NOISE_SOURCES).filter(|&j| keep.parts() && setup.noise.source(j).is_active()).collect();
    let mut noise_parts: Vec<DMatrix<f64>> = noise_sources
        .iter()
        .map(|&j| {
            let mut m = DMatrix::zeros(d, d);
            if let Some(b) = layout.biases.iter().find(|b| b.source == j) {
                m[(b.state, b.state)] = b.model.initial_variance;
            }
            m
        })
        .collect();
    let fix_rows: Vec<(usize, usize)> = if keep.parts() {
        setup.aided.aidings.iter().enumerate().flat_map(|(i, a)| (0..a.kind.dimension()).map(move |r| (i, r))).collect()
    } else {
        Vec::new()
    };
    let mut fix_parts: Vec<DMatrix<f64>> = fix_rows.iter().map(|_| DMatrix::zeros(d, d)).collect();

    let rows = grid.output_rows();
    let mut out = AidedCovariance {
        t_s: Vec::with_capacity(rows),
        truth: Vec::with_capacity(rows),
        filter: Vec::with_capacity(rows),
        mean_shift: Vec::with_capacity(rows),
        free_nav: Vec::with_capacity(rows),
        fix_times_s: setup.fixes.iter().map(|f| f.t_s).collect(),
        layout: layout.clone(),
        gains: Vec::new(),
        steps: None,
        filter_full: Vec::new(),
        parts: Vec::new(),
        source_names: Vec::new(),
    };
    let record = |out: &mut AidedCovariance,
                  t_s: f64,
                  p: &DMatrix<f64>,
                  p_f: &DMatrix<f64>,
                  shift: NavVector,
                  free: NavVector| {
        out.t_s.push(t_s);
        out.free_nav.push(free);
        out.truth.push(nav_block(p));
        out.filter.push(Nav9::from_fn(|i, j| {
            let (a, b) = (fs.iter().position(|&s| s == i), fs.iter().position(|&s| s == j));
            a.zip(b).map_or(0.0, |(a, b)| p_f[(a, b)])
        }));
        out.mean_shift.push(shift);
        if keep.filter_full {
            out.filter_full.push(p_f.clone());
        }
    };
    record(&mut out, grid.start_s, &p, &p_f, NavVector::zeros(), free_mean);
    if keep.parts_at.first() == Some(&0) {
        out.parts.push(snapshot(&columns, &noise_parts, &noise_sources, &fix_parts));
    }

    let (mut top, mut left) = (DMatrix::zeros(NAV_STATES, d), DMatrix::zeros(d, NAV_STATES));
    let mut top_columns = DMatrix::zeros(NAV_STATES, columns.ncols());
    let mut phi_f = DMatrix::zeros(nav_f, m);
    let mut phi_f_t = DMatrix::zeros(m, nav_f);
    let (mut top_f, mut left_f) = (DMatrix::zeros(nav_f, m), DMatrix::zeros(m, nav_f));
    let mut next_fix = 0;
    let mut grid_step = 0;
    let bias_modelled: Vec<bool> = layout.biases.iter().map(|b| modelled[b.state]).collect();
    // Where each navigation state and bias sits in the truth's and in the filter's covariance.
    let nav_truth: Vec<Option<usize>> = (0..NAV_STATES).map(Some).collect();
    let bias_truth: Vec<Option<usize>> = layout.biases.iter().map(|b| Some(b.state)).collect();
    let compact = |s: usize| fs.iter().position(|&f| f == s);
    let nav_filter: Vec<Option<usize>> = (0..NAV_STATES).map(compact).collect();
    let bias_filter: Vec<Option<usize>> = layout.biases.iter().map(|b| compact(b.state)).collect();
    let mut blocks = NoiseBlocks::new(layout.biases.len());
    let mut part_blocks = NoiseBlocks::new(layout.biases.len());
    let mut nav_buffer = DVector::zeros(NAV_STATES);
    // The Monte Carlo reads every step's model from memory when it fits (else recomputes it).
    let pieces = grid.steps + grid.steps / 8 + 16;
    let mut models = (keep.gains
        && pieces.saturating_mul(StepModels::bytes_per_step(d, layout.biases.len())) <= MAX_STEP_MODEL_BYTES)
        .then(|| StepModels::new(d, layout.biases.len(), pieces));
    for_each_step(grid, &problem.flight, problem.cancel.as_deref(), |step| {
        disc.advance(step);
        let (phi, phi_t, diagonal) = (&disc.phi_nav, &disc.phi_nav_t, &disc.diagonal);
        propagate(&mut p, phi, phi_t, diagonal, &mut top, &mut left);
        disc.noise_blocks(&disc.white_q, |_| true, &mut blocks);
        blocks.add_to(&mut p, &nav_truth, &bias_truth);
        // The filter's own model: its states only.
        for (c, &j) in fs.iter().enumerate() {
            for (r, &i) in fs[..nav_f].iter().enumerate() {
                phi_f[(r, c)] = phi[(i, j)];
            }
            if c >= nav_f {
                diagonal_f[c - nav_f] = diagonal[j - NAV_STATES];
            }
        }
        phi_f.transpose_to(&mut phi_f_t);
        propagate(&mut p_f, &phi_f, &phi_f_t, &diagonal_f, &mut top_f, &mut left_f);
        if bias_modelled.iter().any(|m| !m) {
            disc.noise_blocks(&disc.white_q, |k| bias_modelled[k], &mut blocks);
        }
        blocks.add_to(&mut p_f, &nav_filter, &bias_filter);
        // The means: with the fixes and without.
        nav_buffer.gemv(1.0, phi, &mean, 0.0);
        for i in NAV_STATES..d {
            mean[i] *= diagonal[i - NAV_STATES];
        }
        for i in 0..NAV_STATES {
            mean[i] = nav_buffer[i] + disc.present_response[i];
        }
        free_mean = phi.fixed_view::<NAV_STATES, NAV_STATES>(0, 0) * free_mean + disc.present_response;
        if keep.parts() {
            propagate_vectors(&mut columns, phi, diagonal, &mut top_columns);
            for (part, &j) in noise_parts.iter_mut().zip(&noise_sources) {
                propagate(part, phi, phi_t, diagonal, &mut top, &mut left);
                let source = setup.noise.source(j);
                if source.bias_state.is_none() {
                    let axis = source.axis + if source.triad == Triad::Gyro { 0 } else { 3 };
                    disc.noise_blocks(&disc.white_q_axis[axis], |_| false, &mut part_blocks);
                } else {
                    let k = layout.biases.iter().position(|b| b.source == j);
                    disc.noise_blocks(&Nav9::zeros(), |b| Some(b) == k, &mut part_blocks);
                }
                part_blocks.add_to(part, &nav_truth, &bias_truth);
            }
            for part in &mut fix_parts {
                propagate(part, phi, phi_t, diagonal, &mut top, &mut left);
            }
        }
        problem.gravity.check_distance("the nominal position", step.end_s, &disc.nominal.r_m)?;
        // A grid step's end (not a split point inside it) may hold fixes.
        let is_grid_end = grid_step < grid.steps && step.end_s == crate::analysis::step_end_s(grid, grid_step + 1);
        if let Some(models) = models.as_mut() {
            models.push(&disc, step.h_s, step.output, if is_grid_end { grid_step + 1 } else { 0 });
        }
        if is_grid_end {
            grid_step += 1;
            while next_fix < setup.fixes.len() && setup.fixes[next_fix].step == grid_step {
                let fix = setup.fixes[next_fix];
                next_fix += 1;
                let (truth, filter) = setup.measurements(&fix, &disc, &step.inputs[2].rate_rad_s);
                let r = truth.r();
                let h_f = filter.h.select_columns(&fs);
                let hp = &h_f * &p_f;
                let s = &hp * h_f.transpose() + &r;
                let Some(chol) = s.clone().cholesky() else {
                    return Err(SinsError::Invalid {
                        field: format!("aiding[{}]", fix.aiding),
                        reason: format!(
                            "at t = {} s the innovation covariance H P H^T + R is not positive definite",
                            short(fix.t_s)
                        ),
                    });
                };
                let mut k_f = chol.solve(&hp).transpose();
                let mut k = DMatrix::zeros(d, r.nrows());
                for (row, &i) in fs.iter().enumerate() {
                    if layout.corrected[i] {
                        k.row_mut(i).copy_from(&k_f.row(row));
                    } else {
                        k_f.row_mut(row).fill(0.0);
                    }
                }
                let a = DMatrix::<f64>::identity(d, d) - &k * &truth.h;
                let a_f = DMatrix::<f64>::identity(m, m) - &k_f * &h_f;
                joseph(&mut p, &a, &(&k * &r * k.transpose()));
                joseph(&mut p_f, &a_f, &(&k_f * &r * k_f.transpose()));
                mean = &a * &mean;
                if keep.parts() {
                    columns = &a * &columns;
                    for part in &mut noise_parts {
                        joseph(part, &a, &DMatrix::zeros(d, d));
                    }
                    for (part, (i, row)) in fix_parts.iter_mut().zip(&fix_rows) {
                        let own = if *i == fix.aiding {
                            let c = truth.axes.column(*row) * truth.sigma[*row];
                            let kc = &k * c;
                            &kc * kc.transpose()
                        } else {
                            DMatrix::zeros(d, d)
                        };
                        joseph(part, &a, &own);
                    }
                }
                if keep.gains {
                    out.gains.push(Gain { step: grid_step, k, h: truth.h, axes: truth.axes, sigma: truth.sigma });
                }
            }
        }
        if step.output {
            if !(p.iter().all(|v| v.is_finite()) && p_f.iter().all(|v| v.is_finite())) {
                return Err(SinsError::Diverged { t_s: step.end_s });
            }
            check_covariance(&p, "the aided covariance", step.end_s)?;
            check_covariance(&p_f, "the filter's covariance", step.end_s)?;
            let shift = NavVector::from_iterator(mean.rows(0, NAV_STATES).iter().copied()) - free_mean;
            record(&mut out, step.end_s, &p, &p_f, shift, free_mean);
            if keep.parts_at.binary_search(&(out.t_s.len() - 1)).is_ok() {
                out.parts.push(snapshot(&columns, &noise_parts, &noise_sources, &fix_parts));
            }
        }
        Ok(())
    })?;
    out.steps = models;
    if keep.parts() {
        out.source_names = setup.source_names();
    }
    Ok(out)
}

/// Every source's part of the navigation block: the constants' columns (33), the noise
/// processes' (18, zero where inactive), the fix rows'.
fn snapshot(
    columns: &DMatrix<f64>,
    noise: &[DMatrix<f64>],
    noise_sources: &[usize],
    fixes: &[DMatrix<f64>],
) -> Vec<Nav9> {
    let mut parts: Vec<Nav9> = (0..ARTICLE_PARAMETERS)
        .map(|j| {
            let c = columns.column(j);
            Nav9::from_fn(|a, b| c[a] * c[b])
        })
        .collect();
    let mut by_source = vec![Nav9::zeros(); NOISE_SOURCES];
    for (part, &j) in noise.iter().zip(noise_sources) {
        by_source[j] = nav_block(part);
    }
    parts.extend(by_source);
    parts.extend(fixes.iter().map(nav_block));
    parts
}
