//! The variance budget (docs/METHOD.md section 8): the variance of each of the 12 components at one
//! time from every independent source alone, the 33 random constants of [`crate::analysis`]
//! and the 18 noise processes of [`crate::model`]. The linear model makes each component a sum of
//! independent contributions, so the variances add: the sources sum to the total (the same
//! covariance as [`crate::analysis::total_covariance`]) to rounding. The angle errors (9)
//! are linearised at the mean for every source, as in the total.
use crate::analysis::{parameter_warnings, spread_warnings, Propagation};
use crate::analysis::{Inputs, NoiseCovariance};
use crate::error::Result;
use crate::model::{NoiseModel, NOISE_SOURCES, NOISE_SOURCE_NAMES};
use crate::run::{component_rows, source_names, Components, Sensitivity, ARTICLE_PARAMETERS};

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
    /// Where the total spread passes the linear model's validity at that time (the rules of
    /// [`crate::analysis::spread_warnings`] and [`crate::analysis::parameter_warnings`]).
    pub warnings: Vec<String>,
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
        let (_, c) = Propagation::new(&sensitivity, &mean, uncertainty).at(&sensitivity, row);
        let mut sources: Vec<String> = source_names(mean.attitude).iter().map(|s| (*s).to_owned()).collect();
        let mut variance: Vec<Components> =
            (0..ARTICLE_PARAMETERS).map(|j| std::array::from_fn(|k| c[(k, j)] * c[(k, j)])).collect();
        let mut total: Components = std::array::from_fn(|k| c.row(k).norm_squared());
        let da = sensitivity.error_state(row, &sensitivity.map.exact(&mean)).da;
        let map = component_rows(&sensitivity.nominal[row].a, &da, sensitivity.attitude_extraction);
        // A problem that ends at the budget's time: nothing later matters.
        let mut until = problem.clone();
        until.duration_s = sensitivity.t_s[row] - sensitivity.t_s[0];
        // Only the last row is wanted (the start and the end are always kept).
        until.output_every = usize::MAX;
        let noise_row = |model: &NoiseModel| -> Result<Components> {
            if until.duration_s <= 0.0 {
                return Ok([0.0; 12]);
            }
            let covariance = NoiseCovariance::compute(&until, model)?;
            Ok(covariance.component_variance(covariance.len() - 1, &map))
        };
        for (j, name) in NOISE_SOURCE_NAMES.iter().enumerate() {
            sources.push((*name).to_owned());
            variance.push(if noise.source(j).is_active() { noise_row(&noise.only(j))? } else { [0.0; 12] });
        }
        if !noise.is_zero() {
            let all = noise_row(noise)?;
            for (t, n) in total.iter_mut().zip(all) {
                *t += n;
            }
        }
        debug_assert_eq!(variance.len(), ARTICLE_PARAMETERS + NOISE_SOURCES);
        let t_s = sensitivity.t_s[row];
        let gravity = &problem.gravity;
        let centre = (gravity.mu_m3_s2 > 0.0).then_some(gravity.earth_center_m);
        let position = [sensitivity.nominal[row].r_m];
        let mut warnings = parameter_warnings(uncertainty);
        warnings.extend(spread_warnings(&[t_s], &[total.map(f64::sqrt)], centre.map(|c| (&position[..], c))));
        Ok(Self { sources, variance, total, t_s, warnings })
    }
}
