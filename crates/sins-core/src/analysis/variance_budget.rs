//! The variance budget (docs/METHOD.md section 8): the variance of each of the 12 components at one
//! time from every independent source alone, the 33 random constants of [`crate::analysis`]
//! and the 18 noise processes of [`crate::model`]. The linear model makes each component a sum of
//! independent contributions, so the variances add: the sources sum to the total (the same
//! covariance as [`crate::analysis::total_covariance`]) to rounding. The angle errors (9)
//! are linearised at the mean for every source, as in the total.
use crate::analysis::{earth_map_at, EarthRow, Inputs, NoiseCovariance};
use crate::analysis::{parameter_warnings, spread_warnings, Propagation};
use crate::error::Result;
use crate::model::{NoiseModel, NOISE_SOURCES, NOISE_SOURCE_NAMES};
use crate::run::{component_rows, source_names, Components, Sensitivity, ARTICLE_PARAMETERS, EARTH_COLUMNS};

/// The variance of each component from each source at one time.
#[derive(Debug, Clone, PartialEq)]
pub struct VarianceBudget {
    /// The sources: the 33 constants (`accelerometer.bias.x` ..), then the 18 noise processes
    /// (`gyro.angle_random_walk.x` ..).
    pub sources: Vec<String>,
    /// The variance of each component from each source alone (m^2, (m/s)^2, rad^2).
    pub variance: Vec<Components>,
    /// The variance with every source at once.
    pub total: Components,
    /// The time, s.
    pub t_s: f64,
    /// The same on the ground, with a launch site: the variance of each of the nine columns of
    /// `errors_earth.csv` from each source (m^2, (m/s)^2), then the total; else `None`.
    pub earth: Option<EarthVarianceBudget>,
    /// Where the total spread passes the linear model's validity at that time (the rules of
    /// [`crate::analysis::spread_warnings`] and [`crate::analysis::parameter_warnings`]).
    pub warnings: Vec<String>,
}

/// A [`VarianceBudget`] on the ground: each source's covariance mapped by the Earth map `M` of the
/// budget's time, `diag(M P_s M^T)`; the sources are independent, so they sum to the total's.
#[derive(Debug, Clone, PartialEq)]
pub struct EarthVarianceBudget {
    /// Per source (the order of [`VarianceBudget::sources`]).
    pub variance: Vec<EarthRow>,
    /// Every source at once.
    pub total: EarthRow,
}

impl VarianceBudget {
    /// The budget of `inputs` (their uncertainty is required) at the output time nearest `at_s`
    /// (`None`: the end).
    pub fn compute(inputs: &Inputs, at_s: Option<f64>) -> Result<Self> {
        let (problem, noise) = (&inputs.problem, &inputs.noise);
        let uncertainty = inputs.required_uncertainty("a variance budget needs one")?;
        noise.validate()?;
        let mean = uncertainty.mean_for(problem)?;
        let sensitivity = Sensitivity::compute(problem)?;
        let row = sensitivity.row_at(at_s)?;
        if let Some(setup) = crate::analysis::Setup::new(inputs)? {
            return Self::aided(inputs, &setup, &sensitivity, row);
        }
        let (_, c) = Propagation::new(&sensitivity, &mean, uncertainty).at(&sensitivity, row);
        let mut sources: Vec<String> = source_names(mean.attitude).iter().map(|s| (*s).to_owned()).collect();
        let mut variance: Vec<Components> =
            (0..ARTICLE_PARAMETERS).map(|j| std::array::from_fn(|k| c[(k, j)] * c[(k, j)])).collect();
        let mut total: Components = std::array::from_fn(|k| c.row(k).norm_squared());
        let earth_map = problem.launch.as_ref().map(|frame| earth_map_at(frame, &sensitivity, row));
        // On the ground: each constant's column mapped, squared; the noise's covariance mapped.
        let mut earth: Option<EarthVarianceBudget> = earth_map.as_ref().map(|m| {
            let mc = m * c;
            let variance: Vec<EarthRow> =
                (0..ARTICLE_PARAMETERS).map(|j| std::array::from_fn(|k| mc[(k, j)] * mc[(k, j)])).collect();
            EarthVarianceBudget { variance, total: std::array::from_fn(|k| mc.row(k).norm_squared()) }
        });
        let da = sensitivity.error_state(row, &sensitivity.map.exact(&mean)).da;
        let map = component_rows(&sensitivity.nominal[row].a, &da, sensitivity.attitude_extraction);
        // A problem that ends at the budget's time: nothing later matters.
        let mut until = problem.clone();
        until.duration_s = sensitivity.t_s[row] - sensitivity.t_s[0];
        // Only the last row is wanted (the start and the end are always kept).
        until.output_every = usize::MAX;
        // The noise's covariance of the components at the budget's time, and its Earth-fixed
        // variance where there is a site.
        let noise_row = |model: &NoiseModel| -> Result<(Components, EarthRow)> {
            if until.duration_s <= 0.0 {
                return Ok(([0.0; 12], [0.0; EARTH_COLUMNS]));
            }
            let covariance = NoiseCovariance::compute(&until, model)?;
            let p = covariance.component_covariance(covariance.len() - 1, &map);
            let on_ground = earth_map.as_ref().map_or([0.0; EARTH_COLUMNS], |m| {
                let mp = m * p * m.transpose();
                std::array::from_fn(|k| mp[(k, k)])
            });
            Ok((std::array::from_fn(|k| p[(k, k)]), on_ground))
        };
        for (j, name) in NOISE_SOURCE_NAMES.iter().enumerate() {
            sources.push((*name).to_owned());
            let (v, e) = if noise.source(j).is_active() {
                noise_row(&noise.only(j))?
            } else {
                ([0.0; 12], [0.0; EARTH_COLUMNS])
            };
            variance.push(v);
            if let Some(earth) = earth.as_mut() {
                earth.variance.push(e);
            }
        }
        if !noise.is_zero() {
            let (all, on_ground) = noise_row(noise)?;
            for (t, n) in total.iter_mut().zip(all) {
                *t += n;
            }
            if let Some(earth) = earth.as_mut() {
                for (t, n) in earth.total.iter_mut().zip(on_ground) {
                    *t += n;
                }
            }
        }
        debug_assert_eq!(variance.len(), ARTICLE_PARAMETERS + NOISE_SOURCES);
        let t_s = sensitivity.t_s[row];
        let warnings = budget_warnings(problem, uncertainty, &sensitivity, row, &total);
        Ok(Self { sources, variance, total, t_s, earth, warnings })
    }

    /// The budget with `[[aiding]]` (docs/METHOD.md section 10): with the filter's gains fixed the
    /// corrected error is linear in each source, so each constant, noise process and fix row is
    /// propagated alone through the same steps and fixes, and the parts sum to the true total.
    fn aided(
        inputs: &Inputs,
        setup: &crate::analysis::Setup<'_>,
        sensitivity: &Sensitivity,
        row: usize,
    ) -> Result<Self> {
        let problem = &inputs.problem;
        let uncertainty = setup.uncertainty;
        let t_s = sensitivity.t_s[row];
        let mean_p = sensitivity.map.exact(&setup.mean);
        let da = sensitivity.error_state(row, &mean_p).da;
        let a = &sensitivity.nominal[row].a;
        let c = crate::analysis::noise_component_map(a, &component_rows(a, &da, sensitivity.attitude_extraction));
        let earth_map = problem.launch.as_ref().map(|frame| earth_map_at(frame, sensitivity, row));
        // Each source's part at the budget's row (the sweep runs on to the end: simpler than a
        // shorter problem, whose grid could differ).
        let keep = crate::analysis::Keep { parts_at: vec![row], ..Default::default() };
        let mut cov = crate::analysis::aided_covariance(setup, &keep)?;
        let (truth, parts) = (cov.truth[row], cov.parts.pop().unwrap_or_default());
        let sources = cov.source_names;
        let component = |p: &nalgebra::SMatrix<f64, 9, 9>| -> (Components, Option<EarthRow>) {
            let cp = c * p * c.transpose();
            let on_ground = earth_map.as_ref().map(|m| {
                let mp = m * cp * m.transpose();
                std::array::from_fn(|k| mp[(k, k)])
            });
            (std::array::from_fn(|k| cp[(k, k)]), on_ground)
        };
        let mut variance = Vec::with_capacity(parts.len());
        let mut earth_variance = Vec::with_capacity(parts.len());
        for p in &parts {
            let (v, e) = component(p);
            variance.push(v);
            earth_variance.extend(e);
        }
        let (total, earth_total) = component(&truth);
        let earth = earth_total.map(|total| EarthVarianceBudget { variance: earth_variance, total });
        let warnings = budget_warnings(problem, uncertainty, sensitivity, row, &total);
        Ok(Self { sources, variance, total, t_s, earth, warnings })
    }
}

/// Where the budget's total spread at `row` passes the linear model's validity.
fn budget_warnings(
    problem: &crate::run::Problem,
    uncertainty: &crate::analysis::Uncertainty,
    sensitivity: &Sensitivity,
    row: usize,
    total: &Components,
) -> Vec<String> {
    let gravity = &problem.gravity;
    let centre = (gravity.mu_m3_s2 > 0.0).then_some(gravity.earth_center_m);
    let position = [sensitivity.nominal[row].r_m];
    let mut warnings = parameter_warnings(uncertainty);
    warnings.extend(spread_warnings(
        &[sensitivity.t_s[row]],
        &[total.map(f64::sqrt)],
        centre.map(|c| (&position[..], c)),
    ));
    warnings
}
