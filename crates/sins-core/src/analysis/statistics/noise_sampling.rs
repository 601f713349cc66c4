//! The sensor noise sampled on a run's RK4 grid (docs/METHOD.md section 8): the nominal integrated
//! once and kept per step ([`NominalSteps`]), the exact one-step factors of every correlated bias per
//! distinct step length ([`SamplingPlan`]), and one sample's realisation drawn step by step
//! ([`NoiseSampler`]), shared by the linear and the exact Monte Carlo with noise.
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
//! [`crate::analysis::draw_samples`]: whoever draws sample `i` draws the same noise.
use crate::error::{Result, SinsError};
use crate::model::skew;
use crate::model::BiasStep;
use crate::model::{derivative_with_gravity, NavState};
use crate::model::{NoiseModel, Process, SourceModel, Triad, NOISE_SOURCES};
use crate::run::{integrate, Problem};
use nalgebra::{Matrix3, Vector3};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::cell::RefCell;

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
    /// Output times, s (those of [`Sensitivity::compute`](crate::run::Sensitivity::compute)).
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
    pub(crate) white: [f64; NOISE_SOURCES],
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
    pub(crate) fn bias(&self, j: usize, b: f64, z: [f64; 3]) -> [f64; 3] {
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
pub(crate) fn noise_stream(seed: u64, i: usize) -> Xoshiro256PlusPlus {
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
pub(crate) fn noise_step(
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
