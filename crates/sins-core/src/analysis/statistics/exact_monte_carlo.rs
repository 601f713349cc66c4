//! The Monte Carlo of the exact error (docs/METHOD.md section 6): the same samples as the linear
//! one, each an exact run (two navigation solutions), in SIMD lanes where the batch engine can take
//! them, with the noise realisation of its sample index when there is noise.
use crate::analysis::{
    check_runs, draw_samples, MonteCarlo, MonteCarloOptions, MonteCarloSums, OutputRows, PreparedMonteCarlo,
    Uncertainty,
};
use crate::error::Result;
use crate::model::NoiseModel;
use crate::run::Problem;
use crate::run::{ArticleParameters, Components, COMPONENT_COUNT};

/// The Monte Carlo of the exact error: [`Problem::run_nonlinear`] for each of the first `runs`
/// samples (the same samples as [`monte_carlo`](crate::analysis::monte_carlo) with the same seed), at every output row.
pub fn nonlinear_monte_carlo(
    problem: &Problem,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    exact_monte_carlo(problem, mean, uncertainty, &NoiseModel::default(), &OutputRows::All, options)
}

/// The Monte Carlo of the exact error with the random constants and the noise, at the chosen
/// rows: sample `i` is sample `i` of [`draw_samples`] (as in [`monte_carlo`](crate::analysis::monte_carlo)) and, when `noise` is
/// not zero, the noise realisation `i` of [`crate::analysis::noise_monte_carlo`] with
/// the same seed ([`Problem::run_nonlinear_with_noise`]); without noise each sample is
/// [`Problem::run_nonlinear`]. Samples run in blocks merged in order: bit-identical whatever the
/// number of threads.
pub fn exact_monte_carlo(
    problem: &Problem,
    mean: &ArticleParameters,
    uncertainty: &Uncertainty,
    noise: &NoiseModel,
    rows: &OutputRows,
    options: &MonteCarloOptions<'_>,
) -> Result<MonteCarlo> {
    prepare_exact(problem, mean, uncertainty, noise, rows, options)?
        .run(options)?
        .checked("the exact-error Monte Carlo")
}

/// Samples per block of [`exact_monte_carlo`].
pub const EXACT_UNIT_SAMPLES: usize = 16;

/// [`exact_monte_carlo`] made ready, by blocks of [`EXACT_UNIT_SAMPLES`] samples.
pub(crate) fn prepare_exact<'a>(
    problem: &'a Problem,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    noise: &NoiseModel,
    rows: &OutputRows,
    options: &MonteCarloOptions<'a>,
) -> Result<PreparedMonteCarlo<'a>> {
    check_runs(options.runs)?;
    let grid = problem.validate()?;
    let rows = rows.resolve(grid.output_rows())?;
    let plan = if noise.is_zero() { None } else { Some(crate::analysis::NoisePlan::new(problem, noise)?) };
    // The shift only steadies the sums: the linear model at the mean.
    let mean_run = mean.apply(problem)?.run_linear()?;
    let shift: Vec<Components> = rows.iter().map(|&r| row_components(&mean_run, r)).collect();
    let (runs, seed, products) = (options.runs, options.seed, options.products);
    let keep = options.keep.min(runs);
    // Without noise the samples differ only in their constant errors: the batch engine runs a
    // block of them in SIMD lanes, each equal bit for bit to its `run_nonlinear`.
    let engine = if plan.is_some() { None } else { ExactEngine::new(problem, &rows) };
    let (unit_rows, unit_shift) = (rows.clone(), shift.clone());
    let process = move |b: usize| -> Result<MonteCarloSums> {
        let first = b * EXACT_UNIT_SAMPLES;
        let count = EXACT_UNIT_SAMPLES.min(runs - first);
        let mut sums = MonteCarloSums::zeros(unit_rows.len(), products);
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
    Ok(PreparedMonteCarlo {
        runs,
        seed,
        rows,
        t_s,
        shift,
        unit: EXACT_UNIT_SAMPLES,
        products,
        process: Box::new(process),
    })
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
