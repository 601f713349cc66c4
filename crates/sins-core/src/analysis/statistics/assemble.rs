//! The statistics of a problem, assembled: the covariance (constants plus noise), the Monte Carlos
//! of the plan (computed here, or finished from sums merged elsewhere), their warnings.
use crate::analysis::{
    check_covariance, covariance, prepare_exact, prepare_linear, validity_warnings, Covariance, Distribution,
    MonteCarlo, MonteCarloOptions, MonteCarloSums, PreparedMonteCarlo, EXACT_UNIT_SAMPLES, LINEAR_UNIT_SAMPLES,
};
use crate::analysis::{
    prepare_noise, EarthStatistics, Inputs, MonteCarloPlan, NedStatistics, NominalSteps, OutputRows, Uncertainty,
    STATISTICS_NEED_ONE,
};
use crate::error::{Result, SinsError};
use crate::model::NoiseModel;
use crate::run::{ArticleParameters, Problem};
use crate::run::{Components, Sensitivity, COMPONENT_COUNT};

/// Everything the statistics of one scenario give: the covariance against time and, if asked,
/// the Monte Carlo of the linear model and of the exact error, at the chosen output rows
/// ([`statistics_with_parts`]; every row from [`statistics`]), the sensor noise included when there is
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
    /// The statistics on the ground, with a launch site (or a geodetic flight's).
    pub earth: Option<EarthStatistics>,
    /// The statistics in the local level (north-east-down, roll, pitch, heading), for a geodetic
    /// (aircraft) flight.
    pub ned: Option<NedStatistics>,
    /// What aiding adds (`[[aiding]]`): the filter's own and the free sigma, the fixes, the NEES;
    /// `covariance` is then the true covariance of the corrected error.
    pub aided: Option<crate::analysis::AidedStatistics>,
    /// Spreads beyond the linear model's validity ([`STATISTICS_LINEARITY_LIMIT`](crate::analysis::STATISTICS_LINEARITY_LIMIT) on 3 sigma).
    pub warnings: Vec<String>,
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
/// ([`monte_carlo`](crate::analysis::monte_carlo) without noise, [`crate::analysis::noise_monte_carlo`] with it) and
/// `plan.nonlinear_runs` of the exact error ([`exact_monte_carlo`](crate::analysis::exact_monte_carlo)), at `plan.rows`, with the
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
    let aided_setup = crate::analysis::Setup::new(inputs)?;
    if aided_setup.is_some() {
        refuse_with_aiding(nonlinear_runs, matches!(source, SumsSource::Given { .. }))?;
    }
    let with_fixes = aided_setup.as_ref().is_some_and(|s| !s.fixes.is_empty());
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
    // With aiding the true covariance of the corrected error replaces the free one.
    let products = problem.launch.is_some();
    let (full, aided, filter_mc) = match &aided_setup {
        Some(setup) => {
            let plan = (runs, seed, KEPT_SAMPLES, products);
            let (truth, aided, mc) = crate::analysis::aided_statistics(setup, &sensitivity, &full, &selected, plan)?;
            (truth, Some(aided), mc)
        }
        None => (full, None, None),
    };
    let warnings = validity_warnings(&full, uncertainty, &sensitivity, &problem.gravity);
    let cancel = problem.cancel.as_deref();
    let progress = match &source {
        SumsSource::Compute(progress) => *progress,
        SumsSource::Given { .. } => None,
    };
    // With a site the Monte Carlos sum the products too: the Earth-fixed spread maps their covariance.
    let options = |runs| MonteCarloOptions { runs, seed, keep: KEPT_SAMPLES, progress, cancel, products };
    let (mut given_linear, mut given_exact) = match source {
        SumsSource::Compute(_) => (None, None),
        SumsSource::Given { linear, exact } => (Some(linear), Some(exact)),
    };
    // Computed here, or finished from the sums given (their rows checked).
    let finish =
        |prepared: PreparedMonteCarlo<'_>, given: Option<Option<MonteCarloSums>>, what: &str| -> Result<MonteCarlo> {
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
    let noise_nominal = if runs > 0 && !with_fixes { nominal_for_noise(problem, noise)? } else { None };
    let filter_mc = filter_mc.map(|m| m.monte_carlo).map(|m| m.checked("the filter's Monte Carlo")).transpose()?;
    let monte_carlo = (runs > 0 && !with_fixes)
        .then(|| {
            let given = given_linear.take().map(Option::<&MonteCarloSums>::cloned);
            let nominal = noise_nominal.as_ref();
            let prepared =
                prepare_linear_model(&sensitivity, nominal, &mean, uncertainty, noise, rows, &options(runs))?;
            finish(prepared, given, "linear")?.checked("the linear-model Monte Carlo")
        })
        .transpose()?
        .or(filter_mc);
    let nonlinear = (nonlinear_runs > 0)
        .then(|| {
            let given = given_exact.take().map(Option::<&MonteCarloSums>::cloned);
            let prepared = prepare_exact(problem, &mean, uncertainty, noise, rows, &options(nonlinear_runs))?;
            finish(prepared, given, "nonlinear")?.checked("the exact-error Monte Carlo")
        })
        .transpose()?;
    let pick = |v: &[Components]| -> Vec<Components> { selected.iter().map(|&r| v[r]).collect() };
    let t_s: Vec<f64> = selected.iter().map(|&r| full.t_s[r]).collect();
    let covariance = Covariance {
        t_s: t_s.clone(),
        mean: pick(&full.mean),
        sigma: pick(&full.sigma),
        covariance: selected.iter().map(|&r| full.covariance[r]).collect(),
    };
    let (earth, ned) = on_the_earth(problem, &sensitivity, &selected, &covariance, [&monte_carlo, &nonlinear])?;
    let parts = VarianceParts { t_s, constants: pick(&constants_variance), noise: pick(&noise_variance) };
    let distribution = uncertainty.distribution;
    Ok((Statistics { distribution, covariance, monte_carlo, nonlinear, earth, ned, aided, warnings }, parts))
}

/// What the statistics do not do with `[[aiding]]`: the exact error in closed loop, and the
/// Monte Carlo sums merged elsewhere (Dask).
fn refuse_with_aiding(nonlinear_runs: usize, given: bool) -> Result<()> {
    if nonlinear_runs > 0 {
        return Err(SinsError::CountOutOfRange {
            field: "nonlinear_runs".into(),
            value: nonlinear_runs,
            reason: "with [[aiding]] the exact SINS would need the filter's corrections fed back into the nonlinear \
                     navigation (closed loop), which is not implemented: use runs (the filter's Monte Carlo on the \
                     linear model) and nonlinear_runs = 0"
                .into(),
        });
    }
    if given {
        return Err(SinsError::Invalid {
            field: "aiding".into(),
            reason: "the filter's Monte Carlo runs in this process: its sums are not split into units for a cluster"
                .into(),
        });
    }
    Ok(())
}

/// The statistics on the ground (with a site) and in the local level (a geodetic flight) of the
/// covariance and Monte Carlos at the rows `selected` of `sensitivity`.
fn on_the_earth(
    problem: &Problem,
    sensitivity: &Sensitivity,
    selected: &[usize],
    covariance: &Covariance,
    [monte_carlo, nonlinear]: [&Option<MonteCarlo>; 2],
) -> Result<(Option<EarthStatistics>, Option<NedStatistics>)> {
    let Some(frame) = problem.launch.as_ref() else { return Ok((None, None)) };
    let (start_s, nominal): (f64, Vec<_>) =
        (sensitivity.t_s[0], selected.iter().map(|&r| sensitivity.nominal[r]).collect());
    let r_m: Vec<_> = nominal.iter().map(|n| n.r_m).collect();
    let earth = EarthStatistics::compute(frame, start_s, &r_m, covariance, monte_carlo.as_ref(), nonlinear.as_ref())?;
    let ned = problem.geodetic_flight.then(|| {
        NedStatistics::compute(frame, start_s, &nominal, covariance, monte_carlo.as_ref(), nonlinear.as_ref())
    });
    Ok((Some(earth), ned))
}

/// Which Monte Carlo of the statistics.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sampling {
    /// The linear model ([`monte_carlo`](crate::analysis::monte_carlo), with noise [`crate::analysis::noise_monte_carlo`]).
    Linear,
    /// The exact error ([`exact_monte_carlo`](crate::analysis::exact_monte_carlo)).
    Exact,
}

/// Samples per unit of a Monte Carlo of the statistics: [`LINEAR_UNIT_SAMPLES`] for the linear model without
/// noise, [`crate::analysis::NOISE_UNIT_SAMPLES`] with noise, [`EXACT_UNIT_SAMPLES`] for the exact error.
#[must_use]
pub fn unit_samples(sampling: Sampling, noise_is_zero: bool) -> usize {
    match (sampling, noise_is_zero) {
        (Sampling::Linear, true) => LINEAR_UNIT_SAMPLES,
        (Sampling::Linear, false) => crate::analysis::NOISE_UNIT_SAMPLES,
        (Sampling::Exact, _) => EXACT_UNIT_SAMPLES,
    }
}

/// The number of units of `runs` samples of `sampling` with sensor noise `noise` (which decides
/// the linear model's unit).
#[must_use]
pub fn unit_count(noise: &NoiseModel, sampling: Sampling, runs: usize) -> usize {
    runs.div_ceil(unit_samples(sampling, noise.is_zero()))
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
    if crate::analysis::Setup::new(inputs)?.is_some() {
        refuse_with_aiding(0, true)?;
    }
    let mean = uncertainty.mean_for(problem)?;
    let runs = match sampling {
        Sampling::Linear => plan.runs,
        Sampling::Exact => plan.nonlinear_runs,
    };
    let products = problem.launch.is_some();
    let options =
        MonteCarloOptions { runs, seed: plan.seed, keep: KEPT_SAMPLES, progress: None, cancel: None, products };
    match sampling {
        Sampling::Linear => {
            let sensitivity = Sensitivity::compute(problem)?;
            let nominal = nominal_for_noise(problem, noise)?;
            let prepared =
                prepare_linear_model(&sensitivity, nominal.as_ref(), &mean, uncertainty, noise, rows, &options)?;
            prepared.partials(units)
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

/// The nominal per RK4 step that the linear model's Monte Carlo with noise integrates along
/// (`None` without noise: the samples are pushed through the sensitivities alone).
fn nominal_for_noise(problem: &Problem, noise: &NoiseModel) -> Result<Option<NominalSteps>> {
    if noise.is_zero() {
        return Ok(None);
    }
    NominalSteps::compute(problem).map(Some)
}

/// The linear model's Monte Carlo, prepared: through the sensitivities without noise
/// ([`prepare_linear`]), along `nominal` with it ([`prepare_noise`]).
fn prepare_linear_model<'a>(
    sensitivity: &'a Sensitivity,
    nominal: Option<&'a NominalSteps>,
    mean: &'a ArticleParameters,
    uncertainty: &'a Uncertainty,
    noise: &NoiseModel,
    rows: &OutputRows,
    options: &MonteCarloOptions<'a>,
) -> Result<PreparedMonteCarlo<'a>> {
    match nominal {
        Some(nominal) => prepare_noise(sensitivity, nominal, mean, uncertainty, noise, rows, options),
        None => prepare_linear(sensitivity, mean, uncertainty, rows, options),
    }
}
