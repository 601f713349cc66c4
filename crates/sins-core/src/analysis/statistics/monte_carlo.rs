//! The Monte Carlo of the linear model: samples of the article's parameters drawn around their
//! means ([`draw_samples`], reproducible by seed and sample index in chunks of [`LINEAR_UNIT_SAMPLES`]), pushed
//! through the sensitivities, their sums reduced in chunk order ([`MonteCarloSums`]) into means and
//! sigmas at the chosen output rows ([`OutputRows`]).
use crate::analysis::{ComponentCovariance, Distribution, Uncertainty};
use crate::error::{short, Result, SinsError};
use crate::run::{
    components_of, error_state_from, ArticleParameters, Components, Sensitivity, COMPONENTS, COMPONENT_COUNT,
    LINEAR_PARAMETERS, STATE_ROWS,
};
use nalgebra::{Const, Dyn, OMatrix};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rayon::prelude::*;

use std::sync::atomic::{AtomicBool, Ordering};

/// Samples per chunk of the Monte Carlo (one random stream each).
pub const LINEAR_UNIT_SAMPLES: usize = 2048;

/// Which output rows a Monte Carlo evaluates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum OutputRows {
    /// Every output time.
    All,
    /// The last output time only (final errors).
    Last,
    /// These output rows, in this order.
    Indices(Vec<usize>),
}

impl OutputRows {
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
    /// How many sample trajectories to keep (the first ones, at most [`LINEAR_UNIT_SAMPLES`]), for plots.
    pub keep: usize,
    /// Called with `(samples done, runs)` as the work proceeds.
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    /// Set from another thread to stop: the Monte Carlo then returns
    /// [`SinsError::MonteCarloCancelled`] within one chunk's output row.
    pub cancel: Option<&'a AtomicBool>,
    /// Also sum the products of every pair of components, for the samples' covariance
    /// ([`MonteCarlo::covariance`]: what the Earth-fixed statistics map).
    pub products: bool,
}

impl MonteCarloOptions<'_> {
    /// `runs` samples with `seed`, none kept, no progress report, no cancel flag, no products.
    #[must_use]
    pub fn new(runs: usize, seed: u64) -> Self {
        Self { runs, seed, keep: 0, progress: None, cancel: None, products: false }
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
    /// The sample covariance (with `runs - 1`) of the components at each row, when the products
    /// were summed ([`MonteCarloOptions::products`]); else empty.
    pub covariance: Vec<ComponentCovariance>,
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
    let mut chunk = first / LINEAR_UNIT_SAMPLES;
    while chunk * LINEAR_UNIT_SAMPLES < end {
        let (start, stop) = ((chunk * LINEAR_UNIT_SAMPLES).max(first), ((chunk + 1) * LINEAR_UNIT_SAMPLES).min(end));
        let mut rng = stream(seed, chunk);
        for i in chunk * LINEAR_UNIT_SAMPLES..stop {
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
/// samples, of one unit of a Monte Carlo (a chunk of [`LINEAR_UNIT_SAMPLES`] samples, or a block of the noise
/// and exact-error paths), or of several merged in unit order. A Monte Carlo is the left fold of
/// its units' sums in unit order from zero ([`MonteCarloSums::merge`]), so the sums of the units
/// computed anywhere ([`partial_sums`](crate::analysis::partial_sums)) and merged in that order give its numbers bit for
/// bit ([`statistics_from_sums`](crate::analysis::statistics_from_sums)).
#[derive(Debug, Clone, PartialEq)]
pub struct MonteCarloSums {
    /// Per evaluated row: the sum of `x - shift` of each component.
    pub first: Vec<Components>,
    /// Per evaluated row: the sum of `(x - shift)^2`.
    pub second: Vec<Components>,
    /// The kept samples of these units (`kept[k][i]`: sample `k` at evaluated row `i`).
    pub kept: Vec<Vec<Components>>,
    /// Per evaluated row, when summed ([`MonteCarloOptions::products`]): the sums of
    /// `(x - shift)_i (x - shift)_j`, every pair (the diagonal is `second`'s). Else empty.
    pub products: Vec<ComponentCovariance>,
}

impl MonteCarloSums {
    /// Zero sums for `rows` evaluated rows, nothing kept, the products summed when `products`.
    #[must_use]
    pub fn zeros(rows: usize, products: bool) -> Self {
        Self {
            first: vec![[0.0; COMPONENT_COUNT]; rows],
            second: vec![[0.0; COMPONENT_COUNT]; rows],
            kept: Vec::new(),
            products: if products { vec![ComponentCovariance::zeros(); rows] } else { Vec::new() },
        }
    }

    pub(crate) fn add_sample(&mut self, ri: usize, x: &Components, shift: &Components) {
        let d: Components = std::array::from_fn(|c| x[c] - shift[c]);
        for ((first, second), dc) in self.first[ri].iter_mut().zip(self.second[ri].iter_mut()).zip(&d) {
            *first += dc;
            *second += dc * dc;
        }
        if let Some(p) = self.products.get_mut(ri) {
            // The whole d d^T, column by column: fixed-length slices the compiler vectorises
            // (cheaper than the 66 products of the triangle through bounds-checked indexing).
            for (column, dj) in p.as_mut_slice().chunks_exact_mut(COMPONENT_COUNT).zip(d) {
                for (x, di) in column.iter_mut().zip(&d) {
                    *x += di * dj;
                }
            }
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
        for (a, b) in self.products.iter_mut().zip(&other.products) {
            *a += b;
        }
        self.kept.extend(other.kept);
    }

    pub(crate) fn finish(
        self,
        runs: usize,
        seed: u64,
        rows: Vec<usize>,
        t_s: Vec<f64>,
        shift: &[Components],
    ) -> MonteCarlo {
        #[allow(clippy::cast_precision_loss)]
        let n = runs as f64;
        let mut mean = Vec::with_capacity(rows.len());
        let mut sigma = Vec::with_capacity(rows.len());
        let mut covariance = Vec::with_capacity(self.products.len());
        for (ri, products) in self.products.iter().enumerate() {
            // (S2 - S1 S1^T / n) / (n - 1), the diagonal from `second` (the same sums).
            let (s1, s2) = (&self.first[ri], &self.second[ri]);
            covariance.push(ComponentCovariance::from_fn(|i, j| {
                let sum = if i == j { s2[i] } else { products[(i, j)] };
                (sum - s1[i] * s1[j] / n) / (n - 1.0)
            }));
        }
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
        MonteCarlo { runs, seed, rows, t_s, mean, sigma, samples: self.kept, covariance }
    }
}

/// A Monte Carlo made ready: its rows, times and shift, and the work of one unit.
pub(crate) struct PreparedMonteCarlo<'a> {
    pub(crate) runs: usize,
    pub(crate) seed: u64,
    pub(crate) rows: Vec<usize>,
    pub(crate) t_s: Vec<f64>,
    pub(crate) shift: Vec<Components>,
    /// Samples per unit.
    pub(crate) unit: usize,
    /// Whether the units sum the products.
    pub(crate) products: bool,
    /// The sums of one unit.
    #[allow(clippy::type_complexity)]
    pub(crate) process: Box<dyn Fn(usize) -> Result<MonteCarloSums> + Sync + 'a>,
}

impl PreparedMonteCarlo<'_> {
    pub(crate) fn units(&self) -> usize {
        self.runs.div_ceil(self.unit)
    }

    fn samples_in(&self, unit: usize) -> usize {
        self.unit.min(self.runs.saturating_sub(unit * self.unit))
    }

    /// Every unit, merged in order.
    pub(crate) fn run(self, options: &MonteCarloOptions<'_>) -> Result<MonteCarlo> {
        let mut total = MonteCarloSums::zeros(self.rows.len(), self.products);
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
    rows: &OutputRows,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    prepare_linear(sensitivity, mean, uncertainty, rows, options)?.run(options)?.checked("the linear-model Monte Carlo")
}

/// [`monte_carlo`] made ready, by chunks of [`LINEAR_UNIT_SAMPLES`] samples.
#[allow(clippy::many_single_char_names)]
pub(crate) fn prepare_linear<'a>(
    sensitivity: &'a Sensitivity,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    rows: &OutputRows,
    options: &MonteCarloOptions<'a>,
) -> Result<PreparedMonteCarlo<'a>> {
    check_runs(options.runs)?;
    let rows = rows.resolve(sensitivity.len())?;
    let shift: Vec<Components> = {
        let p = sensitivity.map.exact(mean);
        rows.iter().map(|&r| sensitivity.components(r, &p)).collect()
    };
    let (runs, seed, cancel, products) = (options.runs, options.seed, options.cancel, options.products);
    let keep = options.keep.min(LINEAR_UNIT_SAMPLES).min(runs);
    let (unit_rows, unit_shift) = (rows.clone(), shift.clone());
    let process = move |chunk: usize| -> Result<MonteCarloSums> {
        let n = LINEAR_UNIT_SAMPLES.min(runs - chunk * LINEAR_UNIT_SAMPLES);
        let mut rng = stream(seed, chunk);
        let mut p = OMatrix::<f64, Const<LINEAR_PARAMETERS>, Dyn>::zeros(n);
        for k in 0..n {
            p.set_column(k, &sensitivity.map.exact(&draw_one(&mut rng, mean, uncertainty)));
        }
        let mut e = OMatrix::<f64, Const<STATE_ROWS>, Dyn>::zeros(n);
        let mut sums = MonteCarloSums::zeros(unit_rows.len(), products);
        let kept_here = if chunk == 0 { keep } else { 0 };
        sums.kept = vec![Vec::with_capacity(unit_rows.len()); kept_here];
        for (ri, &row) in unit_rows.iter().enumerate() {
            if cancel.is_some_and(|c| c.load(Ordering::Relaxed)) {
                return Err(SinsError::MonteCarloCancelled { done: chunk * LINEAR_UNIT_SAMPLES, runs });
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
    Ok(PreparedMonteCarlo {
        runs,
        seed,
        rows,
        t_s,
        shift,
        unit: LINEAR_UNIT_SAMPLES,
        products,
        process: Box::new(process),
    })
}

fn cancelled(options: &MonteCarloOptions<'_>) -> bool {
    options.cancel.is_some_and(|c| c.load(Ordering::Relaxed))
}

/// Runs the units `units` of `prepared` in parallel batches and hands their sums to `sink` in unit
/// order, so the sums do not depend on the number of threads.
fn reduce_in_order(
    prepared: &PreparedMonteCarlo<'_>,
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
