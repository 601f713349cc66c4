//! The filter's Monte Carlo (docs/METHOD.md section 10): per sample the constants, the noise of
//! every step and of every fix are drawn, the error of the linear model propagates over each step
//! by the step's discrete model ([`super::discrete`]: white noise held over the step, the biases'
//! exact steps), and at each fix the filter's correction `K z`, `z = H e + v`, is fed back with
//! the gains of the covariance. The sample covariance of the corrected error checks the true
//! covariance; the mean of `e^T P_f^+ e` over the filter's states (the NEES) checks the filter's
//! own.
//!
//! # Reproducibility
//! Samples run in units of [`AIDED_UNIT_SAMPLES`]; sample `i`'s draws come from its own stream,
//! keyed by the seed and `i`, in a fixed order (the 33 constants, the bias states' start, then per
//! step the white axes and each bias's three, per fix its rows), and the units' sums merge in unit
//! order: a seed gives the same bits on any number of threads.
use super::discrete::StepView;
use super::lincov::{AidedCovariance, Setup};
use crate::analysis::{Distribution, MonteCarlo, MonteCarloSums, NAV_STATES};
use crate::error::Result;
use crate::run::{for_each_step, Components, ARTICLE_PARAMETERS, COMPONENT_COUNT};
use nalgebra::{DMatrix, SMatrix};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;

/// Samples per unit of the filter's Monte Carlo.
pub const AIDED_UNIT_SAMPLES: usize = 250;

/// The filter's Monte Carlo at the evaluated rows.
#[derive(Debug, Clone, PartialEq)]
pub struct FilterMonteCarlo {
    /// The corrected error's sample statistics.
    pub monte_carlo: MonteCarlo,
    /// The mean NEES over the filter's states at each evaluated row.
    pub nees: Vec<f64>,
    /// The states the NEES is taken over there (the rank of the filter's covariance).
    pub nees_dof: Vec<usize>,
}

/// What the Monte Carlo evaluates at each of its rows.
pub(crate) struct Evaluation<'a> {
    /// The output rows (indices into the covariance's rows).
    pub rows: &'a [usize],
    /// The component map `(phi, dV, dR)` -> components at each.
    pub maps: &'a [SMatrix<f64, COMPONENT_COUNT, NAV_STATES>],
    /// The free mean's components at each.
    pub free_mean: &'a [Components],
    /// The aided mean's (the sums' shift).
    pub mean: &'a [Components],
    /// The free mean of `(phi, dV, dR)` there (the recursion without fixes).
    pub free_nav: &'a [super::NavVector],
}

fn stream(seed: u64, i: usize) -> Xoshiro256PlusPlus {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..24].copy_from_slice(b"sins-aided-mc-v1");
    let mut keyed = ChaCha8Rng::from_seed(key);
    keyed.set_stream(i as u64);
    let mut state = [0u8; 32];
    for chunk in state.chunks_exact_mut(8) {
        chunk.copy_from_slice(&keyed.random::<u64>().to_le_bytes());
    }
    Xoshiro256PlusPlus::from_seed(state)
}

/// The whitening `W` (rank x the filter's states) of the filter's covariance: `|W e|^2` is
/// `e^T P_f^+ e`. The states' units differ by many orders (m^2 beside (rad/s)^2), so the rank is
/// taken on the correlation matrix `D^-1/2 P_f D^-1/2` (a state of zero variance is left out).
fn whitening(p_f: &DMatrix<f64>) -> DMatrix<f64> {
    let m = p_f.nrows();
    let scale: Vec<f64> = (0..m).map(|i| if p_f[(i, i)] > 0.0 { 1.0 / p_f[(i, i)].sqrt() } else { 0.0 }).collect();
    let correlation = DMatrix::from_fn(m, m, |i, j| p_f[(i, j)] * scale[i] * scale[j]);
    let eigen = correlation.symmetric_eigen();
    let kept: Vec<usize> = (0..m).filter(|&k| eigen.eigenvalues[k] > 1e-12 * m as f64).collect();
    DMatrix::from_fn(kept.len(), m, |r, c| {
        eigen.eigenvectors[(c, kept[r])] * scale[c] / eigen.eigenvalues[kept[r]].sqrt()
    })
}

/// The Monte Carlo of `runs` samples with `seed`, the gains of `covariance` (kept with its
/// `filter_full` at every output row), evaluated as `at` says.
#[allow(clippy::too_many_arguments)]
pub(crate) fn filter_monte_carlo(
    setup: &Setup<'_>,
    covariance: &AidedCovariance,
    at: &Evaluation<'_>,
    runs: usize,
    seed: u64,
    keep: usize,
    products: bool,
) -> Result<FilterMonteCarlo> {
    let states: Vec<usize> = (0..setup.layout.dim()).filter(|&s| setup.layout.modelled[s]).collect();
    let whitenings: Vec<DMatrix<f64>> = at.rows.iter().map(|&r| whitening(&covariance.filter_full[r])).collect();
    let units = runs.div_ceil(AIDED_UNIT_SAMPLES);
    let sums: Vec<Result<(MonteCarloSums, Vec<f64>)>> = (0..units)
        .into_par_iter()
        .map(|u| {
            let first = u * AIDED_UNIT_SAMPLES;
            let n = AIDED_UNIT_SAMPLES.min(runs - first);
            unit(
                setup,
                covariance,
                at,
                &states,
                &whitenings,
                (first, n),
                seed,
                keep.saturating_sub(first).min(n),
                products,
            )
        })
        .collect();
    let mut total = MonteCarloSums::zeros(at.rows.len(), products);
    let mut nees = vec![0.0; at.rows.len()];
    for s in sums {
        let (sums, unit_nees) = s?;
        total.merge(sums);
        for (a, b) in nees.iter_mut().zip(unit_nees) {
            *a += b;
        }
    }
    #[allow(clippy::cast_precision_loss)]
    let n = runs as f64;
    let t_s = at.rows.iter().map(|&r| covariance.t_s[r]).collect();
    Ok(FilterMonteCarlo {
        monte_carlo: total.finish(runs, seed, at.rows.to_vec(), t_s, at.mean),
        nees: nees.into_iter().map(|v| v / n).collect(),
        nees_dof: whitenings.iter().map(DMatrix::nrows).collect(),
    })
}

/// One unit: samples `first..first + n`, keeping the first `keep` samples.
#[allow(clippy::too_many_arguments, clippy::too_many_lines)]
fn unit(
    setup: &Setup<'_>,
    covariance: &AidedCovariance,
    at: &Evaluation<'_>,
    states: &[usize],
    whitenings: &[DMatrix<f64>],
    (first, n): (usize, usize),
    seed: u64,
    keep: usize,
    products: bool,
) -> Result<(MonteCarloSums, Vec<f64>)> {
    let layout = &setup.layout;
    let d = layout.dim();
    let nb = layout.biases.len();
    let mut rngs: Vec<Xoshiro256PlusPlus> = (0..n).map(|i| stream(seed, first + i)).collect();
    let distribution = setup.uncertainty.distribution;
    let draw_constant = |rng: &mut Xoshiro256PlusPlus| -> f64 {
        match distribution {
            Distribution::Normal => rng.sample(StandardNormal),
            Distribution::Uniform => 3.0_f64.sqrt() * (2.0 * rng.random::<f64>() - 1.0),
        }
    };
    // The start: the present initial errors plus each sample's draw.
    let mut e = DMatrix::zeros(d, n);
    let mut z = DMatrix::zeros(ARTICLE_PARAMETERS, n);
    for (i, rng) in rngs.iter_mut().enumerate() {
        for j in 0..ARTICLE_PARAMETERS {
            z[(j, i)] = draw_constant(rng);
        }
        for b in &layout.biases {
            let s: f64 = rng.sample(StandardNormal);
            e[(b.state, i)] = b.model.initial_variance.sqrt() * s;
        }
    }
    e.gemm(1.0, &setup.initial_columns, &z, 1.0);
    for i in 0..n {
        for r in 0..NAV_STATES {
            e[(r, i)] += setup.initial_mean[r];
        }
    }
    let mut sums = MonteCarloSums::zeros(at.rows.len(), products);
    let mut nees = vec![0.0; at.rows.len()];
    let mut kept: Vec<Vec<Components>> = vec![Vec::with_capacity(at.rows.len()); keep];
    let mut evaluate = |ri: usize, e: &DMatrix<f64>| {
        let map = &at.maps[ri];
        for i in 0..n {
            let dev = nalgebra::SVector::<f64, NAV_STATES>::from_fn(|r, _| e[(r, i)]) - at.free_nav[ri];
            let c = map * dev;
            let x: Components = std::array::from_fn(|k| at.free_mean[ri][k] + c[k]);
            sums.add_sample(ri, &x, &at.mean[ri]);
            if i < keep {
                kept[i].push(x);
            }
        }
        let w = &whitenings[ri];
        if w.nrows() > 0 {
            let em = DMatrix::from_fn(states.len(), n, |r, c| e[(states[r], c)]);
            let we = w * em;
            nees[ri] += we.iter().map(|v| v * v).sum::<f64>();
        }
    };
    let mut row_cursor = 0;
    let mut output_row = 0;
    if at.rows.first() == Some(&0) {
        evaluate(0, &e);
        row_cursor = 1;
    }
    let (mut top, mut w6, mut xi0, mut xi1, mut xi2) = (
        DMatrix::zeros(NAV_STATES, n),
        DMatrix::zeros(6, n),
        DMatrix::zeros(nb.max(1), n),
        DMatrix::zeros(nb.max(1), n),
        DMatrix::zeros(nb.max(1), n),
    );
    let gains = &covariance.gains;
    let mut next_gain = 0;
    let white_axes: Vec<usize> = (0..6).filter(|&a| setup.white_psd[a] > 0.0).collect();
    let bias_states: Vec<usize> = layout.biases.iter().map(|b| b.state).collect();
    let (mut white_scale, mut scale_h_s) = (vec![0.0; white_axes.len()], f64::NAN);
    // One step: the draws, the propagation, the fixes that end it, the evaluation at an output.
    let mut step = |v: &StepView<'_>, output: bool, grid_step: usize| {
        // The white draws' scale, sqrt(PSD / h): recomputed only when the step's length changes.
        if v.h_s != scale_h_s {
            scale_h_s = v.h_s;
            for (s, &a) in white_scale.iter_mut().zip(&white_axes) {
                *s = (setup.white_psd[a] / v.h_s).sqrt();
            }
        }
        // The draws, sample by sample (each from its own stream), into column-major buffers.
        let columns = rngs.iter_mut().zip(w6.as_mut_slice().chunks_exact_mut(6));
        let bias_columns = xi0
            .as_mut_slice()
            .chunks_exact_mut(nb.max(1))
            .zip(xi1.as_mut_slice().chunks_exact_mut(nb.max(1)))
            .zip(xi2.as_mut_slice().chunks_exact_mut(nb.max(1)));
        for ((rng, w), ((x0, x1), x2)) in columns.zip(bias_columns) {
            for (&a, s) in white_axes.iter().zip(&white_scale) {
                let g: f64 = rng.sample(StandardNormal);
                w[a] = s * g;
            }
            for (k, l) in v.factors.chunks_exact(9).enumerate() {
                let g: [f64; 3] = std::array::from_fn(|_| rng.sample(StandardNormal));
                x0[k] = l[0] * g[0];
                x1[k] = l[3] * g[0] + l[4] * g[1];
                x2[k] = l[6] * g[0] + l[7] * g[1] + l[8] * g[2];
            }
        }
        top.gemm(1.0, &v.phi_nav, &e, 0.0);
        if !white_axes.is_empty() {
            top.gemm(1.0, &v.white, &w6, 1.0);
        }
        if nb > 0 {
            top.gemm(1.0, &v.m0, &xi0, 1.0);
            top.gemm(1.0, &v.m1, &xi1, 1.0);
        }
        // Column by column: the navigation rows, the diagonal, the biases' step noise.
        let rest = v.diagonal;
        for ((column, nav), x2) in e
            .as_mut_slice()
            .chunks_exact_mut(d)
            .zip(top.as_slice().chunks_exact(NAV_STATES))
            .zip(xi2.as_slice().chunks_exact(nb.max(1)))
        {
            for ((x, t), p) in column[..NAV_STATES].iter_mut().zip(nav).zip(v.present) {
                *x = t + p;
            }
            for (x, s) in column[NAV_STATES..].iter_mut().zip(rest) {
                *x *= s;
            }
            for (b, x) in bias_states.iter().zip(x2) {
                column[*b] += x;
            }
        }
        while grid_step > 0 && next_gain < gains.len() && gains[next_gain].step == grid_step {
            let g = &gains[next_gain];
            next_gain += 1;
            let m = g.sigma.len();
            let mut noise = DMatrix::zeros(m, n);
            for (i, rng) in rngs.iter_mut().enumerate() {
                for r in 0..m {
                    let x: f64 = rng.sample(StandardNormal);
                    noise[(r, i)] = g.sigma[r] * x;
                }
            }
            let mut innovation = &g.axes * noise;
            innovation.gemm(1.0, &g.h, &e, 1.0);
            e.gemm(-1.0, &g.k, &innovation, 1.0);
        }
        if output {
            output_row += 1;
            if at.rows.get(row_cursor) == Some(&output_row) {
                evaluate(row_cursor, &e);
                row_cursor += 1;
            }
        }
    };
    let cancel = setup.problem.cancel.as_deref();
    if let Some(models) = covariance.steps.as_ref() {
        let mut t_s = setup.grid.start_s;
        for k in 0..models.len() {
            if k % crate::run::CANCEL_CHECK_STEPS == 0
                && cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
            {
                return Err(crate::error::SinsError::Cancelled { t_s });
            }
            step(&models.view(k), models.output[k], models.grid_step[k]);
            t_s += models.h_s[k];
        }
    } else {
        // Too long a flight to keep every step's model: each unit recomputes them.
        let (grid, mut disc, mut grid_step) = (&setup.grid, setup.discrete(false), 0);
        for_each_step(grid, &setup.problem.flight, cancel, |s| {
            disc.advance(s);
            let end = grid_step < grid.steps && s.end_s == crate::analysis::step_end_s(grid, grid_step + 1);
            grid_step += usize::from(end);
            let factors = disc.factors();
            step(&disc.view(&factors, s.h_s), s.output, if end { grid_step } else { 0 });
            Ok(())
        })?;
    }
    sums.kept = kept;
    Ok((sums, nees))
}
