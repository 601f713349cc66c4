//! The Monte Carlo of the linear model with sensor noise (docs/METHOD.md section 8): each sample
//! draws the random constants (as [`crate::analysis::monte_carlo`] does, pushed through the
//! sensitivities) and a realisation of every noise process on the run's RK4 grid, and integrates
//! the phi form of (8) driven by it along the nominal, which is integrated once
//! ([`NominalSteps`]) and shared by every sample.
//!
//! # The sampling rule, per RK4 step of length h (split steps included)
//! - White noise of PSD `N^2`: one draw `N / sqrt(h) z` per step, held over the four stages
//!   (independent draws per stage would give 10/36 of the variance).
//! - Gauss-Markov bias `(s, T)`: `b(0) = s z`; random walk `K`: `b(0) = 0`. Over each step three
//!   draws give, exactly for any `h/T` ([`crate::model`]), the bias's mean `m0` and first
//!   Legendre moment `m1` over the step and its end value `b+` (the next step's start), jointly
//!   Gaussian given its start; the four stages see `m0 - m1`, `m0`, `m0`, `m0 + m1`, the bias's
//!   straight line over the step in the least-squares sense (for `h << T` the line between its
//!   ends). Its integrals over the step, of `b` and of `t b`, are then exact: the Monte Carlo is
//!   right for a correlation time far below the step, where the bias acts as white noise.
//!
//! # Reproducibility
//! Sample `i`'s noise comes from xoshiro256++ whose state is drawn from `ChaCha8` keyed by the seed
//! (and a tag that keeps it apart from the constants' streams) on stream `i`; its constants are sample `i` of
//! [`crate::analysis::draw_samples`]. Samples are processed in blocks of [`BLOCK`] and their sums
//! merged in block order, so a seed gives bit-identical results whatever the number of threads.
use crate::analysis::{draw_samples, MonteCarlo, MonteCarloOptions, MonteCarloSums, Prepared, Rows, Uncertainty};
use crate::error::{Result, SinsError};
use crate::model::skew;
use crate::model::BiasStep;
use crate::model::ErrorState;
use crate::model::{derivative_with_gravity, NavState};
use crate::model::{NoiseModel, Process, SourceModel, Triad, NOISE_SOURCES};
use crate::run::{components_of, error_state_from, ArticleParameters, Components, Sensitivity, COMPONENT_COUNT};
use crate::run::{integrate, Problem};
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::cell::RefCell;

/// Samples per parallel block.
pub const BLOCK: usize = 64;

/// At most this many bytes of nominal stages are kept (one [`Stage`] per RK4 stage).
pub const MAX_NOMINAL_BYTES: usize = 1 << 31;

/// What the phi form of (8) needs of the nominal at one RK4 stage.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stage {
    /// The nominal attitude `A`.
    pub a: Matrix3<f64>,
    /// `skew(A W)`, s^-2 times m.
    pub specific_force_skew: Matrix3<f64>,
    /// The gravity gradient `G`, s^-2.
    pub gradient: Matrix3<f64>,
}

/// One RK4 step of the run (a split step's two parts are two steps).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NominalStep {
    /// Its length, s.
    pub h_s: f64,
    /// Its four stages (the nominal states RK4 evaluates, in order).
    pub stages: [Stage; 4],
    /// The index of the output row it ends on, if it ends on one.
    pub output_row: Option<usize>,
}

/// The nominal along the run, integrated once: every step's stages and the output rows' times and
/// attitudes.
#[derive(Debug, Clone, PartialEq)]
pub struct NominalSteps {
    /// The steps in order.
    pub steps: Vec<NominalStep>,
    /// Output times, s (those of [`Sensitivity::compute`]).
    pub t_s: Vec<f64>,
    /// The nominal attitude at each output time.
    pub a: Vec<Matrix3<f64>>,
}

impl NominalSteps {
    /// Integrates the nominal of `problem` by the run's RK4 on its grid, keeping every stage.
    pub fn compute(problem: &Problem) -> Result<Self> {
        let grid = problem.validate()?;
        let bytes = grid.steps.saturating_mul(2 * std::mem::size_of::<NominalStep>());
        if bytes > MAX_NOMINAL_BYTES {
            return Err(SinsError::OutOfRange {
                field: "step_s".into(),
                value: problem.step_s,
                reason: format!(
                    "{} steps of nominal stages need about {bytes} bytes (at most {MAX_NOMINAL_BYTES}) for the noise Monte Carlo",
                    grid.steps
                ),
            });
        }
        let gravity = problem.gravity;
        let stages: RefCell<Vec<Stage>> = RefCell::new(Vec::with_capacity(4));
        let mut out = Self {
            steps: Vec::with_capacity(grid.steps + 16),
            t_s: Vec::with_capacity(grid.output_rows()),
            a: Vec::with_capacity(grid.output_rows()),
        };
        let mut last_s = grid.start_s;
        integrate(
            &grid,
            &problem.flight,
            problem.initial_state(),
            |inputs| *inputs,
            |n: &NavState, inputs| {
                let (g, gradient) = gravity.acceleration_and_gradient(&n.r_m);
                stages.borrow_mut().push(Stage {
                    a: n.a,
                    specific_force_skew: skew(&(n.a * inputs.accel_m_s2)),
                    gradient,
                });
                derivative_with_gravity(n, inputs, &g)
            },
            NavState::is_finite,
            problem.cancel.as_deref(),
            |t_s, n, _, output| {
                gravity.check_distance("the nominal position", t_s, &n.r_m)?;
                let mut s = stages.borrow_mut();
                if s.len() == 4 {
                    out.steps.push(NominalStep {
                        h_s: t_s - last_s,
                        stages: [s[0], s[1], s[2], s[3]],
                        output_row: output.then_some(out.t_s.len()),
                    });
                }
                s.clear();
                last_s = t_s;
                if output {
                    out.t_s.push(t_s);
                    out.a.push(n.a);
                }
                Ok(())
            },
        )?;
        Ok(out)
    }
}

/// The factors of each active source's draws over a step of one length.
#[derive(Debug, Clone, Copy)]
pub(crate) struct StepFactors {
    /// White: `N / sqrt(h)`.
    white: [f64; NOISE_SOURCES],
    /// A bias: the mean of `(m0, m1, b+)` per unit of its start value ([`BiasStep::alpha`]).
    alpha: [[f64; 3]; NOISE_SOURCES],
    /// A bias: the lower-triangular factor of their covariance given the start.
    factor: [[[f64; 3]; 3]; NOISE_SOURCES],
}

impl StepFactors {
    fn new(h: f64, sources: &[SourceModel; NOISE_SOURCES]) -> Self {
        let mut f = Self {
            white: [0.0; NOISE_SOURCES],
            alpha: [[0.0; 3]; NOISE_SOURCES],
            factor: [[[0.0; 3]; 3]; NOISE_SOURCES],
        };
        for (j, s) in sources.iter().enumerate() {
            match s.process {
                Process::White => f.white[j] = s.psd.sqrt() / h.sqrt(),
                Process::GaussMarkov | Process::RandomWalk => {
                    let step = BiasStep::new(h, s.decay_per_s, s.psd);
                    f.alpha[j] = step.alpha;
                    f.factor[j] = step.cholesky();
                }
            }
        }
        f
    }

    /// Bias `j` over the step from its start value `b` and three standard normals `z`:
    /// `(m0, m1, b+)`.
    #[inline]
    fn bias(&self, j: usize, b: f64, z: [f64; 3]) -> [f64; 3] {
        let (a, l) = (&self.alpha[j], &self.factor[j]);
        [
            a[0] * b + l[0][0] * z[0],
            a[1] * b + l[1][0] * z[0] + l[1][1] * z[1],
            a[2] * b + l[2][0] * z[0] + l[2][1] * z[1] + l[2][2] * z[2],
        ]
    }
}

/// What sampling the noise needs, once per problem: the sources, the active ones, and the factors
/// of every step (one set per distinct step length: the grid's and its split steps').
#[derive(Debug, Clone)]
pub(crate) struct SamplingPlan {
    pub(crate) sources: [SourceModel; NOISE_SOURCES],
    pub(crate) active: Vec<usize>,
    factors: Vec<StepFactors>,
    /// Per step, its entry in `factors`.
    per_step: Vec<u32>,
}

impl SamplingPlan {
    /// Number of steps planned.
    pub(crate) fn steps(&self) -> usize {
        self.per_step.len()
    }

    /// The factors of step `k`.
    #[inline]
    pub(crate) fn factors(&self, k: usize) -> &StepFactors {
        &self.factors[self.per_step[k] as usize]
    }
}

/// The noise stream of sample `i`: xoshiro256++ (Blackman and Vigna, 2019; passes `BigCrush`), whose
/// `u64` is several times cheaper than `ChaCha8`'s without SIMD (the 18 normals per step and
/// sample are the Monte Carlo's largest cost), its state keyed by `ChaCha8` from (seed, sample
/// index), so samples stay independent and reproducible.
fn noise_stream(seed: u64, i: usize) -> Xoshiro256PlusPlus {
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..24].copy_from_slice(b"sins-noise-mc-v1");
    let mut keyed = ChaCha8Rng::from_seed(key);
    keyed.set_stream(i as u64);
    let mut state = [0u8; 32];
    for (chunk, word) in state.chunks_exact_mut(8).zip(std::iter::repeat_with(|| keyed.random::<u64>())) {
        chunk.copy_from_slice(&word.to_le_bytes());
    }
    // An all-zero state (probability 2^-256) is replaced by the crate's own fixed seed.
    Xoshiro256PlusPlus::from_seed(state)
}

/// One RK4 step of the phi form of (8) from `(phi, dV, dR)` with the gyro and accelerometer noise
/// `ug`, `ua` at the step's start, middle (the two middle stages) and end.
#[inline]
fn noise_step(
    step: &NominalStep,
    (phi, dv, dr): (&Vector3<f64>, &Vector3<f64>, &Vector3<f64>),
    ug: &[Vector3<f64>; 3],
    ua: &[Vector3<f64>; 3],
) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let h = step.h_s;
    let derivative = |k: usize, phi: &Vector3<f64>, dv: &Vector3<f64>, dr: &Vector3<f64>| {
        let s = &step.stages[k];
        let input = [0, 1, 1, 2][k];
        (s.a * ug[input], s.a * ua[input] - s.specific_force_skew * phi + s.gradient * dr, *dv)
    };
    let k1 = derivative(0, phi, dv, dr);
    let k2 = derivative(1, &(phi + 0.5 * h * k1.0), &(dv + 0.5 * h * k1.1), &(dr + 0.5 * h * k1.2));
    let k3 = derivative(2, &(phi + 0.5 * h * k2.0), &(dv + 0.5 * h * k2.1), &(dr + 0.5 * h * k2.2));
    let k4 = derivative(3, &(phi + h * k3.0), &(dv + h * k3.1), &(dr + h * k3.2));
    (
        phi + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
        dv + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
        dr + h / 6.0 * (k1.2 + 2.0 * k2.2 + 2.0 * k3.2 + k4.2),
    )
}

/// The noise of one sample, step by step: the draws of the sampling rule (module doc) in the
/// order every Monte Carlo of this crate takes them, so that the linear and the exact-error Monte
/// Carlo with one seed see the same realisation.
pub(crate) struct NoiseSampler<'a> {
    sources: &'a [SourceModel; NOISE_SOURCES],
    active: &'a [usize],
    /// Bias values per source (white entries unused): their start-of-step values.
    bias: [f64; NOISE_SOURCES],
    rng: Xoshiro256PlusPlus,
}

impl<'a> NoiseSampler<'a> {
    /// Sample `i` of `seed`: its stream, and the Gauss-Markov biases drawn at the start.
    pub(crate) fn new(sources: &'a [SourceModel; NOISE_SOURCES], active: &'a [usize], seed: u64, i: usize) -> Self {
        let mut rng = noise_stream(seed, i);
        let mut bias = [0.0; NOISE_SOURCES];
        for &j in active {
            if sources[j].process == Process::GaussMarkov {
                bias[j] = sources[j].sigma * rng.sample::<f64, _>(StandardNormal);
            }
        }
        Self { sources, active, bias, rng }
    }

    /// The next step's noise: gyro and accelerometer noise (body axes) at the step's start,
    /// middle (the two middle stages) and end.
    #[inline]
    pub(crate) fn step(&mut self, f: &StepFactors) -> ([Vector3<f64>; 3], [Vector3<f64>; 3]) {
        // Per triad: the held value (white noise plus the biases' means) and the biases' slope.
        let (mut held, mut slope) = ([Vector3::zeros(); 2], [Vector3::zeros(); 2]);
        for &j in self.active {
            let s = &self.sources[j];
            let t = usize::from(s.triad == Triad::Accelerometer);
            if s.process == Process::White {
                let z: f64 = self.rng.sample(StandardNormal);
                held[t][s.axis] += f.white[j] * z;
            } else {
                let z: [f64; 3] = std::array::from_fn(|_| self.rng.sample(StandardNormal));
                let [m0, m1, end] = f.bias(j, self.bias[j], z);
                held[t][s.axis] += m0;
                slope[t][s.axis] += m1;
                self.bias[j] = end;
            }
        }
        let u = |t: usize| [held[t] - slope[t], held[t], held[t] + slope[t]];
        (u(0), u(1))
    }
}

/// The sampling plan of `noise` on `nominal`'s steps.
pub(crate) fn sampling_plan(noise: &NoiseModel, nominal: &NominalSteps) -> SamplingPlan {
    let sources = noise.sources();
    let active: Vec<usize> = (0..NOISE_SOURCES).filter(|&j| sources[j].is_active()).collect();
    let mut lengths: std::collections::HashMap<u64, u32> = std::collections::HashMap::new();
    let mut factors = Vec::new();
    let per_step = nominal
        .steps
        .iter()
        .map(|s| {
            *lengths.entry(s.h_s.to_bits()).or_insert_with(|| {
                factors.push(StepFactors::new(s.h_s, &sources));
                u32::try_from(factors.len() - 1).expect("fewer distinct step lengths than steps")
            })
        })
        .collect();
    SamplingPlan { sources, active, factors, per_step }
}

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
    rows: &Rows,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    prepare_noise(sensitivity, nominal, mean, uncertainty, noise, rows, options)?.run(options)
}

/// [`noise_monte_carlo`] made ready, by blocks of [`BLOCK`] samples.
pub(crate) fn prepare_noise<'a>(
    sensitivity: &'a Sensitivity,
    nominal: &'a NominalSteps,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    noise: &NoiseModel,
    rows: &Rows,
    options: &MonteCarloOptions<'a>,
) -> Result<Prepared<'a>> {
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
    let (runs, seed) = (options.runs, options.seed);
    let keep = options.keep.min(runs);
    let (unit_rows, unit_shift) = (rows.clone(), shift.clone());
    let process = move |b: usize| -> Result<MonteCarloSums> {
        let first = b * BLOCK;
        let count = BLOCK.min(runs - first);
        let mut sums = MonteCarloSums::zeros(unit_rows.len());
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
    Ok(Prepared { runs, seed, rows, t_s, shift, unit: BLOCK, process: Box::new(process) })
}
