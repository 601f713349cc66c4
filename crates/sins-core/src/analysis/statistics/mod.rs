//! Statistics of the errors for uncertain sensors: linear propagation of the covariance through
//! the sensitivities of [`crate::run`], a Monte Carlo of the linear model pushed through the
//! same sensitivities, and an optional Monte Carlo of the exact nonlinear error (docs/METHOD.md
//! section 6) to show where linearity ends. With sensor noise ([`statistics_with`], the scenario
//! entry points) the covariance is the total of [`crate::analysis`], the linear Monte
//! Carlo that of [`crate::analysis`], and the exact error is driven by the same noise
//! realisations (docs/METHOD.md section 8).
//!
//! # The `[uncertainty]` section of a scenario
//! ```toml
//! [uncertainty]
//! distribution = "normal"          # or "uniform"; required
//! [uncertainty.accelerometer]      # the keys of [accelerometer]
//! bias_m_s2 = [0.01, 0.01, 0.01]
//! scale = [0.01, 0.01, 0.01]
//! nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
//! [uncertainty.gyro]               # the keys of [gyro]
//! bias_deg_h = [1.0, 1.0, 1.0]
//! scale = [0.01, 0.01, 0.01]
//! nonorthogonality_arcmin = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
//! [uncertainty.initial_errors]     # the keys of [initial_errors]
//! position_m = [10.0, 10.0, 10.0]
//! velocity_m_s = [0.1, 0.1, 0.1]
//! attitude_deg = [0.1, 0.1, 0.1]   # or rotation_rad, the key the scenario's initial_errors use
//! ```
//! Each value is the 1-sigma of a normal distribution, or the half-width of a uniform one, of
//! that parameter, in the unit of its key; omitted keys (and sections) are zero; unknown keys are
//! errors. Every parameter is independent of the others.
//!
//! # Mean and spread
//! The samples are drawn in the article's parameters (bias, scale, non-orthogonality per axis,
//! initial errors) **around the scenario's present values**: the mean of each parameter is its
//! value in `[accelerometer]`, `[gyro]`, `[initial_errors]`, its spread the uncertainty. A
//! zero-mean study sets the present values to zero.
//!
//! # Where first order is used
//! - The covariance: `Sigma_p = J Sigma_x J^T` with `J = dp/dx` of the map from the article's
//!   parameters to the linear ones ([`crate::run::ParameterMap::jacobian`], at the mean: the products
//!   `(1 + k_i) phi` of `M = (I + K)(I + N) - I` and the initial attitude `A(angles + d)` are
//!   linearised), then `sigma_c(t)^2 = (R_c S(t)) Sigma_p (R_c S(t))^T`, with `R_c` the
//!   component map of [`component_rows`] (exact for `dR`, `dV`, `phi`; the angle errors (9)
//!   linearised at the mean `A + dA`). `Sigma_x` is diagonal: `sigma^2` (normal) or
//!   `half_width^2 / 3` (uniform).
//! - The Monte Carlo is exact in the map: each sample is mapped to `p` exactly and its angle
//!   errors taken by (9) from `A + dA`. Only the error model (8) itself is linear; the nonlinear
//!   Monte Carlo removes that too.
//!
//! # Reproducibility
//! Samples are drawn in chunks of [`CHUNK`]: chunk `c` uses `ChaCha8` seeded with `seed` on stream
//! `c`, each sample 33 draws in the order of [`ArticleParameters::values`] (all 33, zero spread or
//! not). So sample `i` is the same whatever the number of threads or runs, the nonlinear and the
//! linear Monte Carlo with one seed see the same samples, and sums are reduced in chunk order:
//! a seed gives bit-identical results.
mod noise_covariance;
mod noise_exact;
mod noise_monte_carlo;
mod uncertainty;

pub use noise_covariance::*;
pub use noise_exact::*;
pub use noise_monte_carlo::*;
pub use uncertainty::*;

use crate::analysis::{Inputs, MonteCarloPlan};
use crate::error::{short, Result, SinsError};
use crate::model::Gravity;
use crate::model::NoiseModel;
use crate::run::{
    component_rows, components_of, error_state_from, ArticleParameters, Components, Sensitivity, ARTICLE_PARAMETERS,
    COMPONENTS, COMPONENT_COUNT, GROUP_COUNT, LINEAR_PARAMETERS, STATE_ROWS,
};
use crate::run::{Problem, LINEARITY_LIMIT};
use crate::units::DEG;
use nalgebra::{Const, Dyn, OMatrix, SMatrix, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;
use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

/// Samples per chunk of the Monte Carlo (one random stream each).
pub const CHUNK: usize = 2048;

/// The linear propagation: the mean (the linear model at the present values) and the standard
/// deviation of every component at every output time.
#[derive(Debug, Clone, PartialEq)]
pub struct Covariance {
    /// Output times, s.
    pub t_s: Vec<f64>,
    /// The linear model (8) at the mean, components of [`COMPONENTS`] (m, m/s, rad).
    pub mean: Vec<Components>,
    /// 1-sigma of each component from `S Sigma S^T` (m, m/s, rad).
    pub sigma: Vec<Components>,
}

/// The first-order map from standardised parameters (one unit = one standard deviation) to the
/// components at each output row: `C(t) = R(t) S(t) J diag(sd)`, 12x33.
pub(crate) struct Propagation {
    scaled_jacobian: SMatrix<f64, LINEAR_PARAMETERS, ARTICLE_PARAMETERS>,
    mean_p: crate::run::LinearParameters,
}

impl Propagation {
    pub(crate) fn new(sensitivity: &Sensitivity, mean: &ArticleParameters, uncertainty: &Uncertainty) -> Self {
        let sd = uncertainty.standard_deviation();
        let mut scaled_jacobian = sensitivity.map.jacobian(mean);
        for (j, s) in sd.iter().enumerate() {
            scaled_jacobian.column_mut(j).scale_mut(*s);
        }
        Self { scaled_jacobian, mean_p: sensitivity.map.exact(mean) }
    }

    /// `(mean components, C)` at `row`.
    pub(crate) fn at(
        &self,
        sensitivity: &Sensitivity,
        row: usize,
    ) -> (Components, SMatrix<f64, COMPONENT_COUNT, ARTICLE_PARAMETERS>) {
        let e = sensitivity.error_state(row, &self.mean_p);
        let a = &sensitivity.nominal[row].a;
        let rows = component_rows(a, &e.da, sensitivity.attitude_extraction);
        let mean = components_of(a, &e, sensitivity.attitude_extraction);
        (mean, rows * sensitivity.matrices[row] * self.scaled_jacobian)
    }

    /// The variance of each component by group at `row` (their sum over groups is the variance).
    pub(crate) fn variance_by_group(
        c: &SMatrix<f64, COMPONENT_COUNT, ARTICLE_PARAMETERS>,
    ) -> [[f64; GROUP_COUNT]; COMPONENT_COUNT] {
        let mut out = [[0.0; GROUP_COUNT]; COMPONENT_COUNT];
        for (g, (_, range)) in crate::run::GROUPS.iter().enumerate() {
            for (k, row) in out.iter_mut().enumerate() {
                row[g] = range.clone().map(|j| c[(k, j)].powi(2)).sum();
            }
        }
        out
    }
}

/// The covariance of every component at every output time, by linear propagation.
#[must_use]
pub fn covariance(sensitivity: &Sensitivity, mean: &ArticleParameters, uncertainty: &Uncertainty) -> Covariance {
    let propagation = Propagation::new(sensitivity, mean, uncertainty);
    let (mut means, mut sigma) = (Vec::with_capacity(sensitivity.len()), Vec::with_capacity(sensitivity.len()));
    for row in 0..sensitivity.len() {
        let (m, c) = propagation.at(sensitivity, row);
        means.push(m);
        let mut s = [0.0; COMPONENT_COUNT];
        for (k, v) in s.iter_mut().enumerate() {
            *v = c.row(k).norm();
        }
        sigma.push(s);
    }
    Covariance { t_s: sensitivity.t_s.clone(), mean: means, sigma }
}

/// Which output rows a Monte Carlo evaluates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rows {
    /// Every output time.
    All,
    /// The last output time only (final errors).
    Last,
    /// These output rows, in this order.
    Indices(Vec<usize>),
}

impl Rows {
    pub(crate) fn resolve(&self, len: usize) -> Result<Vec<usize>> {
        match self {
            Self::All => Ok((0..len).collect()),
            Self::Last => Ok(vec![len.saturating_sub(1)]),
            Self::Indices(rows) => {
                if let Some(bad) = rows.iter().find(|r| **r >= len) {
                    return Err(SinsError::CountOutOfRange {
                        field: "rows".into(),
                        value: *bad,
                        reason: format!("there are {len} output rows"),
                    });
                }
                Ok(rows.clone())
            }
        }
    }
}

/// Options of a Monte Carlo.
#[derive(Clone, Copy)]
pub struct MonteCarloOptions<'a> {
    /// Number of samples (at least 2).
    pub runs: usize,
    /// Seed of the random streams.
    pub seed: u64,
    /// How many sample trajectories to keep (the first ones, at most [`CHUNK`]), for plots.
    pub keep: usize,
    /// Called with `(samples done, runs)` as the work proceeds.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Set from another thread to stop: the Monte Carlo then returns
    /// [`SinsError::MonteCarloCancelled`] within one chunk's output row.
    pub cancel: Option<&'a AtomicBool>,
}

impl MonteCarloOptions<'_> {
    /// `runs` samples with `seed`, none kept, no progress report, no cancel flag.
    #[must_use]
    pub fn new(runs: usize, seed: u64) -> Self {
        Self { runs, seed, keep: 0, progress: None, cancel: None }
    }
}

/// Sample statistics of a Monte Carlo at the evaluated rows.
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarlo {
    /// Number of samples.
    pub runs: usize,
    /// The seed.
    pub seed: u64,
    /// The evaluated output rows.
    pub rows: Vec<usize>,
    /// Their times, s.
    pub t_s: Vec<f64>,
    /// Sample mean of each component (m, m/s, rad).
    pub mean: Vec<Components>,
    /// Sample standard deviation (with `runs - 1`) of each component.
    pub sigma: Vec<Components>,
    /// The first kept samples: `samples[k][i]` is sample `k` at `rows[i]`.
    pub samples: Vec<Vec<Components>>,
}

impl MonteCarlo {
    /// The statistics themselves, refused when one is not finite (the samples' spread overflows
    /// f64), naming the component and the time.
    pub(crate) fn checked(self, what: &str) -> Result<Self> {
        for (i, (mean, sigma)) in self.mean.iter().zip(&self.sigma).enumerate() {
            if let Some(c) = (0..COMPONENT_COUNT).find(|&c| !(mean[c].is_finite() && sigma[c].is_finite())) {
                return Err(SinsError::Invalid {
                    field: format!("{what}: {} at t = {} s", COMPONENTS[c], short(self.t_s[i])),
                    reason: format!(
                        "its sample mean {} or sigma {} is not finite: the [uncertainty] spreads are too large for \
                         the numbers to be represented",
                        short(mean[c]),
                        short(sigma[c])
                    ),
                });
            }
        }
        Ok(self)
    }
}

/// Draws samples `first .. first + count` of the article's parameters: the mean plus the spread
/// times a standard normal (or a uniform on [-1, 1)), the streams of the module doc.
#[must_use]
pub fn draw_samples(
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    seed: u64,
    first: usize,
    count: usize,
) -> Vec<ArticleParameters> {
    let mut out = Vec::with_capacity(count);
    let end = first.saturating_add(count);
    let mut chunk = first / CHUNK;
    while chunk * CHUNK < end {
        let (start, stop) = ((chunk * CHUNK).max(first), ((chunk + 1) * CHUNK).min(end));
        let mut rng = stream(seed, chunk);
        for i in chunk * CHUNK..stop {
            let x = draw_one(&mut rng, mean, uncertainty);
            if i >= start {
                out.push(x);
            }
        }
        chunk += 1;
    }
    out
}

fn stream(seed: u64, chunk: usize) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(chunk as u64);
    rng
}

#[inline]
fn draw_one(rng: &mut ChaCha8Rng, mean: &ArticleParameters, uncertainty: &Uncertainty) -> ArticleParameters {
    let mut x = *mean;
    for (v, spread) in x.values.iter_mut().zip(&uncertainty.spread_si) {
        let z: f64 = match uncertainty.distribution {
            Distribution::Normal => rng.sample(StandardNormal),
            Distribution::Uniform => 2.0 * rng.random::<f64>() - 1.0,
        };
        *v += spread * z;
    }
    x
}

/// Sums of `x - shift` and `(x - shift)^2` per evaluated row and component, and the kept
/// samples, of one unit of a Monte Carlo (a chunk of [`CHUNK`] samples, or a block of the noise
/// and exact-error paths), or of several merged in unit order. A Monte Carlo is the left fold of
/// its units' sums in unit order from zero ([`MonteCarloSums::merge`]), so the sums of the units
/// computed anywhere ([`scenario_partial_sums`]) and merged in that order give its numbers bit for
/// bit ([`scenario_statistics_from_sums`]).
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloSums {
    /// Per evaluated row: the sum of `x - shift` of each component.
    pub first: Vec<Components>,
    /// Per evaluated row: the sum of `(x - shift)^2`.
    pub second: Vec<Components>,
    /// The kept samples of these units (`kept[k][i]`: sample `k` at evaluated row `i`).
    pub kept: Vec<Vec<Components>>,
}

impl MonteCarloSums {
    /// Zero sums for `rows` evaluated rows, nothing kept.
    #[must_use]
    pub fn zeros(rows: usize) -> Self {
        Self { first: vec![[0.0; COMPONENT_COUNT]; rows], second: vec![[0.0; COMPONENT_COUNT]; rows], kept: Vec::new() }
    }

    pub(crate) fn add_sample(&mut self, ri: usize, x: &Components, shift: &Components) {
        for c in 0..COMPONENT_COUNT {
            let d = x[c] - shift[c];
            self.first[ri][c] += d;
            self.second[ri][c] += d * d;
        }
    }

    /// Adds `other`'s sums to these, element by element, and appends its kept samples: merged in
    /// unit order from [`MonteCarloSums::zeros`], the units give the Monte Carlo's own sums.
    pub fn merge(&mut self, other: Self) {
        for (a, b) in self.first.iter_mut().zip(&other.first).chain(self.second.iter_mut().zip(&other.second)) {
            for (x, y) in a.iter_mut().zip(b) {
                *x += y;
            }
        }
        self.kept.extend(other.kept);
    }

    fn finish(self, runs: usize, seed: u64, rows: Vec<usize>, t_s: Vec<f64>, shift: &[Components]) -> MonteCarlo {
        #[allow(clippy::cast_precision_loss)]
        let n = runs as f64;
        let mut mean = Vec::with_capacity(rows.len());
        let mut sigma = Vec::with_capacity(rows.len());
        for (ri, s) in shift.iter().enumerate() {
            let (mut m, mut sd) = ([0.0; COMPONENT_COUNT], [0.0; COMPONENT_COUNT]);
            for c in 0..COMPONENT_COUNT {
                let (s1, s2) = (self.first[ri][c], self.second[ri][c]);
                m[c] = s[c] + s1 / n;
                sd[c] = ((s2 - s1 * s1 / n) / (n - 1.0)).max(0.0).sqrt();
            }
            mean.push(m);
            sigma.push(sd);
        }
        MonteCarlo { runs, seed, rows, t_s, mean, sigma, samples: self.kept }
    }
}

/// A Monte Carlo made ready: its rows, times and shift, and the work of one unit.
pub(crate) struct Prepared<'a> {
    pub(crate) runs: usize,
    pub(crate) seed: u64,
    pub(crate) rows: Vec<usize>,
    pub(crate) t_s: Vec<f64>,
    pub(crate) shift: Vec<Components>,
    /// Samples per unit.
    pub(crate) unit: usize,
    /// The sums of one unit.
    #[allow(clippy::type_complexity)]
    pub(crate) process: Box<dyn Fn(usize) -> Result<MonteCarloSums> + Sync + 'a>,
}

impl Prepared<'_> {
    pub(crate) fn units(&self) -> usize {
        self.runs.div_ceil(self.unit)
    }

    fn samples_in(&self, unit: usize) -> usize {
        self.unit.min(self.runs.saturating_sub(unit * self.unit))
    }

    /// Every unit, merged in order.
    pub(crate) fn run(self, options: &MonteCarloOptions<'_>) -> Result<MonteCarlo> {
        let mut total = MonteCarloSums::zeros(self.rows.len());
        reduce_in_order(&self, 0..self.units(), options, |_, sums| total.merge(sums))?;
        Ok(self.finish(total))
    }

    /// The sums of the units `units`, one each, in order.
    pub(crate) fn partials(&self, units: std::ops::Range<usize>) -> Result<Vec<MonteCarloSums>> {
        if units.end > self.units() || units.start > units.end {
            return Err(SinsError::CountOutOfRange {
                field: "units".into(),
                value: units.end,
                reason: format!("this Monte Carlo has units 0 to {} (a range start..end)", self.units()),
            });
        }
        let mut out = Vec::with_capacity(units.len());
        reduce_in_order(self, units, &MonteCarloOptions::new(self.runs, self.seed), |_, sums| out.push(sums))?;
        Ok(out)
    }

    /// The Monte Carlo from the merged sums of every unit.
    pub(crate) fn finish(self, total: MonteCarloSums) -> MonteCarlo {
        total.finish(self.runs, self.seed, self.rows, self.t_s, &self.shift)
    }
}

pub(crate) fn check_runs(runs: usize) -> Result<()> {
    if runs < 2 {
        return Err(SinsError::CountOutOfRange {
            field: "runs".into(),
            value: runs,
            reason: "a Monte Carlo needs at least 2 runs".into(),
        });
    }
    Ok(())
}

/// The Monte Carlo of the linear model: samples of the article's parameters around `mean`, each
/// mapped exactly to `p` and pushed through `S(t)` at the chosen rows (`S P` for a chunk of
/// samples at once, no allocation per sample), angles by (9).
pub fn monte_carlo(
    sensitivity: &Sensitivity,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    rows: &Rows,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    prepare_linear(sensitivity, mean, uncertainty, rows, options)?.run(options)?.checked("the linear-model Monte Carlo")
}

/// [`monte_carlo`] made ready, by chunks of [`CHUNK`] samples.
#[allow(clippy::many_single_char_names)]
pub(crate) fn prepare_linear<'a>(
    sensitivity: &'a Sensitivity,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    rows: &Rows,
    options: &MonteCarloOptions<'a>,
) -> Result<Prepared<'a>> {
    check_runs(options.runs)?;
    let rows = rows.resolve(sensitivity.len())?;
    let shift: Vec<Components> = {
        let p = sensitivity.map.exact(mean);
        rows.iter().map(|&r| sensitivity.components(r, &p)).collect()
    };
    let (runs, seed, cancel) = (options.runs, options.seed, options.cancel);
    let keep = options.keep.min(CHUNK).min(runs);
    let (unit_rows, unit_shift) = (rows.clone(), shift.clone());
    let process = move |chunk: usize| -> Result<MonteCarloSums> {
        let n = CHUNK.min(runs - chunk * CHUNK);
        let mut rng = stream(seed, chunk);
        let mut p = OMatrix::<f64, Const<LINEAR_PARAMETERS>, Dyn>::zeros(n);
        for k in 0..n {
            p.set_column(k, &sensitivity.map.exact(&draw_one(&mut rng, mean, uncertainty)));
        }
        let mut e = OMatrix::<f64, Const<STATE_ROWS>, Dyn>::zeros(n);
        let mut sums = MonteCarloSums::zeros(unit_rows.len());
        let kept_here = if chunk == 0 { keep } else { 0 };
        sums.kept = vec![Vec::with_capacity(unit_rows.len()); kept_here];
        for (ri, &row) in unit_rows.iter().enumerate() {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(SinsError::MonteCarloCancelled { done: chunk * CHUNK, runs });
            }
            e.gemm(1.0, &sensitivity.matrices[row], &p, 0.0);
            let a = &sensitivity.nominal[row].a;
            for k in 0..n {
                let x = components_of(
                    a,
                    &error_state_from(&e.fixed_view::<STATE_ROWS, 1>(0, k).into_owned()),
                    sensitivity.attitude_extraction,
                );
                sums.add_sample(ri, &x, &unit_shift[ri]);
                if k < kept_here {
                    sums.kept[k].push(x);
                }
            }
        }
        Ok(sums)
    };
    let t_s = rows.iter().map(|&r| sensitivity.t_s[r]).collect();
    Ok(Prepared { runs, seed, rows, t_s, shift, unit: CHUNK, process: Box::new(process) })
}

fn cancelled(options: &MonteCarloOptions<'_>) -> bool {
    options.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
}

/// Runs the units `units` of `prepared` in parallel batches and hands their sums to `sink` in unit
/// order, so the sums do not depend on the number of threads.
fn reduce_in_order(
    prepared: &Prepared<'_>,
    units: std::ops::Range<usize>,
    options: &MonteCarloOptions<'_>,
    mut sink: impl FnMut(usize, MonteCarloSums),
) -> Result<()> {
    let batch = 4 * rayon::current_num_threads().max(1);
    let mut done = 0;
    let mut start = units.start;
    while start < units.end {
        if cancelled(options) {
            return Err(SinsError::MonteCarloCancelled { done, runs: options.runs });
        }
        let end = (start + batch).min(units.end);
        let results: Vec<Result<MonteCarloSums>> = (start..end).into_par_iter().map(&prepared.process).collect();
        for (i, r) in (start..end).zip(results) {
            sink(i, r?);
            done += prepared.samples_in(i);
        }
        if let Some(progress) = options.progress {
            progress(done, options.runs);
        }
        start = end;
    }
    Ok(())
}

/// The Monte Carlo of the exact error: [`Problem::run_nonlinear`] for each of the first `runs`
/// samples (the same samples as [`monte_carlo`] with the same seed), at every output row.
pub fn nonlinear_monte_carlo(
    problem: &Problem,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    exact_monte_carlo(problem, mean, uncertainty, &NoiseModel::default(), &Rows::All, options)
}

/// The Monte Carlo of the exact error with the random constants and the noise, at the chosen
/// rows: sample `i` is sample `i` of [`draw_samples`] (as in [`monte_carlo`]) and, when `noise` is
/// not zero, the noise realisation `i` of [`crate::analysis::noise_monte_carlo`] with
/// the same seed ([`Problem::run_nonlinear_with_noise`]); without noise each sample is
/// [`Problem::run_nonlinear`]. Samples run in blocks merged in order: bit-identical whatever the
/// number of threads.
pub fn exact_monte_carlo(
    problem: &Problem,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    noise: &NoiseModel,
    rows: &Rows,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    prepare_exact(problem, mean, uncertainty, noise, rows, options)?
        .run(options)?
        .checked("the exact-error Monte Carlo")
}

/// Samples per block of [`exact_monte_carlo`].
pub const EXACT_BLOCK: usize = 16;

/// [`exact_monte_carlo`] made ready, by blocks of [`EXACT_BLOCK`] samples.
pub(crate) fn prepare_exact<'a>(
    problem: &'a Problem,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    noise: &NoiseModel,
    rows: &Rows,
    options: &MonteCarloOptions<'a>,
) -> Result<Prepared<'a>> {
    const BLOCK: usize = EXACT_BLOCK;
    check_runs(options.runs)?;
    let grid = problem.validate()?;
    let rows = rows.resolve(grid.output_rows())?;
    let plan = if noise.is_zero() { None } else { Some(crate::analysis::NoisePlan::new(problem, noise)?) };
    // The shift only steadies the sums: the linear model at the mean.
    let mean_run = mean.apply(problem)?.run_linear()?;
    let shift: Vec<Components> = rows.iter().map(|&r| row_components(&mean_run, r)).collect();
    let (runs, seed) = (options.runs, options.seed);
    let keep = options.keep.min(runs);
    // Without noise the samples differ only in their constant errors: the batch engine runs a
    // block of them in SIMD lanes, each equal bit for bit to its `run_nonlinear`.
    let engine = if plan.is_some() { None } else { ExactEngine::new(problem, &rows) };
    let (unit_rows, unit_shift) = (rows.clone(), shift.clone());
    let process = move |b: usize| -> Result<MonteCarloSums> {
        let first = b * BLOCK;
        let count = BLOCK.min(runs - first);
        let mut sums = MonteCarloSums::zeros(unit_rows.len());
        let samples = draw_samples(mean, uncertainty, seed, first, count)
            .iter()
            .map(|x| x.apply(problem))
            .collect::<Result<Vec<_>>>()?;
        let in_lanes = engine.as_ref().map(|e| e.run(&samples)).transpose()?;
        for (k, sample) in samples.iter().enumerate() {
            let components: Vec<Components> = match (&in_lanes, &plan) {
                (Some(lanes), _) if lanes.computed[k] => (0..unit_rows.len()).map(|i| lanes.components(k, i)).collect(),
                (_, None) => {
                    let h = sample.run_nonlinear()?;
                    unit_rows.iter().map(|&r| row_components(&h, r)).collect()
                }
                (_, Some(plan)) => {
                    let h = sample.run_nonlinear_with_noise(plan, seed, first + k)?;
                    unit_rows.iter().map(|&r| row_components(&h, r)).collect()
                }
            };
            for (i, (s, c)) in unit_shift.iter().zip(&components).enumerate() {
                sums.add_sample(i, c, s);
            }
            if first + k < keep {
                sums.kept.push(components);
            }
        }
        Ok(sums)
    };
    let t_s = rows.iter().map(|&r| mean_run.t_s[r]).collect();
    Ok(Prepared { runs, seed, rows, t_s, shift, unit: BLOCK, process: Box::new(process) })
}

/// The exact-error samples of a Monte Carlo in the batch engine's lanes
/// ([`crate::batch::ExactBatch`]), at the Monte Carlo's output rows.
struct ExactEngine {
    batch: crate::batch::ExactBatch,
    /// The slot of each Monte Carlo row among the batch's outputs.
    slots: Vec<usize>,
    path: crate::batch::SimdPath,
}

/// One block's samples from [`ExactEngine::run`]: rows of `3 times` numbers per output.
struct LaneSamples {
    out: [Vec<f64>; 4],
    computed: Vec<bool>,
    slots: Vec<usize>,
    times: usize,
}

impl LaneSamples {
    /// Sample `k`'s components at Monte Carlo row `i`.
    fn components(&self, k: usize, i: usize) -> Components {
        let at = 3 * (k * self.times + self.slots[i]);
        let mut c = [0.0; COMPONENT_COUNT];
        for (q, series) in self.out.iter().enumerate() {
            c[3 * q..3 * q + 3].copy_from_slice(&series[at..at + 3]);
        }
        c
    }
}

impl ExactEngine {
    /// The engine for `problem`'s grid at output rows `rows`, or `None` where it does not apply
    /// (then every sample is a scalar run, which says why if it fails).
    fn new(problem: &Problem, rows: &[usize]) -> Option<Self> {
        let mut batch = crate::batch::ExactBatch::new(problem, false).ok()?;
        let mut kept: Vec<usize> = rows.to_vec();
        kept.sort_unstable();
        kept.dedup();
        batch.keep_outputs(&kept);
        let slots = rows.iter().map(|r| kept.binary_search(r).unwrap_or(0)).collect();
        Some(Self { batch, slots, path: crate::batch::SimdPath::detected() })
    }

    /// The samples in lanes; `computed[k]` false for a sample the scalar run must answer.
    fn run(&self, samples: &[Problem]) -> Result<LaneSamples> {
        let (n, times) = (samples.len(), self.batch.times());
        let mut params = Vec::with_capacity(n * crate::run::SENSOR_PARAMETERS);
        let mut initial = Vec::with_capacity(n);
        for sample in samples {
            // A sample the scalar run would refuse is refused the same way.
            sample.validate()?;
            params.extend_from_slice(&sample.sensor_parameters());
            initial.push(sample.erroneous_initial_state());
        }
        let mut out: [Vec<f64>; 4] = std::array::from_fn(|_| vec![0.0; 3 * n * times]);
        let mut computed = vec![false; n];
        let [dr, dv, dangles, phi] = &mut out;
        let target = crate::batch::BatchOut { dr, dv, dangles, phi };
        self.batch.run_from(self.path, &params, &initial, target, &mut computed, samples[0].cancel.as_deref())?;
        Ok(LaneSamples { out, computed, slots: self.slots.clone(), times })
    }
}

fn row_components(h: &crate::ErrorHistory, i: usize) -> Components {
    let mut c = [0.0; COMPONENT_COUNT];
    c.copy_from_slice(&h.row(i)[1..=COMPONENT_COUNT]);
    c
}

/// Everything the statistics of one scenario give: the covariance against time and, if asked,
/// the Monte Carlo of the linear model and of the exact error, at the chosen output rows
/// ([`statistics_with`]; every row from [`statistics`]), the sensor noise included when there is
/// some.
#[derive(Debug, Clone, PartialEq)]
pub struct Statistics {
    /// The distribution of the parameters.
    pub distribution: Distribution,
    /// The mean and the linear propagation.
    pub covariance: Covariance,
    /// The linear-model Monte Carlo (runs > 0).
    pub monte_carlo: Option<MonteCarlo>,
    /// The nonlinear Monte Carlo (nonlinear runs > 0).
    pub nonlinear: Option<MonteCarlo>,
    /// Spreads beyond the linear model's validity ([`STATISTICS_LINEARITY_LIMIT`] on 3 sigma).
    pub warnings: Vec<String>,
}

/// Refuses a covariance with a non-finite sigma, naming the source whose spread overflows it.
pub fn check_covariance(
    covariance: &Covariance,
    sensitivity: &Sensitivity,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
) -> Result<()> {
    let Some((row, c)) = covariance.sigma.iter().enumerate().find_map(|(row, s)| {
        (0..COMPONENT_COUNT).find(|&c| !(s[c].is_finite() && covariance.mean[row][c].is_finite())).map(|c| (row, c))
    }) else {
        return Ok(());
    };
    let propagation = Propagation::new(sensitivity, mean, uncertainty);
    let (_, map) = propagation.at(sensitivity, row);
    let names = crate::run::source_names(mean.attitude);
    // The source whose own contribution is not finite, else the one contributing most.
    let j = (0..ARTICLE_PARAMETERS)
        .find(|&j| !(map[(c, j)] * map[(c, j)]).is_finite())
        .or_else(|| (0..ARTICLE_PARAMETERS).max_by(|&a, &b| map[(c, a)].abs().total_cmp(&map[(c, b)].abs())))
        .unwrap_or(0);
    Err(SinsError::Invalid {
        field: format!("uncertainty ({})", names[j]),
        reason: format!(
            "its spread makes the covariance of {} at t = {} s overflow (sigma {}): no finite statistic follows; \
             such a spread is also far beyond the linear model",
            COMPONENTS[c],
            short(covariance.t_s[row]),
            short(covariance.sigma[row][c])
        ),
    })
}

/// How far 3 sigma may reach before the statistics warn: twice [`LINEARITY_LIMIT`], since a run
/// warns at the limit and the 3-sigma samples are the tail (the typical sample is a third of it;
/// the article's sensor table reaches 3.0 deg of `|phi|` at 3 sigma, where the exact-error Monte
/// Carlo agrees with the linear one to 1 %).
pub const STATISTICS_LINEARITY_LIMIT: f64 = 2.0 * LINEARITY_LIMIT;

/// Warnings where 3 sigma passes [`STATISTICS_LINEARITY_LIMIT`]: of a scale or non-orthogonality
/// parameter, or of the attitude error `|phi|` at some time. The covariance and the linear Monte
/// Carlo then drop terms of that relative size in the tail; the exact-error Monte Carlo does not.
/// ([`validity_warnings`] adds the position's rule.)
#[must_use]
pub fn linearity_warnings(covariance: &Covariance, uncertainty: &Uncertainty) -> Vec<String> {
    let mut out = parameter_warnings(uncertainty);
    out.extend(spread_warnings(&covariance.t_s, &covariance.sigma, None));
    out
}

/// [`linearity_warnings`] and the position's rule, as a run has it: 3 sigma of `|dR|` against the
/// nominal's distance to the Earth's centre at the sensitivities' rows (with gravity on).
#[must_use]
pub fn validity_warnings(
    covariance: &Covariance,
    uncertainty: &Uncertainty,
    sensitivity: &Sensitivity,
    gravity: &Gravity,
) -> Vec<String> {
    let positions: Vec<Vector3<f64>> = sensitivity.nominal.iter().map(|n| n.r_m).collect();
    let centre = (gravity.mu_m3_s2 > 0.0).then_some(gravity.earth_center_m);
    let mut out = parameter_warnings(uncertainty);
    out.extend(spread_warnings(&covariance.t_s, &covariance.sigma, centre.map(|c| (&positions[..], c))));
    out
}

/// The warning on the random constants' spread: 3 sigma of a scale or non-orthogonality parameter
/// past [`STATISTICS_LINEARITY_LIMIT`] (the largest).
#[must_use]
pub fn parameter_warnings(uncertainty: &Uncertainty) -> Vec<String> {
    let sd = uncertainty.standard_deviation();
    let names = crate::run::source_names(uncertainty.attitude.unwrap_or_default());
    let matrix_parameters = (3..12).chain(15..24);
    matrix_parameters
        .filter(|&j| 3.0 * sd[j] > STATISTICS_LINEARITY_LIMIT)
        .max_by(|&a, &b| sd[a].total_cmp(&sd[b]))
        .map(|j| {
            format!(
                "3 sigma of {} is {:.3e} (more than {STATISTICS_LINEARITY_LIMIT}): the linear model (8) drops terms of that \
                 relative size; compare with nonlinear runs",
                names[j],
                3.0 * sd[j]
            )
        })
        .into_iter()
        .collect()
}

/// The warnings on a spread at rows with times `t_s` and sigmas `sigma` (m, m/s, rad): 3 sigma of
/// `|phi|` past [`STATISTICS_LINEARITY_LIMIT`] rad, and, given the rows' nominal positions and the
/// Earth's centre, 3 sigma of `|dR|` past that fraction of the distance between them (the rules
/// of a run's warnings, [`crate::run::LINEARITY_LIMIT`], on the 3-sigma tail). Each names its
/// worst time.
#[must_use]
pub fn spread_warnings(
    t_s: &[f64],
    sigma: &[Components],
    positions: Option<(&[Vector3<f64>], Vector3<f64>)>,
) -> Vec<String> {
    let mut out = Vec::new();
    let phi = |s: &Components| 3.0 * (s[9] * s[9] + s[10] * s[10] + s[11] * s[11]).sqrt();
    if let Some((row, s)) = sigma.iter().enumerate().max_by(|a, b| phi(a.1).total_cmp(&phi(b.1))) {
        if phi(s) > STATISTICS_LINEARITY_LIMIT {
            out.push(format!(
                "3 sigma of the attitude error |phi| reaches {:.4} deg at t = {} s (more than {STATISTICS_LINEARITY_LIMIT} rad = \
                 {:.2} deg): the linear model (8) drops terms of that relative size; compare with nonlinear runs",
                phi(s) / DEG,
                short(t_s[row]),
                STATISTICS_LINEARITY_LIMIT / DEG
            ));
        }
    }
    if let Some((r_m, centre)) = positions {
        let dr = |s: &Components| 3.0 * (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
        let relative = |row: usize| dr(&sigma[row]) / (r_m[row] - centre).norm();
        if let Some(row) = (0..sigma.len().min(r_m.len())).max_by(|&a, &b| relative(a).total_cmp(&relative(b))) {
            if relative(row) > STATISTICS_LINEARITY_LIMIT {
                out.push(format!(
                    "3 sigma of the position error |dR| reaches {} m at t = {} s, {:.3} of the distance to the Earth's centre \
                     (more than {STATISTICS_LINEARITY_LIMIT}): the linear model (8) drops terms of that relative size (the \
                     gravity gradient's); the statistics mean little there; compare with nonlinear runs",
                    short(dr(&sigma[row])),
                    short(t_s[row]),
                    relative(row)
                ));
            }
        }
    }
    out
}

/// The variance of every component split into the random constants' part and the noise's, at
/// the rows of a [`Statistics`] (for plots: which part is noise). Their sum is the square of
/// `Statistics::covariance.sigma`.
#[derive(Debug, Clone, PartialEq)]
pub struct VarianceParts {
    /// The rows' times, s.
    pub t_s: Vec<f64>,
    /// The constants' variance (`S Sigma S^T`).
    pub constants: Vec<Components>,
    /// The noise's variance ([`crate::analysis`]); zero without noise.
    pub noise: Vec<Components>,
}

/// The statistics of `inputs` (their uncertainty is required) with the Monte Carlos of `plan`:
/// the covariance of the random constants around the problem's present errors plus the sensor
/// noise ([`crate::analysis::total_covariance`]), `plan.runs` samples of the linear model
/// ([`monte_carlo`] without noise, [`crate::analysis::noise_monte_carlo`] with it) and
/// `plan.nonlinear_runs` of the exact error ([`exact_monte_carlo`]), at `plan.rows`, with the
/// validity warnings of the total covariance over every row. Without noise the numbers are those
/// of the constants alone, bit for bit.
pub fn statistics(inputs: &Inputs, plan: &MonteCarloPlan) -> Result<Statistics> {
    statistics_with_parts(inputs, plan, None).map(|(s, _)| s)
}

/// [`statistics`] with a progress report, `progress(done, total)` from the calling thread as each
/// Monte Carlo proceeds (the linear one first, then the nonlinear one, each with its own `total`),
/// and the split of its variance into constants and noise
/// at the same rows.
pub fn statistics_with_parts(
    inputs: &Inputs,
    plan: &MonteCarloPlan,
    progress: Option<&(dyn Fn(usize, usize) + Sync)>,
) -> Result<(Statistics, VarianceParts)> {
    assemble(inputs, plan, SumsSource::Compute(progress))
}

/// How many samples of each Monte Carlo the statistics keep for plots (the first ones).
pub const KEPT_SAMPLES: usize = 50;

/// Where the statistics take their Monte Carlo sums from.
#[derive(Clone, Copy)]
enum SumsSource<'a> {
    /// Computed here, with this progress report.
    Compute(Option<&'a (dyn Fn(usize, usize) + Sync)>),
    /// Merged elsewhere from the units' sums ([`scenario_partial_sums`]).
    Given { linear: Option<&'a MonteCarloSums>, exact: Option<&'a MonteCarloSums> },
}

fn assemble(inputs: &Inputs, plan: &MonteCarloPlan, source: SumsSource<'_>) -> Result<(Statistics, VarianceParts)> {
    let (problem, noise) = (&inputs.problem, &inputs.noise);
    let uncertainty = inputs.required_uncertainty(STATISTICS_NEED_ONE)?;
    let MonteCarloPlan { runs, seed, nonlinear_runs, ref rows } = *plan;
    noise.validate()?;
    let mean = uncertainty.mean_for(problem)?;
    let sensitivity = Sensitivity::compute(problem)?;
    let selected = rows.resolve(sensitivity.len())?;
    let constants = covariance(&sensitivity, &mean, uncertainty);
    // The constants' overflow is named by its source.
    check_covariance(&constants, &sensitivity, &mean, uncertainty)?;
    let (full, constants_variance, noise_variance) = if noise.is_zero() {
        let variance: Vec<Components> = constants.sigma.iter().map(|s| s.map(|v| v * v)).collect();
        let zeros = vec![[0.0; COMPONENT_COUNT]; variance.len()];
        (constants, variance, zeros)
    } else {
        let noise_covariance = crate::analysis::NoiseCovariance::compute(problem, noise)?;
        let total = crate::analysis::total_covariance(&sensitivity, &mean, uncertainty, &noise_covariance)?;
        check_covariance(&total.covariance, &sensitivity, &mean, uncertainty)?;
        (total.covariance, total.constants_variance, total.noise_variance)
    };
    let warnings = validity_warnings(&full, uncertainty, &sensitivity, &problem.gravity);
    let cancel = problem.cancel.as_deref();
    let progress = match &source {
        SumsSource::Compute(progress) => *progress,
        SumsSource::Given { .. } => None,
    };
    let options = |runs| MonteCarloOptions { runs, seed, keep: KEPT_SAMPLES, progress, cancel };
    let (mut given_linear, mut given_exact) = match source {
        SumsSource::Compute(_) => (None, None),
        SumsSource::Given { linear, exact } => (Some(linear), Some(exact)),
    };
    // Computed here, or finished from the sums given (their rows checked).
    let finish = |prepared: Prepared<'_>, given: Option<Option<MonteCarloSums>>, what: &str| -> Result<MonteCarlo> {
        match given {
            None => {
                let n = prepared.runs;
                prepared.run(&options(n))
            }
            Some(Some(total))
                if total.first.len() == prepared.rows.len() && total.second.len() == prepared.rows.len() =>
            {
                Ok(prepared.finish(total))
            }
            Some(other) => Err(SinsError::Invalid {
                field: format!("{what} sums"),
                reason: match other {
                    None => "missing: the statistics ask for this Monte Carlo".into(),
                    Some(t) => {
                        format!("given for {} rows, the statistics evaluate {}", t.first.len(), prepared.rows.len())
                    }
                },
            }),
        }
    };
    let noise_nominal =
        if runs > 0 && !noise.is_zero() { Some(crate::analysis::NominalSteps::compute(problem)?) } else { None };
    let monte_carlo = (runs > 0)
        .then(|| {
            let given = given_linear.take().map(Option::<&MonteCarloSums>::cloned);
            if let Some(nominal) = &noise_nominal {
                let prepared = crate::analysis::prepare_noise(
                    &sensitivity,
                    nominal,
                    &mean,
                    uncertainty,
                    noise,
                    rows,
                    &options(runs),
                )?;
                finish(prepared, given, "linear")?.checked("the linear-model Monte Carlo")
            } else {
                let prepared = prepare_linear(&sensitivity, &mean, uncertainty, rows, &options(runs))?;
                finish(prepared, given, "linear")?.checked("the linear-model Monte Carlo")
            }
        })
        .transpose()?;
    let nonlinear = (nonlinear_runs > 0)
        .then(|| {
            let given = given_exact.take().map(Option::<&MonteCarloSums>::cloned);
            let prepared = prepare_exact(problem, &mean, uncertainty, noise, rows, &options(nonlinear_runs))?;
            finish(prepared, given, "nonlinear")?.checked("the exact-error Monte Carlo")
        })
        .transpose()?;
    let pick = |v: &[Components]| -> Vec<Components> { selected.iter().map(|&r| v[r]).collect() };
    let t_s: Vec<f64> = selected.iter().map(|&r| full.t_s[r]).collect();
    let covariance = Covariance { t_s: t_s.clone(), mean: pick(&full.mean), sigma: pick(&full.sigma) };
    let parts = VarianceParts { t_s, constants: pick(&constants_variance), noise: pick(&noise_variance) };
    Ok((Statistics { distribution: uncertainty.distribution, covariance, monte_carlo, nonlinear, warnings }, parts))
}

/// Which Monte Carlo of the statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// The linear model ([`monte_carlo`], with noise [`crate::analysis::noise_monte_carlo`]).
    Linear,
    /// The exact error ([`exact_monte_carlo`]).
    Exact,
}

/// Samples per unit of a Monte Carlo of the statistics: [`CHUNK`] for the linear model without
/// noise, [`crate::analysis::BLOCK`] with noise, [`EXACT_BLOCK`] for the exact error.
#[must_use]
pub fn unit_samples(sampling: Sampling, noise_is_zero: bool) -> usize {
    match (sampling, noise_is_zero) {
        (Sampling::Linear, true) => CHUNK,
        (Sampling::Linear, false) => crate::analysis::BLOCK,
        (Sampling::Exact, _) => EXACT_BLOCK,
    }
}

/// The number of units of `runs` samples of `sampling` for `inputs` (their noise decides the
/// linear model's unit).
#[must_use]
pub fn unit_count(inputs: &Inputs, sampling: Sampling, runs: usize) -> usize {
    runs.div_ceil(unit_samples(sampling, inputs.noise.is_zero()))
}

/// The sums of units `units` (a range of unit indices, [`unit_count`] in all) of the Monte Carlo
/// `sampling` of `plan` (its `runs` for the linear model, its `nonlinear_runs` for the exact
/// error) that [`statistics_with_parts`] runs for `inputs`, one [`MonteCarloSums`] per unit in
/// order, each with the samples it keeps for plots. Merged in unit order from zero
/// ([`MonteCarloSums::merge`]) over every unit and given to [`statistics_from_sums`], they give
/// [`statistics_with_parts`]'s numbers bit for bit, however the units were split among processes
/// or machines: a unit's samples and noise are those of their sample indices, whoever computes
/// them.
pub fn partial_sums(
    inputs: &Inputs,
    sampling: Sampling,
    plan: &MonteCarloPlan,
    units: std::ops::Range<usize>,
) -> Result<Vec<MonteCarloSums>> {
    let uncertainty = inputs.required_uncertainty(STATISTICS_NEED_ONE)?;
    let (problem, noise, rows) = (&inputs.problem, &inputs.noise, &plan.rows);
    noise.validate()?;
    let mean = uncertainty.mean_for(problem)?;
    let runs = match sampling {
        Sampling::Linear => plan.runs,
        Sampling::Exact => plan.nonlinear_runs,
    };
    let options = MonteCarloOptions { runs, seed: plan.seed, keep: KEPT_SAMPLES, progress: None, cancel: None };
    match sampling {
        Sampling::Linear => {
            let sensitivity = Sensitivity::compute(problem)?;
            if noise.is_zero() {
                prepare_linear(&sensitivity, &mean, uncertainty, rows, &options)?.partials(units)
            } else {
                let nominal = crate::analysis::NominalSteps::compute(problem)?;
                let prepared =
                    crate::analysis::prepare_noise(&sensitivity, &nominal, &mean, uncertainty, noise, rows, &options)?;
                prepared.partials(units)
            }
        }
        Sampling::Exact => prepare_exact(problem, &mean, uncertainty, noise, rows, &options)?.partials(units),
    }
}

/// [`statistics_with_parts`] with the Monte Carlos finished from their merged sums (every unit of
/// [`partial_sums`] merged in unit order): `linear` for `plan.runs > 0`, `exact` for
/// `plan.nonlinear_runs > 0`, each evaluated at `plan.rows`. The covariance is computed here.
pub fn statistics_from_sums(
    inputs: &Inputs,
    plan: &MonteCarloPlan,
    linear: Option<&MonteCarloSums>,
    exact: Option<&MonteCarloSums>,
) -> Result<(Statistics, VarianceParts)> {
    assemble(inputs, plan, SumsSource::Given { linear, exact })
}

/// The end of the error for statistics asked of inputs without an uncertainty.
const STATISTICS_NEED_ONE: &str = "statistics need one";

/// The components written to the statistics CSV: all 12, `dx .. dgamma, phi_x .. phi_z`.
const CSV_COMPONENTS: usize = COMPONENT_COUNT;

impl Statistics {
    /// Writes the statistics CSV: `t`, `sigma_dx .. sigma_phi_z` (covariance), `mean_dx ..
    /// mean_phi_z` (the linear model at the mean), then with a Monte Carlo `mc_mean_*`,
    /// `mc_sigma_*`, with a nonlinear one `nl_mean_*`, `nl_sigma_*` (m, m/s, rad; each block
    /// `dx .. dgamma` then `phi_x .. phi_z`).
    pub fn write_csv<W: Write>(&self, out: W) -> std::result::Result<(), csv::Error> {
        let names = &COMPONENTS[..CSV_COMPONENTS];
        let mut header = vec!["t".to_owned()];
        let mut blocks: Vec<(&str, &[Components])> =
            vec![("sigma", &self.covariance.sigma), ("mean", &self.covariance.mean)];
        for (prefix, mc) in [("mc", &self.monte_carlo), ("nl", &self.nonlinear)] {
            if let Some(mc) = mc.as_ref().filter(|m| m.rows.len() == self.covariance.t_s.len()) {
                blocks.push((if prefix == "mc" { "mc_mean" } else { "nl_mean" }, &mc.mean));
                blocks.push((if prefix == "mc" { "mc_sigma" } else { "nl_sigma" }, &mc.sigma));
            }
        }
        for (prefix, _) in &blocks {
            header.extend(names.iter().map(|n| format!("{prefix}_{n}")));
        }
        let mut w = csv::Writer::from_writer(out);
        w.write_record(&header)?;
        for (i, t) in self.covariance.t_s.iter().enumerate() {
            let mut record = vec![format!("{t:?}")];
            for (_, values) in &blocks {
                record.extend(values[i][..CSV_COMPONENTS].iter().map(|v| format!("{v:?}")));
            }
            w.write_record(&record)?;
        }
        w.flush()?;
        Ok(())
    }

    /// Writes [`Statistics::write_csv`] to a file.
    pub fn to_csv_file(&self, path: impl AsRef<Path>) -> Result<()> {
        crate::run::write_csv_file(path.as_ref(), |f| self.write_csv(f))
    }
}
