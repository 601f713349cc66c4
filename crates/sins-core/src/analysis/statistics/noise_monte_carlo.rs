//! The Monte Carlo of the linear model with sensor noise (docs/METHOD.md section 8): each sample
//! draws the random constants (as [`crate::analysis::monte_carlo`] does, pushed through the
//! sensitivities) and a realisation of every noise process on the run's RK4 grid, and integrates
//! the phi form of (8) driven by it along the nominal, which is integrated once
//! ([`NominalSteps`]) and shared by every sample.
//!
//! Samples are processed in blocks of [`NOISE_UNIT_SAMPLES`] and their sums merged in block order, so a seed gives
//! bit-identical results whatever the number of threads.
use crate::analysis::{
    draw_samples, MonteCarlo, MonteCarloOptions, MonteCarloSums, OutputRows, PreparedMonteCarlo, Uncertainty,
};
use crate::analysis::{noise_step, noise_stream, sampling_plan, NoiseSampler, NominalSteps, SamplingPlan, StepFactors};
use crate::error::{Result, SinsError};
use crate::model::skew;
use crate::model::ErrorState;
use crate::model::{NoiseModel, Process, Triad, NOISE_SOURCES};
use crate::run::{components_of, error_state_from, ArticleParameters, Components, Sensitivity, COMPONENT_COUNT};
use nalgebra::{SMatrix, SVector, Vector3};
use rand::RngExt;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;

/// Samples per parallel block.
pub const NOISE_UNIT_SAMPLES: usize = 64;

/// The noise part of one sample at every output row it reaches: `(phi, dV, dR)` handed to `at`.
fn one_sample(
    nominal: &NominalSteps,
    sampler: &mut NoiseSampler<'_>,
    plan: &SamplingPlan,
    mut at: impl FnMut(usize, &Vector3<f64>, &Vector3<f64>, &Vector3<f64>),
) {
    let (mut phi, mut dv, mut dr) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
    for (k, step) in nominal.steps.iter().enumerate() {
        let (ug, ua) = sampler.step(plan.factors(k));
        (phi, dv, dr) = noise_step(step, (&phi, &dv, &dr), &ug, &ua);
        if let Some(row) = step.output_row {
            at(row, &phi, &dv, &dr);
        }
    }
}

/// The weights of every step's noise in `(phi, dV, dR)` at one output row: the RK4 steps are
/// linear, `x+ = Phi x + Gamma u`, so the row's error is a fixed linear combination of each step's
/// held value (white noise plus the biases' means `m0`) and slope (the biases' `m1`) (the discrete
/// adjoint, built backwards from the row with the very steps [`one_sample`] takes: the same sums to
/// rounding, at a third of the work per sample and step).
struct RowWeights {
    /// Per step: columns 0..6 on the held value (gyro x, y, z, accelerometer x, y, z), 6..12 on the
    /// slope.
    input: Vec<SMatrix<f64, 9, 12>>,
}

fn pack((p, v, r): (Vector3<f64>, Vector3<f64>, Vector3<f64>)) -> SVector<f64, 9> {
    SVector::<f64, 9>::from([p.x, p.y, p.z, v.x, v.y, v.z, r.x, r.y, r.z])
}

fn row_weights(nominal: &NominalSteps, row: usize) -> RowWeights {
    let steps = nominal.steps.iter().position(|s| s.output_row == Some(row)).map_or(0, |k| k + 1);
    let mut out = RowWeights { input: vec![SMatrix::zeros(); steps] };
    let mut lambda = SMatrix::<f64, 9, 9>::identity();
    let (zero, zero3) = (Vector3::zeros(), [Vector3::zeros(); 3]);
    for k in (0..steps).rev() {
        let step = &nominal.steps[k];
        for t in 0..2 {
            for axis in 0..3 {
                // The step's response from rest to a unit input at its start, middle and end.
                let g: [SVector<f64, 9>; 3] = std::array::from_fn(|m| {
                    let mut u = zero3;
                    u[m][axis] = 1.0;
                    let (ug, ua) = if t == 0 { (u, zero3) } else { (zero3, u) };
                    pack(noise_step(step, (&zero, &zero, &zero), &ug, &ua))
                });
                let col = 3 * t + axis;
                out.input[k].set_column(col, &(lambda * (g[0] + g[1] + g[2])));
                out.input[k].set_column(6 + col, &(lambda * (g[2] - g[0])));
            }
        }
        let phi_k = SMatrix::<f64, 9, 9>::from_fn(|i, j| {
            let mut x = SVector::<f64, 9>::zeros();
            x[j] = 1.0;
            let (p, v, r) = (x.fixed_rows::<3>(0).into(), x.fixed_rows::<3>(3).into(), x.fixed_rows::<3>(6).into());
            pack(noise_step(step, (&p, &v, &r), &zero3, &zero3))[i]
        });
        lambda *= phi_k;
    }
    out
}

/// One sample's noise state in the weighted sum.
struct Lane {
    x: SVector<f64, 9>,
    bias: [f64; NOISE_SOURCES],
    rng: Xoshiro256PlusPlus,
}

impl Lane {
    /// This step's inputs (the same draws in the same order as [`NoiseSampler::step`]), added to
    /// the sample's error through the step's weights.
    #[inline]
    fn step(&mut self, input: &SMatrix<f64, 9, 12>, f: &StepFactors, slots: &[(usize, usize, bool)]) {
        let mut u = SVector::<f64, 12>::zeros();
        // A local copy keeps the generator's state in registers over the draws.
        let mut rng = self.rng.clone();
        for &(j, slot, white) in slots {
            if white {
                let z: f64 = rng.sample(StandardNormal);
                u[slot] += f.white[j] * z;
            } else {
                let z: [f64; 3] = std::array::from_fn(|_| rng.sample(StandardNormal));
                let [m0, m1, end] = f.bias(j, self.bias[j], z);
                u[slot] += m0;
                u[6 + slot] += m1;
                self.bias[j] = end;
            }
        }
        self.rng = rng;
        self.x += input * u;
    }
}

/// The noise part `(phi, dV, dR)` at the weights' row of samples `first .. first + count`, the
/// same draws in the same order as [`one_sample`]; step by step across the samples, so that each
/// step's weights are read once per block.
fn weighted_samples(
    weights: &RowWeights,
    plan: &SamplingPlan,
    seed: u64,
    first: usize,
    count: usize,
) -> Vec<SVector<f64, 9>> {
    let (sources, active) = (&plan.sources, &plan.active);
    let mut lanes: Vec<Lane> = (first..first + count)
        .map(|i| {
            let mut rng = noise_stream(seed, i);
            let mut bias = [0.0; NOISE_SOURCES];
            for &j in active {
                if sources[j].process == Process::GaussMarkov {
                    bias[j] = sources[j].sigma * rng.sample::<f64, _>(StandardNormal);
                }
            }
            Lane { x: SVector::zeros(), bias, rng }
        })
        .collect();
    // Per active source: its slot among the six held inputs, and whether it is white.
    let slots: Vec<(usize, usize, bool)> = active
        .iter()
        .map(|&j| {
            let s = &sources[j];
            (j, 3 * usize::from(s.triad == Triad::Accelerometer) + s.axis, s.process == Process::White)
        })
        .collect();
    for (k, input) in weights.input.iter().enumerate() {
        let f = plan.factors(k);
        for lane in &mut lanes {
            lane.step(input, f, &slots);
        }
    }
    lanes.iter().map(|lane| lane.x).collect()
}

/// The Monte Carlo of the linear model with the random constants of `uncertainty` around `mean`
/// and the noise of `noise`, at the chosen output rows. `nominal` must be that of the problem
/// `sensitivity` was computed for. Angles by (9) on `A + dA`, `dA` the constants' plus
/// `skew(phi) A` of the noise.
pub fn noise_monte_carlo(
    sensitivity: &Sensitivity,
    nominal: &NominalSteps,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    noise: &NoiseModel,
    rows: &OutputRows,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    prepare_noise(sensitivity, nominal, mean, uncertainty, noise, rows, options)?.run(options)
}

/// [`noise_monte_carlo`] made ready, by blocks of [`NOISE_UNIT_SAMPLES`] samples.
pub(crate) fn prepare_noise<'a>(
    sensitivity: &'a Sensitivity,
    nominal: &'a NominalSteps,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    noise: &NoiseModel,
    rows: &OutputRows,
    options: &MonteCarloOptions<'a>,
) -> Result<PreparedMonteCarlo<'a>> {
    noise.validate()?;
    crate::analysis::check_runs(options.runs)?;
    if nominal.t_s != sensitivity.t_s {
        return Err(SinsError::Invalid {
            field: "nominal steps".into(),
            reason: "not those of the sensitivities' problem: compute both for the same problem".into(),
        });
    }
    let len = sensitivity.len();
    let rows = rows.resolve(len)?;
    // Where each output row is evaluated (several entries may ask for one row).
    let mut slots: Vec<Vec<usize>> = vec![Vec::new(); len];
    for (i, &r) in rows.iter().enumerate() {
        slots[r].push(i);
    }
    let plan = sampling_plan(noise, nominal);
    let mean_p = sensitivity.map.exact(mean);
    let shift: Vec<Components> = rows.iter().map(|&r| sensitivity.components(r, &mean_p)).collect();
    let extraction = sensitivity.attitude_extraction;
    // One row (the final errors, say): the weighted sum; several: the samples stepped forward.
    let weights = (rows.len() == 1).then(|| row_weights(nominal, rows[0]));
    let (runs, seed, products) = (options.runs, options.seed, options.products);
    let keep = options.keep.min(runs);
    let (unit_rows, unit_shift) = (rows.clone(), shift.clone());
    let process = move |b: usize| -> Result<MonteCarloSums> {
        let first = b * NOISE_UNIT_SAMPLES;
        let count = NOISE_UNIT_SAMPLES.min(runs - first);
        let mut sums = MonteCarloSums::zeros(unit_rows.len(), products);
        let constants = draw_samples(mean, uncertainty, seed, first, count);
        let weighted = weights.as_ref().map(|w| weighted_samples(w, &plan, seed, first, count));
        let mut x = vec![[0.0; COMPONENT_COUNT]; unit_rows.len()];
        for (k, sample) in constants.iter().enumerate() {
            let p = sensitivity.map.exact(sample);
            let evaluate =
                |row: usize, phi: &Vector3<f64>, dv: &Vector3<f64>, dr: &Vector3<f64>, x: &mut [Components]| {
                    let e = error_state_from(&(sensitivity.matrices[row] * p));
                    let a = &nominal.a[row];
                    let total = ErrorState { dv_m_s: e.dv_m_s + dv, dr_m: e.dr_m + dr, da: e.da + skew(phi) * a };
                    let c = components_of(a, &total, extraction);
                    for &slot in &slots[row] {
                        x[slot] = c;
                    }
                };
            // Row 0 is the start: no noise yet.
            if !slots[0].is_empty() {
                evaluate(0, &Vector3::zeros(), &Vector3::zeros(), &Vector3::zeros(), &mut x);
            }
            if let Some(w) = &weighted {
                let x9 = &w[k];
                let v = |o: usize| Vector3::new(x9[o], x9[o + 1], x9[o + 2]);
                evaluate(unit_rows[0], &v(0), &v(3), &v(6), &mut x);
            } else {
                let mut sampler = NoiseSampler::new(&plan.sources, &plan.active, seed, first + k);
                one_sample(nominal, &mut sampler, &plan, |row, phi, dv, dr| {
                    if !slots[row].is_empty() {
                        evaluate(row, phi, dv, dr, &mut x);
                    }
                });
            }
            for (i, xi) in x.iter().enumerate() {
                sums.add_sample(i, xi, &unit_shift[i]);
            }
            if first + k < keep {
                sums.kept.push(x.clone());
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
        unit: NOISE_UNIT_SAMPLES,
        products,
        process: Box::new(process),
    })
}
